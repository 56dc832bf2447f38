"""The :class:`Surface` type: a road surface ``z(x, y)`` sampled on a grid.

``z`` has shape ``(ny, nx)``, row ``j`` at lateral position ``y[j]`` (m,
positive to the left of the centre line); saved and loaded as NPZ or OpenCRG
through :mod:`roadsurf.files`. See docs/surfaces.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import files
from ..checks import check_finite_array, check_increasing
from ..paths import check_suffix
from ..profiles import Profile, SampledRoad
from ..psd import RoadPSD, psd_from_dict

__all__ = ["Surface"]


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
        check_increasing("x", x, unit="m")
        check_increasing("y", y, unit="m")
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
        kind = check_suffix(path, files.SURFACE_FORMATS, fmt=fmt)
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
        kind = check_suffix(path, files.SURFACE_FORMATS, fmt=fmt)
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
