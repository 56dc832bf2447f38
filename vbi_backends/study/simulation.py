"""The vehicle-bridge simulation behind :func:`vbi_backends.study.simulate_task`.

For a task ``(sample, speed, description, backend)``:

1. the bridge is built by ``vbi_backends.bridges.<type>(**[bridge])`` and each
   vehicle by ``vbi_backends.vehicles.<type>(**table)`` (``lane_offset`` and
   ``start`` removed); both are cached per worker process (they do not depend
   on the task);
2. the road (:func:`road_for`): :func:`roadsurf.tracks` of the study spectrum, one
   track per distinct lateral wheel path of the task's own FULL vehicles (where
   their wheels read the road, ``lane_offset + y``, ascending), over the fixed
   :func:`road_frame` (from ``x = -ROAD_LEAD`` to :data:`ROAD_RUN_OUT` past the deck
   end, the deck at :func:`frame_approach`) with step ``dx``, ``coherence =
   description`` and ``seed = SeedSequence(study_seed, spawn_key=(sample,))``. The
   frame and the paths do not depend on the speed, the backend or the other grid
   vehicles and lanes, so one sample is one road for every speed and backend, and
   unchanged by unrelated inputs; reduced (planar, vertical) vehicles read
   the average of the tracks under the wheels they replace (the framework's
   rule). Track 0 is bit-identical across descriptions (:mod:`roadsurf.tracks`
   pairing contract), and ``"surface"`` is paired with ``"isotropic"``: at point
   contact both are the same lines; with a tyre patch of width ``W``
   (``[scenario] tyre_patch`` or ``[grid] tyres``: the widest of them)
   ``"surface"`` is :func:`roadsurf.surface_strip` (lines every :data:`SURFACE_DY`
   across each patch, the wheel-path rows equal to the isotropic tracks), read across
   the patch from its lines, while the line-based descriptions read the width through
   the exact lateral transfer of the pavement (:mod:`vbi_backends.patch`): the same
   tyre model on every description. ``"fit"`` / ``"fit:<model>"`` are tracks with
   :func:`fitted_coherence` from the same noise as ``"isotropic"``. Every tyre model of
   ``[grid] tyres`` reads the same road (the margins of the widest patch);
   ``approach``: ``[road] approach`` if given, else :data:`APPROACH_BOUND` (checked
   against the Scenario's run-in rule at the study's TOP speed,
   :func:`study_approach`), the same for every task;
3. :class:`vbi_backends.Scenario` with one :class:`~vbi_backends.VehiclePass`
   per vehicle (all at the task's speed; with the default approach every start
   moves forward by :func:`start_shift` so that each speed keeps its own run-in
   ``speed * t_settle``), the bumps, ``approach``, the output points and the
   ``[scenario]`` settings, run by
   ``vbi_backends.simulate(scenario, backend, **[backend_options.<backend>])``;
4. the metrics (see :data:`~vbi_backends.study.definition.METRICS`), every one
   measured while the vehicle is on the deck (:func:`metric_value`; no metric includes
   the rigid approach): ``daf_deflection``/``daf_moment`` from :meth:`Result.daf` at
   each output point, ``max_contact_force`` the largest TYRE force over each tyre's
   on-deck samples (N, per physical tyre on every backend: :meth:`Result.tyre_forces`,
   a lumped planar / vertical wheel's force split among the tyres it replaces by their
   stiffness shares, so 3D and reduced models compare like with like), ``dlc`` the
   largest wheel DLC on the deck (the same per tyre or per lumped wheel: the split is
   a constant factor), ``liftoff_count`` the TYRE lift-off events on the deck
   (:meth:`Result.tyre_liftoff` with ``window="deck"``: a lumped wheel lifts all its
   tyres), and the raw and ``Wk``-weighted body acceleration RMS and the body roll and
   pitch acceleration RMS of the FIRST vehicle while any of its wheels is on the deck
   (NaN for a rotation the model lacks).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import registry
from ..registry import wheel_paths
from ..resources import lru_lookup
from ..scenario import run_in_approach
from .definition import (
    PLACEMENT_KEYS,
    Study,
    StudyError,
    Task,
    fit_model,
    is_fit_description,
    road_psd,
)

__all__ = ["build_bridge", "build_vehicle", "build_vehicles", "check_models",
           "check_road_frame", "fitted_coherence", "frame_approach", "measured_road",
           "metric_value", "metrics_of", "road_for", "road_frame", "road_length",
           "run_simulation", "run_simulations", "scenario_for", "start_shift",
           "study_approach", "task_output", "track_separations", "wheel_paths"]

#: Road length beyond the front axle's last position, m (constant: pairing).
ROAD_MARGIN = registry.ROAD_MARGIN
DEFAULT_DX = 0.05
#: The frame of every generated road (descriptions other than the measured ones): it
#: starts :data:`ROAD_LEAD` m before the road origin (room for half a tyre patch behind
#: the rearmost wheel at ``x = 0``), the deck starts at :func:`frame_approach` (``[road]
#: approach``, default :data:`APPROACH_BOUND`) and the road ends :data:`ROAD_RUN_OUT` m
#: beyond the deck end. It depends on the bridge and ``[road]`` only, so a sample's road
#: is the same whatever the vehicles, lanes and speeds (:func:`road_for`); a run that
#: needs more is refused (:func:`check_road_frame`).
ROAD_LEAD = 1.0
#: Default road coordinate of the deck start, m: above the run-in of every library
#: vehicle at 40 m/s (``flm4_lorry3``: 322 m).
APPROACH_BOUND = 400.0
#: Road beyond the deck end, m: a vehicle's length plus :data:`ROAD_MARGIN`, or an
#: opposing vehicle's start and run-in, or a platoon, must fit.
ROAD_RUN_OUT = 400.0
#: Lateral spacing of the surface lines under a tyre patch ("surface" description), m.
SURFACE_DY = 0.05
#: Generated roads kept per process by :func:`road_for` (a study's samples x descriptions
#: of one cell, e.g. 30 x 4 = 120, fit: the speeds and backends of a sample reuse them).
ROAD_CACHE_SIZE = 256
#: ... and at most this many bytes of road elevations.
ROAD_CACHE_BYTES = 128 * 2**20
_ROADS: dict[tuple[Any, ...], Any] = {}


@functools.lru_cache(maxsize=8)
def _bridge_cached(spec: str, base_dir: str) -> Any:
    import vbi_backends as vbi

    try:
        br = registry.build_bridge(json.loads(spec)["table"], base_dir or None, "[bridge]")
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    if not isinstance(br, vbi.bridges.Bridge):
        raise StudyError(f"[bridge] type {json.loads(spec)['table']['type']!r} does not "
                         "build a Bridge")
    return br


def build_bridge(study: Study) -> Any:
    """The study's bridge (cached per process; do not modify it)."""
    return _bridge_cached(_key(study.bridge, study.base_dir), study.base_dir)


def _key(table: dict[str, Any], base_dir: str) -> str:
    try:
        return registry.table_digest(table, base_dir or None)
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
        veh = registry.build_vehicle(d, base_dir or None, label)
        return veh if weight is None else scale_vehicle(veh, float(weight))
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def build_vehicles(study: Study) -> list[tuple[Any, float, float]]:
    """The study's vehicles as ``(vehicle, lane_offset, start)`` (m), cached per process."""
    out = []
    for i, tab in enumerate(study.vehicles):
        label = "[vehicle]" if len(study.vehicles) == 1 else f"vehicles[{i}]"
        veh = _vehicle_cached(_key(tab, study.base_dir), label, study.base_dir)
        out.append((veh, float(tab.get("lane_offset", 0.0)), float(tab.get("start", 0.0))))
    return out


def build_vehicle(study: Study) -> tuple[Any, float]:
    """The first vehicle of the study and its lane offset (m)."""
    veh, lane, _ = build_vehicles(study)[0]
    return veh, lane


def _passes(study: Study, speed: float, shift: float, deck_end: float) -> list[Any]:
    """The study's :class:`~vbi_backends.VehiclePass` list at ``speed`` (m/s).

    A +x vehicle's rearmost wheel starts at ``start + shift`` (m); an opposing one
    (``direction = -1``) at ``deck_end + length + start + speed * t_settle`` (its own
    run-in beyond the deck exit, :meth:`Vehicle.settling_time`); ``speed_profile`` starts
    at ``speed`` (:func:`registry.build_speed_profile`).
    """
    import vbi_backends as vbi
    from vbi_backends.scenario import RUN_IN_TOLERANCE

    out = []
    for i, (tab, (veh, lane, start)) in enumerate(zip(study.vehicles, build_vehicles(study))):
        label = "[vehicle]" if len(study.vehicles) == 1 else f"vehicles[{i}]"
        direction = int(tab.get("direction", 1))
        if direction > 0:
            x0 = start + shift
        else:
            ts = veh.settling_time(RUN_IN_TOLERANCE)
            x0 = deck_end + veh.length + start + (speed * ts if math.isfinite(ts) else 0.0)
        prof = None
        if "speed_profile" in tab:
            prof = registry.build_speed_profile(tab["speed_profile"], f"{label} speed_profile",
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
    """The Scenario's run-in rule (:func:`vbi_backends.scenario.run_in_approach`, m)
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
        lengths = [registry.build_vehicle(vehicle_table(d.vehicle), base_dir or None,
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
    opposing = [v.length for (v, _, _), tab in zip(build_vehicles(study), study.vehicles)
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
    vehicle of every grid entry and lane offset (:func:`registry.wheel_paths`; with
    ``[traffic]``: of ``sample``'s platoon)."""
    return np.unique(np.concatenate([wheel_paths(v, lane) for var in variants(study, sample)
                                     for v, lane, _ in build_vehicles(var)]))


def road_length(study: Study, bridge: Any, sample: int | None = None) -> float:
    """Length of road the study's runs need, m (independent of the speed and the backend;
    the generated roads are longer: :func:`road_frame`; a measured road is this long).

    The run ends when the rearmost wheel of the last vehicle leaves the deck; all
    vehicles have the task's speed, so the front axle of vehicle ``i`` is then at
    ``deck_end + start_i + length_i - min(start)`` (:func:`registry.road_length`); with
    a tyre patch of length ``L``, plus ``L/2`` at each end (the road then starts at
    ``x = -L/2``, :func:`road_for`).
    """
    a = study_approach(study, sample)
    half = _half_patch(study, bridge, sample)
    return max(_length_one(v, bridge, a, half) for v in variants(study, sample)) + 2 * half


def _length_one(variant: Study, bridge: Any, approach: float, half: float) -> float:
    """:func:`road_length` of one vehicle entry x lane, without the patch margins."""
    deck_end = approach + bridge.length
    ahead = [(v.length, s, 1.0) for (v, _, s), tab in zip(build_vehicles(variant),
                                                          variant.vehicles)
             if tab.get("direction", 1) > 0]
    length = registry.road_length(deck_end, ahead) if ahead else 0.0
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


def road_for(study: Study, task: Task, bridge: Any) -> Any:
    """The random wheel tracks of ``task`` (its sample, description and own vehicles).

    Rule (pairing): a generated road is :func:`roadsurf.tracks` (or the surface strip)
    over the fixed :func:`road_frame` (``x`` from ``-ROAD_LEAD``, the deck at
    :func:`frame_approach`), for the wheel paths of the task's OWN vehicles
    (:func:`task_study`: its grid vehicle entry at its lane; with ``[traffic]``: its
    sample's platoon), with the task's seed. Nothing else enters it, so the road under
    a vehicle is bit-identical whatever the other grid vehicles, lanes, speeds or
    backends are. Vehicle entries with the same wheel paths read the same road; across
    lanes and track widths the roads share their random numbers (track 0, the
    rightmost path, is the same profile; the others are drawn from the same noises),
    a common-random-numbers pairing.

    The measured descriptions (``[road] measured``, :func:`measured_road`):
    ``"measured"`` is the file itself, the same road for every sample, its lines
    under the wheel paths by :func:`registry.measured_lines` (the file's sampling;
    its first sample at the road's start, ``x = -L/2`` for a tyre patch of length
    ``L``; cut at :func:`road_length` and detrended over it); ``"measured-fit"`` is
    :func:`roadsurf.tracks` of the measured spectrum (a
    :class:`roadsurf.TabulatedPSD`) with the fitted coherence over that length,
    seeded like the other descriptions and reproducible, but NOT paired with them: the
    FFT grid of :func:`roadsurf.tracks` depends on the spectrum's band (its padding on
    ``n_min``, its kept bins on the band), so the same seed maps to other bins and
    a twin sample is statistically independent of the ISO roads of that sample
    (its differences to them have unpaired confidence intervals). Twin samples
    of one study are paired across speeds and backends, as every description.

    The generated roads are cached per process (the last :data:`ROAD_CACHE_SIZE`, up to
    :data:`ROAD_CACHE_BYTES`; :func:`~vbi_backends.resources.lru_lookup`), by every input
    of the generation (the ``[road]`` table, description, paths, length, dx, patch,
    seed), since every speed and backend of a sample needs the same road (a 2D
    ``"surface"`` strip takes ~0.3 s); their arrays are read-only.

    Raises
    ------
    StudyError
        The task's runs do not fit in the frame (:func:`check_road_frame`).
    """
    import roadsurf as rs

    own = task_study(study, task, tyre=False)   # every tyre model reads this road
    paths = road_paths(own, task.sample)
    dx = float(study.road.get("dx", DEFAULT_DX))
    seed = task.seed_sequence(study.seed)
    if task.description in registry.MEASURED_DESCRIPTIONS:
        t = _measured_road_for(study, task.description, paths,
                               road_length(own, bridge, task.sample), dx, seed)
        return _shift(t, _half_patch(own, bridge, task.sample))
    check_road_frame(own, bridge, task.sample)
    half_width = _half_patch_width(own, bridge, task.sample)
    half, length = ROAD_LEAD, road_frame(study, bridge)[1]
    key = (json.dumps(study.road, sort_keys=True, default=str), study.base_dir,
           task.description, json.dumps(study.fit, sort_keys=True),
           tuple(np.round(paths, 12)), length, dx, half_width, half,
           seed.entropy, seed.spawn_key)

    def build() -> Any:
        psd = road_psd(study.road)
        if is_fit_description(task.description):
            coherence = fitted_coherence(psd, paths, fit_model(task.description, study.fit))
        else:
            coherence = registry.road_coherence(task.description, study.base_dir or None,
                                                "[grid] descriptions")
        if coherence == "surface" and half_width > 0:
            # the 2D surface under the tyre patches: lines across each patch's width,
            # the wheel-path rows bit-identical to the "isotropic" tracks (paired)
            t = rs.surface_strip(psd, paths, length, dx, half_width=half_width,
                                 dy=min(SURFACE_DY, half_width), seed=seed)
        else:
            t = rs.tracks(psd, paths, length, dx, coherence=coherence, seed=seed)
        road = _shift(t, half)
        for arr in (road.x, road.y, road.z):
            arr.setflags(write=False)   # shared by the tasks that hit the cache
        return road

    return lru_lookup(_ROADS, key, build, nbytes=lambda r: r.z.nbytes,
                      max_bytes=ROAD_CACHE_BYTES, max_items=ROAD_CACHE_SIZE)


def track_separations(paths: Any) -> tuple[float, ...]:
    """The distinct lateral separations ``|y_i - y_j|`` (m, ascending, rounded to 1e-12)
    of the wheel paths ``paths``."""
    y = np.asarray(paths, dtype=float)
    b = np.abs(y[:, None] - y[None, :])[np.triu_indices(y.size, 1)]
    return tuple(float(v) for v in np.unique(np.round(b, 12)))


def fitted_coherence(psd: Any, paths: Any, model: str) -> Any:
    """The ``coherence=`` of the ``fit`` description: :func:`roadsurf.fit_coherence` of
    ``psd``'s isotropic coherence at the separations of ``paths`` (:func:`track_separations`)
    with the closed-form ``model`` (a :class:`roadsurf.CoherenceFit`; cached per process);
    ``"isotropic"`` for a single path (no separation: every coherence gives that line)."""
    b = track_separations(paths)
    return _fit_cached(psd, b, model) if b else "isotropic"


@functools.lru_cache(maxsize=16)
def _fit_cached(psd: Any, b: tuple[float, ...], model: str) -> Any:
    import roadsurf as rs

    try:
        return rs.fit_coherence(psd, b=list(b), model=model)
    except ValueError as exc:
        raise StudyError(f"[grid] descriptions 'fit' ({model}): {exc}") from None


def _shift(t: Any, half: float) -> Any:
    """Tracks ``t`` moved back by ``half`` (m) so that a tyre patch fits at the start."""
    import roadsurf as rs

    if half == 0:
        return t
    return rs.Tracks(x=t.x - half, y=t.y, z=t.z, psd=t.psd, coherence=t.coherence,
                     seed=t.seed, meta=t.meta)


def measured_road(study: Study) -> Any:
    """The study's measured pair and its statistics (:func:`registry.measured_road`).

    Raises
    ------
    StudyError
        No ``[road] measured`` key, or a file that cannot be read or analysed.
    """
    if "measured" not in study.road:
        raise StudyError("[road] measured is required by the 'measured' and 'measured-fit' "
                         "descriptions (a left/right pair: ERD, CSV, NPZ or JSON tracks)")
    path = registry.resolve_path(study.road["measured"], study.base_dir or None,
                                 "[road] measured")
    try:
        return registry.measured_road(path, study.road.get("measured_offsets"))
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def _measured_road_for(study: Study, description: str, paths: np.ndarray, length: float,
                       dx: float, seed: Any) -> Any:
    """The road of a measured description (see :func:`road_for`)."""
    import roadsurf as rs

    m = measured_road(study)
    if description == "measured":
        try:
            return registry.measured_lines(m.tracks, paths, length)
        except ValueError as exc:
            raise StudyError(str(exc)) from None
    return rs.tracks(m.psd, paths, length, dx, coherence=m.coherence, seed=seed)


def _scenario(study: Study, task: Task, road: Any) -> Any:
    return scenario_for(study, task, road)


def scenario_for(study: Study, task: Task, road: Any, bridge: Any = None) -> Any:
    """The :class:`~vbi_backends.Scenario` of ``task`` on ``road`` (:func:`road_for`).

    ``bridge`` replaces the study's bridge (default :func:`build_bridge`) by one of the
    same geometry, e.g. a damaged copy (:mod:`vbi_backends.damage`).
    """
    import vbi_backends as vbi

    bridge = build_bridge(study) if bridge is None else bridge
    approach = study_approach(study, task.sample)
    passes = _passes(task_study(study, task), task.speed,
                     start_shift(study, task.speed, task), approach + bridge.length)
    bumps = [registry.build_bump(b, f"bumps[{i}]") for i, b in enumerate(study.bumps)]
    points = [p for p in study.points if p != "midspan"]
    return vbi.Scenario(bridge=bridge, passes=passes, road=road, bumps=bumps,
                        approach=approach, output_points=points,
                        **task_study(study, task).scenario)


def _simulate(study: Study, task: Task, road: Any, sc: Any = None) -> Any:
    import vbi_backends as vbi
    from vbi_backends.backends.base import UnknownOptionWarning

    sc = _scenario(study, task, road) if sc is None else sc
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnknownOptionWarning)
        return vbi.simulate(sc, backend=task.backend,
                            **study.backend_options.get(task.backend, {}))


#: The body DOF of each body-acceleration metric (:meth:`Result.body_acceleration_rms`).
_BODY_METRICS = {"body_acc_rms": "bounce", "body_acc_rms_wk": "bounce",
                 "body_roll_acc_rms": "roll", "body_pitch_acc_rms": "pitch"}


def metric_value(res: Any, quantity: str) -> float:
    """One point-independent study metric of a :class:`vbi_backends.Result`, measured
    on the deck (the extent rule of :data:`vbi_backends.registry.METRICS`).

    Parameters
    ----------
    res : Result
    quantity : str
        ``"max_contact_force"`` (N, :meth:`Result.max_tyre_force` over each tyre's
        on-deck samples), ``"dlc"`` (the largest wheel DLC, :meth:`Result.dlc`, on the
        deck), ``"liftoff_count"`` (tyre lift-off events on the deck,
        :meth:`Result.tyre_liftoff`), or a body metric of the FIRST vehicle while any of
        its wheels is on the deck (:meth:`Result.body_acceleration_rms`): ``body_acc_rms``,
        ``body_acc_rms_wk`` (m/s^2), ``body_roll_acc_rms``, ``body_pitch_acc_rms``
        (rad/s^2).

    Returns
    -------
    float
        NaN where the metric does not exist: no body (a moving force), no such rotation
        (roll on planar / vertical, pitch on vertical), never on the deck.
    """
    if quantity == "max_contact_force":
        return res.max_tyre_force(window="deck")
    if quantity == "dlc":
        d = res.dlc()
        return float(np.nanmax(d)) if np.any(np.isfinite(d)) else math.nan
    if quantity == "liftoff_count":
        return float(res.tyre_liftoff(window="deck").total)
    if quantity in _BODY_METRICS:
        if int(res.comfort_dofs[0]) < 0:
            return math.nan                  # a moving force has no body
        return res.body_acceleration_rms(weighted=quantity == "body_acc_rms_wk",
                                         window="deck", dof=_BODY_METRICS[quantity])
    raise ValueError(f"quantity must be a point-independent metric of "
                     f"vbi_backends.registry.METRICS; got {quantity!r}")


def metrics_of(study: Study, res: Any, scenario: Any = None) -> dict[str, float]:
    """Extract :attr:`Study.metric_names` from a :class:`vbi_backends.Result` (the DAFs
    at each output point, ``element_moment`` by
    :func:`~vbi_backends.section_forces.element_moment` of each element of
    ``[outputs] elements``, which needs the ``scenario`` that was run, the others by
    :func:`metric_value`)."""
    from vbi_backends.section_forces import element_moment

    out: dict[str, float] = {}
    has_moment = res.moment is not None and len(res.moment_x) > 0
    for q in study.quantities:
        if q == "element_moment":
            for tag in study.elements:
                out[f"{q}@{tag}"] = element_moment(res, scenario, tag)
        elif q in ("daf_deflection", "daf_moment"):
            for p in study.points:
                name = q if p == "midspan" else f"{q}@{float(p):g}m"
                point = None if p == "midspan" else float(p)
                if q == "daf_moment" and not has_moment:
                    out[name] = math.nan
                else:
                    out[name] = res.daf("deflection" if q == "daf_deflection" else "moment",
                                        point)
        else:
            out[q] = metric_value(res, q)
    return out


def run_simulation(study: Study, task: Task) -> Any:
    """Simulate ``task`` and return its metrics (and time histories if asked for)."""
    road = road_for(study, task, build_bridge(study))
    sc = _scenario(study, task, road)
    return task_output(study, _simulate(study, task, road, sc), sc)


def run_simulations(study: Study, tasks: Sequence[Task]) -> list[Any]:
    """:func:`run_simulation` for the tasks of one study cell, their crossings advanced
    together by :func:`vbi_backends.simulate_batch` (one factorisation, block right-hand
    sides; equal to one-at-a-time runs to round-off; each crossing checked against the
    memory limit first).

    Parameters
    ----------
    study : Study
    tasks : sequence of Task
        Tasks of one cell (:func:`~vbi_backends.study.runner.cell_key`: same speed,
        backend, vehicle and lane; other samples and descriptions).

    Returns
    -------
    list
        What :func:`run_simulation` returns for each task, in order.

    Raises
    ------
    ValueError
        Tasks with different backends, or crossings that differ in more than their road.
    """
    import vbi_backends as vbi
    from vbi_backends.backends.base import UnknownOptionWarning

    backend = {t.backend for t in tasks}
    if len(backend) != 1:
        raise ValueError(f"tasks of one cell must share the backend; got {sorted(backend)}")
    bridge = build_bridge(study)
    scs = [_scenario(study, t, road_for(study, t, bridge)) for t in tasks]
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnknownOptionWarning)
        results = vbi.simulate_batch(scs, backend=tasks[0].backend,
                                     **study.backend_options.get(tasks[0].backend, {}))
    return [task_output(study, res, sc) for res, sc in zip(results, scs)]


def task_output(study: Study, res: Any, scenario: Any = None) -> Any:
    """What a task returns for the :class:`vbi_backends.Result` ``res`` of ``scenario``:
    its metrics (:func:`metrics_of`), with the time histories if the study asks for
    them (and ``element_force@<tag>``, shape (nt, k), for ``[outputs] elements``)."""
    metrics = metrics_of(study, res, scenario)
    if not study.time_histories:
        return metrics
    hist = {"t": res.t, "contact_force": res.contact_force, "in_contact": res.in_contact,
            "output_x": res.output_x, "displacement": res.displacement,
            "static_displacement": res.static_displacement,
            "vehicle_acceleration": res.vehicle_acceleration}
    if res.moment is not None:
        hist.update(moment_x=res.moment_x, moment=res.moment, static_moment=res.static_moment)
    for tag in study.elements:
        hist[f"element_force@{tag}"] = res.element_forces(tag, scenario)
    return metrics, hist


def check_models(study: Study) -> None:
    """Check, in the parent and before anything is written, that the study can run.

    Builds the bridge and the vehicle, instantiates every backend with its
    options (an unknown option is an error here, not a warning), and builds
    the scenario of the first task on a smooth road (lane offset on the deck,
    approach, output points, time step), checks that the runs fit in the road frame
    (:func:`check_road_frame`); with a measured description, analyses
    the measured pair and checks that its lines cover the wheel paths and the
    road length.

    Raises
    ------
    StudyError
    """
    import vbi_backends as vbi
    from vbi_backends.backends.base import UnknownOptionWarning

    try:
        if study.elements:
            from vbi_backends.section_forces import check_elements

            check_elements(build_bridge(study), study.elements, "[outputs] elements")
        else:
            build_bridge(study)
        for b in study.backends:
            cls = vbi.get_backend(b)
            with warnings.catch_warnings():
                warnings.simplefilter("error", UnknownOptionWarning)
                try:
                    cls(**study.backend_options.get(b, {}))
                except UnknownOptionWarning as w:
                    raise StudyError(f"[backend_options.{b}]: {w}") from None
        for i, b in enumerate(study.bumps):
            registry.build_bump(b, f"bumps[{i}]")
        approach = study_approach(study)
        need = max(start + v.length if tab.get("direction", 1) > 0 else v.length
                   for var in variants(study)
                   for (v, _, start), tab in zip(build_vehicles(var), var.vehicles))
        if approach < need:
            raise StudyError(f"[road] approach must be >= start + vehicle length "
                             f"({need:g} m) so that every vehicle starts off the deck; "
                             f"got {approach:g}")
        if any(d not in registry.MEASURED_DESCRIPTIONS for d in study.descriptions):
            check_road_frame(study, build_bridge(study))
        n_extra = len(study.vehicle_axis) * len(study.lane_axis) * len(study.tyre_axis)
        # sample 0: every vehicle entry x lane x tyre
        for task in itertools.islice(study.iter_tasks(), n_extra):
            _scenario(study, task, None).time_step()
        if any(d in registry.MEASURED_DESCRIPTIONS for d in study.descriptions):
            bridge = build_bridge(study)
            paths = road_paths(study)
            try:
                registry.measured_lines(measured_road(study).tracks, paths,
                                        road_length(study, bridge))
            except ValueError as exc:
                raise StudyError(str(exc)) from None
        dx = float(study.road.get("dx", DEFAULT_DX))
        if "measured-fit" in study.descriptions:
            n_top = measured_road(study).psd.band[1]
            if dx > 1.0 / (2.0 * n_top):
                raise StudyError(f"[road] dx must be <= 1/(2 n_max) = {1 / (2 * n_top):.4g} m "
                                 f"(Nyquist of the measured band, for 'measured-fit'); "
                                 f"got {dx:g}")
        n_max = road_psd(study.road).band[1]
        if dx > 1.0 / (2.0 * n_max):
            raise StudyError(f"[road] dx must be <= 1/(2 n_max) = {1 / (2 * n_max):.4g} m "
                             f"(Nyquist of the road band); got {dx:g}")
    except StudyError:
        raise
    except (ValueError, TypeError) as exc:
        raise StudyError(f"study {study.name!r} cannot run: {exc}") from None
