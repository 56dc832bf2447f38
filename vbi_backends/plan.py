"""The planning layer: what a crossing needs, derived once from its records.

A :class:`~vbi_backends.Scenario` (or a study cell) says WHAT runs; this module
derives what the run NEEDS from it: the road (:class:`RoadNeed`: its extent, the
lateral wheel paths and the tyre patch margins), the crossing's geometry and time
(:class:`CrossingPlan` of :func:`plan_crossing`), the approach that fits a given
road (:func:`fitted_approach`) and whether crossings can share one
:func:`~vbi_backends.simulate_batch` (:func:`batch_key`). ``vbi run``
(:mod:`vbi_backends.scenario_io`) and ``vbi study``
(:mod:`vbi_backends.study.plan`) size their roads through :func:`road_need` and
:func:`road_length`.

The functions read the public attributes of the records they are given (passes,
vehicles, bridge length, tyre settings) and import none of the record modules (only
the builders' :func:`~vbi_backends.builders.wheel_paths`), so the records can
delegate their derived methods here without an import circle.
Layout and rules: docs/scenarios.md ("The road a run needs").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .builders.roads import wheel_paths

__all__ = ["ROAD_MARGIN", "CrossingPlan", "RoadNeed", "batch_key", "crossing_duration",
           "fitted_approach", "generated_road_end", "patch_halves", "plan_crossing", "road_length",
           "road_need", "run_extent", "wheel_patches"]

#: Road length beyond the lead vehicle's front axle at the end of the run, m.
ROAD_MARGIN = 2.0
#: Bisection steps of :func:`fitted_approach` (2^-60 of the bracket: below round-off).
FIT_STEPS = 60


def road_length(deck_end: float, placements: Sequence[tuple[float, float, float]],
                extra_time: float = 0.0) -> float:
    """Length of a generated road, m: to the lead front axle at the end of the run + margin.

    The run ends ``extra_time`` after the rearmost wheel of the last vehicle
    leaves the deck (road x = ``deck_end``).

    Parameters
    ----------
    deck_end : float
        Road coordinate of the end of the deck, m (``approach + bridge length``).
    placements : sequence of (length, start, speed)
        Per vehicle: its length (m), the road x of its rearmost wheel at t = 0 (m)
        and its speed (m/s). With one common speed and no ``extra_time`` the
        length does not depend on the speed:
        ``deck_end + max(start + length) - min(start) + ROAD_MARGIN``.
    extra_time : float
        Simulated time after the last wheel leaves the deck, s.
    """
    speeds = {float(v) for _, _, v in placements}
    if len(speeds) == 1 and extra_time == 0.0:
        front = max(s + L for L, s, _ in placements) - min(s for _, s, _ in placements)
        return deck_end + front + ROAD_MARGIN
    t_end = max((deck_end - s) / v for _, s, v in placements) + extra_time
    return max(s + L + v * t_end for L, s, v in placements) + ROAD_MARGIN


def wheel_patches(vehicle: Any, tyre_patch: Any = "point", envelopment: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Tyre patch length and width (m) of each wheel of ``vehicle``, shapes (n_wheels,).

    Parameters
    ----------
    vehicle : Vehicle
    tyre_patch : "point", "vehicle" or (length, width)
        :attr:`Scenario.tyre_patch` (validated there): point contact (the
        ``envelopment`` length, no width), each tyre's ``patch_length`` /
        ``patch_width``, or one patch in m for every tyre.
    envelopment : float
        Tyre contact length of point contact, m.
    """
    nw = vehicle.n_wheels
    if isinstance(tyre_patch, str) and tyre_patch == "vehicle":
        return (np.asarray(vehicle.patch_length, dtype=float).copy(),
                np.asarray(vehicle.patch_width, dtype=float).copy())
    if isinstance(tyre_patch, str) and tyre_patch == "point":
        return np.full(nw, float(envelopment)), np.zeros(nw)
    return np.full(nw, tyre_patch[0]), np.full(nw, tyre_patch[1])


def patch_halves(passes: Sequence[Any], tyre_patch: Any = "point", envelopment: float = 0.0
                 ) -> tuple[float, float]:
    """Half the longest and half the widest tyre patch over the wheels of ``passes``, m
    (:func:`wheel_patches` of each pass's vehicle)."""
    pat = [wheel_patches(p.vehicle, tyre_patch, envelopment) for p in passes]
    return (max(0.5 * float(np.max(lw[0], initial=0.0)) for lw in pat),
            max(0.5 * float(np.max(lw[1], initial=0.0)) for lw in pat))


def _pass_time(p: Any, deck_start: float, deck_end: float) -> float:
    """Time (s) the rearmost wheel of pass ``p`` leaves the deck, or the time it stops."""
    d = deck_end - p.start if p.direction > 0 else p.start - deck_start
    t = p.time_to_travel(d)
    return p.profile.stop_time if not math.isfinite(t) else t


def crossing_duration(passes: Sequence[Any], deck_start: float, deck_end: float,
                      extra_time: float = 0.0) -> float:
    """Simulated time, s: until the rearmost wheel of the last vehicle leaves the deck
    (road ``[deck_start, deck_end]``, m), plus ``extra_time`` (s)."""
    return max(_pass_time(p, deck_start, deck_end) for p in passes) + extra_time


def run_extent(passes: Sequence[Any], duration: float, half_length: float
               ) -> tuple[float, float]:
    """Road-coordinate range (m) the wheels travel in ``duration`` (s): from the rearmost
    start to the foremost front-axle position at the end, widened by ``half_length`` (m,
    half the longest tyre patch)."""
    ends = [(float(p.start), float(p.front_x(duration))) for p in passes]
    return min(min(e) for e in ends) - half_length, max(max(e) for e in ends) + half_length


@dataclass(frozen=True)
class RoadNeed:
    """The road a run needs.

    Attributes
    ----------
    x0, x1 : float
        Road coordinates (m) the road must cover: from the rearmost start to the
        foremost front-axle position at the end of the run, widened by ``half_length``.
    paths : tuple of float
        Lateral wheel paths, m, ascending and distinct (:func:`wheel_paths` of every pass).
    half_length, half_width : float
        Half the longest and half the widest tyre patch of the run, m.
    """

    x0: float
    x1: float
    paths: tuple[float, ...]
    half_length: float
    half_width: float


def road_need(scenario: Any) -> RoadNeed:
    """The :class:`RoadNeed` of a :class:`~vbi_backends.Scenario` (its passes, approach,
    bridge and tyre settings); the road itself is not read."""
    half, half_w = patch_halves(scenario.passes, scenario.tyre_patch, scenario.envelopment)
    x0, x1 = run_extent(scenario.passes, scenario.duration, half)
    paths = np.unique(np.concatenate([wheel_paths(p.vehicle, p.lane_offset)
                                      for p in scenario.passes]))
    return RoadNeed(x0, x1, tuple(float(y) for y in paths), half, half_w)


def generated_road_end(scenario: Any, need: RoadNeed | None = None) -> float:
    """Road coordinate (m) where a road generated for ``scenario`` from ``x = 0`` ends:
    :func:`road_length` of its passes (their own speeds, its ``extra_time``), and at
    least :data:`ROAD_MARGIN` beyond ``need.x1`` (opposing or variable-speed passes)."""
    need = road_need(scenario) if need is None else need
    end = road_length(scenario.deck_end,
                      [(p.vehicle.length, p.start, p.speed) for p in scenario.passes],
                      scenario.extra_time)
    return max(end, need.x1 + ROAD_MARGIN)


def fitted_approach(passes: Sequence[Any], bridge_length: float, road_end: float,
                    rule: float, shortest: float, *, extra_time: float = 0.0,
                    half_length: float = 0.0) -> tuple[float, bool]:
    """The approach (m) the run-in ``rule`` asks for, or the longest one a road ending at
    ``road_end`` (m) allows.

    Parameters
    ----------
    passes : sequence of VehiclePass
    bridge_length : float
        Deck length, m.
    road_end : float
        Last road coordinate the wheels (and half a patch) may reach, m.
    rule, shortest : float
        The run-in approach and the shortest acceptable one (every vehicle off the
        deck), m.
    extra_time, half_length : float
        The scenario's extra simulated time (s) and half its longest tyre patch (m).

    Returns
    -------
    approach : float
        ``rule`` when it fits (or when even ``shortest`` does not), else the bisection
        (:data:`FIT_STEPS` steps) between ``shortest`` and ``rule``.
    fitted : bool
        Whether the approach is shorter than ``rule``.
    """
    def fits(a: float) -> bool:
        t = crossing_duration(passes, a, a + bridge_length, extra_time)
        return run_extent(passes, t, half_length)[1] <= road_end + 1e-9

    if fits(rule) or not fits(shortest):
        return rule, False
    lo, hi = shortest, rule
    for _ in range(FIT_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo, True


@dataclass(frozen=True)
class CrossingPlan:
    """What a crossing derives from its :class:`~vbi_backends.Scenario`.

    Attributes
    ----------
    approach, deck_start, deck_end : float
        Road coordinates of the deck, m (``deck_start = approach``).
    duration : float
        Simulated time, s (:func:`crossing_duration`).
    road : RoadNeed
        The road the run needs.
    patches : tuple of (ndarray, ndarray)
        Per pass: tyre patch length and width of each wheel, m, shapes (n_wheels,).
    dt, dt_max : float or None
        The time step and its bound, s (:meth:`Scenario.time_step`), when asked for.
    """

    approach: float
    deck_start: float
    deck_end: float
    duration: float
    road: RoadNeed
    patches: tuple[tuple[np.ndarray, np.ndarray], ...]
    dt: float | None = None
    dt_max: float | None = None


def plan_crossing(scenario: Any, *, time_step: bool = False) -> CrossingPlan:
    """The :class:`CrossingPlan` of ``scenario`` (``time_step``: also its time step and
    bound, which need the bridge's eigenfrequencies)."""
    dt = scenario.time_step() if time_step else (None, None)
    return CrossingPlan(
        approach=float(scenario.approach), deck_start=float(scenario.deck_start),
        deck_end=float(scenario.deck_end), duration=float(scenario.duration),
        road=road_need(scenario),
        patches=tuple(wheel_patches(p.vehicle, scenario.tyre_patch, scenario.envelopment)
                      for p in scenario.passes),
        dt=dt[0], dt_max=dt[1])


def batch_key(speed: Any, backend: Any, placement: Sequence[Any] = (), sample: Any = None
              ) -> tuple[Any, ...]:
    """Key of the crossings that can share one :func:`~vbi_backends.simulate_batch`.

    Crossings batch when only their road differs: the same speed, backend and
    vehicles (their entry, lane and tyre model: ``placement``), and, when the vehicles
    are drawn per sample (random traffic), the same ``sample`` (``None`` otherwise).

    Returns
    -------
    tuple
        ``(speed, backend, *placement, sample)``; equal keys batch.
    """
    return (speed, backend, *placement, sample)
