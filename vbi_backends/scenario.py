"""What is simulated: a bridge, vehicle passes, the road, road features and the run settings.

:class:`Scenario` is the record of one vehicle-bridge interaction run. Its parts live in
their own modules: vehicle motion
(:mod:`vbi_backends.motion`: :class:`SpeedProfile`, :class:`VehiclePass`,
:func:`run_in_approach`), road features (:mod:`vbi_backends.features`: :class:`Bump`,
:class:`JointStep`, :class:`JointGap`, :class:`SettlementDip`) and the tyre contact
(:mod:`vbi_backends.contact`: :func:`road_elevation`, :func:`lateral_weights`).

Coordinates: road ``x`` (m) starts at the start of the approach; the deck (bridge
``x_start .. x_end``) begins at road ``x = approach``. Lateral ``y`` (m, positive left): a
wheel runs at ``lane_offset + wheel.y``. The run ends when the rearmost wheel of the last
vehicle leaves the deck (or a vehicle braking on the deck comes to rest), plus
``extra_time``.

Default approach (run-in): on a rough road ``max_i(start_i + length_i + v_i t_settle_i)``
so every vehicle reaches its stationary response before the deck; on a smooth road the
vehicle length. Default time step: ``dt = min(1 / (20 f_max), t_bump / 20,
1 / (5 n_max v))``; a user ``dt`` above ``1 / (10 f_max)`` is a ``ValueError``. The
rules, their measured accuracy and the tyre patch are described in docs/scenarios.md.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from roadsurf.checks import check_finite_array, check_positive

from .bridges.base import Bridge
from .contact import road_elevation, road_kind
from .features import Bump, RoadFeature
from .motion import VehiclePass, check_overlap, run_in_approach, shortest_approach
from .plan import crossing_duration, fitted_approach, patch_halves, run_extent, wheel_patches
from .vehicles.model import Vehicle

__all__ = ["Scenario"]

#: default time steps per bump duration (peak tyre force within ~0.2 %, docs/scenarios.md)
STEPS_PER_BUMP = 20
#: default time steps per period of the road's shortest wavelength (docs/scenarios.md)
STEPS_PER_ROAD_WAVE = 5
_ISO_N_MAX = 2.83
_MAX_OVERSHOOT = 0.05  # s, bound on the time grid's overshoot used by the run-in fallback


class _DefaultApproach(float):
    """An ``approach`` (m) set by the run-in rule, not by the user (recomputed when the
    scenario is copied with :func:`dataclasses.replace`, e.g. at another speed).

    A ``float`` subclass, so the field reads as the number it is, while
    ``__post_init__`` tells a defaulted approach (recomputed) from a given one
    (kept): ``dataclasses.replace`` passes the current value back in."""


class _ShorthandPass(VehiclePass):
    """The pass made from ``Scenario(vehicle=, speed=, lane_offset=)`` (rebuilt when the
    scenario is copied with :func:`dataclasses.replace`)."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A vehicle-bridge interaction run (coordinates: module docstring, docs/scenarios.md).

    Parameters
    ----------
    bridge : Bridge
    vehicle, speed, lane_offset : optional
        Single-vehicle shorthand for ``passes=[VehiclePass(vehicle, speed, lane_offset)]``.
    passes : sequence of VehiclePass, optional
        One or more vehicles (on the deck at the same time if their timing says so).
    road : None, Profile-like or Tracks-like
        Road elevation in road coordinates (:mod:`vbi_backends.contact`).
    bumps : sequence of RoadFeature
        A list (a single feature is refused); each feature must lie, at least in part,
        on the road the wheels travel (:meth:`road_extent`), else it is refused.
    approach : float or None
        Road length before the deck, m, >= every vehicle's length (each vehicle
        starts off the deck). Default (the run-in rule, module docstring): on a
        smooth road (``road=None``) the longest vehicle's length (the front axle
        starts at the deck entrance: the static start is already stationary);
        on a rough road ``max_i(start_i + length_i + speed_i * t_settle_i)`` so
        every vehicle reaches its stationary random response before the deck
        (a defaulted approach is recomputed by ``dataclasses.replace``, e.g. at a
        new speed; a given one is kept).
    dt : float or None
        Time step, s (default and bound: module docstring, docs/scenarios.md).
    gravity : float
        m/s^2, > 0.
    output_points : sequence of float or (x, y) pairs
        Deck points (bridge coordinates, m) where displacements (and moments, if the
        bridge has them) are recorded, in addition to every midspan (numbers only:
        text such as ``"mid"`` is refused naming the entry).
    envelopment : float
        Tyre contact length for the road moving average, m (0 = point contact):
        shorthand for ``tyre_patch=(envelopment, 0.0)``.
    extra_time : float
        Extra simulated time after the last vehicle leaves the deck, s (free vibration).
    retained_modes : int
        Number of bridge modes the default time step resolves.
    tyre_patch : "point", "vehicle" or (length, width)
        Tyre contact patch (docs/scenarios.md): ``"point"`` (default; point contact,
        or ``envelopment``), ``"vehicle"`` (each tyre's ``patch_length`` /
        ``patch_width`` from the vehicle data) or one ``(length, width)`` in m for
        every tyre.
    """

    bridge: Bridge
    vehicle: Vehicle | None = None
    speed: float | None = None
    lane_offset: float = 0.0
    passes: Sequence[VehiclePass] = ()
    road: Any = None
    bumps: Sequence[Bump] = ()
    approach: float | None = None
    dt: float | None = None
    gravity: float = 9.81
    output_points: Sequence[Any] = ()
    envelopment: float = 0.0
    extra_time: float = 0.0
    retained_modes: int = 5
    name: str = ""
    tyre_patch: Any = "point"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.bridge, Bridge):
            raise ValueError(f"bridge must be a vbi_backends.bridges.Bridge; got "
                             f"{type(self.bridge).__name__}")
        for key, kind in (("passes", VehiclePass), ("bumps", RoadFeature)):
            if isinstance(getattr(self, key), kind):
                raise ValueError(f"{key} must be a list (of {kind.__name__}); got a single "
                                 f"{type(getattr(self, key)).__name__}: write {key}=[...]")
        passes = list(self.passes)
        if len(passes) == 1 and type(passes[0]) is _ShorthandPass:
            # built from the shorthand (e.g. dataclasses.replace(sc, speed=30.0)): rebuild
            passes = []
        if self.vehicle is not None:
            if passes:
                raise ValueError("give either vehicle/speed/lane_offset or passes, not both")
            if self.speed is None:
                raise ValueError("speed (m/s) is required with vehicle=")
            passes = [_ShorthandPass(self.vehicle, self.speed, self.lane_offset)]
            object.__setattr__(self, "speed", passes[0].speed)
        if not passes:
            raise ValueError("a Scenario needs a vehicle (vehicle=, speed=) or passes=[...]")
        for i, p in enumerate(passes):
            if not isinstance(p, VehiclePass):
                raise ValueError(f"passes[{i}] must be a VehiclePass; got {type(p).__name__}")
        object.__setattr__(self, "passes", tuple(passes))
        object.__setattr__(self, "bumps", tuple(self.bumps))
        for i, b in enumerate(self.bumps):
            if not isinstance(b, RoadFeature):
                raise ValueError(f"bumps[{i}] must be a Bump, JointStep, JointGap or "
                                 f"SettlementDip; got {type(b).__name__}")
        check_positive("gravity", self.gravity)
        check_positive("envelopment", self.envelopment, allow_zero=True)
        check_positive("extra_time", self.extra_time, allow_zero=True)
        if self.dt is not None:
            check_positive("dt", self.dt)
        if not (isinstance(self.retained_modes, (int, np.integer)) and self.retained_modes >= 1):
            raise ValueError(f"retained_modes must be an integer >= 1; got "
                             f"{self.retained_modes!r}")
        self._check_tyre_patch()
        for p in passes:
            for b in self.bumps:
                for length in self.wheel_patches(p.vehicle)[0]:
                    b.check_contact(float(length))
        if self.approach is None or type(self.approach) is _DefaultApproach:
            # (a defaulted approach is recomputed by dataclasses.replace(sc, speed=...))
            object.__setattr__(self, "approach",
                               _DefaultApproach(self._fitted_default_approach()))
        a = check_positive("approach", self.approach, allow_zero=True)
        for i, p in enumerate(passes):
            if p.direction > 0 and p.start + p.vehicle.length > a + 1e-9:
                raise ValueError(
                    f"approach must be >= start + vehicle length so that vehicle {i} starts "
                    f"off the deck: approach={a:g} m, start={p.start:g} m, vehicle length="
                    f"{p.vehicle.length:g} m")
            if p.direction < 0 and p.start - p.vehicle.length < a + self.bridge.length - 1e-9:
                raise ValueError(
                    f"passes[{i}] travels in -x (direction=-1): its start must be >= deck end "
                    f"+ vehicle length = {a + self.bridge.length + p.vehicle.length:g} m so "
                    f"that it starts off the deck; got start={p.start:g} m")
        check_overlap(passes)
        self._check_stops()
        br = self.bridge
        for i, p in enumerate(passes):
            for j, y in enumerate(p.vehicle.wheel_road_y):
                ys = [*(p.lane_offset + np.asarray(y)).tolist(),
                      p.lane_offset + p.vehicle.wheel_y[j]]
                for yy in ys:
                    if not (br.y_min - 1e-9 <= yy <= br.y_max + 1e-9):
                        raise ValueError(
                            f"lane_offset={p.lane_offset:g} m puts wheel {j} of vehicle {i} at "
                            f"y={yy:g} m, off the deck (y in [{br.y_min:g}, {br.y_max:g}] m)")
        road_kind(self.road)
        # the road must cover every wheel (and its tyre patch) from t = 0 to the end
        if self.road is not None:
            x0, x1 = self.road_extent()
            rx = np.asarray(self.road.x, dtype=float)
            if rx[0] > x0 + 1e-9 or rx[-1] < x1 - 1e-9:
                raise ValueError(
                    f"road too short: it covers x in [{rx[0]:g}, {rx[-1]:g}] m but the run "
                    f"needs [{x0:g}, {x1:g}] m (approach {a:g} m + deck {br.length:g} m + "
                    f"vehicle length, from the vehicles' start, +- half the longest tyre "
                    f"patch)")
        self._check_features_on_road()
        pts = []
        for i, pnt in enumerate(self.output_points):
            try:
                xy = np.atleast_1d(check_finite_array(f"output_points[{i}]", pnt))
            except ValueError:
                xy = np.zeros(0)
            if xy.size == 1:
                xy = np.array([xy[0], 0.0])
            if xy.shape != (2,) or not np.all(np.isfinite(xy)):
                raise ValueError(f"output_points[{i}] must be x or (x, y) in m; got {pnt!r}")
            if not (br.x_start - 1e-9 <= xy[0] <= br.x_end + 1e-9):
                raise ValueError(f"output_points[{i}] x={xy[0]:g} m is off the deck "
                                 f"[{br.x_start:g}, {br.x_end:g}] m")
            pts.append((float(xy[0]), float(xy[1])))
        object.__setattr__(self, "output_points", tuple(pts))

    def _check_features_on_road(self) -> None:
        """Refuse a road feature whose excitation lies wholly outside the road the wheels
        travel (:meth:`road_extent`): it would never be felt."""
        x0, x1 = self.road_extent()
        for i, b in enumerate(self.bumps):
            c = float(getattr(b, "centre", b.x))
            half = 0.5 * b.excitation_length()
            if c + half < x0 or c - half > x1:
                raise ValueError(
                    f"bumps[{i}] ({type(b).__name__} at x = {c:g} m) is off the simulated "
                    f"road: the wheels travel x in [{x0:g}, {x1:g}] m (road coordinates: "
                    f"the deck is [{self.deck_start:g}, {self.deck_end:g}] m)")

    def _check_tyre_patch(self) -> None:
        tp = self.tyre_patch
        if isinstance(tp, str):
            if tp not in ("point", "vehicle"):
                raise ValueError(f"tyre_patch must be 'point', 'vehicle' or (length, width) "
                                 f"in m; got {tp!r}")
            if tp == "vehicle" and self.envelopment > 0:
                raise ValueError(f"give either envelopment={self.envelopment:g} m or "
                                 "tyre_patch='vehicle', not both")
            return
        vals = np.asarray(tp, dtype=float) if np.ndim(tp) == 1 else np.zeros(0)
        if vals.shape != (2,) or not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise ValueError(f"tyre_patch must be 'point', 'vehicle' or (length, width) with "
                             f"finite lengths >= 0 m; got {tp!r}")
        if self.envelopment > 0:
            raise ValueError(f"give either envelopment={self.envelopment:g} m or "
                             f"tyre_patch={tuple(vals.tolist())}, not both")
        object.__setattr__(self, "tyre_patch", (float(vals[0]), float(vals[1])))

    def default_approach(self) -> float:
        """The default ``approach`` (m): the run-in rule of the module docstring."""
        if self.road is None:
            return shortest_approach(self.passes)
        return run_in_approach(self.passes)

    def _fitted_default_approach(self) -> float:
        """:meth:`default_approach`, or, when the given road is too short for it, the
        longest approach the road allows (at least the vehicle length) with a warning."""
        rule = self.default_approach()
        if self.road is None:
            return rule
        # the time grid may overshoot the end of the run by one step (<= 50 ms, kept
        # independent of the bridge so every backend's reduced deck gets the same value)
        end = float(np.asarray(self.road.x, dtype=float)[-1])
        end -= max(p.max_speed for p in self.passes) * _MAX_OVERSHOOT
        lo, fitted = fitted_approach(
            self.passes, self.bridge.length, end, rule, shortest_approach(self.passes),
            extra_time=self.extra_time, half_length=self._halves()[0])
        if not fitted:
            return rule
        warnings.warn(
            f"the road (to x = {end:g} m) is too short for the default run-in approach "
            f"{rule:g} m (the vehicles reach their stationary response before the deck); "
            f"using approach = {lo:g} m: give a longer road or approach= explicitly",
            UserWarning, stacklevel=4)
        return lo

    def wheel_patches(self, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
        """Tyre patch length and width (m) of each wheel of ``vehicle`` in this run,
        shapes (n_wheels,) (``tyre_patch`` and ``envelopment``)."""
        return wheel_patches(vehicle, self.tyre_patch, self.envelopment)

    def _halves(self) -> tuple[float, float]:
        """Half the longest and half the widest tyre patch of the run, m."""
        return patch_halves(self.passes, self.tyre_patch, self.envelopment)

    def road_extent(self) -> tuple[float, float]:
        """Road-coordinate range (m) the road must cover: from the rearmost start to the
        foremost front-axle position at the end, widened by half the longest tyre patch
        (:func:`vbi_backends.plan.road_need`)."""
        return run_extent(self.passes, self.duration, self._halves()[0])

    def wheel_road(self, vpass: VehiclePass, vehicle: Vehicle, t: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Road input of each wheel of ``vehicle`` (the possibly reduced model of
        ``vpass``) at times ``t`` (s): elevation (m) and its rate (m/s), shapes
        (nt, n_wheels). Each wheel reads the average, over its ``wheel_road_y``
        positions, of the road (+ bumps) under its tyre patch."""
        x_w = vpass.wheel_road_x(vehicle, t)
        vx = vpass.direction * vpass.speed_at(t)  # dx/dt of every wheel, m/s
        lengths, widths = self.wheel_patches(vehicle)
        z = np.zeros(x_w.shape)
        rate = np.zeros(x_w.shape)
        for j in range(vehicle.n_wheels):
            ys = vpass.lane_offset + np.asarray(vehicle.wheel_road_y[j])
            for yy in ys:
                a, b = road_elevation(self.road, self.bumps, x_w[:, j], np.full(len(t), yy),
                                      float(lengths[j]), float(widths[j]))
                z[:, j] += a / len(ys)
                rate[:, j] += b * vx / len(ys)
        return z, rate

    # ---- derived ---------------------------------------------------------------
    @property
    def deck_start(self) -> float:
        """Road coordinate of the deck entrance, m."""
        return float(self.approach)

    @property
    def deck_end(self) -> float:
        """Road coordinate of the deck exit, m."""
        return float(self.approach) + self.bridge.length

    @property
    def duration(self) -> float:
        """Simulated time, s: until the rearmost wheel of the last vehicle leaves the deck,
        plus ``extra_time``."""
        return crossing_duration(self.passes, self.deck_start, self.deck_end, self.extra_time)

    def _check_stops(self) -> None:
        for i, p in enumerate(self.passes):
            d = self.deck_end - p.start if p.direction > 0 else p.start - self.deck_start
            if not math.isfinite(p.time_to_travel(d)):
                front = float(p.front_x(p.profile.stop_time))
                entry = self.deck_start if p.direction > 0 else self.deck_end
                if p.direction * (front - entry) <= 0:
                    raise ValueError(f"passes[{i}] stops (speed profile) before reaching the "
                                     f"deck: front axle at rest at x = {front:g} m")

    def vehicle_loads(self, vpass: VehiclePass, vehicle: Vehicle, t: np.ndarray
                      ) -> np.ndarray:
        """External generalised forces on the DOFs of ``vehicle`` (the possibly reduced
        model of ``vpass``) at times ``t`` (s), shape (nt, n_dof) (N, N m).

        The inertial pitch moment of each body with a pitch DOF under the longitudinal
        acceleration ``a(t)`` (:meth:`VehiclePass.acceleration`): ``m_b a h_b``
        (``h_b`` = ``vpass.cg_height``), nose down (negative, the pitch DOF being
        nose-up positive) when braking (``a < 0``). Bodies without a pitch DOF (axles,
        sprung masses, the lumped bodies of the ``vertical`` reduction) get none.
        """
        out = np.zeros((len(t), vehicle.n_dof))
        h = vpass.cg_height
        if vpass.profile is None or h is None:
            return out
        acc = vpass.acceleration(t)
        for b in vehicle.spec.bodies:
            dof = f"{b.name}.pitch"
            if dof not in vehicle.dof_names:
                continue
            hb = float(h.get(b.name, 0.0)) if isinstance(h, Mapping) else float(h)
            out[:, vehicle.dof_names.index(dof)] = b.mass * hb * acc
        return out

    def deck_loads(self, t: np.ndarray) -> sp.csr_matrix | None:
        """Longitudinal tyre forces on the deck at times ``t`` (s) as generalised bridge
        forces, shape (nt, n_bridge_dofs) (N, N m), or ``None`` when there are none.

        A pass of total mass ``m`` with longitudinal acceleration ``a(t)`` along its
        travel direction (:meth:`VehiclePass.acceleration`; ``a < 0`` brakes) is pushed
        by the road with ``m a`` along its travel; the deck gets the reaction, ``-m a
        direction`` in ``+x`` (a braking truck pushes the deck forwards). It is split over
        the wheels in proportion to their static loads
        (:meth:`Vehicle.static_wheel_loads`: every tyre uses the same share of its static
        load, i.e. brake forces follow the axle loads; the dynamic vertical load transfer
        of braking is in the vertical contact forces, through the pitch moment
        ``m_b a h_b`` of :meth:`vehicle_loads`). Each wheel's force acts at its contact
        point on the deck SURFACE (:meth:`DeckBridge.longitudinal_interpolation`: the
        force on ``u`` plus the moment of its height above the deck mid-surface, so it
        also bends the deck and the girders); wheels off the deck load the approach
        (not modelled). The split does not follow lift-off.

        ``None`` if no pass accelerates at any of ``t``, or if the bridge has no
        longitudinal DOFs (beams, plate decks; one :class:`UserWarning` per scenario
        when a pass does accelerate).

        Parameters
        ----------
        t : ndarray, shape (nt,)
            Times, s.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        accel = [(p, p.acceleration(t)) for p in self.passes if p.vehicle.mass > 0]
        accel = [(p, a) for p, a in accel if np.any(a != 0)]
        if not accel:
            return None
        interp = getattr(self.bridge, "longitudinal_interpolation", None)
        if interp is None or interp(np.zeros(1), np.zeros(1)) is None:
            if not self._cache.get("deck_loads_warned"):
                self._cache["deck_loads_warned"] = True
                warnings.warn(f"bridge {self.bridge.name!r} has no longitudinal DOFs: the "
                              "braking / traction forces of the accelerating passes are not "
                              "applied to it (only a girder_deck shell deck carries them)",
                              UserWarning, stacklevel=2)
            return None
        nt = t.size
        total = sp.csr_matrix((nt, self.bridge.n_dof))
        for p, a in accel:
            veh = p.vehicle
            p0 = veh.static_wheel_loads(self.gravity)
            force = -p.direction * veh.mass * a[:, None] * (p0 / p0.sum())[None, :]
            xb = self.to_bridge_x(p.wheel_road_x(veh, t))           # (nt, n_wheels)
            yb = np.broadcast_to(p.lane_offset + veh.wheel_y, xb.shape)
            rows = interp(xb.ravel(), yb.ravel())                   # (nt * n_wheels, n_dof)
            nw = xb.shape[1]
            gather = sp.csr_matrix((force.ravel(), (np.repeat(np.arange(nt), nw),
                                                    np.arange(nt * nw))), shape=(nt, nt * nw))
            total = total + gather @ rows
        return total.tocsr()

    def to_bridge_x(self, x_road: np.ndarray) -> np.ndarray:
        """Road coordinate -> bridge coordinate (m)."""
        return np.asarray(x_road) - self.approach + self.bridge.x_start

    def bridge_frequencies(self) -> np.ndarray:
        """The ``retained_modes`` lowest bridge natural frequencies, Hz (cached)."""
        key = ("bridge_f", self.retained_modes)
        if key not in self._cache:
            k = min(self.retained_modes, self.bridge.n_dof)
            self._cache[key] = self.bridge.eigen(k)[0]
        return self._cache[key]

    def excitation_time_step(self) -> float:
        """The excitation part of the default time step, s (``inf`` without road or bumps):
        ``min(t_bump / STEPS_PER_BUMP, 1 / (STEPS_PER_ROAD_WAVE n_max v_max))``, with
        ``t_bump`` the shortest bump's duration ``length / speed`` over the passes and
        ``n_max`` the road's highest spatial frequency (``road.psd.band[1]`` when the
        road carries its spectrum, else ISO 8608's 2.83 cycles/m)."""
        v_max = max(p.max_speed for p in self.passes)
        dt = math.inf
        if self.bumps:
            lp = min(float(np.min(self.wheel_patches(p.vehicle)[0], initial=math.inf))
                     for p in self.passes)
            lp = 0.0 if not math.isfinite(lp) else lp
            dt = min(b.excitation_length(lp) for b in self.bumps) / v_max / STEPS_PER_BUMP
        if self.road is not None:
            band = getattr(getattr(self.road, "psd", None), "band", None)
            n_max = float(band[1]) if band is not None else _ISO_N_MAX
            dt = min(dt, 1.0 / (STEPS_PER_ROAD_WAVE * n_max * v_max))
        return dt

    def time_step(self, vehicles: Sequence[Vehicle] | None = None) -> tuple[float, float]:
        """The time step to use and its upper bound, s: ``(dt, dt_max)``.

        ``f_max`` = max(vehicle natural frequencies, the ``retained_modes`` lowest
        bridge frequencies); default ``dt = min(1 / (20 f_max),``
        :meth:`excitation_time_step` ``)`` (the bumps' and the road's excitation);
        a user ``dt`` above ``dt_max = 1 / (10 f_max)`` raises ``ValueError``.

        Parameters
        ----------
        vehicles : sequence of Vehicle, optional
            The (possibly reduced) vehicles a backend simulates; default the passes'.
        """
        vehs = list(vehicles) if vehicles is not None else [p.vehicle for p in self.passes]
        fv = [float(np.max(v.eigenfrequencies())) for v in vehs if not v.is_force]
        fb = float(np.max(self.bridge_frequencies()))
        fmax = max([fb, *fv])
        dt_max = 1.0 / (10.0 * fmax)
        if self.dt is None:
            return min(1.0 / (20.0 * fmax), self.excitation_time_step()), dt_max
        if self.dt > dt_max * (1 + 1e-12):
            raise ValueError(
                f"dt={self.dt:g} s is too coarse: the highest vehicle / retained bridge "
                f"frequency is {fmax:.4g} Hz, so dt must be <= 1/(10 f_max) = {dt_max:.4g} s")
        return float(self.dt), dt_max
