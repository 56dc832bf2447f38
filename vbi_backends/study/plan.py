"""The study cell's plan: its bridge, vehicles, approach, road frame and passes.

Every task of a study cell (:func:`cell_key`: one speed, backend, vehicle entry,
lane and tyre model; with ``[traffic]`` one sample) crosses the same bridge with
the same vehicles at the same speed: only the road differs. :func:`cell_plan`
derives that crossing ONCE per cell and process (:class:`CellPlan`: bridge,
approach, start shift, passes, bumps, output points, scenario settings) and
:func:`road_plan` the road every sample of a vehicle entry reads
(:class:`RoadPlan`: the wheel paths, the road frame, half the widest tyre patch,
the road need of the measured descriptions); :mod:`vbi_backends.study.simulation`
then draws each sample's road and runs its scenario from them.

The plan lives in the study subpackage, built on :mod:`vbi_backends.plan` (the
road need and batching rules of any crossing), because it reads the study records
(:class:`~vbi_backends.study.definition.Study`, ``[grid]`` vehicle entries,
``[traffic]``); :mod:`vbi_backends.plan` stays below the study layer. The rules
(road frame, approach, start shift, pairing) are in docs/studies.md.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from roadsurf.lru import lru_lookup

from .. import builders
from ..builders import wheel_paths
from ..motion import RUN_IN_TOLERANCE, run_in_approach
from ..plan import ROAD_MARGIN, batch_key
from ..plan import road_length as _need_length
from .definition import (
    PLACEMENT_KEYS,
    Study,
    StudyError,
    Task,
)

__all__ = [
    "APPROACH_BOUND",
    "DEFAULT_DX",
    "ROAD_LEAD",
    "ROAD_RUN_OUT",
    "CellPlan",
    "Outputs",
    "RoadPlan",
    "TaskPlan",
    "cell_key",
    "cell_plan",
    "check_road_frame",
    "frame_approach",
    "plan_scenario",
    "plan_task",
    "road_frame",
    "road_length",
    "road_paths",
    "road_plan",
    "start_shift",
    "study_approach",
    "study_bridge",
    "study_vehicle",
    "study_vehicles",
    "task_study",
    "traffic_tables",
    "variants",
]

DEFAULT_DX = 0.05
#: The frame of every generated road (descriptions other than the measured ones): it
#: starts :data:`ROAD_LEAD` m before the road origin (room for half a tyre patch behind
#: the rearmost wheel at ``x = 0``), the deck starts at :func:`frame_approach` (``[road]
#: approach``, default :data:`APPROACH_BOUND`) and the road ends :data:`ROAD_RUN_OUT` m
#: beyond the deck end. It depends on the bridge and ``[road]`` only, so a sample's road
#: is the same whatever the vehicles, lanes and speeds
#: (:func:`~vbi_backends.study.simulation.road_for`); a run that needs more is refused
#: (:func:`check_road_frame`).
ROAD_LEAD = 1.0
#: Default road coordinate of the deck start, m: above the run-in of every library
#: vehicle at 40 m/s (``flm4_lorry3``: 322 m).
APPROACH_BOUND = 400.0
#: Road beyond the deck end, m: a vehicle's length plus :data:`ROAD_MARGIN`, or an
#: opposing vehicle's start and run-in, or a platoon, must fit.
ROAD_RUN_OUT = 400.0


@functools.lru_cache(maxsize=8)
def _bridge_cached(spec: str, base_dir: str) -> Any:
    import vbi_backends as vbi

    try:
        br = builders.build_bridge(json.loads(spec)["table"], base_dir or None, "[bridge]")
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    if not isinstance(br, vbi.bridges.Bridge):
        raise StudyError(f"[bridge] type {json.loads(spec)['table']['type']!r} does not "
                         "build a Bridge")
    return br


def study_bridge(study: Study) -> Any:
    """The study's bridge (cached per process; do not modify it)."""
    return _bridge_cached(_key(study.bridge, study.base_dir), study.base_dir)


def _key(table: dict[str, Any], base_dir: str) -> str:
    try:
        return builders.table_digest(table, base_dir or None)
    except ValueError as exc:
        raise StudyError(str(exc)) from None


@functools.lru_cache(maxsize=8)
def _vehicle_cached(spec: str, label: str, base_dir: str) -> Any:
    from ..traffic import scale_vehicle

    d = json.loads(spec)["table"]
    weight = d.get("gross_weight")
    for k in PLACEMENT_KEYS:
        d.pop(k, None)
    try:
        veh = builders.build_vehicle(d, base_dir or None, label)
        return veh if weight is None else scale_vehicle(veh, float(weight))
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def study_vehicles(study: Study) -> list[tuple[Any, float, float]]:
    """The study's vehicles as ``(vehicle, lane_offset, start)`` (m), cached per process."""
    out = []
    for i, tab in enumerate(study.vehicles):
        label = "[vehicle]" if len(study.vehicles) == 1 else f"vehicles[{i}]"
        veh = _vehicle_cached(_key(tab, study.base_dir), label, study.base_dir)
        out.append((veh, float(tab.get("lane_offset", 0.0)), float(tab.get("start", 0.0))))
    return out


def study_vehicle(study: Study) -> tuple[Any, float]:
    """The first vehicle of the study and its lane offset (m)."""
    veh, lane, _ = study_vehicles(study)[0]
    return veh, lane


def _passes(study: Study, speed: float, shift: float, deck_end: float) -> list[Any]:
    """The study's :class:`~vbi_backends.VehiclePass` list at ``speed`` (m/s).

    A +x vehicle's rearmost wheel starts at ``start + shift`` (m); an opposing one
    (``direction = -1``) at ``deck_end + length + start + speed * t_settle`` (its own
    run-in beyond the deck exit, :meth:`Vehicle.settling_time`); ``speed_profile`` starts
    at ``speed`` (:func:`builders.build_speed_profile`).
    """
    import vbi_backends as vbi

    out = []
    for i, (tab, (veh, lane, start)) in enumerate(zip(study.vehicles, study_vehicles(study))):
        label = "[vehicle]" if len(study.vehicles) == 1 else f"vehicles[{i}]"
        direction = int(tab.get("direction", 1))
        if direction > 0:
            x0 = start + shift
        else:
            ts = veh.settling_time(RUN_IN_TOLERANCE)
            x0 = deck_end + veh.length + start + (speed * ts if math.isfinite(ts) else 0.0)
        prof = None
        if "speed_profile" in tab:
            prof = builders.build_speed_profile(tab["speed_profile"], f"{label} speed_profile",
                                                speed)
        try:
            out.append(vbi.VehiclePass(veh, speed, lane, x0, direction=direction,
                                       profile=prof, cg_height=tab.get("cg_height")))
        except ValueError as exc:
            raise StudyError(str(exc)) from None
    return out


def _smooth_scenario(study: Study, bridge: Any, approach: float) -> Any:
    """A smooth-road Scenario of the study's passes at its top speed (for the geometry)."""
    import vbi_backends as vbi

    passes = _passes(study, max(study.speeds), 0.0, approach + bridge.length)
    return vbi.Scenario(bridge=bridge, passes=passes, approach=approach, **study.scenario)


def _run_in(study: Study, speed: float) -> float:
    """The Scenario's run-in rule (:func:`vbi_backends.motion.run_in_approach`, m)
    for the study's vehicles at ``speed`` (opposing vehicles do not count)."""
    return run_in_approach(_passes(study, speed, 0.0, 0.0))


def task_study(study: Study, task: Task, *, tyre: bool = True) -> Study:
    """The study restricted to the vehicles of ``task`` (:meth:`Study.vehicle_tables`:
    its ``[grid] vehicles`` entry, shifted by its lane offset) and, unless ``tyre`` is
    false, to its tyre model (``[grid] tyres``: as ``[scenario] tyre_patch``); ``study``
    itself when the grid has none of these dimensions. The road frame and the approach
    come from the FULL study's ``[road]`` and bridge; the road's wheel paths from this
    restriction with every tyre model (:func:`road_for`: one road per sample for every
    tyre model, the margins of the widest patch)."""
    if tyre and study.tyres:     # (a task without a tyre label: the first tyre model)
        study = _with_tyre(study, task.tyre)
    if study.traffic:
        return dataclasses.replace(study, vehicles=traffic_tables(study, task.sample),
                                   traffic={})
    if not study.has_vehicle_grid:
        return study
    return dataclasses.replace(study, vehicles=study.vehicle_tables(task), vehicle_sets=(),
                               lane_offsets=(), vehicle_groups={}, reference_vehicle="",
                               reference_lane=None)


def _with_tyre(study: Study, tyre: str) -> Study:
    """``study`` with the one tyre model labelled ``tyre`` (of ``[grid] tyres``) as its
    ``[scenario] tyre_patch`` and no tyre dimension."""
    value = study.tyre_patch(Task((0, 0, 0, 0, 0), 0, study.speeds[0],
                                  study.descriptions[0], study.backends[0], tyre=tyre))
    return dataclasses.replace(study, scenario={**study.scenario, "tyre_patch": value},
                               tyres=(), reference_tyre="")


def variants(study: Study, sample: int | None = None) -> list[Study]:
    """One :func:`task_study` per tyre model x vehicle entry x lane offset of the grid
    (``[study]`` without those dimensions); with ``[traffic]`` the platoon of ``sample``
    (default 0: the geometry of a traffic study is that of each sample's own vehicles)."""
    if study.tyres:     # one variant per tyre model (each then per vehicle and lane)
        return [v for tyre in study.tyre_axis for v in variants(_with_tyre(study, tyre),
                                                                 sample)]
    if study.traffic:
        return [task_study(study, Task((sample or 0, 0, 0, 0), sample or 0, study.speeds[0],
                                       study.descriptions[0], study.backends[0]))]
    if not study.has_vehicle_grid:
        return [study]
    return [task_study(study, Task((0, 0, 0, 0, 0, 0), 0, study.speeds[0],
                                   study.descriptions[0], study.backends[0], name, lane))
            for name in study.vehicle_axis for lane in study.lane_axis]


def traffic_tables(study: Study, sample: int) -> tuple[dict[str, Any], ...]:
    """The vehicle tables of ``sample`` of a ``[traffic]`` study: its platoon
    (:func:`vbi_backends.traffic.platoon`: types, gross weights and gaps drawn from
    ``SeedSequence(seed, spawn_key=(sample, 1))``, the last vehicle at start 0) in the
    traffic's lane."""
    return _traffic_cached(json.dumps(study.traffic, sort_keys=True), study.base_dir,
                           study.seed, int(sample))


@functools.lru_cache(maxsize=64)
def _traffic_cached(spec: str, base_dir: str, seed: int, sample: int
                    ) -> tuple[dict[str, Any], ...]:
    from ..traffic import Traffic, vehicle_table

    try:
        tr = Traffic.from_dict(json.loads(spec), base_dir or None, "[traffic]")
        drawn = tr.draw(seed, sample)
        lengths = [builders.build_vehicle(vehicle_table(d.vehicle), base_dir or None,
                                          f"[traffic] {d.vehicle}").length for d in drawn]
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    starts = [0.0] * len(drawn)
    for k in range(len(drawn) - 2, -1, -1):       # as traffic.platoon (lengths: unscaled)
        starts[k] = starts[k + 1] + lengths[k + 1] + drawn[k + 1].gap
    out = []
    for d, s in zip(drawn, starts):
        tab = {**vehicle_table(d.vehicle), "start": s, "lane_offset": tr.lane_offset}
        if d.gross_weight is not None:
            tab["gross_weight"] = d.gross_weight
        out.append(tab)
    return tuple(out)


def _approach_one(study: Study) -> float:
    opposing = [v.length for (v, _, _), tab in zip(study_vehicles(study), study.vehicles)
                if tab.get("direction", 1) < 0]        # they leave the deck onto the approach
    return max([_run_in(study, max(study.speeds)), *opposing])


def frame_approach(study: Study) -> float:
    """The road coordinate of the deck start, m, of every road of the study:
    ``[road] approach`` if given, else :data:`APPROACH_BOUND` (independent of the
    vehicles, lanes, speeds, descriptions and backends: the road frame)."""
    return float(study.road.get("approach", APPROACH_BOUND))


def study_approach(study: Study, sample: int | None = None) -> float:
    """The study's approach, m: :func:`frame_approach`, checked against what the runs
    need: without ``[road] approach`` the Scenario run-in rule at the study's top speed,
    the largest over the grid's vehicle entries and lanes (with ``[traffic]``: that of
    ``sample``'s platoon), must not exceed :data:`APPROACH_BOUND`.

    Raises
    ------
    StudyError
        A run-in longer than :data:`APPROACH_BOUND` (give ``[road] approach``).
    """
    if "approach" in study.road:
        return frame_approach(study)
    need = max(_approach_one(v) for v in variants(study, sample))
    if need > APPROACH_BOUND:
        raise StudyError(f"the run-in rule needs an approach of {need:.4g} m at the top speed "
                         f"{max(study.speeds):g} m/s, more than the road frame's "
                         f"{APPROACH_BOUND:g} m; set [road] approach >= {math.ceil(need):d} "
                         "(every road of the study then starts that far before the deck)")
    return APPROACH_BOUND


def start_shift(study: Study, speed: float, task: Task | None = None) -> float:
    """How far (m) every vehicle's ``start`` moves forward at ``speed``: with the default
    approach each speed keeps the run-in ``speed * t_settle`` of the rule (so slower tasks
    do not simulate the top speed's longer approach); 0 with a given ``[road] approach``.
    ``task`` selects the vehicles of a grid with a vehicle / lane dimension."""
    if "approach" in study.road:
        return 0.0
    own = study if task is None else task_study(study, task)
    return max(0.0, study_approach(study, None if task is None else task.sample)
               - _run_in(own, speed))


def _half_patch_one(variant: Study, bridge: Any, approach: float) -> float:
    sc = _smooth_scenario(variant, bridge, approach)
    if any(p.direction < 0 for p in sc.passes):    # opposing vehicles: the longest patch
        return max(0.5 * float(np.max(sc.wheel_patches(p.vehicle)[0], initial=0.0))
                   for p in sc.passes)
    return min(p.start for p in sc.passes) - sc.road_extent()[0]


def _half_patch(study: Study, bridge: Any, sample: int | None = None) -> float:
    """Half the longest tyre patch of the study's runs, m (``[scenario] envelopment``)."""
    a = study_approach(study, sample)
    return max(_half_patch_one(v, bridge, a) for v in variants(study, sample))


def _half_patch_width(study: Study, bridge: Any, sample: int | None = None) -> float:
    """Half the widest tyre patch of the study's runs, m (``[scenario] tyre_patch``)."""
    a = study_approach(study, sample)
    return max(0.5 * float(np.max(sc.wheel_patches(p.vehicle)[1], initial=0.0))
               for sc in (_smooth_scenario(v, bridge, a) for v in variants(study, sample))
               for p in sc.passes)


def road_paths(study: Study, sample: int | None = None) -> np.ndarray:
    """Lateral wheel paths (m, ascending) of the study's road: the union over every
    vehicle of every grid entry and lane offset (:func:`vbi_backends.builders.wheel_paths`; with
    ``[traffic]``: of ``sample``'s platoon)."""
    return np.unique(np.concatenate([wheel_paths(v, lane) for var in variants(study, sample)
                                     for v, lane, _ in study_vehicles(var)]))


def road_length(study: Study, bridge: Any, sample: int | None = None) -> float:
    """Length of road the study's runs need, m (independent of the speed and the backend;
    the generated roads are longer: :func:`road_frame`; a measured road is this long).

    The run ends when the rearmost wheel of the last vehicle leaves the deck; all
    vehicles have the task's speed, so the front axle of vehicle ``i`` is then at
    ``deck_end + start_i + length_i - min(start)`` (:func:`vbi_backends.plan.road_length`); with
    a tyre patch of length ``L``, plus ``L/2`` at each end (the road then starts at
    ``x = -L/2``, :func:`road_for`).
    """
    a = study_approach(study, sample)
    half = _half_patch(study, bridge, sample)
    return max(_length_one(v, bridge, a, half) for v in variants(study, sample)) + 2 * half


def _length_one(variant: Study, bridge: Any, approach: float, half: float) -> float:
    """:func:`road_length` of one vehicle entry x lane, without the patch margins."""
    deck_end = approach + bridge.length
    ahead = [(v.length, s, 1.0) for (v, _, s), tab in zip(study_vehicles(variant),
                                                          variant.vehicles)
             if tab.get("direction", 1) > 0]
    length = _need_length(deck_end, ahead) if ahead else 0.0
    if len(ahead) < len(variant.vehicles):    # opposing vehicles start beyond the deck exit
        sc = _smooth_scenario(variant, bridge, approach)
        length = max(length, sc.road_extent()[1] + half + ROAD_MARGIN)
    return length


def road_frame(study: Study, bridge: Any) -> tuple[float, float]:
    """``(x_start, length)`` of every generated road of the study, m: from
    ``-ROAD_LEAD`` to ``frame_approach + deck length + ROAD_RUN_OUT`` (the bridge and
    ``[road]`` only; see :data:`ROAD_LEAD`)."""
    return -ROAD_LEAD, ROAD_LEAD + frame_approach(study) + bridge.length + ROAD_RUN_OUT


def check_road_frame(study: Study, bridge: Any, sample: int | None = None) -> None:
    """Check that every run of ``study`` (each grid vehicle entry x lane; with
    ``[traffic]`` ``sample``'s platoon) fits in :func:`road_frame`.

    Raises
    ------
    StudyError
        Half a tyre patch longer than :data:`ROAD_LEAD`, or a road end beyond the frame
        (a platoon or an opposing vehicle's start more than :data:`ROAD_RUN_OUT` m past
        the deck end).
    """
    x0, length = road_frame(study, bridge)
    for v in variants(study, sample):
        half = _half_patch(v, bridge, sample)
        if half > ROAD_LEAD:
            raise StudyError(f"half the tyre patch ({half:g} m, [scenario] envelopment / "
                             f"tyre_patch) exceeds the road frame's lead of {ROAD_LEAD:g} m")
        end = road_length(v, bridge, sample) - half
        if end > x0 + length + 1e-9:
            raise StudyError(f"the runs need road up to x = {end:.4g} m, beyond the road "
                             f"frame's end {x0 + length:.4g} m (deck end + {ROAD_RUN_OUT:g} "
                             "m): a shorter platoon or opposing-vehicle start is needed")



# ----------------------------------------------------------------------------
# The plans of a cell
# ----------------------------------------------------------------------------
#: Plans kept per process (cells of the studies a worker runs; each a few passes).
PLAN_CACHE_SIZE = 64
_PLANS: dict[tuple[Any, ...], Any] = {}


def cell_key(study: Study, task: Task) -> tuple[Any, ...]:
    """The cell of ``task``: what its crossing shares with other tasks except the road.

    Returns
    -------
    tuple
        ``(speed index, backend index, *vehicle/lane/tyre indices, sample or None)``
        (:func:`vbi_backends.plan.batch_key`): the sample only with ``[traffic]``, whose
        vehicles are drawn per sample. Tasks with equal keys can run as one batch.
    """
    idx = tuple(task.index)
    return batch_key(idx[1], idx[3], idx[4:], task.sample if study.traffic else None)


def _study_id(study: Study) -> str:
    """A key of the study's tables and of the files they name (equal studies share
    their plans; an edited vehicle file is another study)."""
    try:
        files = sorted(study.file_digests().items())
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    return hashlib.sha256(repr((study, files)).encode()).hexdigest()


def _cached(key: tuple[Any, ...], build: Any) -> Any:
    return lru_lookup(_PLANS, key, build, nbytes=lambda _: 0, max_bytes=1,
                      max_items=PLAN_CACHE_SIZE)


@dataclass(frozen=True)
class RoadPlan:
    """The road every sample of one vehicle entry x lane of a study reads (every speed,
    backend and tyre model; with ``[traffic]`` of one sample's platoon).

    Attributes
    ----------
    study : Study
        The full study (its ``[road]``, seed and descriptions).
    bridge : Bridge
    paths : ndarray, shape (n_paths,)
        Lateral wheel paths, m, ascending (:func:`road_paths` of the entry).
    dx : float
        Profile step, m.
    length : float
        Length of a generated road, m (:func:`road_frame`, from ``x = -ROAD_LEAD``).
    half_width : float or None
        Half the widest tyre patch, m (``None`` without a generated description).
    frame_error : str or None
        Why the runs do not fit in the road frame (:func:`check_road_frame`), if so.
    measured_length, measured_half : float or None
        The road length (:func:`road_length`) and half the longest tyre patch of a
        measured description, m (``None`` without one).
    """

    study: Study
    bridge: Any
    paths: np.ndarray
    dx: float
    length: float
    half_width: float | None
    frame_error: str | None
    measured_length: float | None
    measured_half: float | None


def _build_road_plan(study: Study, task: Task, bridge: Any) -> RoadPlan:
    own = task_study(study, task, tyre=False)   # every tyre model reads this road
    s = task.sample
    half_width = frame_error = m_length = m_half = None
    if any(d not in builders.MEASURED_DESCRIPTIONS for d in study.descriptions):
        try:
            check_road_frame(own, bridge, s)
        except StudyError as exc:
            frame_error = str(exc)
        else:
            half_width = _half_patch_width(own, bridge, s)
    if any(d in builders.MEASURED_DESCRIPTIONS for d in study.descriptions):
        m_length, m_half = road_length(own, bridge, s), _half_patch(own, bridge, s)
    return RoadPlan(study, bridge, road_paths(own, s), float(study.road.get("dx", DEFAULT_DX)),
                    road_frame(study, bridge)[1], half_width, frame_error, m_length, m_half)


def road_plan(study: Study, task: Task, bridge: Any = None, *, study_id: str | None = None
              ) -> RoadPlan:
    """The :class:`RoadPlan` of ``task``'s vehicle entry and lane (with ``[traffic]``
    its sample) on ``bridge`` (default :func:`study_bridge`), built once per process
    (the plan holds the bridge, so its identity stays a valid key); ``study_id``: the
    study's key if already computed."""
    bridge = study_bridge(study) if bridge is None else bridge
    key = ("road", study_id or _study_id(study), id(bridge), task.vehicle, task.lane,
           task.sample if study.traffic else None)
    return _cached(key, lambda: _build_road_plan(study, task, bridge))


@dataclass(frozen=True)
class CellPlan:
    """The crossing of one study cell (:func:`cell_key`), shared by its samples.

    Attributes
    ----------
    bridge : Bridge
    approach : float
        Road coordinate of the deck start, m (:func:`study_approach`).
    passes : tuple of VehiclePass
        The cell's vehicles at its speed, moved forward by :func:`start_shift`.
    bumps : tuple of RoadFeature
    points : tuple of float
        Output points besides midspan (bridge coordinates, m).
    settings : dict
        The other ``Scenario`` keywords (``[scenario]`` with the cell's tyre model).
    """

    bridge: Any
    approach: float
    passes: tuple[Any, ...]
    bumps: tuple[Any, ...]
    points: tuple[Any, ...]
    settings: dict[str, Any]


def _build_cell_plan(study: Study, task: Task) -> CellPlan:
    bridge = study_bridge(study)
    approach = study_approach(study, task.sample)
    passes = _passes(task_study(study, task), task.speed,
                     start_shift(study, task.speed, task), approach + bridge.length)
    bumps = [builders.build_bump(b, f"bumps[{i}]") for i, b in enumerate(study.bumps)]
    points = [p for p in study.points if p != "midspan"]
    return CellPlan(bridge, approach, tuple(passes), tuple(bumps), tuple(points),
                    dict(task_study(study, task).scenario))


def cell_plan(study: Study, task: Task, *, study_id: str | None = None) -> CellPlan:
    """The :class:`CellPlan` of ``task``'s cell, built once per process and cell (its
    speed, vehicle entry, lane, tyre model; with ``[traffic]`` its sample);
    ``study_id``: the study's key if already computed."""
    key = ("cell", study_id or _study_id(study), task.speed, task.vehicle, task.lane, task.tyre,
           task.sample if study.traffic else None)
    return _cached(key, lambda: _build_cell_plan(study, task))


def plan_scenario(plan: CellPlan, road: Any, bridge: Any = None) -> Any:
    """The :class:`~vbi_backends.Scenario` of ``plan`` on ``road``; ``bridge`` replaces
    the plan's by one of the same deck length (e.g. a damaged copy)."""
    import vbi_backends as vbi

    bridge = plan.bridge if bridge is None else bridge
    return vbi.Scenario(bridge=bridge, passes=list(plan.passes), road=road,
                        bumps=list(plan.bumps), approach=plan.approach,
                        output_points=list(plan.points), **plan.settings)


@dataclass(frozen=True)
class Outputs:
    """What a task returns: ``[outputs]`` of the study (its quantities, DAF points,
    whether it keeps the time histories, and the imported elements whose forces it
    records)."""

    quantities: tuple[str, ...]
    points: tuple[Any, ...]
    time_histories: bool
    elements: tuple[Any, ...] = ()


@dataclass(frozen=True)
class TaskPlan:
    """One task from the plans of its cell: everything its run reads besides the study.

    Attributes
    ----------
    cell : CellPlan
    road : RoadPlan
    description : str
        The road description.
    seed : numpy.random.SeedSequence
        The sample's road seed.
    backend : str
    options : dict
        ``[backend_options.<backend>]``.
    outputs : Outputs
    """

    cell: CellPlan
    road: RoadPlan
    description: str
    seed: np.random.SeedSequence
    backend: str
    options: dict[str, Any]
    outputs: Outputs


def plan_task(study: Study, task: Task) -> TaskPlan:
    """The :class:`TaskPlan` of ``task`` (its cell's :func:`cell_plan` and
    :func:`road_plan`, built once per process, with the task's own road seed)."""
    sid, seed = _study_id(study), task.seed_sequence(study.seed)
    road = road_plan(study, task, study_bridge(study), study_id=sid)
    if road.frame_error is not None and task.description not in builders.MEASURED_DESCRIPTIONS:
        raise StudyError(road.frame_error)      # before the crossing, as the road is drawn
    return TaskPlan(cell_plan(study, task, study_id=sid), road, task.description, seed,
                    task.backend, dict(study.backend_options.get(task.backend, {})),
                    Outputs(tuple(study.quantities), tuple(study.points),
                            bool(study.time_histories), tuple(study.elements)))
