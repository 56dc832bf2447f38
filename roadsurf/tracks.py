"""Parallel wheel-track profiles with a prescribed coherence.

``tracks(psd, offsets, length, dx, coherence=..., seed=...)`` generates
``n_tracks`` longitudinal profiles at lateral offsets ``y`` (m, positive to
the left), each with the one-sided PSD ``Gd`` of ``psd``, and with the
cross-PSD ``G_ij(n) = Gd(n) gamma(n, |y_i - y_j|)`` between tracks.

Coherence options
-----------------
``"isotropic"``
    The semi-analytical coherence of a homogeneous isotropic surface
    (:func:`roadsurf.coherence.coherence`).
``"identical"``
    Every track equals track 0 (``gamma = 1``).
``"independent"``
    Independent tracks (``gamma = 0``).
``"surface"``
    The wheel-path lines of :func:`surface_strip`: lines of the isotropic
    surface sharing common random numbers with ``"isotropic"``. At point
    contact the two descriptions therefore COINCIDE by construction (bit for
    bit): a 2D surface differs from coherent lines only through what a tyre
    patch of finite width sees, i.e. through the extra lines of
    :func:`surface_strip`. A randomization surface is still
    available as :func:`roadsurf.surface_at`.
a :class:`~roadsurf.coherence.CoherenceFit` or any callable ``gamma(n, b)``
    A closed-form coherence (``n`` in cycles/m, array of shape ``(nf,)``;
    ``b`` a float in m); it must return finite values in ``[-1, 1]`` of shape
    ``(nf,)``.

The tracks share the FFT grid of :func:`roadsurf.profile`; at each frequency
bin the coherence matrix ``R_ij = gamma(n, |y_i - y_j|)`` is factorised with
``L[0] = (1, 0, ..., 0)``, and the noises are drawn track 0 FIRST with exactly
the calls of :func:`roadsurf.profile` (a contract): track 0 is bit for bit
``roadsurf.profile(psd, length, dx, seed=seed).z`` under every option, so road
descriptions compare on paired samples. A fitted closed form that makes ``R``
indefinite is repaired to the nearest correlation matrix with a
``RuntimeWarning``. See docs/coherence.md (section 3: factorisation, draw
order, the interpolated isotropic coherence, :func:`surface_strip`).
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from . import files
from .checks import (
    SeedLike,
    check_finite_array,
    check_in,
    check_increasing,
    check_memory,
    check_positive,
    seed_record,
    tracks_bytes,
)
from .coherence import CoherenceEstimate, CoherenceFit, estimate_coherence
from .coherence import coherence as _coherence
from .isotropic import outer_band
from .lru import lru_lookup
from .profiles import (
    AMPLITUDES,
    Profile,
    SampledRoad,
    check_start,
    fft_grid,
    fft_synthesize,
    spectral_noise,
    start_at,
)
from .psd import RoadPSD, psd_from_dict

__all__ = ["COHERENCE_OPTIONS", "Tracks", "surface_strip", "tracks"]

#: Named coherence options of :func:`tracks`.
COHERENCE_OPTIONS = ("isotropic", "identical", "independent", "surface")


@dataclass(frozen=True, eq=False)
class Tracks(SampledRoad):
    """Parallel longitudinal profiles ("wheel tracks").

    Attributes
    ----------
    x : ndarray, shape (nx,)
        Longitudinal positions, m (uniform, from 0 for generated tracks).
    y : ndarray, shape (n_tracks,)
        Lateral offsets, m, positive to the left of the lane centre, strictly
        increasing (other orders raise ValueError).
    z : ndarray, shape (n_tracks, nx)
        Heights, m, positive upwards; row ``i`` at offset ``y[i]``.
    psd : RoadPSD or None
        Target line spectrum.
    coherence : str or None
        How the tracks were correlated: an option name, ``"fit:<model>"`` or
        ``"callable"``.
    seed : dict or None
        Seed record (see :class:`roadsurf.profiles.Profile`).
    meta : dict
        Other JSON metadata (e.g. the fit's JSON).

    The arrays are read-only.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None = None
    coherence: str | None = None
    seed: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = np.array(check_finite_array("x", self.x, ndim=1))
        y = np.array(check_finite_array("y", self.y)).ravel()
        z = np.array(check_finite_array("z", self.z))
        if x.size < 2 or y.size < 1:
            raise ValueError(f"Tracks needs at least 2 positions x and 1 offset y; got "
                             f"{x.size} and {y.size}")
        check_increasing("x", x, unit="m")
        # the rule of tracks(offsets) and Scenario's road.y
        check_increasing("y", y, unit="m, lateral offsets right to left: positive to the left",
                         hint=f"; got {y.tolist()[:8]}; sort the rows of z with them")
        if z.ndim != 2 or z.shape != (y.size, x.size):
            raise ValueError(
                f"Tracks needs x (nx,), y (n_tracks,), z (n_tracks, nx); got x {x.shape}, "
                f"y {y.shape}, z {z.shape}"
            )
        for a in (x, y, z):
            a.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)

    @property
    def n_tracks(self) -> int:
        """Number of tracks."""
        return int(self.y.size)

    def track(self, i: int) -> Profile:
        """Track ``i`` as a :class:`~roadsurf.profiles.Profile`."""
        if not (isinstance(i, (int, np.integer)) and -self.n_tracks <= i < self.n_tracks):
            raise ValueError(f"i must be a track index in [0, {self.n_tracks}); got {i!r}")
        return Profile(x=self.x, z=self.z[i], psd=self.psd,
                       meta={"offset_m": float(self.y[i])})

    def estimate_coherence(self, i: int = 0, j: int = 1, **kwargs: Any) -> CoherenceEstimate:
        """Welch estimate of the coherence between tracks ``i`` and ``j``.

        See :func:`roadsurf.coherence.estimate_coherence` for ``kwargs``.
        """
        for name, v in (("i", i), ("j", j)):
            if not (isinstance(v, (int, np.integer)) and 0 <= v < self.n_tracks):
                raise ValueError(f"{name} must be a track index in [0, {self.n_tracks}); "
                                 f"got {v!r}")
        return estimate_coherence(self.x, self.z[i], self.z[j], **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """JSON metadata (no arrays): offsets, psd, coherence, seed, sampling."""
        d = self._metadata(offsets_m=self.y.tolist(), nx=self.nx, dx_m=self.dx)
        if self.coherence is not None:
            d["coherence"] = self.coherence
        return d

    def to_columns(self) -> dict[str, np.ndarray]:
        """The columns of a tracks file: ``x_m``, ``z0_m``, ..., ``z{N-1}_m``, each (nx,)."""
        cols = {"x_m": self.x}
        for i in range(self.n_tracks):
            cols[f"z{i}_m"] = self.z[i]
        return cols

    @classmethod
    def from_columns(cls, c: files.Columns, offsets: Any = None) -> Tracks:
        """Rebuild tracks from columns ``x_m, z0_m, z1_m, ...`` and their metadata.

        Parameters
        ----------
        c : Columns
            As read by :func:`roadsurf.files.read_columns`.
        offsets : array_like, optional
            Lateral offsets (m) when the metadata has no ``offsets_m``.

        Rows are put in increasing order of the offsets (a :class:`Tracks`
        rule); when that reorders the file's columns (a file listing its lines
        left to right), ``meta["file_columns"]`` names the file column of each
        row.

        Raises
        ------
        ValueError
            Missing ``z0_m``, a gap in the ``z<i>_m`` numbering, offsets missing,
            of the wrong length or not distinct; the message names the file.
        """
        zs = []
        i = 0
        while f"z{i}_m" in c.columns:
            zs.append(c[f"z{i}_m"])
            i += 1
        if not zs or "x_m" not in c.columns:
            raise ValueError(f"{c.path}: tracks need columns x_m, z0_m, z1_m, ...; found "
                             f"{', '.join(c.names)}")
        named = {f"z{j}_m" for j in range(i)}
        extra = [k for k in c.names if k.startswith("z") and k not in named]
        if extra:
            raise ValueError(f"{c.path}: track columns must be z0_m, z1_m, ... without gaps; "
                             f"also found {', '.join(extra)}")
        meta = dict(c.meta)
        off = meta.pop("offsets_m", None) if offsets is None else offsets
        if off is None:
            raise ValueError(f"{c.path}: no '# offsets_m: [...]' metadata; pass offsets=")
        try:
            y = check_finite_array("offsets", off, ndim=1)
        except ValueError as exc:
            raise ValueError(f"{c.path}: {exc}") from None
        if y.size != len(zs):
            raise ValueError(f"{c.path}: {len(zs)} track columns but {y.size} offsets")
        order = np.argsort(y, kind="stable")
        if np.any(order != np.arange(y.size)):  # a file listing its lines left to right
            meta["file_columns"] = [f"z{int(j)}_m" for j in order]
            y, zs = y[order], [zs[int(j)] for j in order]
        psd_d = meta.pop("psd", None)
        coh = meta.pop("coherence", None)
        seed = meta.pop("seed", None)
        for k in ("nx", "dx_m", "road_class"):
            meta.pop(k, None)
        try:
            psd = psd_from_dict(psd_d) if isinstance(psd_d, dict) else None
            return cls(x=c["x_m"], y=y, z=np.vstack(zs), psd=psd,
                       coherence=coh if isinstance(coh, str) else None,
                       seed=seed if isinstance(seed, dict) else None, meta=meta)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{c.path}: invalid tracks ({exc})") from None

    def save(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write to CSV/NPZ/JSON (columns ``x_m,z0_m,z1_m,...``, metadata ``offsets_m``).

        Atomic; the format follows the suffix (or ``fmt``), unknown suffixes are
        refused (see :mod:`roadsurf.files`).
        """
        return files.write_columns(path, self.to_columns(), self.to_dict(), fmt=fmt)

    @classmethod
    def load(cls, path: str | Path, *, offsets: Any = None, fmt: str | None = None) -> Tracks:
        """Read a file written by :meth:`save` (or any ``x_m,z0_m,z1_m,...`` file).

        ``offsets`` (m) are needed when the file has no ``offsets_m`` metadata.
        """
        c = files.read_columns(path, required=("x_m", "z0_m"), fmt=fmt)
        return cls.from_columns(c, offsets)

    def target_coherence(self, n: Any, b: float) -> np.ndarray | None:
        """The coherence the tracks were generated with, at frequencies ``n`` and separation ``b``.

        Parameters
        ----------
        n : array_like, shape (k,)
            Spatial frequencies, cycles/m (clipped to the band of ``psd`` for
            the isotropic options).
        b : float
            Separation, m.

        Returns
        -------
        ndarray, shape (k,), or None
            ``gamma(n, b)`` (not squared) for "identical" (1), "independent"
            (0), "isotropic"/"surface" (:func:`roadsurf.coherence`) and fits
            (the fit stored in ``meta["coherence_fit"]``); None when unknown
            (a callable, or no spectrum recorded).
        """
        n = np.asarray(n, dtype=float)
        kind = self.coherence or ""
        if kind == "identical":
            return np.ones_like(n)
        if kind == "independent":
            return np.zeros_like(n)
        if self.psd is None:
            return None
        if kind in ("isotropic", "surface"):
            return _coherence(self.psd, np.clip(n, self.psd.n_min, self.psd.n_max), b)
        fit = self.meta.get("coherence_fit")
        if kind.startswith("fit:") and isinstance(fit, dict):
            return CoherenceFit.from_dict(fit, where="meta['coherence_fit']")(n, b)
        return None

    def plot(self, fig: Any = None) -> Any:
        """Figure of the tracks and their estimated coherence vs target.

        See :func:`roadsurf.plot.plot_tracks`; returns the matplotlib Figure.
        """
        from .plot import plot_tracks  # matplotlib is imported only when a figure is drawn

        return plot_tracks(self, fig=fig)

    def __repr__(self) -> str:
        return (f"Tracks(n_tracks={self.n_tracks}, nx={self.nx}, dx={self.dx:.6g} m, "
                f"y={self.y.tolist()}, coherence={self.coherence!r})")


# ----------------------------------------------------------------------------
# Coherence on the FFT bins
# ----------------------------------------------------------------------------

def _iso_nodes(psd: RoadPSD, b: float, n_outer: float) -> list[np.ndarray]:
    """Spline nodes (cycles/m) of each piece of :func:`_iso_table`, split at the kinks.

    Stretched coordinates, s in [0, 1]: n = c - (c - a) (1 - s)^2 clusters at c (the
    sqrt(n_max - n) behaviour); n = a (c/a)^(s^3) is log-graded and clustered at a, where
    gamma bends sharply next to the cut at n_min (plain log spacing missed by 1.7e-5 just
    above n_min for ISO C, 5e-4 for a 0.05-1 cycles/m band). About 120 nodes a piece at least.
    """
    lo, hi = psd.n_min, psd.n_max
    kinks = np.asarray(psd.kinks(), dtype=float)
    knots = [lo, *kinks[(kinks > lo) & (kinks < hi)].tolist(), hi]
    # oscillation count over the band of the outer-edge term J0(2 pi b sqrt(n_outer^2 - n^2))
    # sets the density near hi (2 b hi for the hard band n_outer = n_max; ~1 for the default)
    n_osc = 2.0 * b * (n_outer - math.sqrt(max(n_outer * n_outer - hi * hi, 0.0)))
    out = []
    for a, c in itertools.pairwise(knots):
        m = int(min(max(60, 40 * n_osc * math.sqrt((c - a) / hi) + 40 * math.log(c / a)), 4000))
        s = np.linspace(0.0, 1.0, m)
        n_lin = c - (c - a) * (1.0 - s) ** 2
        n_log = a * (c / a) ** (s**3)
        n_lin[0], n_log[-1] = a, c   # c - (c - a) and a (c/a) miss the ends by an ulp
        nodes = np.unique(np.clip(np.concatenate([n_lin, n_log]), a, c))
        # two nodes an ulp apart would set the spline's slope from the quadrature's
        # round-off: next to a kink (where the quadrature's panels change) a node an ulp
        # below it gave errors of 1.4e-5 (10 % of gamma) for a 48-point table
        nodes = nodes[np.concatenate([[True], np.diff(nodes) > 1e-9 * (c - a)])]
        nodes[-1] = c
        out.append(nodes)
    return out


@functools.lru_cache(maxsize=1024)
def _iso_table(psd: RoadPSD, b: float,
               n_outer: float) -> tuple[tuple[float, ...], tuple[CubicSpline, ...]]:
    """Cubic-spline tables of the isotropic coherence for one separation ``b``.

    Cached by the spectrum itself (equality and hash by type and attribute
    values, :class:`~roadsurf.psd.RoadPSD`), split at its kinks
    (``psd.kinks()``; none for a smooth user ``_shape``; nodes: :func:`_iso_nodes`).
    """
    breaks, splines = [], []
    for nodes in _iso_nodes(psd, b, n_outer):
        breaks.append(float(nodes[0]))
        splines.append(CubicSpline(nodes, _coherence(psd, nodes, b, n_outer=n_outer)))
    return tuple(breaks), tuple(splines)


#: A spectrum of more kinks than this (a :class:`~roadsurf.TabulatedPSD` of many points,
#: e.g. a user spectrum saved by ``to_dict``: 1024 pieces) has its coherence evaluated
#: at the FFT bins themselves, exactly, where they are fewer than the table's nodes (the
#: table splits at every kink, ~120 nodes a piece or more: minutes a separation at 1024 pieces,
#: against ~1 s at the 282 bins of a 100 m road).
DIRECT_KINKS = 32


@functools.lru_cache(maxsize=64)
def _iso_direct(psd: RoadPSD, b: float, n_outer: float, n_bytes: bytes) -> np.ndarray:
    """The isotropic coherence at the frequencies ``np.frombuffer(n_bytes)`` (cycles/m),
    read-only; cached by the spectrum, separation, outer band and frequencies."""
    g = _coherence(psd, np.frombuffer(n_bytes), b, n_outer=n_outer)
    g.setflags(write=False)
    return g


def separation_key(b: float) -> float:
    """``b`` (m) rounded to 12 significant digits: the separation at which the isotropic
    coherence is evaluated and cached.

    Lines built as ``y + j dy`` give the same separation in several last-bit variants
    (1.83 and 1.8300000000000003 m); each would cost its own coherence table
    (~40 ms). Moving ``b`` by at most 5e-13 of itself changes ``gamma`` by at most
    2.4e-13 (measured for ISO 8608 class C, ``b`` = 0.05-3 m, at 400 frequencies: the
    size of the quadrature's own round-off), far below the tables' 1e-6 interpolation
    error.
    """
    return float(f"{float(b):.12g}")


def _iso_on_bins(psd: RoadPSD, n: np.ndarray, b: float,
                 n_outer: float | None = None) -> np.ndarray:
    """The isotropic coherence at the frequencies ``n`` (cycles/m, in the band) for the
    separation ``b`` (m): from the spline tables, or exact where :data:`DIRECT_KINKS`
    says so."""
    b, outer = separation_key(b), outer_band(psd, n_outer)
    if np.asarray(psd.kinks()).size > DIRECT_KINKS:
        un, inv = np.unique(np.asarray(n, dtype=float), return_inverse=True)
        if un.size < sum(nodes.size for nodes in _iso_nodes(psd, b, outer)):
            return np.clip(_iso_direct(psd, b, outer, un.tobytes())[inv.reshape(np.shape(n))],
                           -1.0, 1.0)
    breaks, splines = _iso_table(psd, b, outer)
    idx = np.clip(np.searchsorted(np.asarray(breaks), n, side="right") - 1, 0, len(splines) - 1)
    out = np.empty(n.shape)
    for i, sp in enumerate(splines):
        sel = idx == i
        if np.any(sel):
            out[sel] = sp(n[sel])
    # spline overshoot (where gamma -> 1, e.g. n_max with n_outer = n_max) is below the
    # 1e-6 interpolation error; clip it so that sqrt(1 - gamma^2) stays real
    return np.clip(out, -1.0, 1.0)


def _callable_on_bins(fn: Callable[..., Any], n: np.ndarray, b: float) -> np.ndarray:
    try:
        g = np.asarray(fn(n, b), dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"coherence callable failed for b={b} m: {exc}") from None
    if g.shape != n.shape:
        raise ValueError(f"coherence callable must return shape {n.shape} (one value per "
                         f"frequency) for b={b} m; got shape {g.shape}")
    if not np.all(np.isfinite(g)) or np.any(np.abs(g) > 1.0):
        bad = g[~(np.isfinite(g) & (np.abs(g) <= 1.0))]
        raise ValueError(f"coherence callable must return finite values in [-1, 1]; got "
                         f"{bad[:3].tolist()} for b={b} m")
    return g


def _factor(r: np.ndarray) -> tuple[np.ndarray, float]:
    """``L`` with ``L L^T = R`` and ``L[:, 0] = R[:, 0]`` for a batch ``R`` (nf, N, N).

    Returns ``(L, repair)``, ``repair`` the largest change of an entry of R made
    to turn it into a valid correlation matrix (0 if none was needed).
    """
    nt = r.shape[1]
    repair = 0.0
    lam = np.linalg.eigvalsh(r)
    if np.min(lam) < -1e-10:
        w, v = np.linalg.eigh(r)
        w = np.clip(w, 0.0, None)
        r2 = np.einsum("fij,fj,fkj->fik", v, w, v)
        d = np.sqrt(np.einsum("fii->fi", r2))
        r2 = r2 / d[:, :, None] / d[:, None, :]
        repair = float(np.max(np.abs(r2 - r)))
        r = r2
    big_l = np.zeros_like(r)
    big_l[:, :, 0] = r[:, :, 0]
    if nt > 1:
        col = r[:, 1:, 0]
        schur = r[:, 1:, 1:] - col[:, :, None] * col[:, None, :]
        try:
            sq = np.linalg.cholesky(schur)
        except np.linalg.LinAlgError:
            w, v = np.linalg.eigh(schur)
            # semi-definite: rounding-level negative eigenvalues (|.| < 1e-10) -> 0
            sq = v * np.sqrt(np.clip(w, 0.0, None))[:, None, :]
        big_l[:, 1:, 1:] = sq
    return big_l, repair


def _check_offsets(offsets: Any) -> np.ndarray:
    try:
        y = np.atleast_1d(np.asarray(offsets, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"offsets must be lateral positions in m (numbers); got "
                         f"{offsets!r}") from None
    if y.ndim != 1:
        raise ValueError(f"offsets must be a 1-D sequence of lateral positions (m); got "
                         f"shape {y.shape}")
    if y.size == 0 or not np.all(np.isfinite(y)):
        raise ValueError(f"offsets must be one or more finite lateral positions (m); "
                         f"got {offsets!r}")
    if np.unique(y).size != y.size:
        raise ValueError(f"offsets must be distinct (duplicate lateral positions); got "
                         f"{y.tolist()}")
    # one rule with vbi.Scenario(road=...), which needs increasing road.y: refuse
    # rather than reorder (row i of z is at offsets[i], as the caller wrote it)
    check_increasing("offsets", y, unit="m, right to left: positive to the left",
                     hint=f"; got {y.tolist()}; sort them, e.g. {sorted(y.tolist())}")
    return y


def _coherence_kind(coherence: Any) -> str:
    if isinstance(coherence, str):
        check_in("coherence", coherence, COHERENCE_OPTIONS)
        return coherence
    if isinstance(coherence, CoherenceFit):
        return f"fit:{coherence.model}"
    if callable(coherence):
        return "callable"
    raise ValueError(
        "coherence must be one of 'isotropic', 'identical', 'independent', 'surface', a "
        f"CoherenceFit or a callable gamma(n, b); got {coherence!r}"
    )


def _bin_coherence(psd: RoadPSD, grid: Any, kind: str, coherence: Any,
                   n_outer: float | None) -> Callable[[float], np.ndarray]:
    """``gamma(n_bins, b)`` for one separation ``b`` (cached per ``b``)."""
    cache: dict[float, np.ndarray] = {}

    def get(b: float) -> np.ndarray:
        if kind in ("isotropic", "surface"):
            b = separation_key(b)
        if b not in cache:
            if kind in ("isotropic", "surface"):
                # the edge bins straddle n_min / n_max: their variance is the in-band
                # part, so evaluate the coherence inside the band
                cache[b] = _iso_on_bins(psd, np.clip(grid.n, psd.n_min, psd.n_max), b,
                                        n_outer)
            else:
                cache[b] = _callable_on_bins(coherence, grid.n, b)
        return cache[b]

    return get


def _mixed(grid: Any, y: np.ndarray, xis: np.ndarray, gam: Callable[[float], np.ndarray],
           meta: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``(nt, nf)`` of correlated tracks and the factor ``L`` (nf, nt, nt)."""
    nt = y.size
    amp = grid.amplitude
    r = np.empty((grid.nf, nt, nt))
    r[:, np.arange(nt), np.arange(nt)] = 1.0
    for i in range(nt):
        for j in range(i + 1, nt):
            r[:, i, j] = r[:, j, i] = gam(float(abs(y[i] - y[j])))
    if nt == 2:
        g = r[:, 1, 0]
        h = np.sqrt(1.0 - g * g)
        coeffs = np.empty((2, grid.nf), dtype=complex)
        coeffs[0] = amp * xis[0]
        coeffs[1] = amp * (g * xis[0] + h * xis[1])
        big_l = np.zeros_like(r)
        big_l[:, 0, 0], big_l[:, 1, 0], big_l[:, 1, 1] = 1.0, g, h
        return coeffs, big_l
    big_l, repair = _factor(r)
    if repair > 0:
        warnings.warn(
            f"coherence matrix indefinite for {nt} tracks: repaired to the nearest "
            f"valid correlation matrix (largest change of a coherence value "
            f"{repair:.3g})", RuntimeWarning, stacklevel=4)
        meta["coherence_repair"] = repair
    coeffs = amp * np.einsum("fij,jf->if", big_l, xis)
    coeffs[0] = amp * xis[0]  # L[0] = (1, 0, ...): exactly the profile's coefficients
    return coeffs, big_l


def _wheel_lines(psd: RoadPSD, y: np.ndarray, length: float, dx: float, kind: str,
                 coherence: Any, seed: SeedLike, amplitudes: str, n_outer: float | None,
                 meta: dict[str, Any]) -> dict[str, Any]:
    """The spectral synthesis shared by :func:`tracks` and :func:`surface_strip`.

    Returns the grid, rng, seed record, unit noises ``xis`` (nt, nf), the
    coefficients (nt, nf), the factor ``L`` (or None) and the heights (nt, nx).
    """
    grid = fft_grid(psd, length, dx)
    rng, rec = seed_record(seed)
    nt = y.size
    xi0 = spectral_noise(rng, grid.nf, amplitudes)
    amp = grid.amplitude
    out: dict[str, Any] = {"grid": grid, "rng": rng, "rec": rec, "L": None}
    if kind == "identical" or nt == 1:
        z1 = fft_synthesize(grid, amp * xi0)
        out.update(xis=xi0[None, :], coeffs=(amp * xi0)[None, :],
                   z=np.broadcast_to(z1, (nt, grid.nx)).copy())
        if nt == 1:
            out["L"] = np.ones((grid.nf, 1, 1))
        return out
    xis = np.empty((nt, grid.nf), dtype=complex)
    xis[0] = xi0
    for j in range(1, nt):
        xis[j] = spectral_noise(rng, grid.nf, amplitudes)
    if kind == "independent":
        coeffs = amp * xis
    else:
        coeffs, out["L"] = _mixed(grid, y, xis, _bin_coherence(psd, grid, kind, coherence,
                                                               n_outer), meta)
    out.update(xis=xis, coeffs=coeffs, z=fft_synthesize(grid, coeffs))
    return out


def tracks(psd: RoadPSD, offsets: Any, length: float, dx: float,
           coherence: str | CoherenceFit | Callable[..., Any] = "isotropic",
           seed: SeedLike = None, *, amplitudes: str = "deterministic",
           n_modes: int | None = None, n_outer: float | None = None,
           start: float = 0.0) -> Tracks:
    """Generate parallel wheel-track profiles with a prescribed coherence.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited line spectrum ``Gd`` (m^3) of every track.
    offsets : array_like, shape (n_tracks,)
        Strictly increasing lateral positions, m (positive to the left, so
        listed from right to left). Other orders are refused (ValueError),
        the rule of :class:`vbi_backends.Scenario`'s ``road.y``: ``z[i]`` is
        always the track at ``offsets[i]``, never a silently reordered one.
    length : float
        Length, m; ``nx = round(length / dx) + 1`` samples at ``x = start + i dx``.
    dx : float
        Spacing, m (``<= 1/(2 n_max)``).
    coherence : {"isotropic", "identical", "independent", "surface"}, CoherenceFit or callable
        See the module docstring. ``"surface"`` gives the wheel-path lines of
        :func:`surface_strip`, which are bit-identical to ``"isotropic"``.
    seed : int, SeedSequence, Generator or None
        Randomness; track 0 equals ``roadsurf.profile(psd, length, dx, seed)``
        for every option.
    amplitudes : {"deterministic", "rayleigh"}
        Spectral amplitude model, as in :func:`roadsurf.profile`.
    n_modes : int, optional
        No longer used by any option (``"surface"`` is now paired with
        ``"isotropic"``; use :func:`roadsurf.surface_at` for a randomization
        surface); giving it raises ``ValueError``.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum behind ``"isotropic"`` /
        ``"surface"``, cycles/m (default ``8 n_max``; see
        :func:`roadsurf.isotropic_spectrum`).
    start : float, keyword-only, default 0.0
        ``x`` of the first sample, m (finite; e.g. ``-L/2`` so that a tyre
        patch of length ``L`` centred on ``x = 0`` has road under it). The
        heights do not depend on it: the same seed gives the same ``z``,
        placed from ``start`` (as :func:`roadsurf.profile`).

    Returns
    -------
    Tracks
        ``x`` (nx,), ``y`` (n_tracks,), ``z`` (n_tracks, nx), m.

    Warns
    -----
    RuntimeWarning
        When a closed-form coherence gives an indefinite coherence matrix
        that had to be repaired (size of the repair in the message).

    Examples
    --------
    >>> import roadsurf as rs
    >>> t = rs.tracks(rs.ISO8608("C"), [-0.915, 0.915], length=200.0, dx=0.05, seed=1)
    >>> t.z.shape
    (2, 4001)
    >>> bool((t.z[0] == rs.profile(rs.ISO8608("C"), 200.0, 0.05, seed=1).z).all())
    True
    """
    x0 = check_start(start)
    plain = isinstance(coherence, str) and coherence in ("identical", "independent")
    check_memory(f"tracks(length={length!r}, dx={dx!r})",
                 tracks_bytes(psd, offsets, length, dx, matrix=not plain),
                 hint="use a shorter length, a coarser dx or fewer offsets")
    y = _check_offsets(offsets)
    check_in("amplitudes", amplitudes, AMPLITUDES)
    kind = _coherence_kind(coherence)
    if n_modes is not None:
        raise ValueError(f"n_modes no longer applies to tracks (coherence='surface' is paired "
                         f"with 'isotropic'; rs.surface_at draws a randomization surface); "
                         f"got n_modes={n_modes!r}")
    if n_outer is not None and kind not in ("isotropic", "surface"):
        raise ValueError(f"n_outer applies to coherence='isotropic' or 'surface' only; got "
                         f"n_outer={n_outer!r} with coherence={kind!r}")
    if n_outer is not None:
        outer_band(psd, n_outer)          # validates
    meta: dict[str, Any] = {}
    if isinstance(coherence, CoherenceFit):
        meta["coherence_fit"] = json.loads(coherence.to_json())
        for k in ("n", "target", "weights", "report"):
            meta["coherence_fit"].pop(k, None)
    if kind in ("isotropic", "surface"):
        meta["n_outer"] = outer_band(psd, n_outer)
    if kind == "surface":
        meta["paired_with"] = "isotropic"
    res = _wheel_lines(psd, y, length, dx, kind, coherence, seed, amplitudes, n_outer, meta)
    return Tracks(x=start_at(res["grid"].x, x0), y=y, z=res["z"], psd=psd, coherence=kind,
                  seed=res["rec"], meta=meta)


def _strip_offsets(y: np.ndarray, half_width: float, dy: float) -> np.ndarray:
    """Extra lateral positions ``y_i +- j dy`` (j = 1..J), sorted, not on a wheel line."""
    nj = round(half_width / dy)
    if nj == 0:
        return np.empty(0)
    j = np.arange(1, nj + 1) * dy
    cand = np.sort(np.concatenate([y[:, None] - j, y[:, None] + j]).ravel())
    tol = 1e-9 * max(1.0, float(np.max(np.abs(y))))
    keep = np.concatenate([[True], np.diff(cand) > tol])         # patches that overlap
    cand = cand[keep]
    off_wheel = np.min(np.abs(cand[:, None] - y[None, :]), axis=1) > tol
    return cand[off_wheel]


def surface_strip(psd: RoadPSD, offsets: Any, length: float, dx: float, *,
                  half_width: float = 0.15, dy: float = 0.05, seed: SeedLike = None,
                  amplitudes: str = "deterministic", n_outer: float | None = None) -> Tracks:
    """Lines of the isotropic road surface under and beside each wheel path (paired).

    Returns the wheel-path lines at ``offsets`` AND extra lines at
    ``offsets +- j dy`` (``j = 1 .. round(half_width / dy)``): what a tyre
    patch of width ``2 half_width`` sees. All lines are jointly Gaussian with
    the isotropic cross-PSD ``Gd(n) gamma(n, |y_i - y_j|)``
    (:func:`roadsurf.coherence`): per longitudinal FFT bin the lateral field is
    Gaussian with that cross-PSD matrix as covariance. It is factorised with the
    wheel-path lines FIRST, so their rows are bit-identical to
    ``tracks(psd, offsets, length, dx, coherence="isotropic", seed=seed)`` and
    the extra lines are drawn conditioned on them (exact block factorisation:
    ``c_e = a (M xi_w + S xi_e)``, ``M = R_ew L_w^-T``,
    ``S S^T = R_ee - M M^T``), from unit noises drawn after the wheel lines'
    (one :func:`~roadsurf.profiles.spectral_noise` call per extra line, in
    increasing ``y``). Paired differences between a point-contact and a
    patch description are therefore differences of one road sample.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited line spectrum ``Gd`` (m^3) of every line.
    offsets : array_like, shape (n_wheels,)
        Distinct lateral positions of the wheel paths, m (positive to the left).
    length, dx : float
        Length and spacing, m, as in :func:`tracks`.
    half_width : float, default 0.15
        Half width of the strip around each wheel path, m (>= 0; 0 gives the
        wheel-path lines only).
    dy : float, default 0.05
        Lateral spacing of the extra lines, m (> 0, at most ``half_width``).
    seed : int, SeedSequence, Generator or None
        Randomness (the same as for :func:`tracks`).
    amplitudes : {"deterministic", "rayleigh"}
        Spectral amplitude model, as in :func:`roadsurf.profile`.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``).

    Returns
    -------
    Tracks
        ``y`` (n_lines,) strictly increasing; ``z`` (n_lines, nx);
        ``coherence = "surface-strip"``; ``meta["wheel_rows"]`` the row of each
        offset (in the order of ``offsets``), ``meta["half_width_m"]``,
        ``meta["dy_m"]``, ``meta["n_outer"]``. Extra lines of overlapping strips
        are shared (one line per lateral position).

    Raises
    ------
    ValueError
        Bad offsets, a negative ``half_width``, a non-positive ``dy``, a
        ``dy > half_width > 0`` (no line would lie inside the strip beside the
        wheel paths), bad sampling (as :func:`tracks`).

    Examples
    --------
    >>> import roadsurf as rs
    >>> s = rs.surface_strip(rs.ISO8608("C"), [-0.915, 0.915], 100.0, 0.05, seed=1)
    >>> s.z.shape, s.meta["wheel_rows"]
    ((14, 2001), [3, 10])
    """
    yw = _check_offsets(offsets)
    check_in("amplitudes", amplitudes, AMPLITUDES)
    hw = check_positive("half_width", half_width, allow_zero=True)
    dyv = check_positive("dy", dy)
    if hw > 0 and dyv > hw:
        raise ValueError(f"dy must be <= half_width (m) so that lines lie inside the strip "
                         f"beside each wheel path; got dy = {dyv:g} m > half_width = {hw:g} m "
                         f"(half_width=0 gives the wheel-path lines only)")
    meta: dict[str, Any] = {"n_outer": outer_band(psd, n_outer), "half_width_m": hw,
                            "dy_m": dyv, "paired_with": "isotropic"}
    res = _wheel_lines(psd, yw, length, dx, "isotropic", "isotropic", seed, amplitudes,
                       n_outer, meta)
    ye = _strip_offsets(yw, hw, dyv)
    z = res["z"]
    if ye.size:
        grid = res["grid"]
        big_l = res["L"]
        xe = np.empty((ye.size, grid.nf), dtype=complex)
        for j in range(ye.size):
            xe[j] = spectral_noise(res["rng"], grid.nf, amplitudes)
        key = (psd.state_key(), float(length), float(dx), yw.tobytes(), ye.tobytes(),
               meta["n_outer"])
        m, sq = _strip_factor(key, lambda: _conditional_factor(
            yw, ye, big_l, _bin_coherence(psd, grid, "isotropic", None, n_outer)))
        ce = (np.einsum("fik,kf->if", m, res["xis"])
              + np.einsum("fik,kf->if", sq, xe)) * grid.amplitude
        z = np.concatenate([z, fft_synthesize(grid, ce)])
    y_all = np.concatenate([yw, ye])
    order = np.argsort(y_all, kind="stable")
    rank = np.empty(order.size, dtype=int)
    rank[order] = np.arange(order.size)
    meta["wheel_rows"] = rank[: yw.size].tolist()
    return Tracks(x=res["grid"].x, y=y_all[order], z=z[order], psd=psd,
                  coherence="surface-strip", seed=res["rec"], meta=meta)


#: The conditional factors of the last strips (:func:`_strip_factor`): every sample of a
#: study's road draws new noises on the same geometry and spectrum.
_STRIP_FACTORS: dict[Any, tuple[np.ndarray, np.ndarray]] = {}
_STRIP_CACHE_ITEMS, _STRIP_CACHE_BYTES = 4, 256 * 2**20


def _strip_factor(key: Any, build: Callable[[], tuple[np.ndarray, np.ndarray]]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``build()`` (the factors ``M``, ``S`` of :func:`_conditional_factor`), cached by
    ``key`` (spectrum, length, spacing, line positions, outer band) for the last
    :data:`_STRIP_CACHE_ITEMS` strips of at most :data:`_STRIP_CACHE_BYTES` in all (a
    larger one is not kept; :func:`roadsurf.lru.lru_lookup`); read-only arrays."""
    def read_only() -> tuple[np.ndarray, np.ndarray]:
        out = build()
        for a in out:
            a.setflags(write=False)
        return out

    return lru_lookup(_STRIP_FACTORS, key, read_only, nbytes=lambda v: v[0].nbytes + v[1].nbytes,
                      max_bytes=_STRIP_CACHE_BYTES, max_items=_STRIP_CACHE_ITEMS)


def _conditional_factor(yw: np.ndarray, ye: np.ndarray, big_l: np.ndarray,
                        gam: Callable[[float], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Factors ``(M, S)`` (nf, ne, nw), (nf, ne, ne) of lines at ``ye`` given the wheel
    lines at ``yw``: their unit-amplitude coefficients are ``M xi_w + S xi_e``.

    ``R_ew`` (nf, ne, nw) and ``R_ee`` (nf, ne, ne) from ``gam``; ``M = R_ew L_w^-T``
    (pseudo-inverse: exact where ``L_w`` is singular, e.g. coincident coherence 1);
    ``S`` a square root of the Schur complement ``R_ee - M M^T`` (eigen, clipped at 0:
    it is semi-definite up to rounding when lines are very close at low n).
    """
    nf = big_l.shape[0]
    ne, nw = ye.size, yw.size
    r_ew = np.empty((nf, ne, nw))
    for i in range(ne):
        for j in range(nw):
            r_ew[:, i, j] = gam(float(abs(ye[i] - yw[j])))
    r_ee = np.empty((nf, ne, ne))
    r_ee[:, np.arange(ne), np.arange(ne)] = 1.0
    for i in range(ne):
        for j in range(i + 1, ne):
            r_ee[:, i, j] = r_ee[:, j, i] = gam(float(abs(ye[i] - ye[j])))
    m = np.einsum("fij,fkj->fik", r_ew, np.linalg.pinv(big_l, rcond=1e-12))
    w, v = np.linalg.eigh(r_ee - np.einsum("fik,fjk->fij", m, m))
    sq = v * np.sqrt(np.clip(w, 0.0, None))[:, None, :]
    return m, sq
