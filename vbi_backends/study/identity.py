"""Code identity of a study's results: which code, and which task function, computed them.

A store records :func:`code_identity` (the package version and a digest of the package
files, plus a user's task module) and :func:`task_identity` (the task function's name and
bound options), so that a study resumed by other code is refused instead of mixing results
(docs/studies.md).
"""

from __future__ import annotations

import functools
import hashlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .definition import Study, Task

__all__ = ["TaskFn", "code_identity", "task_identity"]

#: A study's task function: ``task_fn(study, task)`` returning the task's metrics (a mapping
#: ``{metric: float}``) or ``(metrics, histories)``.
TaskFn = Callable[[Study, Task], Any]


def code_identity(task_fn: TaskFn | None = None) -> str:
    """The identity of the code that computes a study's results.

    ``"roadsurf-vbi <version>, sources <digest>"``: the digest (BLAKE2b, 64 bits) covers
    every file of the installed ``roadsurf`` and ``vbi_backends`` packages (sources and
    data such as the vehicle library; not ``__pycache__``) and the source file of
    ``task_fn``'s module when it lies outside them (a user's task function). A store
    records it (:class:`~vbi_backends.study.store.StudyStore`), so that a study resumed
    after any change of that code (an upgrade, an edited task) is refused instead of
    mixing results of two codes. Files that a study reads (a vehicle TOML, a measured
    road) are covered by the study's fingerprint instead.

    Parameters
    ----------
    task_fn : callable, optional
        The study's task function (a :func:`functools.partial` is unwrapped); ``None``:
        the packages only.

    Returns
    -------
    str
        E.g. ``"roadsurf-vbi 0.1.0, sources f147394313f8883a"`` (16 hexadecimal digits).
    """
    import vbi_backends

    h = hashlib.blake2b(_packages_digest().encode(), digest_size=8)
    fn: Any = task_fn
    while isinstance(fn, functools.partial):
        fn = fn.func
    path = getattr(sys.modules.get(getattr(fn, "__module__", "") or ""), "__file__", None)
    if path and not any(Path(path).resolve().is_relative_to(root) for root in _package_roots()):
        h.update(fn.__module__.encode())
        h.update(Path(path).read_bytes())
    return f"roadsurf-vbi {vbi_backends.__version__}, sources {h.hexdigest()}"


def _package_roots() -> tuple[Path, ...]:
    import roadsurf
    import vbi_backends

    return tuple(Path(m.__file__).resolve().parent for m in (roadsurf, vbi_backends))


@functools.lru_cache(maxsize=1)
def _packages_digest() -> str:
    """Digest of the files of the two packages (read once per process)."""
    h = hashlib.blake2b(digest_size=16)
    for root in _package_roots():
        for f in sorted(root.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                h.update(f.relative_to(root.parent).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()


def task_identity(task_fn: TaskFn) -> str:
    """A text identity of a task function (``module:qualname`` plus bound options)."""
    args: tuple[Any, ...] = ()
    kw: dict[str, Any] = {}
    fn: Any = task_fn
    while isinstance(fn, functools.partial):
        args = fn.args + args
        kw = {**fn.keywords, **kw}
        fn = fn.func
    name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
    if args or kw:
        name += "(" + ", ".join([repr(a) for a in args]
                                + [f"{k}={v!r}" for k, v in sorted(kw.items())]) + ")"
    return name
