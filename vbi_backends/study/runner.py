"""Run a study on any :class:`concurrent.futures.Executor`, resumably.

:func:`run_study` submits the missing tasks of a study to an executor (a local
process pool by default, or the executor of a ``dask.distributed`` client),
keeps a bounded number of tasks in flight, and commits every returned task to
the SQLite store at once, from this (the parent) process. A killed run loses
nothing that was committed; running it again computes only the missing and the
failed tasks. Results depend only on the study and the task key, never on the
executor, the number of workers or the completion order; the output tables
are written from the store in grid order.

Workers run :func:`execute_task`, a top-level (picklable) function that calls
the task function and turns any exception into a ``"failed"``
:class:`~vbi_backends.study.store.TaskOutcome` (error and traceback), so a
failing task never stops the others.

The local pool is in :mod:`.pool`, the progress bar in :mod:`.progress` and the code
identity a store records in :mod:`.identity`.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import os
import socket
import sqlite3
import time
import traceback
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from roadsurf.checks import format_bytes

from . import plan
from .definition import Study, StudyError, Task, load_study
from .identity import TaskFn, code_identity, task_identity
from .pool import ExternalExecutor, LocalPool, default_workers, kill_pool, pool_plan
from .progress import FailureLog, Progress
from .store import StudyStore, TaskOutcome

__all__ = [
    "CELL_BATCH",
    "Progress",
    "StudyRun",
    "cell_function",
    "cell_key",
    "check_grid_size",
    "code_identity",
    "default_workers",
    "execute_batch",
    "execute_task",
    "prepare_task",
    "run_study",
    "task_identity",
]


#: Stop the study after this many consecutive isolated tasks killed their worker.
_MAX_CRASHES_IN_A_ROW = 3


def execute_task(task_fn: TaskFn, study: Study, task: Task) -> TaskOutcome:
    """Run one task in a worker and package its outcome.

    Parameters
    ----------
    task_fn : callable
        ``task_fn(study, task)`` returning a mapping ``{metric: float}`` or a
        pair ``(metrics, histories)`` with ``histories`` a mapping of arrays.
    study : Study
    task : Task

    Returns
    -------
    TaskOutcome
        ``status="ok"`` with the metrics, or ``status="failed"`` with
        ``"Type: message"`` and the traceback if ``task_fn`` raised an
        :class:`Exception` (``KeyboardInterrupt``/``SystemExit`` propagate).
    """
    worker = f"{socket.gethostname()}:{os.getpid()}"
    t0 = time.perf_counter()
    try:
        out = task_fn(study, task)
        histories = None
        if isinstance(out, tuple) and len(out) == 2:
            out, histories = out
        if not isinstance(out, Mapping):
            raise TypeError(f"task function must return a mapping of metrics; got "
                            f"{type(out).__name__}")
        metrics = {str(k): float(v) for k, v in out.items()}
        if histories is not None and not study.time_histories:
            histories = None
        return TaskOutcome(task.key, "ok", metrics, None, time.perf_counter() - t0, worker,
                           dict(histories) if histories else None)
    except Exception as exc:
        err = f"{_one_line(exc)}\n{traceback.format_exc()}"
        return TaskOutcome(task.key, "failed", {}, err, time.perf_counter() - t0, worker)


#: Default tasks per executor call for a task function with ``run_cell``.
CELL_BATCH = 16


def execute_batch(task_fn: TaskFn, study: Study, tasks: tuple[Task, ...]) -> list[TaskOutcome]:
    """Run several tasks in one worker call, in order.

    Batching amortises the executor's per-call overhead (a Dask round trip is
    milliseconds) over several tasks. A task function with a ``run_cell`` attribute
    (``run_cell(study, tasks) -> list`` of what ``task_fn`` returns, one per task; the
    default simulation has one) gets the consecutive tasks of one cell
    (:func:`cell_key`: same speed, backend, vehicle and lane; other roads) in one call,
    e.g. to advance their crossings together
    (:meth:`vbi_backends.backends.base.Backend.simulate_batch`: equal to one-at-a-time
    runs to round-off, ~1e-12). If that call raises, its tasks run one at a time
    (:func:`execute_task`), so each failure is recorded with its own traceback.
    """
    cell_fn = cell_function(task_fn)
    if cell_fn is None:
        return [execute_task(task_fn, study, t) for t in tasks]
    out: list[TaskOutcome] = []
    for _, group in itertools.groupby(tasks, key=lambda t: cell_key(study, t)):
        out += _execute_cell(task_fn, cell_fn, study, tuple(group))
    return out


def cell_function(task_fn: TaskFn) -> Callable[..., Any] | None:
    """``task_fn.run_cell`` if callable (a task function bound to ``[task]`` options by
    :func:`functools.partial` has none: its tasks run one at a time)."""
    fn = getattr(task_fn, "run_cell", None)
    return fn if callable(fn) else None


def cell_key(study: Study, task: Task) -> tuple[Any, ...]:
    """The cell of ``task``: what its crossing shares with other tasks except the road.

    Parameters
    ----------
    study : Study
    task : Task

    Returns
    -------
    tuple
        ``(speed index, backend index, *vehicle/lane indices, sample or None)``: the
        sample only with ``[traffic]``, whose vehicles are drawn per sample. Tasks with
        equal keys can run as one batch (:func:`execute_batch`;
        :func:`vbi_backends.study.plan.cell_key`).
    """
    return plan.cell_key(study, task)


def _execute_cell(task_fn: TaskFn, cell_fn: Callable[..., Any], study: Study,
                  group: tuple[Task, ...]) -> list[TaskOutcome]:
    """The tasks of one cell through ``cell_fn`` (one at a time if it raises)."""
    if len(group) == 1:
        return [execute_task(task_fn, study, group[0])]
    t0 = time.perf_counter()
    try:
        outs = list(cell_fn(study, list(group)))
        if len(outs) != len(group):
            raise ValueError(f"run_cell returned {len(outs)} results for {len(group)} tasks")
    except Exception:
        return [execute_task(task_fn, study, t) for t in group]
    share = (time.perf_counter() - t0) / len(group)   # each task's share of the cell's time
    return [dataclasses.replace(execute_task(_Returns(o), study, t), elapsed=share)
            for o, t in zip(outs, group)]


class _Returns:
    """A task function that returns a result already computed (``run_cell``'s), so that
    :func:`execute_task` checks and records it like any other."""

    def __init__(self, value: Any) -> None:
        self.value = value

    def __call__(self, study: Study, task: Task) -> Any:
        return self.value


def _one_line(exc: BaseException) -> str:
    """``"Type: message"`` with the message's whitespace (newlines too) collapsed."""
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


@dataclass
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    folder : Path
        Output folder.
    n_tasks : int
        Tasks in the grid.
    n_skipped : int
        Tasks already finished in the store (not run again).
    n_ran, n_ok, n_failed : int
        Tasks run now, and how many of them succeeded / failed.
    n_failed_total : int
        Tasks of the grid whose stored status is ``"failed"`` after this run.
    elapsed : float
        Wall time of this run, s.
    outputs : dict of str to Path
        Files written (``metrics``, ``summary``, ``report``, figures).
    """

    folder: Path
    n_tasks: int
    n_skipped: int = 0
    n_ran: int = 0
    n_ok: int = 0
    n_failed: int = 0
    n_failed_total: int = 0
    elapsed: float = 0.0
    outputs: dict[str, Path] = field(default_factory=dict)


#: Memory of the runner per task of the grid, bytes: the task list and its key set
#: (424 B measured with ``tracemalloc`` on the template's grid) plus the queue of pending
#: tasks and its cell-ordered copy, which hold as much again.
RUNNER_BYTES_PER_TASK = 1000


def check_grid_size(study: Study, out: str | os.PathLike[str] | None = None) -> None:
    """Refuse a grid too large to run, from its size alone (the tasks are not built).

    The runner holds about :data:`RUNNER_BYTES_PER_TASK` per task, checked against
    :func:`vbi_backends.resources.memory_limit` (``VBI_MEMORY_LIMIT``); the store holds
    about :data:`~vbi_backends.study.store.STORE_BYTES_PER_TASK` per task and stored
    metric, checked against the free space of the output folder (or of its nearest
    existing parent) when ``out`` is given.

    Raises
    ------
    StudyError
        Naming the grid, the estimate and the limit.
    """
    import shutil

    from ..resources import ENV_VAR, memory_limit
    from .store import STORE_BYTES_PER_METRIC, STORE_BYTES_PER_TASK

    n = study.n_tasks
    need = n * RUNNER_BYTES_PER_TASK
    limit = memory_limit()
    if need > limit:
        raise StudyError(f"study {study.name!r}: {study.grid_text()} would need about "
                         f"{format_bytes(need)} of memory to schedule; the limit is "
                         f"{format_bytes(limit)} (set {ENV_VAR}): use fewer samples or a "
                         f"smaller grid")
    if out is None:
        return
    disk = n * (STORE_BYTES_PER_TASK + STORE_BYTES_PER_METRIC * len(study.metric_names))
    folder = Path(out).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    if disk > free:
        raise StudyError(f"study {study.name!r}: {study.grid_text()} would need about "
                         f"{format_bytes(disk)} for its store in {out}; {format_bytes(free)} "
                         f"are free there: use fewer samples or a smaller grid, or another "
                         f"output folder")


def prepare_task(study: Study, task_fn: TaskFn | None = None) -> TaskFn:
    """The task function of ``study`` (its ``[task]`` options bound), validated.

    If the (unwrapped) function has a ``validate_study(study)`` attribute, it is
    called here, in the parent, so that a study that cannot run is refused before
    anything is written (the default simulation checks its models this way).

    Raises
    ------
    StudyError
    """
    if task_fn is None:
        task_fn = study.task_function()
        if study.task_options:
            task_fn = functools.partial(task_fn, **study.task_options)
    base_fn: Any = task_fn
    while isinstance(base_fn, functools.partial):
        base_fn = base_fn.func
    validate = getattr(base_fn, "validate_study", None)
    if validate is not None:
        validate(study)
    return task_fn


def run_study(study: Study | str | os.PathLike[str] | None, out: str | os.PathLike[str], *,
              executor: Executor | None = None, workers: int | None = None,
              task_fn: TaskFn | None = None, force: bool = False,
              progress: bool | None = None, max_in_flight: int | None = None,
              mp_context: str | None = None, write_outputs: bool = True,
              figures: bool = True, overwrite: bool = False,
              failure_stream: IO[str] | None = None, batch: int | None = None,
              keep_other_code: bool = False) -> StudyRun:
    """Run (or resume) a study and write its tables and report.

    Parameters
    ----------
    study : Study, path or None
        The study, a study TOML file, or ``None`` for the built-in demo study.
    out : path-like
        Output folder: ``study.sqlite`` (the store), ``metrics.csv``,
        ``summary.csv``, ``report.md`` and ``figures/``.
    executor : concurrent.futures.Executor, optional
        Where tasks run, e.g. ``distributed.Client(addr).get_executor()``. Default:
        a local :class:`~concurrent.futures.ProcessPoolExecutor` with ``workers``
        processes, created and shut down here.
    workers : int, optional
        Size of the default pool (default: all cores). Ignored with ``executor``.
    task_fn : callable, optional
        ``task_fn(study, task) -> {metric: value}``; a top-level (picklable)
        function. Default: the study's ``[task] function`` (the vehicle-bridge
        simulation, :func:`vbi_backends.study.tasks.simulate_task`), with the
        ``[task]`` options bound as keywords.
    force : bool
        Discard a store that holds a different study, or results of other code.
    progress : bool, optional
        Show the progress bar on stderr (default: only when stderr is a terminal).
    max_in_flight : int, optional
        Futures (batches of ``batch`` tasks) submitted but not finished at any
        time (default: twice the workers; with an external executor, 4).
        Finished tasks are committed to the store and dropped at once, so the
        memory of this process does not grow with the number of tasks.
    mp_context : str, optional
        Start method of the default pool (default: the platform's, ``"fork"`` on
        Linux up to Python 3.13, except ``"forkserver"`` once this process has
        started numba's parallel threads, which do not survive a fork). With
        ``"spawn"``/``"forkserver"`` the workers do not re-run the calling script
        (no ``if __name__ == "__main__":`` guard needed) unless ``task_fn`` is
        defined in that script: then the guard is required, and its absence is
        a :class:`StudyError` before anything runs. Workers never use the
        parent's database connection.
    write_outputs : bool
        Write ``metrics.csv``, ``summary.csv`` and the report at the end.
    figures : bool
        Draw the report's figures (``figures/*.png``).
    overwrite : bool
        Replace output files that were edited since this study wrote them
        (default: keep them and write ``<name>.new<suffix>`` beside them; see
        :func:`vbi_backends.study.report.write_outputs`).
    failure_stream : file, optional
        Where to write one line per failed task as it is committed (task key,
        exception type and message; at most 20 lines, then a count). Default:
        nothing. Full tracebacks are in the store (:func:`~.store.read_failures`).
    batch : int, optional
        Tasks per executor call (:func:`execute_batch`): amortises a per-call
        overhead such as Dask's round trip (see ``benchmarks/bench_dask.py``). A batch
        is committed when it returns. Default 1, or :data:`CELL_BATCH` for a task
        function with ``run_cell`` (the default simulation): its tasks are then
        submitted cell by cell (:func:`cell_key`) and the crossings of a cell in one
        batch advance together; results equal one-at-a-time runs to round-off (~1e-12
        relative), so they depend on ``batch`` only at that level.
    keep_other_code : bool
        Resume a store whose results other code computed (:func:`code_identity`: another
        version of the packages, or another task module); by default that is refused,
        since the results would mix two codes.

    Returns
    -------
    StudyRun

    Raises
    ------
    StudyError
        Bad study, output folder holding a different study or results of other code
        (``keep_other_code``), bad ``workers``, a
        task function in an unguarded main script that the workers would need.
    KeyboardInterrupt
        Propagated after the pool is stopped; every finished task is committed.
    """
    if not isinstance(study, Study):
        study = load_study(study)
    if isinstance(out, bool) or not isinstance(out, (str, os.PathLike)) or not str(out):
        raise StudyError(f"out must be the output folder (a path); got {out!r}")
    check_grid_size(study, out)
    task_fn = prepare_task(study, task_fn)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise StudyError(f"workers must be an integer >= 1; got {workers!r}")
    if max_in_flight is not None and (not isinstance(max_in_flight, int) or max_in_flight < 1):
        raise StudyError(f"max_in_flight must be an integer >= 1; got {max_in_flight!r}")
    cells = cell_function(task_fn) is not None
    if batch is None:
        batch = CELL_BATCH if cells else 1
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise StudyError(f"batch must be an integer >= 1; got {batch!r}")
    plan = pool_plan(mp_context, task_fn, study) if executor is None else None
    t_start = time.perf_counter()
    folder = Path(out)
    tasks = study.tasks()
    store = StudyStore(folder, study, task_identity(task_fn), force=force,
                       code=code_identity(task_fn), keep_other_code=keep_other_code)
    run = StudyRun(folder=folder, n_tasks=len(tasks))
    try:
        done = store.done_keys()
        pending = deque(t for t in tasks if t.key not in done)
        if cells and batch > 1:   # the tasks of a cell next to each other (one batch)
            pending = deque(sorted(pending, key=lambda t: (cell_key(study, t), t.index)))
        run.n_skipped = len(tasks) - len(pending)
        if pending:
            bar = Progress(run.n_tasks, run.n_skipped, enabled=progress)
            log = FailureLog(bar, failure_stream)
            try:
                if plan is None:
                    assert executor is not None
                    _run_tasks(store, study, task_fn, pending, run, bar, log,
                               ExternalExecutor(executor), max_in_flight or 4, batch)
                else:
                    n = min(workers or default_workers(), len(pending))
                    _run_tasks(store, study, task_fn, pending, run, bar, log,
                               LocalPool(n, *plan), max_in_flight or 2 * n, batch)
            finally:
                bar.close()
                log.close()
        run.n_failed_total = store.status_counts(t.key for t in tasks)["failed"]
        run.elapsed = time.perf_counter() - t_start
        if write_outputs:
            from .report import write_outputs as _write

            run.outputs = _write(study, store, folder, figures=figures, overwrite=overwrite)
    finally:
        store.close()
    run.elapsed = time.perf_counter() - t_start
    return run


def _run_tasks(store: StudyStore, study: Study, task_fn: TaskFn, pending: deque[Task],
               run: StudyRun, bar: Progress, log: FailureLog, pool: LocalPool | ExternalExecutor,
               window: int, batch: int = 1) -> None:
    """Submit ``pending`` in batches of ``batch`` tasks, at most ``window`` batches in
    flight; commit each outcome as its batch returns.

    Only the futures in flight are held: each finished outcome is committed to
    the store and dropped, so memory is bounded by ``window x batch`` outcomes
    whatever the number of tasks. A batch that the executor fails as a whole
    (e.g. Dask's ``KilledWorker``) is re-run task by task, so that only the
    task at fault is recorded as failed.
    """
    inflight: dict[Future[list[TaskOutcome]], tuple[Task, ...]] = {}
    alone: deque[Task] = deque()     # tasks of a batch the executor failed: one per future
    isolate: deque[Task] = deque()   # suspects of a worker crash, re-run one at a time
    isolated: set[str] = set()
    crashes_in_a_row = 0             # isolated tasks that crashed, consecutively

    def commit(t: Task, outcome: TaskOutcome) -> None:
        try:
            store.record(t, outcome)
        except sqlite3.Error as exc:
            raise StudyError(
                f"cannot write task {t.key} to the store {store.path} ({exc}): the "
                f"{run.n_skipped + run.n_ran} tasks committed so far are kept; free disk "
                f"space (or fix the folder) and rerun the same command to resume") from None
        run.n_ran += 1
        run.n_ok += outcome.status == "ok"
        run.n_failed += outcome.status != "ok"
        bar.update(outcome.status == "ok")
        log.add(outcome)

    def next_unit() -> tuple[deque[Task], tuple[Task, ...]] | None:
        if isolate:
            return (isolate, (isolate[0],)) if not inflight else None
        if len(inflight) >= window:
            return None
        if alone:
            return alone, (alone[0],)
        return (pending, tuple(itertools.islice(pending, batch))) if pending else None

    try:
        while pending or inflight or isolate or alone:
            broken: list[Task] = []
            try:
                while (nxt := next_unit()) is not None:
                    queue, unit = nxt
                    inflight[pool.submit(execute_batch, task_fn, study, unit)] = unit
                    for _ in unit:            # popped only once submitted
                        queue.popleft()
                    if queue is isolate:
                        isolated.add(unit[0].key)
            except BrokenProcessPool:
                # The pool broke after the last wait: the tasks stay queued; the tasks
                # in flight report the breakage below.
                if not inflight:
                    pool.restart()
                    continue
            finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: inflight[f]):
                unit = inflight.pop(fut)
                try:
                    outcomes = fut.result()
                except BrokenProcessPool:
                    broken += unit
                    continue
                except Exception as exc:  # e.g. dask KilledWorker, unpicklable result
                    if len(unit) > 1:
                        alone.extend(unit)
                        continue
                    outcomes = [TaskOutcome(unit[0].key, "failed", {},
                                            f"{_one_line(exc)} (raised by the executor, "
                                            "not by the task)")]
                for t, outcome in zip(unit, outcomes):
                    commit(t, outcome)
                crashes_in_a_row = 0
            if broken:
                # The pool died (a worker process crashed): every task in flight failed
                # with it. Tasks that were already isolated are the culprits; the others
                # are re-run alone so that an innocent task is never blamed.
                broken += [t for unit in inflight.values() for t in unit]
                inflight.clear()
                pool.restart()
                for t in sorted(broken):
                    if t.key in isolated:
                        commit(t, TaskOutcome(t.key, "failed", {},
                                              "WorkerCrash: the worker process died while "
                                              "running this task (BrokenProcessPool)"))
                        crashes_in_a_row += 1
                    else:
                        isolate.append(t)
                if crashes_in_a_row >= _MAX_CRASHES_IN_A_ROW:
                    raise StudyError(
                        f"{crashes_in_a_row} tasks in a row killed their worker process; "
                        "the workers cannot run this study (see failures in the store). "
                        "Finished tasks are saved; fix the problem and rerun to resume")
    except BaseException:
        if isinstance(pool, LocalPool):
            kill_pool(pool.executor)
        else:
            for fut in inflight:
                fut.cancel()
        raise
    if isinstance(pool, LocalPool):
        pool.executor.shutdown(wait=True)
