"""Sampled roads: the :class:`Profile` type and the base of every uniformly sampled
road type (:class:`SampledRoad`: profiles, surfaces, tracks)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import files
from ..checks import check_finite_array, check_increasing
from ..psd import Classification, RoadPSD, classify, estimate_psd, psd_from_dict

__all__ = ["Profile", "SampledRoad"]


class SampledRoad:
    """Behaviour shared by road data sampled uniformly along x.

    :class:`Profile`, :class:`~roadsurf.tracks.Tracks` and
    :class:`~roadsurf.surface.Surface` are frozen dataclasses with the
    attributes ``x`` (nx,) in m, ``z`` in m, ``psd``, ``seed`` and ``meta``;
    this mixin gives them the sampling properties and the common metadata.
    """

    x: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None
    seed: dict[str, Any] | None
    meta: dict[str, Any]

    @property
    def nx(self) -> int:
        """Number of samples along x."""
        return int(self.x.size)

    @property
    def dx(self) -> float:
        """Mean sample spacing along x, m."""
        return float((self.x[-1] - self.x[0]) / (self.x.size - 1)) if self.x.size > 1 else 0.0

    @property
    def length(self) -> float:
        """Span ``x[-1] - x[0]``, m."""
        return float(self.x[-1] - self.x[0])

    def rms(self) -> float:
        """Root-mean-square height about the mean, m."""
        return float(np.std(self.z))

    def _metadata(self, **sampling: Any) -> dict[str, Any]:
        """``meta`` + sampling entries + the psd (and its ISO class) + the seed record."""
        d: dict[str, Any] = dict(self.meta)
        d.update(sampling)
        if self.psd is not None:
            d["psd"] = self.psd.to_dict()
            cls = getattr(self.psd, "road_class", None)
            if cls is not None:
                d["road_class"] = cls
        if self.seed is not None:
            d["seed"] = self.seed
        return d


@dataclass(frozen=True, eq=False)
class Profile(SampledRoad):
    """A longitudinal road profile ``z(x)``.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        Uniformly spaced positions, m, from 0 for generated profiles.
    z : ndarray, shape (nx,)
        Heights, m, positive upwards.
    psd : RoadPSD or None
        Target spectrum (None for a measured profile).
    method : str or None
        ``"fft"``, ``"harmonic"``, or None for a measured profile.
    amplitudes : str or None
        ``"deterministic"`` or ``"rayleigh"``.
    seed : dict or None
        How to reproduce the draw: ``{"entropy": int, "spawn_key": [...]}``
        (feed ``numpy.random.SeedSequence(entropy, spawn_key=spawn_key)``), or
        ``{"generator": True}`` when a Generator was passed (not reproducible
        from the metadata alone).
    meta : dict
        Any other JSON-serialisable metadata (e.g. read from a file).

    The arrays are read-only.
    """

    x: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None = None
    method: str | None = None
    amplitudes: str | None = None
    seed: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = np.array(check_finite_array("x", self.x, ndim=1))
        z = np.array(check_finite_array("z", self.z, ndim=1))
        if x.size < 2:
            raise ValueError(f"x must hold at least 2 positions (m); got {x.size}")
        if x.shape != z.shape:
            raise ValueError(
                f"x and z must be 1-D arrays of the same shape; got {x.shape} and {z.shape}"
            )
        check_increasing("x", x, unit="m")
        x.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "z", z)

    def estimate_psd(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """Welch PSD estimate ``(n, gd)`` (cycles/m, m^3); see :func:`roadsurf.estimate_psd`."""
        return estimate_psd(self.x, self.z, **kwargs)

    def classify(self, **kwargs: Any) -> Classification:
        """ISO 8608 classification of the profile; see :func:`roadsurf.classify`."""
        return classify(self.x, self.z, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable metadata (no arrays): psd, method, amplitudes, seed, sampling."""
        d = self._metadata(nx=self.nx, dx_m=self.dx, length_m=self.length)
        if self.method is not None:
            d["method"] = self.method
        if self.amplitudes is not None:
            d["amplitudes"] = self.amplitudes
        return d

    @classmethod
    def from_dict(cls, x: Any, z: Any, meta: dict[str, Any]) -> Profile:
        """Rebuild a profile from arrays and :meth:`to_dict` metadata."""
        meta = dict(meta)
        psd_d = meta.pop("psd", None)
        psd = psd_from_dict(psd_d) if isinstance(psd_d, dict) else None
        method = meta.pop("method", None)
        amplitudes = meta.pop("amplitudes", None)
        seed = meta.pop("seed", None)
        for k in ("nx", "dx_m", "length_m", "road_class"):
            meta.pop(k, None)
        return cls(x=x, z=z, psd=psd, method=method, amplitudes=amplitudes,
                   seed=seed if isinstance(seed, dict) else None, meta=meta)

    @classmethod
    def from_columns(cls, c: files.Columns) -> Profile:
        """Rebuild a profile from columns ``x_m``, ``z_m`` (:func:`roadsurf.files.read_columns`).

        Raises
        ------
        ValueError
            Missing columns or invalid metadata; the message names the file.
        """
        missing = [k for k in ("x_m", "z_m") if k not in c.columns]
        if missing:
            raise ValueError(f"{c.path}: missing column(s) {', '.join(missing)} of a profile; "
                             f"found {', '.join(c.names)}")
        try:
            return cls.from_dict(c["x_m"], c["z_m"], c.meta)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{c.path}: invalid profile ({exc})") from None

    def save(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write the profile (columns ``x_m,z_m`` + :meth:`to_dict` metadata), atomically.

        The format follows the suffix (``.csv``, ``.npz``, ``.json``) or ``fmt``;
        an unknown suffix is refused. See :mod:`roadsurf.files` for the layouts.
        """
        return files.write_columns(path, {"x_m": self.x, "z_m": self.z}, self.to_dict(),
                                   fmt=fmt)

    @classmethod
    def load(cls, path: str | Path, fmt: str | None = None) -> Profile:
        """Read a profile written by :meth:`save` (or any valid ``x_m,z_m`` file).

        Raises
        ------
        ValueError
            Naming the file and the cause (see :func:`roadsurf.files.read_columns`).
        """
        return cls.from_columns(files.read_columns(path, required=("x_m", "z_m"), fmt=fmt))

    def __repr__(self) -> str:
        what = repr(self.psd) if self.psd is not None else "measured"
        return (f"Profile(nx={self.nx}, dx={self.dx:.6g} m, length={self.length:.6g} m, "
                f"rms={self.rms() * 1e3:.4g} mm, {what}, method={self.method!r})")
