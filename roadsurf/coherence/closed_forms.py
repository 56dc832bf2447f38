"""Closed-form coherence models ``gamma(x, r)`` (lmfit), ``x = 2 pi n b``,
``r = n / n_max``: the registry behind :func:`roadsurf.fit_coherence`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import special

from .semi_analytical import matern_coherence

if TYPE_CHECKING:
    from .lmfit_model import CoherenceModel

__all__ = ["ModelSpec", "coherence_models", "get_model", "model_spec"]

# Every model is a function of the independent variables ``x = 2 pi n |b|`` and
# ``r = n / n_max`` (``r = 0`` when the band is unbounded or unknown). The
# x-only models ignore ``r``.
#
# Choice (docs/coherence.md): ``bessel`` (Matern) is the default closed form. With
# the 2D spectrum continued to n_outer = 8 n_max the isotropic coherence is the
# Matern form to 0.0012 (w = 2) on the reporting band; ``edge-matern`` (the
# asymptotic correction for a hard cut AT n_max, in r = n/n_max) fits it no better
# (0.0012, its c's -> 0) and is kept only for the hard-band spectrum (n_outer = n_max).

def _f_bessel(x: np.ndarray, r: np.ndarray, w: float = 2.0) -> np.ndarray:
    return matern_coherence(x, w)


def _f_exp_power(x: np.ndarray, r: np.ndarray, a: float = 1.0, p: float = 1.0) -> np.ndarray:
    return np.exp(-np.power(np.abs(x) / a, p))


def _f_rational(x: np.ndarray, r: np.ndarray, a: float = 1.0, p: float = 2.0,
                q: float = 1.0) -> np.ndarray:
    return np.power(1.0 + np.power(np.abs(x) / a, p), -q)


def _f_edge_matern(x: np.ndarray, r: np.ndarray, w: float = 2.0, c0: float = 1.0,
                   c1: float = 1.0, c2: float = 1.0) -> np.ndarray:
    x = np.abs(np.asarray(x, dtype=float))
    r = np.clip(np.asarray(r, dtype=float), 0.0, 1.0)
    x, r = np.broadcast_arrays(x, r)
    out = matern_coherence(x, w)
    on = (r > 0) & (x > 0)
    if np.any(on):
        xo, ro = x[on], r[on]
        q = np.sqrt((1.0 - ro) * (1.0 + ro))
        y = xo * q / ro              # 2 pi b sqrt(n_max^2 - n^2)
        out = np.array(out, dtype=float)
        j0 = special.j0(y)
        t = ro * q / xo              # = sqrt(1 - r^2) / (2 pi b n_max): expansion parameter
        out[on] += ro**w * (c0 * j0 + c1 * w * t * special.j1(y)
                            - c2 * w * (w + 2.0) * t * t * j0)
    return out


@dataclass(frozen=True)
class ModelSpec:
    """A registered closed-form coherence model: function ``f(x, r, **params)``, formula,
    source, parameter hints (value, min, max), whether it uses ``r = n / n_max``, the
    data-driven starting values, and the parameters that act only through ``r``."""

    name: str
    func: Callable[..., np.ndarray]
    formula: str
    source: str
    hints: dict[str, dict[str, float]]
    band_aware: bool
    guess: Callable[[np.ndarray, np.ndarray, np.ndarray], dict[str, float]]
    #: Parameters that act only through ``r = n / n_max`` (no effect when ``r = 0``,
    #: i.e. ``n_max = inf``: a measured fit keeps them at their start values, unfitted).
    band_params: tuple[str, ...] = ()


def _x_at(gamma: np.ndarray, x: np.ndarray, level: float) -> float:
    """First ``x`` where the data fall below ``level`` (guess helper)."""
    order = np.argsort(x)
    xs, gs = x[order], gamma[order]
    below = np.flatnonzero(gs < level)
    return float(xs[below[0]]) if below.size else float(xs[-1])


def _guess_bessel(g: np.ndarray, x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    # match the x where gamma = 1/2 to the Matern curve's (x_half grows with w)
    xh = _x_at(g, x, 0.5)
    ws = np.linspace(0.6, 5.5, 50)
    xs = np.array([_x_at(matern_coherence(np.geomspace(1e-3, 50, 400), w),
                         np.geomspace(1e-3, 50, 400), 0.5) for w in ws])
    return {"w": float(ws[np.argmin(np.abs(xs - xh))])}


def _guess_exp(g: np.ndarray, x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    x1 = _x_at(g, x, math.exp(-1.0))
    x2 = _x_at(g, x, math.exp(-0.25))   # (x2/a)^p = 1/4
    p = math.log(4.0) / math.log(max(x1 / max(x2, 1e-9), 1.0001))
    return {"a": max(x1, 1e-3), "p": float(np.clip(p, 0.3, 4.0))}


def _guess_rational(g: np.ndarray, x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    return {"a": max(_x_at(g, x, 0.5), 1e-3), "p": 2.0, "q": 1.0}


def _guess_edge(g: np.ndarray, x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    return {"w": _guess_bessel(g, x, r)["w"], "c0": 1.0, "c1": 1.0, "c2": 1.0}


_MODELS: dict[str, ModelSpec] = {
    "bessel": ModelSpec(
        "bessel", _f_bessel,
        "gamma = 2**(1 - w/2) / Gamma(w/2) * x**(w/2) * K_{w/2}(x)",
        "exact coherence of an unbounded power law Gd = C n^-w on an isotropic surface "
        "(Matern form; e.g. Kamash & Robson 1978, Bogsjo 2008); this module, derived from the "
        "Abel pair",
        {"w": {"value": 2.0, "min": 0.2, "max": 8.0}}, False, _guess_bessel),
    "exp-power": ModelSpec(
        "exp-power", _f_exp_power,
        "gamma = exp(-(x/a)**p)",
        "exponential-power (stretched exponential) form, widely used for wheel-track "
        "coherence (e.g. Bogsjo 2008 discusses exponential fits)",
        {"a": {"value": 1.0, "min": 1e-4, "max": 1e3},
         "p": {"value": 1.0, "min": 0.1, "max": 6.0}}, False, _guess_exp),
    "rational": ModelSpec(
        "rational", _f_rational,
        "gamma = (1 + (x/a)**p)**(-q)",
        "rational Ammon-type form (after D. Ammon, 'Problems in road surface modelling', "
        "Vehicle System Dynamics 20 sup. 1, 1992)",
        {"a": {"value": 1.0, "min": 1e-4, "max": 1e3},
         "p": {"value": 2.0, "min": 0.1, "max": 8.0},
         "q": {"value": 1.0, "min": 0.01, "max": 20.0}}, False, _guess_rational),
    "edge-matern": ModelSpec(
        "edge-matern", _f_edge_matern,
        "gamma = M_w(x) + r**w * (c0 J0(y) + c1 w t J1(y) - c2 w (w+2) t**2 J0(y)), "
        "M_w = bessel model, r = n/n_max, t = r sqrt(1-r^2)/x = sqrt(1-r^2)/(2 pi b n_max), "
        "y = x sqrt(1-r^2)/r = 2 pi b sqrt(n_max^2 - n^2)",
        "this project (docs/coherence.md): three-term asymptotic expansion, in "
        "1/(2 pi b n_max), of the exact correction of a power law cut hard at n_max to the "
        "Matern coherence; c0 = c1 = c2 = 1 in theory. Only useful for the hard-band "
        "2D spectrum (isotropic_spectrum(psd, n_outer=psd.n_max)); with the default outer "
        "band the coherence is the bessel form",
        {"w": {"value": 2.0, "min": 0.2, "max": 8.0},
         "c0": {"value": 1.0, "min": -3.0, "max": 3.0},
         "c1": {"value": 1.0, "min": -5.0, "max": 5.0},
         "c2": {"value": 1.0, "min": -10.0, "max": 10.0}}, True, _guess_edge,
        ("c0", "c1", "c2")),
}


def coherence_models() -> dict[str, str]:
    """Registered closed-form coherence models: ``{name: formula}``.

    ``x = 2 pi n b``; band-aware models also use ``r = n / n_max``. See
    :func:`get_model` for the lmfit model (bounds, guess, source).
    """
    return {k: v.formula for k, v in _MODELS.items()}


def model_spec(name: str) -> ModelSpec:
    """The :class:`ModelSpec` of coherence model ``name`` (no lmfit Model built).

    Raises
    ------
    ValueError
        Unknown name (the message lists the registered models).
    """
    if name not in _MODELS:
        raise ValueError(f"model must be one of {', '.join(repr(k) for k in _MODELS)}; "
                         f"got {name!r}")
    return _MODELS[name]


def get_model(name: str) -> CoherenceModel:
    """The lmfit :class:`~lmfit.Model` of coherence model ``name``.

    Its function signature is ``f(x, r, **params)``; ``model.spec.source``
    cites where the form comes from.

    Raises
    ------
    ValueError
        Unknown name (the message lists the registered models).
    """
    from .lmfit_model import CoherenceModel  # lmfit is imported on the first fit

    return CoherenceModel(model_spec(name))
