"""The vehicle-bridge simulation behind :func:`vbi_backends.study.simulate_task`.

A task ``(sample, speed, description, backend[, vehicle, lane, tyre])`` runs from
the plans of its cell (:mod:`vbi_backends.study.plan`, built once per process):
its road (:func:`road_for`: :func:`roadsurf.tracks` or the surface strip of the
study spectrum over the study's fixed road frame, one track per wheel path of the
task's own vehicles, seeded by the sample only, so one sample is one road for every
speed, backend and tyre model), its :class:`~vbi_backends.Scenario`
(:func:`scenario_for`), :func:`vbi_backends.simulate` (or
:func:`~vbi_backends.simulate_batch` for a cell, :func:`run_simulations`) and the
metrics measured on the deck (:func:`metrics_of`, :func:`metric_value`).
:func:`check_models` checks a study in the parent before anything runs. The recipe
step by step, the road frame and the pairing rules: docs/studies.md ("What one task
computes").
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

from roadsurf.lru import lru_lookup

from .. import builders
from .definition import (
    Study,
    StudyError,
    Task,
    fit_model,
    is_fit_description,
    road_psd,
)
from .plan import (
    DEFAULT_DX,
    ROAD_LEAD,
    RoadPlan,
    TaskPlan,
    _passes,
    cell_plan,
    check_road_frame,
    plan_scenario,
    plan_task,
    road_length,
    road_paths,
    road_plan,
    start_shift,
    study_approach,
    study_bridge,
    study_vehicles,
    task_study,
    variants,
)

__all__ = ["check_models", "fitted_coherence", "measured_road", "metric_value", "metrics_of",
           "plan_road", "road_for", "run_plans", "run_simulation", "run_simulations",
           "scenario_for", "task_output", "track_separations"]

#: Lateral spacing of the surface lines under a tyre patch ("surface" description), m.
SURFACE_DY = 0.05
#: Generated roads kept per process by :func:`road_for` (a study's samples x descriptions
#: of one cell, e.g. 30 x 4 = 120, fit: the speeds and backends of a sample reuse them).
ROAD_CACHE_SIZE = 256
#: ... and at most this many bytes of road elevations.
ROAD_CACHE_BYTES = 128 * 2**20
_ROADS: dict[tuple[Any, ...], Any] = {}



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
    under the wheel paths by :func:`builders.measured_lines` (the file's sampling;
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
    ``"surface"`` strip is the costliest: benchmarks/RESULTS.md, "2D surfaces"); their
    arrays are read-only.

    Raises
    ------
    StudyError
        The task's runs do not fit in the frame (:func:`check_road_frame`).
    """
    return plan_road(road_plan(study, task, bridge), task.description,
                     task.seed_sequence(study.seed))


def plan_road(plan: RoadPlan, description: str, seed: np.random.SeedSequence) -> Any:
    """The road of ``description`` drawn with ``seed`` for the vehicles of ``plan`` (the
    rule of :func:`road_for`, which calls it with the task's description and seed).

    Raises
    ------
    StudyError
        The runs do not fit in the road frame (:func:`check_road_frame`).
    """
    import roadsurf as rs

    study, paths, dx = plan.study, plan.paths, plan.dx
    if description in builders.MEASURED_DESCRIPTIONS:
        t = _measured_road_for(study, description, paths, plan.measured_length, dx, seed)
        return _shift(t, plan.measured_half)
    if plan.frame_error is not None:
        raise StudyError(plan.frame_error)
    half_width, half, length = plan.half_width, ROAD_LEAD, plan.length
    key = (json.dumps(study.road, sort_keys=True, default=str), study.base_dir,
           description, json.dumps(study.fit, sort_keys=True),
           tuple(np.round(paths, 12)), length, dx, half_width, half,
           seed.entropy, seed.spawn_key)

    def build() -> Any:
        psd = road_psd(study.road)
        if is_fit_description(description):
            coherence = fitted_coherence(psd, paths, fit_model(description, study.fit))
        else:
            coherence = builders.road_coherence(description, study.base_dir or None,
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
    """The study's measured pair and its statistics (:func:`builders.measured_road`).

    Raises
    ------
    StudyError
        No ``[road] measured`` key, or a file that cannot be read or analysed.
    """
    if "measured" not in study.road:
        raise StudyError("[road] measured is required by the 'measured' and 'measured-fit' "
                         "descriptions (a left/right pair: ERD, CSV, NPZ or JSON tracks)")
    path = builders.resolve_path(study.road["measured"], study.base_dir or None,
                                 "[road] measured")
    try:
        return builders.measured_road(path, study.road.get("measured_offsets"))
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def _measured_road_for(study: Study, description: str, paths: np.ndarray, length: float,
                       dx: float, seed: Any) -> Any:
    """The road of a measured description (see :func:`road_for`)."""
    import roadsurf as rs

    m = measured_road(study)
    if description == "measured":
        try:
            return builders.measured_lines(m.tracks, paths, length)
        except ValueError as exc:
            raise StudyError(str(exc)) from None
    return rs.tracks(m.psd, paths, length, dx, coherence=m.coherence, seed=seed)


def _scenario(study: Study, task: Task, road: Any) -> Any:
    return scenario_for(study, task, road)


def scenario_for(study: Study, task: Task, road: Any, bridge: Any = None) -> Any:
    """The :class:`~vbi_backends.Scenario` of ``task`` on ``road`` (:func:`road_for`).

    ``bridge`` replaces the study's bridge (default :func:`study_bridge`) by one of the
    same geometry, e.g. a damaged copy (:mod:`vbi_backends.damage`).
    """
    plan = cell_plan(study, task)
    if bridge is not None and bridge.length != plan.bridge.length:   # opposing starts move
        plan = dataclasses.replace(plan, passes=tuple(_passes(
            task_study(study, task), task.speed, start_shift(study, task.speed, task),
            plan.approach + bridge.length)))
    return plan_scenario(plan, road, bridge)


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
    on the deck (the extent rule of :data:`vbi_backends.builders.METRICS`).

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
                     f"vbi_backends.builders.METRICS; got {quantity!r}")


def metrics_of(study: Study, res: Any, scenario: Any = None) -> dict[str, float]:
    """Extract :attr:`Study.metric_names` from a :class:`vbi_backends.Result` (the DAFs
    at each output point, ``element_moment`` by
    :func:`~vbi_backends.section_forces.element_moment` of each element of
    ``[outputs] elements``, which needs the ``scenario`` that was run, the others by
    :func:`metric_value`); ``study`` may be its :class:`~vbi_backends.study.plan.Outputs`."""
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
    return run_plans([plan_task(study, task)], batch=False)[0]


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
    backend = {t.backend for t in tasks}
    if len(backend) != 1:
        raise ValueError(f"tasks of one cell must share the backend; got {sorted(backend)}")
    return run_plans([plan_task(study, t) for t in tasks])


def run_plans(plans: Sequence[TaskPlan], batch: bool = True) -> list[Any]:
    """Run the tasks of :class:`~vbi_backends.study.plan.TaskPlan` ``plans`` (one
    backend): each draws its road (:func:`plan_road`) and builds its scenario from its
    cell's plan; ``batch``: their crossings advanced together by
    :func:`vbi_backends.simulate_batch`, else each by :func:`vbi_backends.simulate`.
    Returns what :func:`run_simulation` returns for each, in order."""
    import vbi_backends as vbi
    from vbi_backends.backends.base import UnknownOptionWarning

    scs = [plan_scenario(p.cell, plan_road(p.road, p.description, p.seed)) for p in plans]
    backend, options = plans[0].backend, plans[0].options
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnknownOptionWarning)
        results = vbi.simulate_batch(scs, backend=backend, **options) if batch else \
            [vbi.simulate(sc, backend=backend, **options) for sc in scs]
    return [task_output(p.outputs, res, sc) for p, res, sc in zip(plans, results, scs)]


def task_output(study: Study, res: Any, scenario: Any = None) -> Any:
    """What a task returns for the :class:`vbi_backends.Result` ``res`` of ``scenario``:
    its metrics (:func:`metrics_of`), with the time histories if the study asks for
    them (and ``element_force@<tag>``, shape (nt, k), for ``[outputs] elements``;
    ``study`` may be its :class:`~vbi_backends.study.plan.Outputs`)."""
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

            check_elements(study_bridge(study), study.elements, "[outputs] elements")
        else:
            study_bridge(study)
        for b in study.backends:
            cls = vbi.get_backend(b)
            with warnings.catch_warnings():
                warnings.simplefilter("error", UnknownOptionWarning)
                try:
                    cls(**study.backend_options.get(b, {}))
                except UnknownOptionWarning as w:
                    raise StudyError(f"[backend_options.{b}]: {w}") from None
        for i, b in enumerate(study.bumps):
            builders.build_bump(b, f"bumps[{i}]")
        approach = study_approach(study)
        need = max(start + v.length if tab.get("direction", 1) > 0 else v.length
                   for var in variants(study)
                   for (v, _, start), tab in zip(study_vehicles(var), var.vehicles))
        if approach < need:
            raise StudyError(f"[road] approach must be >= start + vehicle length "
                             f"({need:g} m) so that every vehicle starts off the deck; "
                             f"got {approach:g}")
        if any(d not in builders.MEASURED_DESCRIPTIONS for d in study.descriptions):
            check_road_frame(study, study_bridge(study))
        n_extra = len(study.vehicle_axis) * len(study.lane_axis) * len(study.tyre_axis)
        # sample 0: every vehicle entry x lane x tyre
        for task in itertools.islice(study.iter_tasks(), n_extra):
            _scenario(study, task, None).time_step()
        if any(d in builders.MEASURED_DESCRIPTIONS for d in study.descriptions):
            bridge = study_bridge(study)
            paths = road_paths(study)
            try:
                builders.measured_lines(measured_road(study).tracks, paths,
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
