"""Discrete road features: bumps, expansion-joint steps and gaps, settlement dips.

A :class:`RoadFeature` adds to the road under every wheel inside its lateral extent
(``Scenario(bumps=[...])``). Each feature gives its point elevation and the closed-form
integral of it, so a tyre patch of length ``L`` reads its exact average (a sharp step
becomes a ramp of length ``L``). A point contact on an elevation jump (a sharp step, a
gap, a rectangular bump) is refused, one rule for every jump. Positions are road
coordinates (m); see docs/scenarios.md for the coordinates and the tyre patch.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from roadsurf.checks import check_finite_array, check_positive, check_range

__all__ = ["Bump", "JointGap", "JointStep", "RoadFeature", "SettlementDip"]

_SHAPES = ("cosine", "rectangular")


def _cosine(s: np.ndarray, height: float, length: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A raised-cosine bump ``h (1 + cos(2 pi s / L)) / 2`` on ``|s| < L/2`` centred at
    ``s = 0``: elevation (m), slope (-) and integral from -inf (m^2)."""
    half = 0.5 * length
    inside = np.abs(s) < half
    arg = 2 * math.pi * s / length
    z = np.where(inside, 0.5 * height * (1 + np.cos(arg)), 0.0)
    dz = np.where(inside, -0.5 * height * np.sin(arg) * 2 * math.pi / length, 0.0)
    c = np.clip(s, -half, half)
    integral = 0.5 * height * (c + half + np.sin(2 * math.pi * c / length)
                               * length / (2 * math.pi))
    return z, dz, integral


def _check_lateral(feature: Any, what: str) -> None:
    """Check the lateral extent ``y_min < y_max`` (m, may be infinite) of a road feature,
    then store its numeric fields as floats (checked before by :mod:`roadsurf.checks`,
    which refuses text and flags)."""
    lo, hi = (check_range(f"{what} {k}", getattr(feature, k), -math.inf, math.inf)
              for k in ("y_min", "y_max"))
    if not lo < hi:
        raise ValueError(f"{what} y_min must be < y_max; got {lo}, {hi}")
    for k in ("x", "height", "length", "width", "depth", "y_min", "y_max"):
        if hasattr(feature, k):
            object.__setattr__(feature, k, float(getattr(feature, k)))


def _check_finite(key: str, value: float) -> float:
    """``value`` as a finite float (m), through :func:`roadsurf.checks.check_finite_array`."""
    try:
        return float(check_finite_array(key, value, ndim=0))
    except ValueError:
        raise ValueError(f"{key} must be a finite number (m); got {value!r}") from None


def _check_choice(key: str, value: Any, choices: tuple[str, ...]) -> None:
    """``ValueError`` naming ``key`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{key} must be one of {choices}; got {value!r}")


def _check_nonzero(key: str, value: float) -> float:
    v = _check_finite(key, value)
    if v == 0:
        raise ValueError(f"{key} must be a nonzero finite number (m); got {value!r}")
    return v


class RoadFeature(ABC):
    """Base of the discrete road features added to the road under every wheel inside
    their lateral extent ``[y_min, y_max]`` (m): :class:`Bump`, :class:`JointStep`,
    :class:`JointGap`, :class:`SettlementDip` (``Scenario(bumps=[...])``).

    A feature defines its point :meth:`elevation` and its integral from ``-inf``
    (``_integral``); the tyre patch reads the exact :meth:`mean_elevation`.
    ``sharp`` features (an elevation discontinuity) need a tyre patch: a point
    contact on them would see an infinite road rate (:meth:`check_contact`).
    """

    y_min: float
    y_max: float
    #: True when the elevation jumps (a point contact is refused)
    sharp: bool = False

    @abstractmethod
    def elevation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Point elevation (m) and slope (-) at road coordinates ``x`` (m)."""

    @abstractmethod
    def _integral(self, x: np.ndarray) -> np.ndarray:
        """``integral_{-inf}^{x} elevation dx`` (m^2), the primitive the patch mean uses."""

    def mean_elevation(self, x: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
        """Elevation averaged over ``[x - length/2, x + length/2]`` (m) and its derivative
        (-), exact (closed-form integral); a sharp feature so averaged has a finite
        slope (a step becomes a ramp of the patch length)."""
        x = np.asarray(x, dtype=float)
        a, b = x - 0.5 * length, x + 0.5 * length
        z = (self._integral(b) - self._integral(a)) / length
        return z, (self.elevation(b)[0] - self.elevation(a)[0]) / length

    @abstractmethod
    def excitation_length(self, patch_length: float = 0.0) -> float:
        """Shortest road length (m) over which the feature, read through a patch of
        ``patch_length`` (m), changes: the default time step resolves it in
        :data:`vbi_backends.scenario.STEPS_PER_BUMP` steps."""

    def check_contact(self, patch_length: float) -> None:
        """Refuse a point contact (``patch_length = 0``) on a sharp feature."""
        if self.sharp and patch_length == 0:
            raise ValueError(
                f"{self!r} has an elevation jump: a point tyre contact would see an infinite "
                f"road rate there; give a tyre patch (Scenario tyre_patch='vehicle' or "
                f"(length, width), or envelopment=) or, for a JointStep, a ramp length > 0 "
                f"(for a Bump, shape='cosine')")


@dataclass(frozen=True)
class Bump(RoadFeature):
    """A local bump (or pothole, with negative ``height``) on the road surface.

    Parameters
    ----------
    x : float
        Road coordinate of the bump CENTRE, m.
    height : float
        m (negative for a dip); nonzero.
    length : float
        Longitudinal length, m, > 0.
    shape : {"cosine", "rectangular"}
        ``cosine``: ``h (1 + cos(2 pi (s - x) / length)) / 2`` for ``|s - x| < length/2``
        (smooth, slope-continuous); ``rectangular``: a plateau of height ``h``, a step
        up and a step down: ``sharp``, so a point contact is refused as on a sharp
        :class:`JointStep` or a :class:`JointGap` (the same rule for every elevation
        jump); a tyre patch reads its exact average (a trapezoid).
    y_min, y_max : float
        Lateral extent, m (default the whole width).
    """

    x: float
    height: float
    length: float
    shape: str = "cosine"
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self) -> None:
        _check_finite("Bump x", self.x)
        _check_nonzero("Bump height", self.height)
        check_positive("Bump length", self.length)
        _check_choice("Bump shape", self.shape, _SHAPES)
        _check_lateral(self, "Bump")

    @property
    def sharp(self) -> bool:  # type: ignore[override]
        return self.shape == "rectangular"

    def elevation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bump elevation (m) and slope (-) at road coordinates ``x`` (m), any shape."""
        s = np.asarray(x, dtype=float) - self.x
        if self.shape == "cosine":
            return _cosine(s, float(self.height), float(self.length))[:2]
        inside = np.abs(s) < 0.5 * self.length
        return np.where(inside, float(self.height), 0.0), np.zeros_like(s)

    def _integral(self, x: np.ndarray) -> np.ndarray:
        """Integral of the bump elevation from -inf to ``x`` (m), m^2."""
        s = np.asarray(x, dtype=float) - self.x
        if self.shape == "cosine":
            return _cosine(s, float(self.height), float(self.length))[2]
        half = 0.5 * self.length
        return self.height * (np.clip(s, -half, half) + half)

    def excitation_length(self, patch_length: float = 0.0) -> float:
        """The bump length, m (the time-step rule of docs/scenarios.md)."""
        return float(self.length)


@dataclass(frozen=True)
class JointStep(RoadFeature):
    """An expansion-joint step: the road after ``x`` is ``height`` higher (m; negative =
    a step down), e.g. a deck end above or below its approach slab.

    Parameters
    ----------
    x : float
        Road coordinate of the step (centre of its ramp), m.
    height : float
        Step height, m, nonzero: positive up (in the direction of increasing x).
    length : float
        Ramp length, m, >= 0: the elevation rises linearly over
        ``[x - length/2, x + length/2]``; ``0`` (default) is a sharp step, which a
        point contact refuses (:meth:`RoadFeature.check_contact`): a tyre patch of
        length ``L`` reads a sharp step as a linear ramp of length ``L`` (exact).
    y_min, y_max : float
        Lateral extent, m (default the whole width).
    """

    x: float
    height: float
    length: float = 0.0
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self) -> None:
        _check_finite("JointStep x", self.x)
        _check_nonzero("JointStep height", self.height)
        check_positive("JointStep length", self.length, allow_zero=True)
        _check_lateral(self, "JointStep")

    @property
    def sharp(self) -> bool:  # type: ignore[override]
        return self.length == 0

    def elevation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(x, dtype=float) - self.x
        h, a = float(self.height), float(self.length)
        if a == 0:
            return np.where(s >= 0, h, 0.0), np.zeros_like(s)
        z = h * np.clip(s / a + 0.5, 0.0, 1.0)
        return z, np.where(np.abs(s) < 0.5 * a, h / a, 0.0)

    def _integral(self, x: np.ndarray) -> np.ndarray:
        s = np.asarray(x, dtype=float) - self.x
        h, a = float(self.height), float(self.length)
        if a == 0:
            return h * np.maximum(s, 0.0)
        inside = h * (np.clip(s, -0.5 * a, 0.5 * a) + 0.5 * a) ** 2 / (2 * a)
        return inside + h * np.maximum(s - 0.5 * a, 0.0)

    def excitation_length(self, patch_length: float = 0.0) -> float:
        """Ramp plus patch length, m (the length of the patch-averaged transition)."""
        return float(self.length) + float(patch_length)


@dataclass(frozen=True)
class JointGap(RoadFeature):
    """An open expansion joint: a gap of ``width`` (m) and ``depth`` (m, > 0) centred at
    ``x``, with vertical walls (elevation ``-depth`` inside). A point contact is
    refused (it would fall to the bottom); a tyre patch of length ``L`` reads its exact
    average: a trapezoidal dip of depth ``depth * min(width, L) / L`` (the tyre bridges
    a gap narrower than its patch).

    Parameters
    ----------
    x : float
        Road coordinate of the gap centre, m.
    width : float
        Gap width along x, m, > 0.
    depth : float
        Gap depth, m, > 0.
    y_min, y_max : float
        Lateral extent, m (default the whole width).
    """

    x: float
    width: float
    depth: float
    y_min: float = -math.inf
    y_max: float = math.inf
    sharp = True

    def __post_init__(self) -> None:
        _check_finite("JointGap x", self.x)
        check_positive("JointGap width", self.width)
        check_positive("JointGap depth", self.depth)
        _check_lateral(self, "JointGap")

    def elevation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(x, dtype=float) - self.x
        return np.where(np.abs(s) < 0.5 * self.width, -float(self.depth), 0.0), np.zeros_like(s)

    def _integral(self, x: np.ndarray) -> np.ndarray:
        half = 0.5 * float(self.width)
        s = np.asarray(x, dtype=float) - self.x
        return -float(self.depth) * (np.clip(s, -half, half) + half)

    def excitation_length(self, patch_length: float = 0.0) -> float:
        """Width plus patch length, m (the patch-averaged dip)."""
        return float(self.width) + float(patch_length)


_SIDES = ("before", "after")


@dataclass(frozen=True)
class SettlementDip(RoadFeature):
    """Approach-slab settlement: a raised-cosine dip of ``depth`` (m, > 0) and ``length``
    (m, > 0) just before or after a joint at road coordinate ``x`` (m).

    ``side = "before"`` puts the dip on ``[x - length, x]`` (the approach before the
    deck entrance), ``"after"`` on ``[x, x + length]`` (the slab after the deck exit).
    Elevation ``-depth (1 - cos(2 pi u / length)) / 2``, ``u`` the distance from the dip's
    start: zero elevation and slope at both ends, ``-depth`` at mid-length.

    Parameters
    ----------
    x : float
        Road coordinate of the joint (the deck end of the dip), m.
    depth, length : float
        m, > 0.
    side : {"before", "after"}
    y_min, y_max : float
        Lateral extent, m (default the whole width).
    """

    x: float
    depth: float
    length: float
    side: str = "before"
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self) -> None:
        _check_finite("SettlementDip x", self.x)
        check_positive("SettlementDip depth", self.depth)
        check_positive("SettlementDip length", self.length)
        _check_choice("SettlementDip side", self.side, _SIDES)
        _check_lateral(self, "SettlementDip")

    @property
    def centre(self) -> float:
        """Road coordinate of the deepest point, m."""
        sign = -1.0 if self.side == "before" else 1.0
        return float(self.x) + sign * 0.5 * float(self.length)

    def elevation(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(x, dtype=float) - self.centre
        return _cosine(s, -float(self.depth), float(self.length))[:2]

    def _integral(self, x: np.ndarray) -> np.ndarray:
        s = np.asarray(x, dtype=float) - self.centre
        return _cosine(s, -float(self.depth), float(self.length))[2]

    def excitation_length(self, patch_length: float = 0.0) -> float:
        """The dip length, m."""
        return float(self.length)
