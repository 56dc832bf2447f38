"""Homogeneous isotropic 2D road surfaces consistent with a 1D road spectrum.

A road is a 2D random surface ``z(x, y)`` (x longitudinal, y lateral, both m;
z positive upwards) whose two-sided 2D spectrum is the isotropic
``S2r(|k|)`` of :func:`roadsurf.isotropic.isotropic_spectrum` (``Gd``
continued past the reporting band to ``n_outer``, default ``8 n_max``),
BAND-LIMITED ALONG x ONLY: restricted to ``|k1| <= n_max``, all ``k2`` up to
``n_outer``. Every longitudinal line has exactly the 1D PSD ``Gd`` of the road
on ``[n_min, n_max]`` and nothing above (plus the documented leakage below
``n_min``; the line variance is
:attr:`~roadsurf.isotropic.IsotropicSpectrum.line_variance`, larger than
``psd.variance()`` by that leakage), and the coherence between longitudinal
lines is that of the isotropic surface (decaying to 0 at short wavelengths).
The surface is isotropic for ``|k| <= n_max``; lines in other directions miss
the power at ``|k1| > n_max`` in the top part of the band. Every wheel track
is a line of this surface, so tracks taken from one surface have the physical
coherence. ``n_outer = n_max`` gives the former fully isotropic hard-band
surface.

Two generators
--------------
``method="fft"`` (:func:`surface`)
    Spectral synthesis on a periodic wavenumber grid ``k1 = i / Lx``,
    ``k2 = j / Ly``. Each grid cell carries the variance ``integral_cell S2``
    (cell integral, not a point sample, so the cut at ``n_min`` and the
    integrable singular ring at ``n_outer`` get their exact variance), with
    complex Gaussian coefficients. Because the spectrum lives in the strip
    ``|k1| <= n_max``, ``|k| <= n_outer``, inside the grid's Nyquist range along x,
    the lateral transform is done as a direct (matrix) DFT evaluated at the
    returned lateral positions only, and the longitudinal one by an inverse
    real FFT (in blocks of rows): the padded lateral grid is never formed, so
    the memory is about the output ``ny * nx`` plus the ``O(n_max n_outer Lx Ly)``
    cells, not ``O(n_fft * ny_pad)``.

    Padding rule. A periodic field has the periodised covariance
    ``sum_m C(r + m L)``; the wrap-around terms distort the correlation
    between lines. Both periods are chosen so that

        Lx >= (nx - 1) dx + pad / n_min,      Ly = (ny - 1) dy + pad / n_min,

    (``Lx = n_fft dx`` with ``n_fft`` a fast FFT length), i.e. any two points
    of the returned surface are at least ``pad / n_min`` from each other's
    periodic images. The error of the covariance between any two returned
    points is then bounded by ``max_{rho >= pad/n_min} |C2(rho)|`` of the
    exact 2D covariance, which decays like ``rho^(-3/2)`` (cut-off at
    ``n_min``); for a ``w = 2`` ISO road and the default ``pad = 2`` this
    is 1.4 % of the variance (``pad = 1``: 4 %, ``pad = 4``: 0.6 %). The
    coherence between two lines at a frequency ``n >= n_min`` is aliased only
    by ``gamma(n, Ly - b) ~ exp(-2 pi n pad / n_min)``: below 1e-5 for
    ``pad = 2``. ``tests/test_surface.py`` checks the bound on the exact
    expected covariance of the synthesis.

``method="randomization"`` (:func:`surface_at`)
    A sum of ``n_modes`` random plane waves
    ``z(p) = sum_m a_m cos(2 pi k_m . p) + b_m sin(2 pi k_m . p)``,
    evaluated at ANY points (not only a grid), without periodicity; a numba
    kernel, parallel over points. The wavenumbers are stratified in the
    radial CDF ``F(kappa)`` of ``S2r``: the radial range is cut into
    ``n_modes`` strata, mode ``m`` is drawn from ``S2r`` conditioned on its
    stratum (``kappa = F^-1(F_m + u (F_{m+1} - F_m))``) and carries the
    stratum's variance, ``a_m, b_m ~ N(0, var * (F_{m+1} - F_m))``. The
    stratum edges are equally spaced in the blended CDF
    ``(1 - beta) F + beta log-uniform`` (``beta = 0.5``): half of the modes
    follow the variance, half cover the band evenly in ``log kappa``, so the
    short waves (little variance, but what excites wheel hop) get many modes
    instead of a handful. Directions are uniform, Latin-hypercube stratified
    against the radial strata; a mode with ``kappa > n_max`` takes its direction
    on the arcs ``|k1| <= n_max`` and the variance share
    ``2 arcsin(n_max / kappa) / pi`` (band limit along x). The expected
    covariance is exactly that of the band-limited spectrum (``C2(|p - q|)``
    for ``n_outer = n_max``), and the expected variance given the drawn
    wavenumbers is the target up to the variation of that share within a
    stratum.

    The modes depend only on ``(psd, seed, n_modes, n_outer)``, never on the points:
    any split of a long road into chunks along x gives the same values, so
    a 50 km pair of wheel tracks needs memory for the two output rows only.

Layout: the FFT grid and synthesis live in :mod:`roadsurf.surface_fft`, the
plane waves in :mod:`roadsurf.randomization`; this module holds the
:class:`Surface` type and :func:`surface`, and re-exports their public names
(``roadsurf.surface.fft_plan`` etc. keep working).

Conventions: SI units, ``n``/``kappa`` in cycles/m, ``Surface.z`` shape
``(ny, nx)`` with row ``j`` at lateral position ``y[j]`` (positive to the left
of the centre line). ``surface`` returns ``x = i dx`` from 0 and lateral
positions centred on 0: ``y = (j - (ny - 1)/2) dy``.
"""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import files
from .checks import (
    SeedLike,
    check_finite_array,
    check_in,
    check_memory,
    check_positive,
    seed_record,
    surface_bytes,
)
from .isotropic import outer_band, surface_spectrum
from .profiles.fft1d import check_nyquist_step, check_sampling
from .profiles.sampled import Profile, SampledRoad
from .psd import RoadPSD, psd_from_dict
from .randomization import (
    DEFAULT_MODES,
    Modes,
    check_modes,
    evaluate_modes,
    random_modes,
    surface_at,
)
from .surface_fft import (
    DEFAULT_PAD,
    FFTPlan,
    cell_variances,
    check_pad,
    fft_plan,
    fft_synthesize,
)

__all__ = [
    "DEFAULT_MODES",
    "DEFAULT_PAD",
    "METHODS",
    "FFTPlan",
    "Modes",
    "Surface",
    "cell_variances",
    "evaluate_modes",
    "fft_plan",
    "fft_synthesize",
    "random_modes",
    "surface",
    "surface_at",
]

#: Generation methods of :func:`surface`.
METHODS = ("fft", "randomization")


# ----------------------------------------------------------------------------
# Surface
# ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Surface(SampledRoad):
    """A road surface ``z(x, y)`` sampled on a grid.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        Strictly increasing longitudinal positions, m (from 0 for generated
        surfaces).
    y : ndarray, shape (ny,)
        Strictly increasing lateral positions, m, positive to the left; centred
        on 0 for generated surfaces.
    z : ndarray, shape (ny, nx)
        Heights, m, positive upwards; row ``j`` is the line at ``y[j]``.
    psd : RoadPSD or None
        Target 1D spectrum (None for a measured surface).
    method : str or None
        ``"fft"``, ``"randomization"`` or None.
    seed : dict or None
        How to reproduce the draw (``{"entropy": ..., "spawn_key": [...]}``,
        as for :class:`~roadsurf.profiles.Profile`).
    meta : dict
        Other JSON-serialisable metadata (``n_modes``, ``pad``, file origin...).

    The arrays are read-only.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None = None
    method: str | None = None
    seed: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = np.array(check_finite_array("x", self.x, ndim=1))
        y = np.array(check_finite_array("y", self.y, ndim=1))
        z = np.array(self.z, dtype=float)
        if x.size < 2 or y.size < 2:
            raise ValueError(f"a surface needs nx >= 2 and ny >= 2; got nx={x.size}, ny={y.size}")
        if z.shape != (y.size, x.size):
            raise ValueError(f"z must have shape (ny, nx) = ({y.size}, {x.size}); got {z.shape}")
        if np.any(np.diff(x) <= 0) or np.any(np.diff(y) <= 0):
            raise ValueError("x and y must be strictly increasing (m)")
        if not np.all(np.isfinite(z)):
            raise ValueError("z must contain only finite heights (m)")
        for name, a in (("x", x), ("y", y), ("z", z)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def ny(self) -> int:
        """Number of lateral samples (lines)."""
        return int(self.y.size)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return (self.ny, self.nx)

    @property
    def dy(self) -> float:
        """Mean lateral spacing, m."""
        return float((self.y[-1] - self.y[0]) / (self.y.size - 1))

    @property
    def width(self) -> float:
        """``y[-1] - y[0]``, m."""
        return float(self.y[-1] - self.y[0])

    def track(self, y: float) -> Profile:
        """The longitudinal line at lateral position ``y`` as a :class:`Profile`.

        Rows are returned exactly; between two rows the heights are linearly
        interpolated in ``y``. Linear interpolation attenuates the short waves
        half-way between rows (by the factor ``(1 + gamma(n, dy)) / 2`` in PSD
        at mid-row, ``gamma`` the coherence at the row spacing); put the
        wheel tracks on grid rows, or use :func:`surface_at`, when that matters.

        Parameters
        ----------
        y : float
            Lateral position, m, within ``[y[0], y[-1]]``.

        Returns
        -------
        Profile
            ``x`` (nx,), ``z`` (nx,), with the surface's ``psd``, ``method`` and
            ``seed`` and ``meta["y_m"] = y``.

        Raises
        ------
        ValueError
            If ``y`` is not a finite number or lies outside the surface.
        """
        try:
            yv = float(y)
        except (TypeError, ValueError):
            raise ValueError(f"y must be a number (lateral position, m); got {y!r}") from None
        if not math.isfinite(yv):
            raise ValueError(f"y must be finite (lateral position, m); got {yv}")
        lo, hi = float(self.y[0]), float(self.y[-1])
        tol = 1e-9 * (hi - lo)
        if yv < lo - tol or yv > hi + tol:
            raise ValueError(
                f"y={yv} m is outside the surface: lateral positions must be within "
                f"[{lo:.6g}, {hi:.6g}] m"
            )
        yv = min(max(yv, lo), hi)
        j = int(np.searchsorted(self.y, yv, side="right")) - 1
        j = min(max(j, 0), self.ny - 2)
        t = (yv - self.y[j]) / (self.y[j + 1] - self.y[j])
        if t <= 1e-12:
            z = self.z[j].copy()
        elif t >= 1.0 - 1e-12:
            z = self.z[j + 1].copy()
        else:
            z = (1.0 - t) * self.z[j] + t * self.z[j + 1]
        meta = {"y_m": yv, "source": "surface"}
        return Profile(x=self.x, z=z, psd=self.psd, method=self.method,
                       amplitudes="rayleigh" if self.method else None, seed=self.seed,
                       meta=meta)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable metadata (no arrays)."""
        d = self._metadata(nx=self.nx, ny=self.ny, dx_m=self.dx, dy_m=self.dy,
                           length_m=self.length, width_m=self.width)
        if self.method is not None:
            d["method"] = self.method
        return d

    @classmethod
    def from_dict(cls, x: Any, y: Any, z: Any, meta: dict[str, Any]) -> Surface:
        """Rebuild a surface from arrays and :meth:`to_dict` metadata."""
        meta = dict(meta)
        psd_d = meta.pop("psd", None)
        psd = psd_from_dict(psd_d) if isinstance(psd_d, dict) else None
        method = meta.pop("method", None)
        seed = meta.pop("seed", None)
        for k in ("nx", "ny", "dx_m", "dy_m", "length_m", "width_m", "road_class"):
            meta.pop(k, None)
        return cls(x=x, y=y, z=z, psd=psd, method=method,
                   seed=seed if isinstance(seed, dict) else None, meta=meta)

    def save(self, path: str | Path, fmt: str | None = None, *,
             crg_format: str | None = None) -> Path:
        """Write the surface, atomically; the format follows the suffix (or ``fmt``).

        ``.npz``: arrays ``x_m`` (nx,), ``y_m`` (ny,), ``z_m`` (ny, nx) and
        ``__meta__`` (:meth:`to_dict` as JSON; read without pickle).
        ``.crg``: OpenCRG through ``pyopencrg`` (:func:`roadsurf.files.write_crg_grid`).

        Parameters
        ----------
        path : path-like
            Output file (``.npz`` or ``.crg``; any other suffix is refused).
        fmt : {".npz", ".crg"}, optional
            File format overriding the suffix.
        crg_format : {"KRBI", "KDBI", "LRFI", "LDFI"}, optional
            OpenCRG data format (default KRBI, binary float32); only for ``.crg``.

        Raises
        ------
        ValueError
            Unknown suffix, ``crg_format`` with ``.npz``, unwritable path.
        """
        kind = files.check_suffix(path, files.SURFACE_FORMATS, fmt=fmt)
        if kind == ".crg":
            return files.write_crg_grid(path, self.x, self.y, self.z, self.to_dict(),
                                        fmt="KRBI" if crg_format is None else crg_format)
        if crg_format is not None:
            raise ValueError(f"crg_format applies to .crg files only; got "
                             f"crg_format={crg_format!r} for {str(path)!r}")
        return files.write_arrays(path, {"x_m": self.x, "y_m": self.y, "z_m": self.z},
                                  self.to_dict())

    @classmethod
    def load(cls, path: str | Path, fmt: str | None = None) -> Surface:
        """Read a surface written by :meth:`save` (``.npz``) or any OpenCRG ``.crg`` file.

        Raises
        ------
        ValueError
            Unknown suffix, missing arrays, inconsistent shapes; naming the file.
        """
        kind = files.check_suffix(path, files.SURFACE_FORMATS, fmt=fmt)
        if kind == ".crg":
            x, y, z, meta = files.read_crg_grid(path)
        else:
            arrays, meta = files.read_arrays(path, required=("x_m", "y_m", "z_m"))
            x, y, z = arrays["x_m"], arrays["y_m"], arrays["z_m"]
        try:
            return cls.from_dict(x, y, z, meta)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}: invalid surface ({exc})") from None

    def __repr__(self) -> str:
        what = repr(self.psd) if self.psd is not None else "measured"
        return (f"Surface(ny={self.ny}, nx={self.nx}, dx={self.dx:.6g} m, dy={self.dy:.6g} m, "
                f"length={self.length:.6g} m, width={self.width:.6g} m, "
                f"rms={self.rms() * 1e3:.4g} mm, {what}, method={self.method!r})")



# ----------------------------------------------------------------------------
# Public generator
# ----------------------------------------------------------------------------

def _lateral(psd: RoadPSD, width: Any, dy: Any) -> np.ndarray:
    width = check_positive("width", width)
    dy = check_nyquist_step("dy", check_positive("dy", dy), psd.n_max, " laterally")
    if width < dy:
        raise ValueError(f"width must be >= dy={dy} m (at least two lines); got width={width}")
    ny = round(width / dy) + 1
    return (np.arange(ny) - 0.5 * (ny - 1)) * dy


def surface(psd: RoadPSD, length: float, width: float, dx: float, dy: float | None = None,
            seed: SeedLike = None, method: str = "fft", *, n_modes: int | None = None,
            pad: float | None = None, n_outer: float | None = None) -> Surface:
    """Generate a homogeneous isotropic random road surface.

    Parameters
    ----------
    psd : RoadPSD
        Band-limited 1D road spectrum ``Gd`` (m^3), e.g. ``ISO8608("C")``;
        every straight line of the surface has this PSD on ``[n_min, n_max]``.
    length : float
        Length, m (> 0): ``nx = round(length / dx) + 1`` samples at ``x = i dx``.
    width : float
        Width, m (>= dy): ``ny = round(width / dy) + 1`` lines at
        ``y = (j - (ny - 1)/2) dy`` (centred on 0, positive to the left).
    dx : float
        Longitudinal spacing, m, ``<= 1/(2 n_max)``.
    dy : float, optional
        Lateral spacing, m, ``<= 1/(2 n_max)``; default ``dx``.
    seed : int, SeedSequence, Generator or None
        Randomness; the same seed and inputs give a bit-identical surface.
    method : {"fft", "randomization"}
        Generator (see the module docstring).
    n_modes : int, optional
        Plane waves of ``"randomization"`` (default 2000).
    pad : float, optional
        FFT padding in units of ``1/n_min`` (default 2, must be >= 1): both
        periods exceed the returned extent by ``pad / n_min``.
    n_outer : float, optional
        Outer wavenumber of the 2D spectrum, cycles/m (default ``8 n_max``;
        :func:`roadsurf.isotropic_spectrum`). The surface is band-limited along
        x only (``|k1| <= n_max``): its lines along x have exactly ``Gd`` on
        the band, the coherence between them is the isotropic one.

    Returns
    -------
    Surface
        ``x`` (nx,), ``y`` (ny,), ``z`` (ny, nx), m.

    Raises
    ------
    ValueError
        Non-positive or non-finite sizes or steps; ``dx`` or ``dy`` coarser than
        ``1/(2 n_max)``; an unbounded spectrum; an option of the other method.

    Examples
    --------
    >>> import roadsurf as rs
    >>> s = rs.surface(rs.ISO8608("C"), length=20.0, width=4.0, dx=0.1, seed=1)
    >>> s.z.shape
    (41, 201)
    >>> s.track(0.9).z.shape
    (201,)
    """
    outer = outer_band(psd, n_outer) if isinstance(psd, RoadPSD) else None
    check_memory(f"surface(length={length!r}, width={width!r}, dx={dx!r}, dy={dy!r})",
                 surface_bytes(psd, length, width, dx, dy, method=method, pad=pad or DEFAULT_PAD,
                               n_modes=n_modes or DEFAULT_MODES, n_outer=outer),
                 hint="use a smaller or coarser surface (or surface_at in chunks)")
    check_in("method", method, METHODS)
    iso = surface_spectrum(psd, n_outer)
    psd = iso.psd
    length, dx, nx = check_sampling(psd, length, dx)
    y = _lateral(psd, width, dx if dy is None else dy)
    meta: dict[str, Any] = {"n_outer": iso.n_outer}
    if method == "fft":
        if n_modes is not None:
            raise ValueError(f"n_modes applies to method='randomization' only; got "
                             f"n_modes={n_modes!r} with method='fft'")
        p = check_pad(DEFAULT_PAD if pad is None else pad)
        plan = fft_plan(psd, nx, dx, float(y[-1] - y[0]), p, n_outer=iso.n_outer)
        rng, rec = seed_record(seed)
        z = fft_synthesize(plan, y, rng)
        meta["pad"] = p
    else:
        if pad is not None:
            raise ValueError(f"pad applies to method='fft' only; got pad={pad!r} with "
                             f"method='randomization'")
        m = check_modes(DEFAULT_MODES if n_modes is None else n_modes)
        rng, rec = seed_record(seed)
        z = evaluate_modes(random_modes(iso, m, rng), np.arange(nx) * dx, y)
        meta["n_modes"] = m
    return Surface(x=np.arange(nx) * dx, y=y, z=z, psd=psd, method=method, seed=rec, meta=meta)

