"""Cross-PSD and coherence between parallel lines of an isotropic road surface.

Two parallel lines a lateral distance ``b`` (m) apart on a homogeneous
isotropic surface (2D spectrum of :mod:`roadsurf.isotropic`) have the real
one-sided cross-PSD ``S12(n, b)`` (m^3) and the coherence
``gamma(n, b) = S12 / Gd`` (real, NOT squared, ``gamma(n, 0) = 1``), given on
the reporting band ``[n_min, n_max]``.

Modules: :mod:`~roadsurf.coherence.semi_analytical` (:func:`cross_psd`,
:func:`coherence`, the Matern closed form), :mod:`~roadsurf.coherence.closed_forms`
(lmfit models of ``gamma(x)``, ``x = 2 pi n b``), :mod:`~roadsurf.coherence.estimation`
(Welch estimate from a measured pair), :mod:`~roadsurf.coherence.fit`
(:func:`fit_coherence`, :class:`CoherenceFit`). This package face re-exports
their public names. See docs/coherence.md (derivation, quadrature, accuracy).

``roadsurf.coherence`` as an attribute of :mod:`roadsurf` is the function
:func:`coherence`; this package is reached with ``import roadsurf.coherence``
or ``from roadsurf.coherence import ...``.
"""

from __future__ import annotations

from .closed_forms import ModelSpec, coherence_models, get_model, model_spec
from .estimation import CoherenceEstimate, estimate_coherence
from .fit import CLIP_TOLERANCE, CoherenceFit, fit_coherence
from .semi_analytical import (
    as_frequencies,
    as_separations,
    coherence,
    cross_psd,
    matern_coherence,
)

__all__ = [
    "CLIP_TOLERANCE",
    "CoherenceEstimate",
    "CoherenceFit",
    "ModelSpec",
    "as_frequencies",
    "as_separations",
    "coherence",
    "coherence_models",
    "cross_psd",
    "estimate_coherence",
    "fit_coherence",
    "get_model",
    "matern_coherence",
    "model_spec",
]
