"""The lmfit :class:`~lmfit.Model` of a closed-form coherence model.

A module of its own so that lmfit (~0.4 s to import, with pandas and scipy.stats) is
imported on the first fit (:func:`roadsurf.coherence.closed_forms.get_model`), not with
roadsurf: generating roads, tracks and studies never needs it.
"""

from __future__ import annotations

from typing import Any

import lmfit
import numpy as np

__all__ = ["CoherenceModel"]


class CoherenceModel(lmfit.Model):
    """lmfit Model of ``gamma(x, r)`` with bounds and a data-driven ``guess``.

    Parameters
    ----------
    spec : ModelSpec
        The registered model (:func:`roadsurf.coherence.closed_forms.model_spec`):
        its function ``f(x, r, **params)``, name, parameter hints and guess.
    **kwargs
        Passed to :class:`lmfit.Model`.
    """

    def __init__(self, spec: Any, **kwargs: Any) -> None:
        super().__init__(spec.func, independent_vars=["x", "r"], name=spec.name, **kwargs)
        self.spec = spec
        for p, h in spec.hints.items():
            self.set_param_hint(p, **h)

    def guess(self, data: Any, x: Any = None, r: Any = None, **kws: Any) -> lmfit.Parameters:
        """Starting values from the data (``x``: 2 pi n b; ``r``: n / n_max)."""
        g = np.asarray(data, dtype=float).ravel()
        xx = np.asarray(x, dtype=float).ravel()
        rr = np.zeros_like(xx) if r is None else np.broadcast_to(r, np.shape(x)).ravel()
        vals = self.spec.guess(g, xx, rr)
        pars = self.make_params()
        for k, v in vals.items():
            h = self.spec.hints[k]
            pars[k].set(value=float(np.clip(v, h["min"], h["max"])))
        return lmfit.models.update_param_vals(pars, self.prefix, **kws)
