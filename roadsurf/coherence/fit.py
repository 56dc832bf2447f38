"""Closed-form coherence fits: :class:`CoherenceFit` and :func:`fit_coherence`.

:func:`fit_coherence` fits one of the lmfit models of
:func:`~roadsurf.coherence.closed_forms.coherence_models` (``gamma(x)``,
``x = 2 pi n b``) to the semi-analytical coherence of a spectrum
(:func:`~roadsurf.coherence.semi_analytical.coherence`) or to a measured pair
of profiles (:func:`~roadsurf.coherence.estimation.estimate_coherence`) and
returns a :class:`CoherenceFit` (parameters, standard errors, report; JSON
round trip). See docs/coherence.md.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks import check_finite_array, check_increasing, is_number
from ..files import read_json
from ..psd import RoadPSD
from .closed_forms import coherence_models, get_model, model_spec
from .estimation import CoherenceEstimate, estimate_coherence
from .semi_analytical import as_frequencies, as_separations, coherence

if TYPE_CHECKING:
    import lmfit

__all__ = ["CLIP_TOLERANCE", "CoherenceFit", "fit_coherence"]


@dataclass(frozen=True, eq=False)
class CoherenceFit:
    """A closed-form coherence model fitted by least squares.

    Call it, ``fit(n, b)``, for ``gamma`` at spatial frequencies ``n``
    (cycles/m) and separations ``b`` (m), broadcasting.

    Attributes
    ----------
    model : str
        Registered model name (:func:`coherence_models`).
    params : lmfit.Parameters
        Fitted parameters with standard errors (``params[name].stderr``).
    n_max : float
        ``n_max`` (cycles/m) used for ``r = n / n_max`` by band-aware models
        (``inf`` for measured roads: ``r = 0``).
    n : ndarray, shape (k,)
        Fit frequencies, cycles/m.
    b : ndarray, shape (m,)
        Fit separations, m.
    target : ndarray, shape (m, k)
        Coherence that was fitted (semi-analytical or estimated).
    weights : ndarray, shape (m, k) or None
        Least-squares weights (1/sigma for measured data).
    max_error, rms_error : float
        Max and RMS of ``|fit - target|`` over the fit grid (unweighted).
    report : str
        lmfit fit report.
    source : dict
        ``{"kind": "semi-analytical", "psd": {...}}`` or ``{"kind": "measured", ...}``.
    """

    model: str
    params: lmfit.Parameters
    n_max: float
    n: np.ndarray
    b: np.ndarray
    target: np.ndarray
    weights: np.ndarray | None
    max_error: float
    rms_error: float
    report: str
    source: dict[str, Any]

    @property
    def values(self) -> dict[str, float]:
        """Best-fit parameter values ``{name: value}``."""
        return {k: float(p.value) for k, p in self.params.items()}

    @property
    def stderr(self) -> dict[str, float | None]:
        """Standard errors ``{name: stderr}`` (None where lmfit could not estimate one)."""
        return {k: (None if p.stderr is None else float(p.stderr))
                for k, p in self.params.items()}

    def __call__(self, n: Any, b: Any) -> np.ndarray:
        """``gamma(n, b)`` of the fitted model (broadcasting), dimensionless, in ``[-1, 1]``.

        A coherence is bounded by 1 in magnitude; the closed forms are not
        (``"edge-matern"`` is an asymptotic expansion that overshoots 1 next
        to ``n_max``, where the true coherence tends to 1, by about its fit
        error, and diverges for separations far below the fitted ones). The
        model value is therefore CLIPPED to ``[-1, 1]``; the clip never moves
        it away from any coherence (all lie in ``[-1, 1]``). Where the model
        leaves the interval by more than :data:`CLIP_TOLERANCE` (far more
        than any usable fit's error) a ``RuntimeWarning`` says the model is
        used outside its validity.

        Parameters
        ----------
        n : array_like
            Spatial frequency, cycles/m (> 0).
        b : array_like
            Separation, m (finite, >= 0).

        Returns
        -------
        ndarray, broadcast shape of ``n`` and ``b``
        """
        nn, bb = np.broadcast_arrays(as_frequencies(n), as_separations(b))
        x = 2 * math.pi * nn * np.abs(bb)
        r = np.zeros_like(nn) if math.isinf(self.n_max) else nn / self.n_max
        return _clip_coherence(model_spec(self.model).func(x, r, **self.values), self.model)

    def to_json(self) -> str:
        """JSON text (model, parameters with stderr, fit data summary, source)."""
        d = {"type": "CoherenceFit", "model": self.model, "params": self.values,
             "stderr": self.stderr,
             "not_fitted": [k for k, p in self.params.items() if not p.vary],
             "n_max": None if math.isinf(self.n_max) else self.n_max,
             "max_error": None if math.isnan(self.max_error) else self.max_error,
             "rms_error": None if math.isnan(self.rms_error) else self.rms_error,
             "b": self.b.tolist(), "n": self.n.tolist(), "target": self.target.tolist(),
             "weights": None if self.weights is None else self.weights.tolist(),
             "formula": model_spec(self.model).formula, "source": self.source,
             "report": self.report}
        return json.dumps(d, indent=1)

    @classmethod
    def from_json(cls, text: str | Path) -> CoherenceFit:
        """Rebuild a fit from :meth:`to_json` output (a JSON string or a file path).

        A path is read by :meth:`read`; a string is checked by :meth:`from_dict`.

        Raises
        ------
        ValueError
            Not a CoherenceFit JSON document, an unknown model, or a bad key
            (see :meth:`from_dict`).
        """
        s = str(text)
        if not s.lstrip().startswith("{"):
            if not Path(s).is_file():
                raise ValueError(f"text must be CoherenceFit JSON or a path to one; got {s!r}")
            return cls.read(s)
        try:
            d = json.loads(s)
        except json.JSONDecodeError as exc:
            raise ValueError(f"text is not valid JSON: {exc}") from None
        return cls.from_dict(d, where="text")

    @classmethod
    def read(cls, path: str | Path) -> CoherenceFit:
        """Read a fit file (``roadsurf fit-coherence -o fit.json``, :meth:`to_json`).

        The one loader of fit files: ``roadsurf tracks --coherence fit.json``
        and a study's ``fit.json`` road description use it.

        Raises
        ------
        ValueError
            Naming the file: missing, not UTF-8 JSON (with the line), or a bad
            key (:meth:`from_dict`).
        """
        return cls.from_dict(read_json(path), where=str(path))

    @classmethod
    def from_dict(cls, d: Any, where: str = "fit") -> CoherenceFit:
        """A fit from the object of a fit file, every key checked.

        ``type`` must be ``"CoherenceFit"``; ``model`` a registered model;
        ``params`` a value for every parameter of the model, each a finite
        number inside the model's bounds (:func:`get_model`, e.g. bessel
        ``w`` in [0.2, 8]); ``stderr`` values None or finite >= 0;
        ``not_fitted`` absent or a list of parameter names (kept at their start
        values, ``vary = False``); ``n_max`` None (measured: ``inf``) or > 0; ``b`` finite > 0,
        ``n`` finite > 0, ``target`` finite of shape ``(len(b), len(n))``,
        ``weights`` None or finite > 0 of that shape; ``max_error`` /
        ``rms_error`` None or finite >= 0. JSON ``NaN`` / ``Infinity`` are
        refused wherever a finite number is required.

        Parameters
        ----------
        d : dict
            The decoded JSON object.
        where : str
            Prefix of the error messages (the file name).

        Raises
        ------
        ValueError
            ``"<where>: key '<key>' ..."`` with the value and what is allowed.
        """
        if not isinstance(d, dict) or d.get("type") != "CoherenceFit":
            got = d.get("type") if isinstance(d, dict) else type(d).__name__
            raise ValueError(f"{where}: key 'type' must be 'CoherenceFit' (a file written by "
                             f"'roadsurf fit-coherence -o'); got {got!r}")
        if d.get("model") not in coherence_models():
            raise ValueError(f"{where}: key 'model' must be one of "
                             f"{', '.join(map(repr, coherence_models()))}; got {d.get('model')!r}")
        pars = _fit_params(d, where)
        b = _fit_array(d, "b", where, positive=True)
        n = _fit_array(d, "n", where, positive=True)
        target = _fit_array(d, "target", where, shape=(b.size, n.size))
        w = d.get("weights")
        weights = None if w is None else _fit_array(d, "weights", where, positive=True,
                                                      shape=target.shape)
        return cls(model=d["model"], params=pars, n_max=_fit_number(d, "n_max", where, math.inf),
                   n=n, b=b, target=target, weights=weights,
                   max_error=_fit_number(d, "max_error", where, math.nan, zero=True),
                   rms_error=_fit_number(d, "rms_error", where, math.nan, zero=True),
                   report=str(d.get("report", "")), source=_fit_source(d, where))

    def plot(self, ax: Any = None) -> Any:
        """Fitted model vs target coherence, one curve per separation (matplotlib Axes)."""
        from ..plot import plot_coherence_fit

        return plot_coherence_fit(self, ax=ax)

    def __repr__(self) -> str:
        vals = ", ".join(f"{k}={v:.5g}" for k, v in self.values.items())
        return (f"CoherenceFit(model={self.model!r}, {vals}, max_error={self.max_error:.3g}, "
                f"rms_error={self.rms_error:.3g})")


def _fit_value(v: Any, key: str, where: str, allowed: str, lo: float, hi: float,
               lo_open: bool = False) -> float:
    """A finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``) of a fit file key."""
    ok = (is_number(v) and isinstance(v, (int, float)) and math.isfinite(float(v))
          and (lo < float(v) if lo_open else lo <= float(v)) and float(v) <= hi)
    if not ok:
        raise ValueError(f"{where}: key {key!r} must be {allowed}; got {v!r}")
    return float(v)


def _fit_params(d: dict[str, Any], where: str) -> lmfit.Parameters:
    """The model's parameters from ``d["params"]`` / ``d["stderr"]``, bounds checked."""
    spec = model_spec(d["model"])
    pars = get_model(d["model"]).make_params()
    given = d.get("params")
    if not isinstance(given, dict):
        raise ValueError(f"{where}: key 'params' must be an object {{name: value}} with "
                         f"{', '.join(spec.hints)}; got {given!r}")
    errs = d.get("stderr") or {}
    if not isinstance(errs, dict):
        raise ValueError(f"{where}: key 'stderr' must be an object {{name: value or null}}; "
                         f"got {errs!r}")
    for k in list(given) + list(errs):
        if k not in spec.hints:
            raise ValueError(f"{where}: key 'params.{k}' is not a parameter of model "
                             f"{d['model']!r} (its parameters: {', '.join(spec.hints)})")
    fixed = d.get("not_fitted") or []
    if not (isinstance(fixed, list) and all(k in spec.hints for k in fixed)):
        raise ValueError(f"{where}: key 'not_fitted' must be a list of parameter names of "
                         f"model {d['model']!r} ({', '.join(spec.hints)}); got {fixed!r}")
    for k, h in spec.hints.items():
        if k not in given:
            raise ValueError(f"{where}: key 'params.{k}' is missing (model {d['model']!r} "
                             f"has {', '.join(spec.hints)})")
        v = _fit_value(given[k], f"params.{k}", where,
                       f"a finite number in [{h['min']:g}, {h['max']:g}] (the bounds of "
                       f"model {d['model']!r})", h["min"], h["max"])
        pars[k].set(value=v, vary=k not in fixed)
        e = errs.get(k)
        pars[k].stderr = None if e is None else _fit_value(
            e, f"stderr.{k}", where, "null or a finite number >= 0", 0.0, math.inf)
    return pars


def _fit_number(d: dict[str, Any], key: str, where: str, default: float,
                zero: bool = False) -> float:
    """An optional scalar key: None -> ``default``, else finite, > 0 (>= 0 with ``zero``)."""
    v = d.get(key)
    if v is None:
        return default
    return _fit_value(v, key, where, f"null or a finite number {'>=' if zero else '>'} 0",
                      0.0, math.inf, lo_open=not zero)


def _fit_array(d: dict[str, Any], key: str, where: str, *, positive: bool = False,
               shape: tuple[int, ...] | None = None) -> np.ndarray:
    """An array key of a fit file: numbers (finite; > 0 with ``positive``; ``shape``)."""
    if key not in d:  # optional: the fit data are for plots and reports only
        return np.empty(0) if shape is None else np.empty((shape[0], 0))
    v = d[key]
    try:
        a = check_finite_array(key, v, ndim=1 if shape is None else len(shape))
    except ValueError:
        raise ValueError(f"{where}: key {key!r} must be a {1 if shape is None else len(shape)}"
                         f"-D array of finite numbers; got {str(v)[:60]}") from None
    if shape is not None and a.shape != shape:
        raise ValueError(f"{where}: key {key!r} must have shape {shape} (len(b), len(n)); "
                         f"got {a.shape}")
    if positive and np.any(a <= 0):
        raise ValueError(f"{where}: key {key!r} must hold numbers > 0; got "
                         f"{float(a[a <= 0][0])!r}")
    return a


def _fit_source(d: dict[str, Any], where: str) -> dict[str, Any]:
    src = d.get("source", {})
    if not isinstance(src, dict):
        raise ValueError(f"{where}: key 'source' must be an object; got {src!r}")
    return dict(src)


#: Largest excess of a fitted closed form beyond ``[-1, 1]`` that is clipped silently
#: (see :meth:`CoherenceFit.__call__`); measured overshoots of good fits are ~1e-5.
CLIP_TOLERANCE = 1e-2


def _clip_coherence(g: Any, model: str) -> np.ndarray:
    """Model values clipped to ``[-1, 1]`` (warning beyond :data:`CLIP_TOLERANCE`)."""
    g = np.asarray(g, dtype=float)
    with np.errstate(invalid="ignore"):
        excess = float(np.nanmax(np.abs(g), initial=0.0)) - 1.0
    if excess > CLIP_TOLERANCE:
        warnings.warn(f"coherence model {model!r} reaches |gamma| = {1.0 + excess:.4g} here: "
                      "used outside its validity (e.g. separations far from the fitted "
                      "ones); clipped to [-1, 1]", RuntimeWarning, stacklevel=3)
    return np.clip(g, -1.0, 1.0)


def _check_separations(b: Any) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(b, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"b must be separations in m (numbers); got {b!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"b must be finite positive separations (m); got {b!r}")
    return arr


def _check_fit_n(n: Any, need: int, what: str) -> np.ndarray:
    """Fit frequencies: finite, > 0, strictly increasing, at least ``need`` of them."""
    try:
        arr = np.atleast_1d(np.asarray(n, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"n must be spatial frequencies in cycles/m (numbers); "
                         f"got {n!r}") from None
    if arr.size < need:
        raise ValueError(f"n must hold at least {need} frequencies (cycles/m) {what}; "
                         f"got {arr.size}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"n must contain finite spatial frequencies > 0 (cycles/m); got "
                         f"{arr[:5].tolist()}")
    return check_increasing("n", arr, unit="cycles/m")


#: Model-reweighting passes of a measured fit (w moves < 1e-3 after 2).
REWEIGHT_PASSES = 3
#: Floor of ``1 - gamma^2`` in the weights of a measured fit (no infinite weight at 1).
SIGMA_FLOOR = 0.05
#: Bins whose smaller auto-PSD is below this fraction of the pair's largest carry no
#: content (a synthesised pair above its n_max): their coherence is window leakage.
CONTENT_FLOOR = 1e-10


def _has_content(est: CoherenceEstimate) -> np.ndarray:
    """Welch bins where both lines carry power (:data:`CONTENT_FLOOR`)."""
    top = max(float(np.max(est.s11)), float(np.max(est.s22)))
    return np.minimum(est.s11, est.s22) > CONTENT_FLOOR * top


def _check_flat_pair(est: CoherenceEstimate, sel: np.ndarray, zs: tuple[Any, Any]) -> None:
    """A measured pair without roughness in the fit band has no coherence to fit.

    Flat: the band rms (``sqrt(sum S dn)``) is at most 1e-9 of the largest
    ``|z|`` (rounding level of the detrending; zeros and constants are flat).
    """
    dn = float(est.n[1] - est.n[0]) if est.n.size > 1 else 1.0
    for name, s, z in (("z_left", est.s11, zs[0]), ("z_right", est.s22, zs[1])):
        rms = math.sqrt(max(float(np.sum(s[sel])) * dn, 0.0))
        if rms <= 1e-9 * float(np.max(np.abs(np.asarray(z, dtype=float)), initial=0.0)):
            raise ValueError(f"measured: {name} is flat (band rms {rms:.3g} m after "
                             "detrending, e.g. zeros or a constant); nothing to fit")


def fit_coherence(psd: RoadPSD | None = None, b: Any = None, model: str = "bessel",
                  n: Any = None, *, measured: tuple[Any, Any, Any] | None = None,
                  n_max: float | None = None, nperseg: int | None = None) -> CoherenceFit:
    """Least-squares fit of a closed-form coherence model.

    Parameters
    ----------
    psd : RoadPSD, optional
        Fit the semi-analytical isotropic coherence of this spectrum
        (:func:`coherence`) over the band ``n`` and the separations ``b``.
    b : float or array_like
        Separation(s), m, finite and > 0. For ``measured`` data: the lateral
        distance between the two profiles (one value).
    model : str
        A name from :func:`coherence_models` (default ``"bessel"``: on the
        default outer band it fits the isotropic coherence of ISO spectra
        within 0.0012 for w = 2, 0.0034 for w = 1.5, b in [0.5, 3] m, with
        ``w`` the spectrum's waviness; ``"edge-matern"`` only helps for the
        former hard band limit ``n_outer = n_max``, see docs/coherence.md).
    n : array_like, optional
        Semi-analytical: the fit frequencies, cycles/m, strictly increasing,
        inside the band, more of them than the model has parameters (default
        200 log-spaced values over the band ``[n_min, n_max]``). Measured: only
        its range ``[min(n), max(n)]`` is used (>= 2 increasing values), to
        restrict the Welch frequencies (default all resolved ones,
        ``[2/segment, 0.8 Nyquist]``).
    measured : (x, z_left, z_right), optional
        Fit the Welch coherence of a measured pair instead
        (:func:`estimate_coherence`), over the bins where both lines carry power
        (:data:`CONTENT_FLOOR`: above a synthesised pair's ``n_max`` the Welch
        coherence is window leakage, ~0.5 where the truth is 0), weighted by
        ``1/sigma`` with ``sigma = max(1 - gamma^2, SIGMA_FLOOR) / sqrt(2K)``
        of the MODEL's coherence (:data:`REWEIGHT_PASSES` reweighted fits
        starting from the estimate's sigma: weights from the noisy estimate
        favour points that came out high and biased w by +0.1 at K = 15).
    n_max : float, optional
        Band limit used by band-aware models for ``r = n / n_max``; default
        ``psd.n_max`` (semi-analytical) or ``inf`` (measured: ``r = 0``; the
        parameters acting only through ``r``, ``ModelSpec.band_params``, e.g.
        ``c0, c1, c2`` of ``"edge-matern"``, then keep their start values and
        are marked ``params[k].vary = False``: not fitted).
    nperseg : int, optional
        Welch segment length for ``measured``.

    Returns
    -------
    CoherenceFit
        Its ``__call__`` clips the model to ``[-1, 1]`` (see
        :meth:`CoherenceFit.__call__`); ``max_error`` / ``rms_error`` are those
        of the clipped model.

    Raises
    ------
    ValueError
        Bad ``b``, ``model`` or ``n`` (too few, not increasing, non-finite,
        outside the band); a ``measured`` pair that is flat (zeros, a
        constant) or resolves fewer than 5 frequencies.
    """
    spec_model = get_model(model)
    if (psd is None) == (measured is None):
        raise ValueError("give exactly one of psd (semi-analytical fit) or measured=(x, zl, zr)")
    bs = _check_separations(b)
    if psd is not None:
        if not isinstance(psd, RoadPSD):
            raise ValueError(f"psd must be a roadsurf RoadPSD; got {type(psd).__name__}")
        if not psd.bounded and n is None:
            raise ValueError(f"psd: give n for an unbounded band {psd.band}")
        nf = (np.geomspace(psd.n_min, psd.n_max, 200) if n is None
              else _check_fit_n(n, len(spec_model.param_names) + 1,
                                 f"to fit {len(spec_model.param_names)} parameters"))
        if np.any(nf < psd.n_min) or np.any(nf > psd.n_max):
            raise ValueError(f"n must lie inside the band [{psd.n_min}, {psd.n_max}] cycles/m; "
                             f"got [{nf.min():.6g}, {nf.max():.6g}]")
        target = coherence(psd, nf[None, :], bs[:, None])
        weights = None
        nmx = psd.n_max if n_max is None else float(n_max)
        source: dict[str, Any] = {"kind": "semi-analytical", "psd": psd.to_dict()}
    else:
        if bs.size != 1:
            raise ValueError(f"b must be ONE separation (m) for a measured pair; got {b!r}")
        if not (isinstance(measured, (tuple, list)) and len(measured) == 3):
            raise ValueError("measured must be a tuple (x, z_left, z_right)")
        est = estimate_coherence(*measured, nperseg=nperseg)
        xa = np.asarray(measured[0], dtype=float)
        dx = (xa[-1] - xa[0]) / (xa.size - 1)
        lo, hi = 2.0 * est.n[0], 0.8 * 0.5 / dx
        sel = (est.n >= lo) & (est.n <= hi)
        _check_flat_pair(est, sel, (measured[1], measured[2]))
        sel &= _has_content(est)
        if n is not None:
            nn = _check_fit_n(n, 2, "(the range [min(n), max(n)] of the fit)")
            sel = sel & (est.n >= nn.min()) & (est.n <= nn.max())
        if np.count_nonzero(sel) < 5:
            raise ValueError("measured: fewer than 5 resolved frequencies to fit; use a longer "
                             "pair or a smaller nperseg")
        nf = est.n[sel]
        target = est.gamma[sel][None, :]
        weights = (1.0 / est.sigma[sel])[None, :]
        nmx = math.inf if n_max is None else float(n_max)
        source = {"kind": "measured", "n_averages": est.n_averages, "nx": int(xa.size),
                  "dx_m": float(dx)}
    x = 2 * math.pi * nf[None, :] * bs[:, None]
    r = np.zeros_like(x) if math.isinf(nmx) else np.broadcast_to(nf[None, :] / nmx, x.shape)
    pars = spec_model.guess(target, x=x, r=r)
    if math.isinf(nmx):  # r = 0: parameters acting only through r cannot be fitted
        for k in spec_model.spec.band_params:
            pars[k].set(vary=False)
    res = spec_model.fit(target.ravel(), pars, x=x.ravel(), r=np.asarray(r).ravel(),
                         weights=None if weights is None else weights.ravel())
    if measured is not None:   # weights from the model, not from the noisy estimate
        for _ in range(REWEIGHT_PASSES):
            g = np.clip(res.best_fit, -1.0, 1.0)
            weights = (math.sqrt(2.0 * est.n_averages)
                       / np.maximum(1.0 - g**2, SIGMA_FLOOR))[None, :]
            res = spec_model.fit(target.ravel(), res.params.copy(), x=x.ravel(),
                                 r=np.asarray(r).ravel(), weights=weights.ravel())
        source["weights"] = "model coherence (iteratively reweighted)"
    resid = np.clip(res.best_fit, -1.0, 1.0).reshape(target.shape) - target  # as __call__
    return CoherenceFit(model=model, params=res.params, n_max=nmx, n=nf, b=bs, target=target,
                        weights=weights, max_error=float(np.max(np.abs(resid))),
                        rms_error=float(np.sqrt(np.mean(resid**2))), report=res.fit_report(),
                        source=source)
