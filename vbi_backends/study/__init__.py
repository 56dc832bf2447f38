"""Model-fidelity comparison studies: paired Monte Carlo, resumable, local or on Dask.

A study compares road surface descriptions (identical / independent /
isotropic-coherent / full 2D surface) and interaction backends (coupled-fem /
modal / planar / vertical) on the same random roads: its grid is
``samples x speeds x descriptions x backends``, and sample ``i`` uses the road
drawn from ``SeedSequence(seed, spawn_key=(i,))`` in every cell, so the
differences are paired.

>>> from vbi_backends.study import load_study, run_study        # doctest: +SKIP
>>> run = run_study(load_study("study.toml"), "results/", workers=2)  # doctest: +SKIP

Modules: :mod:`.definition` (TOML file, validation, tasks, seeds),
:mod:`.runner` (:func:`run_study` on any ``concurrent.futures.Executor``), :mod:`.pool`
(the default local process pool), :mod:`.progress` (progress bar), :mod:`.identity` (the
code identity a store records),
:mod:`.store` (SQLite store with resume), :mod:`.summary` (tables, paired
confidence intervals), :mod:`.report` (CSV, Markdown, figures),
:mod:`.tasks` (task functions). See ``docs/studies.md``.
"""

from __future__ import annotations

from ..builders import DESCRIPTIONS, METRICS
from .definition import (
    Study,
    StudyError,
    Task,
    demo_study_path,
    load_study,
)
from .progress import Progress
from .runner import StudyRun, execute_batch, execute_task, run_study
from .store import StudyStore, TaskOutcome, read_failures
from .summary import (
    PairedDifference,
    metrics_table,
    paired_difference,
    read_metrics,
    summarize,
)
from .tasks import simulate_task, synthetic_task

__all__ = [
    "DESCRIPTIONS",
    "METRICS",
    "PairedDifference",
    "Progress",
    "Study",
    "StudyError",
    "StudyRun",
    "StudyStore",
    "Task",
    "TaskOutcome",
    "demo_study_path",
    "execute_batch",
    "execute_task",
    "load_study",
    "metrics_table",
    "paired_difference",
    "read_failures",
    "read_metrics",
    "run_study",
    "simulate_task",
    "summarize",
    "synthetic_task",
]
