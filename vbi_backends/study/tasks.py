"""Task functions: what one cell of the study grid computes.

A task function is a top-level (picklable) callable
``task_fn(study, task, **options) -> {metric: float}`` (or ``(metrics,
histories)``); its result must depend only on the study definition and the
task, never on global state, so that any executor gives the same table.

* :func:`simulate_task` (the default): builds the bridge, the vehicle and the
  random road tracks of the task's sample and description, runs the task's
  backend and extracts the metrics.
* :func:`synthetic_task`: a cheap deterministic stand-in with the same metric
  names, for testing runners, executors and stores (failures, crashes, a run
  log) and for the runner benchmark.
"""

from __future__ import annotations

import math
import os
import time
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from .definition import Study, StudyError, Task

__all__ = ["simulate_cell", "simulate_task", "synthetic_task"]


# ----------------------------------------------------------------------------
# Synthetic task
# ----------------------------------------------------------------------------

def _effect(name: str, scale: float) -> float:
    """A fixed pseudo-random effect of a name in ``[-scale, scale]`` (order independent)."""
    return scale * (2.0 * (zlib.crc32(name.encode()) / 0xFFFFFFFF) - 1.0)


def synthetic_task(study: Study, task: Task, *, delay: float = 0.0, work: int = 0,
                   fail: Sequence[str] = (), fail_while: str | None = None,
                   crash: Sequence[str] = (), log: str | None = None,
                   histories: bool = False) -> Any:
    """Deterministic stand-in for a simulation (same metric names, no physics).

    The "road" of sample ``i`` is four standard normal numbers drawn from the
    task's seed (``task.seed_sequence(study.seed)``), shared by every speed,
    description and backend; each metric is a smooth function of them, of the
    speed and of fixed effects of the description and backend names.

    Parameters
    ----------
    study, task
        As for any task function.
    delay : float
        Sleep this long, s (I/O-like task).
    work : int
        Repeat a fixed CPU-bound numpy kernel this many times (CPU-like task).
    fail : sequence of str
        Task keys that raise :class:`RuntimeError` (a failing task).
    fail_while : str, optional
        Only fail the ``fail`` keys while this file exists (a transient failure
        that a rerun retries successfully).
    crash : sequence of str
        Task keys that kill their worker process (``os._exit``).
    log : str, optional
        Append ``"<key>\\n"`` to this file when the task finishes (a run counter
        that survives the runner being killed).
    histories : bool
        Also return a small time history ``{"t": (50,), "z": (50,)}``.

    Returns
    -------
    dict of str to float, or (dict, dict of arrays)
        One value per :attr:`Study.metric_names` (and the histories).
    """
    if task.key in crash:
        os._exit(13)
    if task.key in fail and (fail_while is None or os.path.exists(fail_while)):
        raise RuntimeError(f"synthetic failure of task {task.key}")
    if delay:
        time.sleep(float(delay))
    if work:
        a = np.arange(4096, dtype=float)
        for _ in range(int(work)):
            a = np.sort(np.sin(a))[::-1] * 4096.0
    z = np.random.default_rng(task.seed_sequence(study.seed)).standard_normal(4)
    v = task.speed
    de = _effect(task.description, 0.05)
    be = _effect(task.backend, 0.03)
    if task.tyre:               # a tyre model (``[grid] tyres``) is one more fixed effect
        be += _effect(task.tyre, 0.02)
    base = {
        "daf_deflection": 1.0 + 0.004 * v + 0.06 * z[0] + de + be + 0.02 * z[1] * de,
        "daf_moment": 1.0 + 0.003 * v + 0.05 * z[0] + 0.8 * de + be,
        "max_contact_force": 1.0e5 * (1.2 + 0.01 * v + 0.1 * abs(z[2]) + de),
        "dlc": 0.05 + 0.002 * v + 0.02 * abs(z[2] + de),
        "liftoff_count": float(max(0, math.floor(2 * z[3] + 10 * de + 0.05 * v))),
        "body_acc_rms": 0.3 + 0.02 * v * (1 + 0.2 * z[1]) + de,
        "body_acc_rms_wk": 0.2 + 0.015 * v * (1 + 0.2 * z[1]) + 0.7 * de,
    }
    out: dict[str, float] = {}
    for name in study.metric_names:
        q, _, point = name.partition("@")
        value = base[q]
        if point:
            value += 0.01 * math.sin(float(point.rstrip("m")))
        out[name] = float(value)
    if log:
        fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{task.key}\n".encode())
        finally:
            os.close(fd)
    if histories:
        t = np.linspace(0.0, 1.0, 50)
        return out, {"t": t, "z": z[0] * np.sin(2 * np.pi * task.speed * t)}
    return out


# ----------------------------------------------------------------------------
# The simulation task
# ----------------------------------------------------------------------------

def simulate_task(study: Study, task: Task) -> Any:
    """Simulate one crossing and return its metrics (the default task function).

    Steps: build the bridge (``[bridge]``) and the vehicle (``[vehicle]``);
    draw the wheel-track profiles of the task's description with
    :func:`roadsurf.tracks` seeded by ``task.seed_sequence(study.seed)`` (so
    sample ``i`` has the same road for every description, speed and backend);
    build the :class:`vbi_backends.Scenario` with the bumps; run
    :func:`vbi_backends.simulate` with the task's backend and its
    ``[backend_options]``; extract :attr:`Study.metric_names`.
    """
    from .simulation import run_simulation

    return run_simulation(study, task)


def _validate_simulation(study: Study) -> None:
    """:func:`check_models`, then the resources of the longest task (the slowest speed).

    Raises
    ------
    StudyError
        A model that cannot be built, or a task (its road or its crossing) that
        would need more memory than :func:`vbi_backends.resources.memory_limit`.
    """
    from ..resources import check_crossing, check_road
    from .plan import DEFAULT_DX, road_frame, road_length, road_paths, study_bridge
    from .simulation import _scenario, check_models

    check_models(study)
    slowest = Task((0, 0, 0, 0), 0, min(study.speeds), study.descriptions[0], study.backends[0])
    # the road of a sample covers the wheel paths of EVERY vehicle entry and lane offset
    paths = road_paths(study, 0 if study.traffic else None)
    try:
        br = study_bridge(study)
        length = max(road_frame(study, br)[1],      # generated roads: the frame
                     road_length(study, br, 0 if study.traffic else None))
        check_road(length, float(study.road.get("dx", DEFAULT_DX)), len(paths))
        check_crossing(_scenario(study, slowest, None))
    except ValueError as exc:
        raise StudyError(f"study {study.name!r} cannot run at {slowest.speed:g} m/s: "
                         f"{exc}") from None


def simulate_cell(study: Study, tasks: list[Task]) -> list[Any]:
    """The crossings of one study cell advanced together (the runner's ``run_cell``
    protocol, :func:`~vbi_backends.study.runner.execute_batch`): what
    :func:`simulate_task` returns for each task, in order, equal to it to round-off."""
    from .simulation import run_simulations

    return run_simulations(study, tasks)


#: Checked by :func:`~vbi_backends.study.run_study` in the parent before anything runs.
simulate_task.validate_study = _validate_simulation  # type: ignore[attr-defined]
#: The tasks of a cell in one call (:func:`simulate_cell`).
simulate_task.run_cell = simulate_cell  # type: ignore[attr-defined]
