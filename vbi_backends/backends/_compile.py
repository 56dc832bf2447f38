"""First-run compilation of the coupled solver's numba kernels on two cores.

:func:`~vbi_backends.backends._solver_kernel.run` is one call tree of compiled
functions; numba compiles it on the first call after an install (or an edit of the
kernel file) and caches it on disk (``cache=True``). Compiling the tree takes about
20 s of CPU in one process. :func:`prepare_run` splits that work before the first call
of a process: a helper process compiles the per-sample stage
(:func:`~vbi_backends.backends._solver_kernel.correct_stage` and its callees) while this
process compiles the other stages, then :func:`run` itself is compiled here, loading the
helper's stage from numba's cache. A lock file makes the processes of a pool (``vbi
study``) wait for the one that compiles, then load the cache. The machine code is the
same whichever process compiles it (the same source and types). Nothing of this runs
when the kernel is already cached, with ``NUMBA_DISABLE_JIT`` or on one core.

The helper is sent nothing: the kernel's argument types do not depend on the problem
(every input is a C-contiguous array of a fixed dtype and dimension, or a fixed
scalar: :data:`INPUT_TYPES`), so it compiles for :func:`example_inputs`, and loads the
kernel and this module by path without importing ``vbi_backends`` (~1 s less on the
path that the first run waits for).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["INPUT_TYPES", "example_inputs", "prepare_run", "signatures"]

#: The helper: loads the kernel (argv[1]) and this module (argv[2]) by path under their
#: own names (the names numba's cache records), without importing ``vbi_backends``
#: (~1 s), and compiles ``correct_stage`` for :func:`example_inputs`.
_CHILD = ("import importlib.util, sys\n"
          "def load(name, path):\n"
          "    spec = importlib.util.spec_from_file_location(name, path)\n"
          "    mod = importlib.util.module_from_spec(spec)\n"
          "    sys.modules[name] = mod\n"
          "    spec.loader.exec_module(mod)\n"
          "    return mod\n"
          "k = load('vbi_backends.backends._solver_kernel', sys.argv[1])\n"
          "c = load('vbi_backends.backends._compile', sys.argv[2])\n"
          "k.correct_stage.compile(c.signatures(k, *c.example_inputs(k))['correct_stage'])\n")

#: The kernel's inputs, field by field: ``f``/``i``/``b`` (float64 / int64 / bool) and
#: the number of dimensions of a C-contiguous array, or ``f``/``i``/``b`` alone for a
#: scalar (``Params``). Every simulation's inputs have these types (a test checks it
#: on real inputs), so the helper can compile for them without being sent any.
INPUT_TYPES: dict[str, str] = {
    "Deck": "f2 i1 i1 f1 i1 i1 f1 i1 i1 f1",
    "Rows": "i1 i1 f1 i1 i1 f1 i1 i1 f1 i1 i1 f1",
    "Vehicles": "f2 f2 f2 f2 f2 f2 f1 f1 f1 b1 f3 f3 f2",
    "Params": "f f f f i b b b",
    "State": "f2 f2 f2 f2 f2 f2 f2 b2 f2 b1",
    "Influence": "f2 i1 f3",
    "Outputs": "f3 f3 f3 b3 f3 f3 f3 i2",
}
_DTYPES = {"f": "float64", "i": "int64", "b": "bool"}
_SCALARS: dict[str, Any] = {"f": 0.0, "i": 0, "b": False}


def example_inputs(kern: Any) -> tuple[Any, ...]:
    """``(dk, rows, veh, prm, st, infl, out)``: kernel inputs of the types of
    :data:`INPUT_TYPES` (empty arrays; for their numba types only, never run)."""
    import numpy as np

    def field(code: str) -> Any:
        if len(code) == 1:
            return _SCALARS[code]
        return np.zeros((0,) * int(code[1:]), dtype=_DTYPES[code[0]])

    return tuple(getattr(kern, name)(*(field(c) for c in INPUT_TYPES[name].split()))
                 for name in ("Deck", "Rows", "Vehicles", "Params", "State", "Influence",
                              "Outputs"))


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _cached(dispatcher: Any, sig: tuple[Any, ...]) -> bool:
    """Whether ``dispatcher`` has ``sig`` compiled in this process or in numba's cache
    (then loaded into the dispatcher, as its own first call would: loaded once)."""
    if sig in dispatcher.overloads:
        return True
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not hasattr(cache, "load_overload"):
        return True   # no cache to share through: compile on first call as usual
    try:
        cres = cache.load_overload(sig, dispatcher.targetctx)
        if cres is None:
            return False
        dispatcher.targetctx.insert_user_function(cres.entry_point, cres.fndesc,
                                                  [cres.library])
        dispatcher.add_overload(cres)
    except Exception:  # pragma: no cover - numba internals moved: compile on first call
        pass
    return True


@contextlib.contextmanager
def _lock(kern: Any) -> Iterator[None]:
    """An exclusive lock (between processes) named after the kernel file and its stamp."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    try:
        src = Path(kern.__file__)
        stamp = f"{src.resolve()}:{src.stat().st_mtime_ns}".encode()
        name = f"vbi-kernel-{hashlib.sha1(stamp).hexdigest()[:16]}.lock"
        fh = open(Path(tempfile.gettempdir()) / name, "a")
    except OSError:   # no writable temporary folder: compile without the lock
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _helper(kern: Any) -> subprocess.Popen[bytes] | None:
    """A Python process compiling ``correct_stage`` for :func:`example_inputs` into
    numba's cache (None if it cannot start)."""
    try:
        return subprocess.Popen([sys.executable, "-c", _CHILD, kern.__file__, __file__],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError:
        return None


def signatures(kern: Any, dk: Any, rows: Any, veh: Any, prm: Any, st: Any, infl: Any,
               out: Any) -> dict[str, tuple[Any, ...]]:
    """The numba argument types with which ``kern.run(dk, rows, veh, prm, st, infl, out,
    n0, n1)`` compiles itself and the stages it calls: ``{"run": ..., "workspace": ...,
    "begin_stage": ..., "predict_stage": ..., "correct_stage": ..., "band_solve": ...,
    "band_solve_multi": ...}`` (the types only: the sizes of the inputs do not matter)."""
    import numba
    import numpy as np

    i64 = numba.typeof(np.int64(0))
    t_dk, t_rows, t_veh, t_prm, t_st, t_infl, t_out = (
        numba.typeof(a) for a in (dk, rows, veh, prm, st, infl, out))
    ws = numba.typeof(kern.workspace.py_func(1, 1, 1, 1))
    lt = t_dk[0]
    return {
        "run": (t_dk, t_rows, t_veh, t_prm, t_st, t_infl, t_out, i64, i64),
        "workspace": (i64, i64, i64, i64),
        "begin_stage": (t_rows, t_veh, t_prm, t_st, t_out),
        "predict_stage": (t_dk, t_rows, t_veh, t_prm, t_st, t_out, i64, ws),
        "correct_stage": (t_rows, t_veh, t_prm, t_st, t_infl, t_out, i64, numba.typeof(True), ws),
        "band_solve": (lt, numba.typeof(np.empty(1)), numba.typeof(np.empty(1))),
        "band_solve_multi": (lt, numba.typeof(np.empty((1, 1))), i64),
    }


def prepare_run(kern: Any, dk: Any, rows: Any, veh: Any, prm: Any, st: Any, infl: Any,
                out: Any) -> None:
    """Compile ``kern.run`` for the types of these inputs (the arguments of the first
    ``kern.run`` call) if neither this process nor numba's cache has it, on two cores
    (module docstring).

    Parameters
    ----------
    kern : module
        :mod:`vbi_backends.backends._solver_kernel`.
    dk, rows, veh, prm, st, infl, out : namedtuple
        The kernel inputs (``Deck``, ``Rows``, ``Vehicles``, ``Params``, ``State``,
        ``Influence``, ``Outputs``).
    """
    import numba

    if numba.config.DISABLE_JIT or _cores() < 2:
        return
    sigs = signatures(kern, dk, rows, veh, prm, st, infl, out)
    if _cached(kern.run, sigs["run"]):
        return
    with _lock(kern):
        if _cached(kern.run, sigs["run"]):
            return
        stage = sigs["correct_stage"]
        # the helper compiles for the example inputs' types: these inputs' (a test checks)
        same = stage == signatures(kern, *example_inputs(kern))["correct_stage"]
        proc = None if not same or _cached(kern.correct_stage, stage) else _helper(kern)
        try:
            # begin_stage first: it compiles sample and record, which the helper's
            # stage also calls and then loads from the cache (~1 s less on its path)
            for name in ("begin_stage", "predict_stage", "workspace", "band_solve",
                         "band_solve_multi"):
                getattr(kern, name).compile(sigs[name])
            if proc is not None:
                proc.wait()
        except BaseException:   # Ctrl-C or an error: the helper's work is not needed
            if proc is not None:
                proc.kill()
                proc.wait()
            raise
        kern.run.compile(sigs["run"])
