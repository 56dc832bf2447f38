"""Road displacement spectra: ISO 8608, two-slope and tabulated PSDs.

Conventions (see the README):

* ``n`` is the spatial frequency in cycles/m.
* ``Gd(n)`` is the ONE-SIDED displacement PSD in m^3 (m^2 per cycle/m), so that
  ``variance = integral_0^inf Gd(n) dn``; it is defined for ``n >= 0`` only
  (``psd(n)`` raises ValueError for ``n < 0``, as ``variance(n_min, n_max)`` does
  for ``n_min > n_max``).
* Every spectrum is band-limited to ``[n_min, n_max]`` (default ISO 8608's
  reporting range 0.011 - 2.83 cycles/m) and is exactly zero outside it.
  ``n_min = 0`` and ``n_max = inf`` are allowed (an unbounded spectrum, useful
  as the reference for closed forms); its variance is then infinite for
  power laws with ``w > 1``.

ISO 8608 class values are the GEOMETRIC MEAN of each class band
(A 16e-6, B 64e-6, ..., H 262144e-6 m^3; boundaries 32e-6, 128e-6, ... x4).
Some other tools tabulate the upper limit of the band or its arithmetic centre
(e.g. class A = 32e-6 or 24e-6): their class-A road is rougher than ours by a
factor 2 or 1.5 in ``Gd(n0)``.

A new spectrum subclasses :class:`RoadPSD`, sets its band with
:meth:`RoadPSD._set_band` and overrides ONE method, :meth:`RoadPSD._shape`
(the unbanded ``Gd(n)``). Everything else has a working base implementation
(the contract is spelled out in :class:`RoadPSD` and docs/profiles.md):
variance by quadrature, ``to_dict`` as a tabulation, equality and hashing by
the instance's attributes, and one cached piecewise power-law tabulation of
``_shape`` (:meth:`RoadPSD.piecewise`) that the isotropic 2D spectrum,
coherence tables and surface plans use. Optional exact pieces, as GSTools'
covariance models offer optional closed forms: :meth:`RoadPSD.segments` (an
exact piecewise power law), :meth:`RoadPSD.kinks`, :meth:`RoadPSD.power_law`
and a closed-form :meth:`RoadPSD.variance`.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from scipy import integrate

from .checks import check_finite_array, check_increasing, check_positive, check_uniform_profile

__all__ = [
    "H_BAND_TOP",
    "ISO8608",
    "ISO_BAND",
    "ISO_CLASSES",
    "ISO_N0",
    "TABULATION_RTOL",
    "Classification",
    "PowerLawPieces",
    "RoadPSD",
    "TabulatedPSD",
    "TwoSlopePSD",
    "classify",
    "estimate_psd",
    "iso_class",
    "iso_class_label",
    "psd_from_dict",
]

#: ISO 8608 reference spatial frequency n0, cycles/m.
ISO_N0 = 0.1
#: ISO 8608 reporting band (n_min, n_max), cycles/m.
ISO_BAND = (0.011, 2.83)
#: ISO 8608 class values Gd(n0) in m^3: the geometric mean of each class band.
ISO_CLASSES: dict[str, float] = {
    c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")
}
#: Relative accuracy of the log-log tabulation of a generic spectrum's ``_shape``
#: (:meth:`RoadPSD.piecewise`): ``|ln Gd_table - ln Gd| <= TABULATION_RTOL`` at the
#: quarter points of every piece.
TABULATION_RTOL = 1e-4
# Initial log-spaced pieces of the tabulation: 1024 over the band (d ln n = 5.4e-3 for ISO's)
# because the isotropic S2r depends on Gd', which the log-log interpolant gives to first order
# only (S2r to ~1e-4 relative; the Gd values themselves to ~4e-6).
_TAB_START = 1024
_TAB_MAX = 16384     # refinement cap (a _shape this rough should declare kinks or segments)


def iso_class(gd0: float) -> str:
    """Return the ISO 8608 class (``"A"``..``"H"``) whose band contains ``gd0``.

    Class ``k`` (A = 0) spans ``[8e-6 * 4**k, 32e-6 * 4**k)`` m^3 (its value
    ``16e-6 * 4**k`` is the band's geometric mean); values below the A band are
    reported as A and values above the H band as H (ISO 8608 leaves A open
    below and H open above). :func:`iso_class_label` says when a value lies
    beyond the H band.

    Parameters
    ----------
    gd0 : float
        Displacement PSD at n0 = 0.1 cycles/m, m^3.
    """
    gd0 = check_positive("gd0", gd0)
    k = math.floor(math.log(gd0 / 8e-6, 4.0))
    return "ABCDEFGH"[min(max(k, 0), 7)]


#: Upper edge of the ISO 8608 H band, m^3 (4 x its lower edge 0.131072).
H_BAND_TOP = 32e-6 * 4.0**7


def iso_class_label(gd0: float) -> str:
    """The ISO class of ``gd0`` for a message: ``"C"``, or ``"beyond H"`` above the H band.

    ISO 8608 leaves class H open above; a ``Gd(n0)`` above the H band's upper
    edge :data:`H_BAND_TOP` (0.524 m^3, rms heights of metres) describes no
    road, so summaries say ``"beyond H"`` instead of calling it class H.
    """
    return "beyond H" if check_positive("gd0", gd0) >= H_BAND_TOP else iso_class(gd0)


def _short_value(v: Any, keep: int = 3) -> str:
    """``repr(v)``, with a long sequence (a tabulated spectrum) cut to its ends and its size."""
    if isinstance(v, (list, tuple, np.ndarray)) and np.size(v) > 2 * keep:
        a = np.asarray(v).ravel()
        ends = [f"{float(x):.6g}" for x in (*a[:keep], *a[-keep:])]
        return f"[{', '.join(ends[:keep])}, ..., {', '.join(ends[keep:])}] ({a.size} values)"
    return repr(v)


def _as_n(n: Any) -> np.ndarray:
    a = np.asarray(n, dtype=float)
    if np.any(np.isnan(a)):
        raise ValueError("n must not contain NaN (spatial frequency, cycles/m)")
    return a


class PowerLawPieces(NamedTuple):
    """A spectrum as a piecewise power law over its band.

    ``Gd(n) = c[i] * n**(-w[i])`` for ``knots[i] <= n <= knots[i + 1]``.

    Attributes
    ----------
    knots : ndarray, shape (k + 1,)
        Strictly increasing, from ``n_min`` to ``n_max`` (cycles/m; the ends
        may be 0 and inf).
    c : ndarray, shape (k,)
        Coefficients, m^3 (cycles/m)^w.
    w : ndarray, shape (k,)
        Exponents: ``w[i] = -d ln Gd / d ln n`` on piece ``i``.
    exact : bool
        True when the pieces ARE the spectrum (:meth:`RoadPSD.segments`);
        False for the tabulation of a generic ``_shape``
        (:meth:`RoadPSD.piecewise`, relative error <= :data:`TABULATION_RTOL`).
    """

    knots: np.ndarray
    c: np.ndarray
    w: np.ndarray
    exact: bool = True

    def kinks(self) -> np.ndarray:
        """Interior knots where the exponent changes, cycles/m; shape (m,)."""
        change = np.abs(np.diff(self.w)) > 1e-12 * np.maximum(1.0, np.abs(self.w[1:]))
        return self.knots[1:-1][change]


class _Ident:
    """Identity wrapper for unhashable attributes inside a state key (holds a reference)."""

    __slots__ = ("obj",)

    def __init__(self, obj: Any) -> None:
        self.obj = obj

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Ident) and other.obj is self.obj

    def __hash__(self) -> int:
        return id(self.obj)


def _freeze(v: Any) -> Any:
    """Hashable, comparable snapshot of an attribute value (arrays by dtype, shape, bytes)."""
    if v is None or isinstance(v, (bool, int, float, complex, str, bytes)):
        return v
    if isinstance(v, np.ndarray):
        return ("ndarray", v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return (type(v).__name__, tuple(_freeze(e) for e in v))
    if isinstance(v, dict):
        return ("dict", tuple(sorted((str(k), _freeze(e)) for k, e in v.items())))
    try:
        hash(v)
    except TypeError:
        return _Ident(v)
    return v


#: Instance attributes holding the base class's caches (not part of the state).
_CACHE_ATTR = "_rs_cache"


class RoadPSD(ABC):
    """Base class of one-sided road displacement spectra ``Gd(n)`` (m^3).

    Contract for subclasses (docs/profiles.md, "Your own spectrum"):

    1. REQUIRED: override :meth:`_shape` (the spectrum without band limits,
       m^3, for ``n > 0``, vectorised, finite and positive inside the band)
       and set the band with :meth:`_set_band` in ``__init__``.
    2. OPTIONAL exact pieces, used where given:

       * :meth:`segments`: the spectrum as an exact piecewise power law
         (:class:`PowerLawPieces`); enables closed-form bin variances, the
         exact isotropic spectrum and unbounded bands;
       * :meth:`kinks`: frequencies where ``Gd`` has a slope discontinuity
         (integration break points); default: those of :meth:`segments`,
         else none (``_shape`` assumed smooth);
       * :meth:`variance` with a closed form; :meth:`power_law` (derived
         from :meth:`segments` by default).
       * :meth:`to_dict`: keep the base (a tabulation, read back by
         :func:`psd_from_dict` as a :class:`TabulatedPSD`); a ``to_dict``
         with a new ``"type"`` makes files that :func:`psd_from_dict`, and so
         every reader, refuses.

    Everything else works for any conforming subclass: ``with_band`` (a
    copy with another band), equality and hashing (type and attribute values,
    no serialisation), and :meth:`piecewise`, which tabulates ``_shape`` ONCE
    per instance state (log-log, relative accuracy :data:`TABULATION_RTOL`,
    cached on the instance and rebuilt if an attribute changes) for the
    isotropic 2D spectrum (surfaces, the ``"surface"`` tracks option, the
    coherence route's break points). Caches keyed by the spectrum (the
    coherence tables of :func:`roadsurf.tracks`, the surface FFT plans) use
    its equality. ``_shape`` must be a pure function of the instance's
    attributes.

    Calling the object, ``psd(n)``, returns ``Gd(n)`` with zeros outside
    ``[n_min, n_max]``.
    """

    n_min: float
    n_max: float

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Keep the base's equality and hash (type and attribute values) on subclasses.

        ``@dataclass`` replaces ``__eq__`` by a comparison of its fields and sets
        ``__hash__ = None`` unless the class itself defines them: a dataclass spectrum
        would be unhashable, and every cache keyed by the spectrum would fail. The
        inherited ones are written into each subclass, which dataclass then keeps; a
        subclass that defines either itself keeps its own.
        """
        super().__init_subclass__(**kwargs)
        for name in ("__eq__", "__hash__"):
            if name not in cls.__dict__:
                setattr(cls, name, getattr(cls, name))

    def _set_band(self, n_min: float, n_max: float) -> None:
        n_min = check_positive("n_min", n_min, allow_zero=True)
        n_max = check_positive("n_max", n_max, allow_inf=True)
        if not n_min < n_max:
            raise ValueError(f"n_min must be < n_max; got n_min={n_min}, n_max={n_max}")
        # object.__setattr__: a frozen dataclass spectrum sets its band in __post_init__
        object.__setattr__(self, "n_min", n_min)
        object.__setattr__(self, "n_max", n_max)

    @abstractmethod
    def _shape(self, n: np.ndarray) -> np.ndarray:
        """Unbanded one-sided PSD at ``n > 0`` (cycles/m), m^3."""

    def __call__(self, n: Any) -> np.ndarray:
        """One-sided displacement PSD ``Gd(n)``, m^3, zero outside the band.

        Parameters
        ----------
        n : array_like
            Spatial frequency, cycles/m, >= 0 (any shape).

        Raises
        ------
        ValueError
            ``n < 0`` or NaN: the one-sided PSD is defined for ``n >= 0`` only
            (its two-sided even extension is ``Gd(|n|) / 2``).
        """
        a = _as_n(n)
        if np.any(a < 0):
            raise ValueError(f"n must be >= 0 (spatial frequency, cycles/m): Gd is one-sided, "
                             f"defined for n >= 0 and zero outside [n_min, n_max]; got "
                             f"{float(a[a < 0].flat[0])!r}")
        out = np.zeros_like(a)
        inside = (a >= self.n_min) & (a <= self.n_max) & (a > 0)
        if np.any(inside):
            out[inside] = self._shape(a[inside])
        return out

    gd = __call__

    @property
    def band(self) -> tuple[float, float]:
        """``(n_min, n_max)``, cycles/m."""
        return (self.n_min, self.n_max)

    @property
    def bounded(self) -> bool:
        """True when both band limits are finite and ``n_min > 0``."""
        return self.n_min > 0 and math.isfinite(self.n_max)

    def variance(self, n_min: float | None = None, n_max: float | None = None) -> float:
        """Variance ``integral Gd(n) dn`` over the band (or a sub-band), m^2.

        The base class integrates numerically in ``log n`` (adaptive
        quadrature split at :meth:`kinks`, relative accuracy about 1e-10);
        subclasses override with closed forms. A sub-band outside the band has
        variance 0; ``n_min > n_max`` raises ValueError.
        """
        lo, hi = self._sub_band(n_min, n_max)
        if lo >= hi:
            return 0.0
        if lo == 0 or math.isinf(hi):
            return self._variance_unbounded(lo, hi)
        pts = [math.log(k) for k in self.kinks() if lo < k < hi]
        val, _ = integrate.quad(
            lambda u: self._shape(np.array([math.exp(u)]))[0] * math.exp(u),
            math.log(lo), math.log(hi), points=pts or None, limit=500, epsabs=0.0,
            epsrel=1e-11,
        )
        return float(val)

    def _variance_unbounded(self, lo: float, hi: float) -> float:
        val, _ = integrate.quad(
            lambda v: float(self._shape(np.array([v]))[0]), max(lo, 1e-300), hi, limit=500
        )
        return float(val)

    def _sub_band(self, n_min: float | None, n_max: float | None) -> tuple[float, float]:
        """The band ``[n_min, n_max]`` cut to the spectrum's band (empty: ``lo >= hi``).

        Raises ValueError for a limit that is not a number >= 0 or ``n_min > n_max``
        (an inverted sub-band is a mistake, not a zero variance).
        """
        a = None if n_min is None else check_positive("n_min", n_min, allow_zero=True)
        b = None if n_max is None else check_positive("n_max", n_max, allow_inf=True)
        if a is not None and b is not None and a > b:
            raise ValueError(f"n_min must be <= n_max (cycles/m); got n_min = {a!r} > "
                             f"n_max = {b!r}")
        lo = self.n_min if a is None else max(self.n_min, a)
        hi = self.n_max if b is None else min(self.n_max, b)
        return lo, hi

    def rms(self) -> float:
        """Root-mean-square height over the band, m."""
        return math.sqrt(self.variance())

    # ------------------------------------------------------------ exact pieces
    def segments(self) -> PowerLawPieces | None:
        """The spectrum as an EXACT piecewise power law over its band, or None.

        Optional hook: override it when ``Gd`` is a piecewise power law
        (ISO 8608, two-slope and log-log tabulated spectra do). The base
        returns None; consumers then use the tabulation of :meth:`piecewise`.
        """
        return None

    def kinks(self) -> np.ndarray:
        """Interior frequencies (cycles/m) where ``Gd`` has a slope discontinuity.

        Optional hook; default: the kinks of :meth:`segments`, or none (a
        smooth ``_shape``). Used as break points of quadratures and tables.
        Returns an increasing array of shape (m,) inside ``(n_min, n_max)``.
        """
        seg = self.segments()
        return np.empty(0) if seg is None else seg.kinks()

    def power_law(self) -> tuple[float, float] | None:
        """``(C, w)`` if ``Gd(n) = C n**-w`` across the whole band, else None.

        Default: from :meth:`segments` (one piece); enables the exact
        isotropic and Bessel-K (Matern) closed forms.
        """
        seg = self.segments()
        if seg is not None and seg.w.size == 1:
            return (float(seg.c[0]), float(seg.w[0]))
        return None

    def piecewise(self) -> PowerLawPieces:
        """Piecewise power-law form used by the 2D spectrum, tables and plans.

        :meth:`segments` when the subclass provides it (exact); otherwise a
        log-log tabulation of ``_shape`` on the band, built ONCE per instance
        state and cached on the instance: 1024 log-spaced pieces plus the
        :meth:`kinks`, each bisected until ``ln Gd`` of the interpolant is
        within :data:`TABULATION_RTOL` of ``ln Gd`` at its quarter points
        (smooth road spectra need no bisection: their error is ~4e-6; the
        isotropic ``S2r``, which depends on ``Gd'``, is then accurate to ~1e-4).

        Raises
        ------
        ValueError
            A generic spectrum without a finite band ``0 < n_min < n_max < inf``,
            or a ``_shape`` that is not finite and positive on the band.
        """
        seg = self.segments()
        if seg is not None:
            return seg
        return self._cached("piecewise", self._tabulate)

    def _tabulate(self) -> PowerLawPieces:
        name = type(self).__name__
        if not self.bounded:
            raise ValueError(
                f"psd: a generic {name} (no segments()) must be band-limited (0 < n_min, "
                f"n_max < inf) to be tabulated; got band {self.band}"
            )
        lo, hi = self.band
        inner = [k for k in np.asarray(self.kinks(), dtype=float) if lo < k < hi]
        ln = np.unique(np.concatenate([np.linspace(math.log(lo), math.log(hi), _TAB_START + 1),
                                       np.log(inner)]))
        lg = self._log_shape(ln)
        while True:
            q = ln[:-1, None] + np.diff(ln)[:, None] * np.array([0.25, 0.5, 0.75])
            lq = self._log_shape(q.ravel()).reshape(q.shape)
            interp = lg[:-1, None] + (lg[1:] - lg[:-1])[:, None] * np.array([0.25, 0.5, 0.75])
            bad = np.max(np.abs(lq - interp), axis=1) > TABULATION_RTOL
            if not np.any(bad):
                break
            if ln.size + np.count_nonzero(bad) > _TAB_MAX:
                raise ValueError(
                    f"psd: {name}._shape is too rough to tabulate to {TABULATION_RTOL:g} with "
                    f"{_TAB_MAX} pieces; declare its kinks() or segments()"
                )
            ln = np.concatenate([ln, q[bad, 1]])
            lg = np.concatenate([lg, lq[bad, 1]])
            order = np.argsort(ln)
            ln, lg = ln[order], lg[order]
        knots = np.exp(ln)
        knots[0], knots[-1] = lo, hi
        s = np.diff(lg) / np.diff(ln)
        c = np.exp(lg[:-1] - s * ln[:-1])
        return PowerLawPieces(knots=knots, c=c, w=-s, exact=False)

    def _log_shape(self, ln: np.ndarray) -> np.ndarray:
        n = np.exp(ln)
        g = np.asarray(self._shape(n), dtype=float)
        if g.shape != n.shape:
            raise ValueError(f"psd: {type(self).__name__}._shape must return one value per "
                             f"frequency (shape {n.shape}); got shape {g.shape}")
        bad = ~(np.isfinite(g) & (g > 0))
        if np.any(bad):
            raise ValueError(f"psd: {type(self).__name__}._shape must be finite and > 0 on the "
                             f"band; got {g[bad][0]!r} at n={n[bad][0]:.6g} cycles/m")
        return np.log(g)

    # ------------------------------------------------------------ state
    def state_key(self) -> tuple[Any, ...]:
        """The spectrum's type and attribute values as a hashable snapshot, a cache key.

        Equal spectra have equal keys; a later change of an attribute (a float set
        again, an array edited in place) does not change a key taken before, so a
        cache keyed by it can neither return the old value for the new spectrum nor
        lose track of the entry (as a key holding the spectrum itself would).
        """
        return self._state_key()

    def _state_key(self) -> tuple[Any, ...]:
        """Type and attribute values (caches excluded): the basis of ==, hash and caches."""
        try:
            items = vars(self)
        except TypeError:  # __slots__ without __dict__: identity
            return (type(self), _Ident(self))
        return (type(self),
                tuple(sorted((k, _freeze(v)) for k, v in items.items() if k != _CACHE_ATTR)))

    def _cached(self, name: str, build: Any) -> Any:
        """``build()`` cached on the instance, rebuilt when the state key changes."""
        key = self._state_key()
        store = getattr(self, "__dict__", None)
        if store is None:
            return build()
        cache = store.setdefault(_CACHE_ATTR, {})
        hit = cache.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        value = build()
        cache[name] = (key, value)
        return value

    def with_band(self, n_min: float, n_max: float) -> RoadPSD:
        """A copy of this spectrum with another band ``[n_min, n_max]`` (cycles/m).

        Works for every subclass: a shallow copy whose band is reset through
        :meth:`_set_band` (a subclass whose other attributes depend on the
        band overrides this method).
        """
        new = copy.copy(self)
        if hasattr(new, "__dict__"):
            new.__dict__.pop(_CACHE_ATTR, None)
        new._set_band(n_min, n_max)
        return new

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description; :func:`psd_from_dict` inverts it.

        The built-in spectra store their parameters. The base implementation
        (a subclass that does not override it) stores the spectrum TABULATED:
        ``{"type": "TabulatedPSD", "n": [...], "gd": [...], "n_min", "n_max",
        "source": "<module>.<class>"}`` with the knots of :meth:`piecewise`
        (exact for :meth:`segments`, else relative error <=
        :data:`TABULATION_RTOL`), so files written from a user spectrum read
        back as a :class:`TabulatedPSD` with the same band.
        """
        pw = self.piecewise()
        if not (self.bounded and pw.knots[0] > 0 and math.isfinite(pw.knots[-1])):
            raise ValueError(f"psd: {type(self).__name__} with band {self.band} cannot be "
                             "tabulated for to_dict (needs 0 < n_min, n_max < inf)")
        k = pw.knots
        gd = np.concatenate([pw.c * k[:-1] ** (-pw.w), pw.c[-1:] * k[-1:] ** (-pw.w[-1:])])
        cls = type(self)
        return {"type": "TabulatedPSD", "n": k.tolist(), "gd": gd.tolist(),
                "n_min": self.n_min, "n_max": self.n_max,
                "source": f"{cls.__module__}.{cls.__qualname__}"}

    def __repr__(self) -> str:
        if type(self).to_dict is RoadPSD.to_dict:
            state = {k: v for k, v in getattr(self, "__dict__", {}).items()
                     if not k.startswith("_")}
        else:
            state = {k: v for k, v in self.to_dict().items() if k != "type"}
        args = ", ".join(f"{k}={_short_value(v)}" for k, v in state.items())
        return f"{type(self).__name__}({args})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RoadPSD):
            return NotImplemented
        return self._state_key() == other._state_key()

    def __hash__(self) -> int:
        return hash(self._state_key())

    # --- IRI <-> spectrum (numerics in roadsurf.iri) -------------------------------------------
    def expected_iri(self, length: float | None = None, *, dx: float | None = None) -> float:
        """Ensemble-mean IRI (ASTM E1926) of profiles with this spectrum, m/km.

        Parameters
        ----------
        length : float, optional
            Segment length, m: the result then also carries ``.std``, the
            standard deviation of one segment's IRI across realisations.
        dx : float, optional
            Sample interval of the IRI algorithm, m (None: the ``dx -> 0``
            limit with the 250 mm moving average).

        Returns
        -------
        roadsurf.iri.ExpectedIRI
            A float (the mean, m/km) with ``.std`` and ``.length``; see
            :func:`roadsurf.iri.expected_iri` and :func:`roadsurf.iri.iri_std`.
        """
        from .iri import expected_iri_of

        return expected_iri_of(self, length, dx)

    def expected_hri(self, b: float, coherence: Any, *, dx: float | None = None) -> float:
        """Ensemble-mean HRI of two tracks ``b`` m apart with coherence ``gamma(n, b)``, m/km.

        ``coherence``: a callable ``gamma(n, b)`` (e.g.
        ``functools.partial(rs.coherence, psd)`` for an isotropic surface),
        ``"identical"`` or ``"independent"``; see :func:`roadsurf.iri.expected_hri`.
        """
        from .iri import expected_hri

        return expected_hri(self, b, coherence, dx)

    def scaled_to_iri(self, iri: float, *, dx: float | None = None) -> RoadPSD:
        """A copy of this spectrum scaled (``Gd(n0)`` or the table) to an expected IRI, m/km.

        The shape and band are kept; ``Gd`` is multiplied by
        :func:`roadsurf.iri.gd_scale_for_iri`. Works for spectra whose
        :meth:`to_dict` has ``gd0`` or a ``gd`` table (all roadsurf spectra).

        Raises
        ------
        ValueError
            ``iri`` not positive; a spectrum type without ``gd0``/``gd``.
        """
        from .iri import gd_scale_for_iri

        f = gd_scale_for_iri(self, iri, dx)
        d = self.to_dict()
        if "gd0" in d:
            d["gd0"] = d["gd0"] * f
        elif "gd" in d:
            d["gd"] = [g * f for g in d["gd"]]
        else:
            raise ValueError(f"cannot scale a {type(self).__name__} to an IRI: its to_dict() "
                             "has neither 'gd0' nor 'gd'")
        return psd_from_dict(d)


class ISO8608(RoadPSD):
    """ISO 8608 power-law road spectrum ``Gd(n) = gd0 * (n/n0)**(-w)``.

    Parameters
    ----------
    road_class : {"A", ..., "H"}, optional
        ISO class; sets ``gd0`` to the class value (geometric mean of the
        class band, :data:`ISO_CLASSES`). Give either ``road_class`` or ``gd0``.
    gd0 : float, optional
        ``Gd(n0)``, m^3.
    w : float, default 2.0
        Waviness (exponent), must be > 1.
    n0 : float, default 0.1
        Reference spatial frequency, cycles/m.
    n_min, n_max : float, default 0.011, 2.83
        Band limits, cycles/m; ``Gd = 0`` outside. ``n_min=0`` / ``n_max=inf``
        give an unbounded spectrum.

    Examples
    --------
    >>> import roadsurf as rs
    >>> psd = rs.ISO8608("C")
    >>> psd.gd0
    0.000256
    >>> round(psd.rms() * 1000, 2)  # mm
    15.23
    """

    def __init__(self, road_class: str | None = None, *, gd0: float | None = None,
                 w: float = 2.0, n0: float = ISO_N0, n_min: float = ISO_BAND[0],
                 n_max: float = ISO_BAND[1]) -> None:
        if (road_class is None) == (gd0 is None):
            raise ValueError("give exactly one of road_class ('A'..'H') or gd0 (m^3)")
        if road_class is not None:
            key = str(road_class).strip().upper()
            if key not in ISO_CLASSES:
                raise ValueError(
                    f"road_class must be one of A, B, C, D, E, F, G, H; got {road_class!r}"
                )
            gd0 = ISO_CLASSES[key]
        self.gd0 = check_positive("gd0", gd0)
        self.w = check_positive("w", w)
        if not self.w > 1.0:
            raise ValueError(f"w must be > 1 (waviness of ISO 8608 roads is ~2); got {w}")
        self.n0 = check_positive("n0", n0)
        self._set_band(n_min, n_max)

    @property
    def road_class(self) -> str:
        """ISO class whose band contains ``gd0`` (exact for the class values)."""
        return iso_class(self.gd0)

    def _shape(self, n: np.ndarray) -> np.ndarray:
        return self.gd0 * (n / self.n0) ** (-self.w)

    def power_law(self) -> tuple[float, float]:
        return (self.gd0 * self.n0**self.w, self.w)

    def segments(self) -> PowerLawPieces:
        """One exact power-law piece over the band (see :meth:`RoadPSD.segments`)."""
        c, w = self.power_law()
        return PowerLawPieces(np.array([self.n_min, self.n_max]), np.array([c]), np.array([w]))

    def variance(self, n_min: float | None = None, n_max: float | None = None) -> float:
        """Exact variance over the band (or a sub-band), m^2 (closed form)."""
        lo, hi = self._sub_band(n_min, n_max)
        if lo >= hi:
            return 0.0
        c, w = self.power_law()
        if lo == 0:
            return math.inf
        hi_term = 0.0 if math.isinf(hi) else hi ** (1 - w)
        return float(c * (lo ** (1 - w) - hi_term) / (w - 1))

    def to_dict(self) -> dict[str, Any]:
        return {"type": "ISO8608", "gd0": self.gd0, "w": self.w, "n0": self.n0,
                "n_min": self.n_min, "n_max": self.n_max}

    # --- IRI <-> spectrum (numerics in roadsurf.iri) -------------------------------------------
    @classmethod
    def from_iri(cls, iri: float, w: float = 2.0, *, dx: float | None = None,
                 **kwargs: Any) -> ISO8608:
        """The ISO 8608 spectrum of waviness ``w`` whose expected IRI is ``iri`` m/km.

        ``Gd(n0)`` is solved in closed form (the expected IRI scales with
        ``sqrt(Gd(n0))``, :func:`roadsurf.iri.gd_scale_for_iri`); ``kwargs``
        (``n0``, ``n_min``, ``n_max``) are passed to the constructor.

        Examples
        --------
        >>> import roadsurf as rs
        >>> psd = rs.ISO8608.from_iri(3.0)
        >>> round(psd.expected_iri(), 6), psd.road_class   # IRI 3 is the top of class A
        (3.0, 'A')
        """
        from .iri import gd_scale_for_iri

        ref = cls(gd0=1e-6, w=w, **kwargs)
        return cls(gd0=1e-6 * gd_scale_for_iri(ref, iri, dx), w=w, **kwargs)


class TwoSlopePSD(RoadPSD):
    """Two-slope road spectrum (the classic ``w1`` / ``w2`` form of ISO 8608 Annex).

    ``Gd(n) = gd0 * (n/n0)**(-w1)`` for ``n <= n0`` and
    ``gd0 * (n/n0)**(-w2)`` for ``n > n0``.

    Parameters
    ----------
    gd0 : float
        ``Gd(n0)``, m^3; or give ``road_class`` for the ISO class value.
    w1, w2 : float, default 2.0 and 1.5
        Waviness below and above ``n0`` (``w1`` > 1 is not required here; the
        band limits keep the variance finite).
    n0 : float, default 0.1
        Break frequency, cycles/m.
    n_min, n_max : float
        Band, cycles/m (default ISO's 0.011 - 2.83).
    road_class : str, optional
        ISO class ``"A"``..``"H"`` instead of ``gd0``.
    """

    def __init__(self, gd0: float | None = None, w1: float = 2.0, w2: float = 1.5, *,
                 n0: float = ISO_N0, n_min: float = ISO_BAND[0], n_max: float = ISO_BAND[1],
                 road_class: str | None = None) -> None:
        if (road_class is None) == (gd0 is None):
            raise ValueError("give exactly one of road_class ('A'..'H') or gd0 (m^3)")
        if road_class is not None:
            gd0 = ISO8608(road_class).gd0
        self.gd0 = check_positive("gd0", gd0)
        self.w1 = check_positive("w1", w1)
        self.w2 = check_positive("w2", w2)
        self.n0 = check_positive("n0", n0)
        self._set_band(n_min, n_max)  # n_min = 0 with w1 >= 1: infinite variance, reported

    def _shape(self, n: np.ndarray) -> np.ndarray:
        w = np.where(n <= self.n0, self.w1, self.w2)
        return self.gd0 * (n / self.n0) ** (-w)

    def power_law(self) -> tuple[float, float] | None:
        if self.w1 == self.w2 or self.n_max <= self.n0:
            return (self.gd0 * self.n0**self.w1, self.w1)
        if self.n_min >= self.n0:
            return (self.gd0 * self.n0**self.w2, self.w2)
        return None

    def segments(self) -> PowerLawPieces:
        """Exact pieces: ``w1`` up to ``n0``, ``w2`` above (one piece if ``n0`` is outside)."""
        pl = self.power_law()
        if pl is not None:
            return PowerLawPieces(np.array([self.n_min, self.n_max]), np.array([pl[0]]),
                                  np.array([pl[1]]))
        return PowerLawPieces(np.array([self.n_min, self.n0, self.n_max]),
                              np.array([self.gd0 * self.n0**self.w1, self.gd0 * self.n0**self.w2]),
                              np.array([self.w1, self.w2]))

    @staticmethod
    def _seg(c: float, w: float, lo: float, hi: float) -> float:
        if lo >= hi:
            return 0.0
        if lo == 0 and w >= 1:  # int_0 n^-w dn diverges for w >= 1
            return math.inf
        if w == 1.0:
            if math.isinf(hi):
                return math.inf
            return c * math.log(hi / lo)
        hi_t = 0.0 if math.isinf(hi) else hi ** (1 - w)
        if math.isinf(hi) and w <= 1:
            return math.inf
        return c * (lo ** (1 - w) - hi_t) / (w - 1)

    def variance(self, n_min: float | None = None, n_max: float | None = None) -> float:
        """Exact variance over the band (or a sub-band), m^2 (closed form)."""
        lo, hi = self._sub_band(n_min, n_max)
        c1 = self.gd0 * self.n0**self.w1
        c2 = self.gd0 * self.n0**self.w2
        return float(self._seg(c1, self.w1, lo, min(hi, self.n0))
                     + self._seg(c2, self.w2, max(lo, self.n0), hi))

    def to_dict(self) -> dict[str, Any]:
        return {"type": "TwoSlopePSD", "gd0": self.gd0, "w1": self.w1, "w2": self.w2,
                "n0": self.n0, "n_min": self.n_min, "n_max": self.n_max}


class TabulatedPSD(RoadPSD):
    """A measured or tabulated spectrum, interpolated linearly in log-log axes.

    Parameters
    ----------
    n : array_like, shape (k,)
        Strictly increasing positive spatial frequencies, cycles/m, k >= 2.
    gd : array_like, shape (k,)
        Positive one-sided PSD values at ``n``, m^3.
    n_min, n_max : float, optional
        Band; default the table's range ``[n[0], n[-1]]``. Outside the table
        (but inside the band) the first/last log-log segment is extrapolated.
    """

    def __init__(self, n: Any, gd: Any, *, n_min: float | None = None,
                 n_max: float | None = None) -> None:
        n = check_finite_array("n", n, ndim=1)
        gd = check_finite_array("gd", gd, ndim=1)
        if n.size < 2 or n.shape != gd.shape:
            raise ValueError(
                f"n and gd must be 1-D arrays of the same length >= 2; got {n.shape}, {gd.shape}"
            )
        check_increasing("n", n, unit="cycles/m")
        if n[0] <= 0:
            raise ValueError(f"n must be positive (cycles/m); got n[0] = {float(n[0])!r}")
        if np.any(gd <= 0):
            raise ValueError("gd must be positive (m^3) for log-log interpolation")
        self.n_table = n
        self.gd_table = gd
        self._ln = np.log(n)
        self._lg = np.log(gd)
        self._set_band(n[0] if n_min is None else n_min, n[-1] if n_max is None else n_max)

    def _shape(self, n: np.ndarray) -> np.ndarray:
        ln = np.log(n)
        out = np.interp(ln, self._ln, self._lg)
        lo, hi = ln < self._ln[0], ln > self._ln[-1]
        if np.any(lo):
            s = (self._lg[1] - self._lg[0]) / (self._ln[1] - self._ln[0])
            out[lo] = self._lg[0] + s * (ln[lo] - self._ln[0])
        if np.any(hi):
            s = (self._lg[-1] - self._lg[-2]) / (self._ln[-1] - self._ln[-2])
            out[hi] = self._lg[-1] + s * (ln[hi] - self._ln[-1])
        return np.exp(out)

    def segments(self) -> PowerLawPieces:
        """Exact pieces: the table's log-log segments inside the band (ends extrapolated)."""
        lo, hi = self.band
        t = self.n_table
        knots = np.concatenate([[lo], t[(t > lo) & (t < hi)], [hi]])
        a, b = knots[:-1], knots[1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            ref = np.where(a == 0, 0.5 * b, np.where(np.isinf(b), 2.0 * a, np.sqrt(a * b)))
        j = np.clip(np.searchsorted(self._ln, np.log(ref)) - 1, 0, t.size - 2)
        s = np.diff(self._lg)[j] / np.diff(self._ln)[j]
        return PowerLawPieces(knots, np.exp(self._lg[j] - s * self._ln[j]), -s)

    def variance(self, n_min: float | None = None, n_max: float | None = None) -> float:
        """Exact variance of the piecewise power law over the band, m^2."""
        lo, hi = self._sub_band(n_min, n_max)
        if lo >= hi:
            return 0.0
        if lo == 0 or math.isinf(hi):
            return super().variance(n_min, n_max)
        knots = np.unique(np.clip(np.concatenate([[lo], self.n_table, [hi]]), lo, hi))
        g = self._shape(knots)
        total = 0.0
        for a, b, ga, gb in zip(knots[:-1], knots[1:], g[:-1], g[1:]):
            s = math.log(gb / ga) / math.log(b / a)  # local slope = -w
            if abs(s + 1.0) < 1e-12:
                total += ga * a * math.log(b / a)
            else:
                total += ga * a ** (-s) * (b ** (s + 1) - a ** (s + 1)) / (s + 1)
        return float(total)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "TabulatedPSD", "n": self.n_table.tolist(), "gd": self.gd_table.tolist(),
                "n_min": self.n_min, "n_max": self.n_max}


def psd_from_dict(d: dict[str, Any]) -> RoadPSD:
    """Rebuild a spectrum from :meth:`RoadPSD.to_dict` output (JSON metadata).

    Raises
    ------
    ValueError
        If ``d`` is not a dict, ``d["type"]`` is not a known spectrum type, or
        a key is missing or unknown for that type.
    """
    if not isinstance(d, dict):
        raise ValueError(f"psd must be a dict from RoadPSD.to_dict(); got {type(d).__name__}")
    d = dict(d)
    kind = d.pop("type", None)
    makers = {"ISO8608": ISO8608, "TwoSlopePSD": TwoSlopePSD, "TabulatedPSD": _tabulated}
    if not isinstance(kind, str) or kind not in makers:
        raise ValueError(
            f"type must be one of 'ISO8608', 'TwoSlopePSD', 'TabulatedPSD'; got {kind!r}"
        )
    try:
        return makers[kind](**d)
    except TypeError as exc:
        raise ValueError(f"psd: invalid keys for type {kind!r} ({exc})") from None


def _tabulated(n: Any, gd: Any, source: str | None = None, **band: Any) -> TabulatedPSD:
    # ``source``: the class a tabulation was written from (RoadPSD.to_dict); not needed here
    return TabulatedPSD(n, gd, **band)


# ----------------------------------------------------------------------------
# Estimation from a profile
# ----------------------------------------------------------------------------

def estimate_psd(x: Any, z: Any, *, nperseg: int | None = None, window: str = "hann",
                 detrend: str | bool = "linear") -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate of a profile's one-sided displacement PSD.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Uniformly spaced longitudinal positions, m.
    z : array_like, shape (nx,)
        Heights, m.
    nperseg : int, optional
        Segment length in samples. Default: the largest power of two not
        above ``nx / 2`` (so at least three 50 %-overlapping segments).
    window : str, default "hann"
        Window passed to :func:`scipy.signal.welch`.
    detrend : {"linear", "constant", False}, default "linear"
        Per-segment detrending.

    Returns
    -------
    n : ndarray, shape (k,)
        Spatial frequencies, cycles/m (the zero frequency is dropped).
    gd : ndarray, shape (k,)
        One-sided PSD estimate, m^3; ``sum(gd) * dn`` equals the (detrended,
        windowed-average) variance of ``z``.
    """
    x, z, dx = check_uniform_profile(x, z)
    if detrend not in ("linear", "constant", False):
        raise ValueError(f"detrend must be 'linear', 'constant' or False; got {detrend!r}")
    if nperseg is None:
        nperseg = 2 ** math.floor(math.log2(max(z.size // 2, 8)))
    elif not (isinstance(nperseg, (int, np.integer)) and 8 <= nperseg <= z.size):
        raise ValueError(f"nperseg must be an integer in [8, {z.size}]; got {nperseg!r}")
    from scipy import signal  # ~0.7 s to import: only when a PSD is estimated

    n, gd = signal.welch(z, fs=1.0 / dx, window=window, nperseg=int(nperseg),
                         detrend=detrend, scaling="density", return_onesided=True)
    return n[1:], gd[1:]


def octave_average(n: np.ndarray, gd: np.ndarray, fraction: int = 3,
                   n_ref: float = ISO_N0) -> tuple[np.ndarray, np.ndarray]:
    """Average a narrow-band PSD into 1/``fraction`` octave bands (ISO 8608 practice).

    Returns the band centre frequencies (cycles/m) and band-averaged PSD (m^3),
    for the bands that contain at least one estimate.
    """
    k = np.round(fraction * np.log2(n / n_ref)).astype(int)
    centres, means = [], []
    for kk in np.unique(k):
        sel = k == kk
        centres.append(n_ref * 2.0 ** (kk / fraction))
        means.append(gd[sel].mean())
    return np.asarray(centres), np.asarray(means)


@dataclass(frozen=True)
class Classification:
    """Result of :func:`classify`.

    Attributes
    ----------
    road_class : str
        ISO 8608 class whose band contains ``gd0``.
    gd0 : float
        Fitted ``Gd(n0)``, m^3.
    w : float
        Fitted waviness.
    n0 : float
        Reference frequency, cycles/m.
    n, gd : ndarray
        The 1/3-octave band spectrum used in the fit (cycles/m, m^3).
    """

    road_class: str
    gd0: float
    w: float
    n0: float = ISO_N0
    n: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    gd: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)

    def psd(self) -> ISO8608:
        """The fitted power law as an :class:`ISO8608` spectrum."""
        return ISO8608(gd0=self.gd0, w=max(self.w, 1.0 + 1e-9), n0=self.n0)


def classify(x: Any, z: Any, *, n_min: float = ISO_BAND[0], n_max: float = ISO_BAND[1],
             nperseg: int | None = None) -> Classification:
    """Classify a measured profile by ISO 8608.

    The Welch estimate (:func:`estimate_psd`) is averaged in 1/3-octave bands;
    ``log Gd`` is fitted by least squares against ``log n`` over the bands
    inside ``[n_min, n_max]`` that the record resolves (frequencies of at
    least two cycles per Welch segment, below 0.8 x Nyquist), giving ``gd0``
    (the fit at n0 = 0.1 cycles/m) and ``w``; the class is the one whose band
    contains ``gd0``.

    Parameters
    ----------
    x, z : array_like, shape (nx,)
        Positions (m, uniform) and heights (m).
    n_min, n_max : float
        Fit band, cycles/m.
    nperseg : int, optional
        Welch segment length (see :func:`estimate_psd`).

    Returns
    -------
    Classification
    """
    n, gd = estimate_psd(x, z, nperseg=nperseg)
    x = np.asarray(x, dtype=float)
    dx = (x[-1] - x[0]) / (x.size - 1)
    seg = n[0] * 1.0  # frequency resolution = 1 / segment length
    lo = max(n_min, 2.0 * seg)
    hi = min(n_max, 0.8 * 0.5 / dx)
    sel = (n >= lo) & (n <= hi) & (gd > 0)
    if np.count_nonzero(sel) < 4:
        raise ValueError(
            f"profile too short or too coarse to classify over [{n_min}, {n_max}] cycles/m: "
            f"resolved band is [{lo:.4g}, {hi:.4g}] cycles/m"
        )
    nb, gb = octave_average(n[sel], gd[sel])
    slope, intercept = np.polyfit(np.log10(nb / ISO_N0), np.log10(gb), 1)
    gd0 = float(10.0**intercept)
    return Classification(road_class=iso_class(gd0), gd0=gd0, w=float(-slope), n=nb, gd=gb)
