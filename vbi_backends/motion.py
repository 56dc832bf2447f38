"""How vehicles move: speed histories, vehicle passes and the run-in approach.

A :class:`SpeedProfile` (constant acceleration / braking ramps, or a ``(t, v)`` table,
linear between knots, speeds >= 0) is integrated exactly by :meth:`VehiclePass.front_x`;
the road rate a tyre sees is ``slope * direction * v(t)``. At ``t = 0`` the REARMOST wheel
of a pass is at road ``x = start``; ``direction = -1`` travels in -x (an opposing vehicle).
:func:`run_in_approach` is the approach that lets every vehicle reach its stationary
random response before the deck (the transient down to :data:`RUN_IN_TOLERANCE`).
Coordinates, the inertial loads of an accelerating pass and the run-in rule are described
in docs/scenarios.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from roadsurf.checks import check_increasing, check_positive

from .vehicles.model import Vehicle

__all__ = ["RUN_IN_TOLERANCE", "SpeedProfile", "VehiclePass", "check_overlap",
           "run_in_approach", "shortest_approach"]

#: the run-in brings the slowest vehicle transient down to this fraction (docs/scenarios.md)
RUN_IN_TOLERANCE = 0.01


@dataclass(frozen=True)
class SpeedProfile:
    """A prescribed speed history ``v(t)`` (m/s): piecewise linear through the knots
    ``(t_k, v_k)`` (constant acceleration between knots), constant at ``v`` of the last
    knot afterwards. ``t[0] = 0``; speeds ``>= 0`` (a vehicle may brake to a stop; it never
    reverses: travel in -x is ``VehiclePass(direction=-1)``).

    Parameters
    ----------
    t : sequence of float
        Knot times, s, ``t[0] = 0``, strictly increasing.
    v : sequence of float
        Speeds at the knots, m/s, >= 0, not all zero.
    """

    t: tuple[float, ...]
    v: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        v = np.asarray(self.v, dtype=float).ravel()
        if t.size < 1 or t.shape != v.shape:
            raise ValueError(f"SpeedProfile t and v must be equally long (>= 1 knot); got "
                             f"{t.size} and {v.size}")
        if not (np.all(np.isfinite(t)) and t[0] == 0):
            raise ValueError(f"SpeedProfile t must start at 0 s and increase strictly; got "
                             f"{t.tolist()}")
        check_increasing("SpeedProfile t", t, unit="s", hint=f"; got {t.tolist()}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"SpeedProfile v must be finite (m/s); got {v.tolist()}")
        if np.any(v < 0):
            k = int(np.flatnonzero(v < 0)[0])
            raise ValueError(f"SpeedProfile v[{k}] = {v[k]:g} m/s < 0: braking to a negative "
                             f"speed is not allowed (a vehicle that stops has v = 0; travel "
                             f"in -x is VehiclePass(direction=-1))")
        if not np.any(v > 0):
            raise ValueError("SpeedProfile v must not be all zero (the vehicle never moves)")
        object.__setattr__(self, "t", tuple(t.tolist()))
        object.__setattr__(self, "v", tuple(v.tolist()))

    @classmethod
    def ramp(cls, v0: float, v1: float, *, distance: float | None = None,
             duration: float | None = None, t_start: float = 0.0) -> SpeedProfile:
        """Constant acceleration (or braking) from ``v0`` to ``v1`` (m/s, >= 0) starting at
        ``t_start`` (s), over a ``distance`` (m; ``a = (v1^2 - v0^2) / (2 distance)``) or a
        ``duration`` (s; ``a = (v1 - v0) / duration``): give exactly one."""
        for key, val in (("v0", v0), ("v1", v1)):
            if not math.isfinite(float(val)) or val < 0:
                raise ValueError(f"SpeedProfile.ramp {key} must be >= 0 m/s; got {val!r}"
                                 + (" (braking to a negative speed)" if key == "v1" else ""))
        if (distance is None) == (duration is None):
            raise ValueError("SpeedProfile.ramp needs exactly one of distance (m) or "
                             "duration (s)")
        if distance is not None:
            check_positive("SpeedProfile.ramp distance", distance)
            if v0 + v1 == 0:
                raise ValueError("SpeedProfile.ramp v0 + v1 must be > 0 with distance=")
            duration = 2.0 * float(distance) / (v0 + v1)
        check_positive("SpeedProfile.ramp duration", duration)
        check_positive("SpeedProfile.ramp t_start", t_start, allow_zero=True)
        if t_start > 0:
            return cls((0.0, float(t_start), float(t_start) + duration), (v0, v0, v1))
        return cls((0.0, float(duration)), (v0, v1))

    @classmethod
    def table(cls, t: Sequence[float], v: Sequence[float]) -> SpeedProfile:
        """A measured or designed ``(t, v)`` table (s, m/s), linearly interpolated."""
        return cls(tuple(t), tuple(v))

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tk, vk = np.asarray(self.t), np.asarray(self.v)
        ak = np.append(np.diff(vk) / np.diff(tk), 0.0)  # acceleration after each knot
        dk = np.concatenate([[0.0], np.cumsum(0.5 * (vk[1:] + vk[:-1]) * np.diff(tk))])
        return tk, vk, ak, dk

    def speed(self, t: np.ndarray | float) -> np.ndarray:
        """Speed at times ``t`` (s), m/s."""
        return np.interp(np.asarray(t, dtype=float), self.t, self.v)

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        """Acceleration at times ``t`` (s), m/s^2 (that of the segment starting at or
        before ``t``; 0 after the last knot)."""
        tk, _, ak, _ = self._arrays()
        return ak[np.searchsorted(tk, np.asarray(t, dtype=float), side="right") - 1]

    def distance(self, t: np.ndarray | float) -> np.ndarray:
        """Distance travelled from ``t = 0`` to ``t`` (s, >= 0), m (exact integral)."""
        tk, vk, ak, dk = self._arrays()
        t = np.asarray(t, dtype=float)
        i = np.searchsorted(tk, t, side="right") - 1
        s = t - tk[i]
        return dk[i] + vk[i] * s + 0.5 * ak[i] * s**2

    def time_to_travel(self, d: float) -> float:
        """First time (s) at which the distance ``d`` (m, >= 0) is travelled; ``inf`` if
        the vehicle stops before."""
        tk, vk, ak, dk = self._arrays()
        if d <= 0:
            return 0.0
        i = int(np.searchsorted(dk, d, side="left")) - 1
        rem = d - dk[i]
        if i == len(tk) - 1:
            return tk[i] + rem / vk[i] if vk[i] > 0 else math.inf
        a, v0 = ak[i], vk[i]
        if abs(a) < 1e-300:
            return tk[i] + rem / v0
        return tk[i] + (math.sqrt(max(v0 * v0 + 2 * a * rem, 0.0)) - v0) / a

    @property
    def max_speed(self) -> float:
        """Highest speed, m/s."""
        return float(max(self.v))

    @property
    def stop_time(self) -> float:
        """Time (s) at which the vehicle comes to rest for good (``inf`` if it never)."""
        if self.v[-1] > 0:
            return math.inf
        k = max(i for i, vv in enumerate(self.v) if vv > 0)
        return float(self.t[k + 1])


@dataclass(frozen=True)
class VehiclePass:
    """One vehicle crossing.

    Parameters
    ----------
    vehicle : Vehicle
    speed : float, optional
        m/s, > 0: a constant speed. With ``profile`` it may be omitted (it is then
        the profile's speed at ``t = 0``) or must equal it.
    lane_offset : float
        Lateral position of the vehicle centre line, m (positive left).
    start : float
        Road coordinate of the rearmost wheel at ``t = 0``, m (negative = further
        back, e.g. a following vehicle; for ``direction = -1`` the rearmost wheel is
        the one at the LARGEST x, beyond the deck exit).
    direction : {1, -1}
        Travel in +x (default) or -x (an opposing vehicle).
    profile : SpeedProfile, optional
        A prescribed speed history (variable speed, braking); default constant ``speed``.
    cg_height : float or mapping of str to float, optional
        Centre-of-mass height above the road (m, >= 0) of every pitching body, or per
        body name: the longitudinal acceleration ``a`` puts the inertial pitch moment
        ``m_b a h_b`` (nose down when braking) on each body with a pitch DOF
        (:meth:`Scenario.vehicle_loads`). Required when ``profile`` accelerates a
        vehicle with pitching bodies (give 0 to neglect the moment).
    """

    vehicle: Vehicle
    speed: float | None = None
    lane_offset: float = 0.0
    start: float = 0.0
    direction: int = 1
    profile: SpeedProfile | None = None
    cg_height: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, Vehicle):
            raise ValueError(f"vehicle must be a vbi_backends.vehicles.Vehicle; got "
                             f"{type(self.vehicle).__name__}")
        if self.profile is None:
            object.__setattr__(self, "speed", check_positive("speed", self.speed))
        else:
            if not isinstance(self.profile, SpeedProfile):
                raise ValueError(f"profile must be a SpeedProfile; got "
                                 f"{type(self.profile).__name__}")
            v0 = self.profile.v[0]
            if self.speed is None:
                object.__setattr__(self, "speed", v0)
            elif not math.isclose(float(self.speed), v0, rel_tol=1e-12, abs_tol=1e-12):
                raise ValueError(f"speed={self.speed!r} m/s differs from the profile's speed "
                                 f"at t = 0 ({v0:g} m/s): omit speed or make them equal")
        for name in ("lane_offset", "start"):
            v = getattr(self, name)
            if not math.isfinite(float(v)):
                raise ValueError(f"{name} must be a finite number (m); got {v!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 (+x) or -1 (-x); got {self.direction!r}")
        self._check_cg_height()

    def _check_cg_height(self) -> None:
        h = self.cg_height
        names = [b.name for b in self.vehicle.spec.bodies]
        if h is None:
            pitching = [n for n in names if f"{n}.pitch" in self.vehicle.dof_names]
            accel = self.profile is not None and len(set(self.profile.v)) > 1
            if accel and pitching:
                raise ValueError(
                    f"cg_height (m) is required with a speed profile that accelerates: bodies "
                    f"{pitching} pitch under m a h; give cg_height=<m> (or a mapping per "
                    f"body, or 0 to neglect the inertial pitch moment)")
            return
        items = h.items() if isinstance(h, Mapping) else [(n, h) for n in names]
        for name, val in items:
            if name not in names:
                raise ValueError(f"cg_height names unknown body {name!r}; bodies are {names}")
            check_positive(f"cg_height[{name!r}]", val, allow_zero=True)

    def travelled(self, t: np.ndarray | float) -> np.ndarray:
        """Distance travelled since ``t = 0`` at times ``t`` (s), m."""
        t = np.asarray(t, dtype=float)
        return self.speed * t if self.profile is None else self.profile.distance(t)

    def speed_at(self, t: np.ndarray | float) -> np.ndarray:
        """Speed (m/s, >= 0) at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if self.profile is None:
            return np.full(t.shape, float(self.speed))
        return self.profile.speed(t)

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        """Longitudinal acceleration along the travel direction (m/s^2) at times ``t``."""
        t = np.asarray(t, dtype=float)
        return np.zeros(t.shape) if self.profile is None else self.profile.acceleration(t)

    @property
    def max_speed(self) -> float:
        """Highest speed of the pass, m/s."""
        return float(self.speed) if self.profile is None else self.profile.max_speed

    def time_to_travel(self, d: float) -> float:
        """First time (s) the pass has travelled ``d`` (m); ``inf`` if it stops before."""
        if self.profile is None:
            return max(d, 0.0) / self.speed
        return self.profile.time_to_travel(d)

    def front_x(self, t: np.ndarray | float) -> np.ndarray:
        """Road coordinate of the front axle at times ``t`` (s), m."""
        return self.start + self.direction * (self.vehicle.length + self.travelled(t))

    def wheel_road_x(self, vehicle: Vehicle, t: np.ndarray) -> np.ndarray:
        """Road coordinates (m) of the wheels of ``vehicle`` (this pass's, possibly
        reduced, model) at times ``t`` (s), shape (nt, n_wheels)."""
        rel = vehicle.wheel_x - np.max(vehicle.wheel_x)
        return self.front_x(t)[:, None] + self.direction * rel[None, :]

    def occupied(self) -> tuple[float, float, float, float]:
        """Road extent at ``t = 0``: ``(x_min, x_max, y_min, y_max)`` (m) of the wheels."""
        x = self.wheel_road_x(self.vehicle, np.zeros(1))[0]
        y = self.lane_offset + self.vehicle.wheel_y
        return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def run_in_approach(passes: Sequence[VehiclePass]) -> float:
    """Approach (m) that brings every vehicle to its stationary random response.

    ``max_i(start_i + length_i + v_i t_settle_i)`` with ``t_settle`` the time its
    slowest free vibration takes to decay to :data:`RUN_IN_TOLERANCE`
    (:meth:`Vehicle.settling_time`; an undamped vehicle gets no run-in). The rule
    of :meth:`Scenario.default_approach` on a rough road, shared by studies and
    scenario files that generate their road. A variable-speed pass counts the
    distance it travels in ``t_settle``; opposing passes (``direction = -1``) start
    beyond the deck and do not constrain the approach.
    """
    out = 0.0
    for p in passes:
        if p.direction < 0:
            continue
        ts = p.vehicle.settling_time(RUN_IN_TOLERANCE)
        out = max(out, p.start + p.vehicle.length
                  + (float(p.travelled(ts)) if math.isfinite(ts) else 0.0))
    return out


def shortest_approach(passes: Sequence[VehiclePass]) -> float:
    """The shortest approach (m): every +x vehicle starts off the deck."""
    return max([0.0, *(p.start + p.vehicle.length for p in passes if p.direction > 0)])


def check_overlap(passes: Sequence[VehiclePass]) -> None:
    """``ValueError`` when two vehicles occupy the same road at ``t = 0`` (their wheel
    extents overlap both along x and across)."""
    boxes = [p.occupied() for p in passes]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            if a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]:
                raise ValueError(
                    f"passes[{i}] and passes[{j}] overlap at start: wheels at x in "
                    f"[{a[0]:g}, {a[1]:g}] and [{b[0]:g}, {b[1]:g}] m, y in [{a[2]:g}, "
                    f"{a[3]:g}] and [{b[2]:g}, {b[3]:g}] m; change start or lane_offset")
