"""The default local process pool of a study and how its workers start.

Workers ignore Ctrl-C (the parent stops them) and exit when their parent dies. The start
method is the platform's (``fork`` on Linux) unless this process has started numba's
parallel threads, which do not survive ``fork`` (then ``forkserver``). ``spawn`` and
``forkserver`` workers would re-run the main script: :func:`pool_plan` hides it from them
when nothing sent to the workers refers to ``__main__``, and refuses an unguarded script
that they do need (docs/studies.md).
"""

from __future__ import annotations

import ast
import contextlib
import multiprocessing
import os
import pickle
import pickletools
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .definition import Study, StudyError
from .identity import TaskFn
from .store import TaskOutcome

__all__ = ["ExternalExecutor", "LocalPool", "default_workers", "kill_pool", "pool_plan"]


def _watch_parent(parent: int) -> None:  # pragma: no cover - runs in worker processes
    """Exit this worker when its parent process dies (e.g. the runner was SIGKILLed)."""
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init() -> None:  # pragma: no cover - runs in worker processes
    """Set up a worker of the default pool.

    Ctrl-C reaches every process of the terminal's foreground group: workers
    ignore SIGINT (the parent stops them), and take back the default SIGTERM
    action (a CLI's handler inherited through ``fork`` would print a traceback
    in every worker when the parent stops the pool). MKL (the ``pardiso`` solver of
    large decks) runs one thread per worker unless ``MKL_NUM_THREADS`` is set: the pool
    already has a worker per core, and MKL's default of a thread per core in every worker
    oversubscribes them.
    """
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True).start()


def default_workers() -> int:
    """Number of cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _numba_threads_started() -> bool:
    """Whether this process has launched numba's parallel thread pool (not fork-safe)."""
    try:
        from numba.np.ufunc import parallel
    except Exception:  # pragma: no cover - numba internals moved
        return False
    return bool(getattr(parallel, "_is_initialized", False))


def _start_method(mp_context: str | None) -> str:
    """The start method of the default pool.

    The platform default (``fork`` on Linux) is kept unless this process has
    already run a numba ``parallel=True`` kernel (e.g. a 2D road surface was
    generated before the study): numba's OpenMP thread pool does not survive
    ``fork``, so the workers would crash; ``forkserver`` is used instead.
    """
    if mp_context is not None:
        return mp_context
    method = multiprocessing.get_start_method(allow_none=False)
    if method == "fork" and _numba_threads_started():
        return "forkserver"
    return method


def _references_main(payload: Any) -> bool:
    """Whether unpickling ``payload`` in another process needs the ``__main__`` module."""
    try:
        data = pickle.dumps(payload)
    except Exception:
        return True              # the pool reports the pickling error as a task failure
    for _op, arg, _pos in pickletools.genops(data):
        if isinstance(arg, str) and (arg == "__main__" or arg.startswith("__main__ ")):
            return True
    return False


def _main_has_guard() -> bool:
    """Whether the main script has an ``if __name__ == "__main__":`` block (True if no
    script: interactive session, ``python -c``, or an unreadable file)."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8")) if path else None
    except (OSError, SyntaxError, ValueError):
        return True
    if tree is None:
        return True
    for node in tree.body:
        t = node.test if isinstance(node, ast.If) else None
        if (isinstance(t, ast.Compare) and len(t.ops) == 1 and isinstance(t.ops[0], ast.Eq)
                and {ast.unparse(t.left), ast.unparse(t.comparators[0])}
                in ({"__name__", "'__main__'"}, {"__name__", '"__main__"'})):
            return True
    return False


@contextlib.contextmanager
def _main_hidden(hide: bool) -> Iterator[None]:
    """Hide the main script from :mod:`multiprocessing` while worker processes start.

    ``spawn`` and ``forkserver`` workers re-run the parent's main script
    (as ``__mp_main__``) before their first task; a script without the
    ``if __name__ == "__main__":`` guard would then start a study inside
    every worker. When nothing sent to the workers refers to ``__main__``
    (the task function and the study come from importable modules), the
    workers do not need the script at all: without ``__file__``/``__spec__``
    on ``__main__`` while a worker is launched, :mod:`multiprocessing` does
    not ask the worker to import it.
    """
    main = sys.modules.get("__main__")
    if not hide or main is None:
        yield
        return
    saved = {k: vars(main)[k] for k in ("__file__", "__spec__") if k in vars(main)}
    main.__spec__ = None
    vars(main).pop("__file__", None)
    try:
        yield
    finally:
        vars(main).update(saved)
        if "__spec__" not in saved:
            vars(main).pop("__spec__", None)


@dataclass
class LocalPool:
    """The default local pool and how its workers are started."""

    workers: int
    method: str
    hide_main: bool
    executor: ProcessPoolExecutor = field(init=False)

    def __post_init__(self) -> None:
        self.executor = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context(self.method),
            initializer=_worker_init)

    def submit(self, *args: Any) -> Future[TaskOutcome]:
        """``executor.submit(*args)``, with ``__main__`` hidden while workers start."""
        with _main_hidden(self.hide_main):       # workers may be launched by submit
            return self.executor.submit(*args)

    def restart(self) -> None:
        """Kill the workers (a broken pool) and start a new pool of the same size."""
        kill_pool(self.executor)
        self.__post_init__()


def pool_plan(mp_context: str | None, task_fn: TaskFn, study: Study) -> tuple[str, bool]:
    """Start method of the default pool and whether to hide ``__main__`` from its workers.

    Raises
    ------
    StudyError
        With ``spawn``/``forkserver`` workers, if the task function (or the
        study) is defined in a main script that has no ``__main__`` guard.
    """
    method = _start_method(mp_context)
    needs_main = method != "fork" and _references_main((task_fn, study))
    if needs_main and not _main_has_guard():
        why = ("this process has started numba's parallel threads (e.g. a 2D road "
               "surface was generated), which do not survive fork, so " if mp_context is None
               else "")
        raise StudyError(
            f"the task function is defined in the main script, which has no "
            f"'if __name__ == \"__main__\":' guard: {why}the worker processes start by "
            f"{method!r} and re-run the main script. Put the run_study call under "
            "'if __name__ == \"__main__\":', or move the task function to an importable module")
    return method, method != "fork" and not needs_main


def kill_pool(pool: Executor) -> None:
    """Cancel pending work and kill the worker processes of an owned pool.

    SIGKILL, not SIGTERM: workers hold nothing to clean up (only the parent
    writes the store), and no Python handler runs in a worker that was still
    starting up (one that would print a traceback).
    """
    procs = list(getattr(pool, "_processes", {}).values() or [])
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.kill()
        except Exception:  # pragma: no cover - already gone
            pass


class ExternalExecutor:
    """A caller's executor: never restarted, never shut down here."""

    def __init__(self, executor: Executor) -> None:
        self.executor = executor

    def submit(self, *args: Any) -> Future[TaskOutcome]:
        """``executor.submit(*args)``."""
        return self.executor.submit(*args)

    def restart(self) -> None:
        """A caller's executor is not restarted: :class:`StudyError` (rerun to resume)."""
        raise StudyError("the executor's worker processes died (BrokenProcessPool); "
                         "finished tasks are saved, rerun to resume")
