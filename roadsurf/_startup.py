"""Start-up of the ``roadsurf`` and ``vbi`` console scripts: Ctrl-C while importing.

A console script imports its package (numpy, scipy, numba: seconds) before its
``main`` runs, so a Ctrl-C in that time is not seen by the command's own handler
(:func:`roadsurf.clitools.build_main`). :func:`install` runs when this module is
imported, first thing in ``roadsurf``'s package import (``vbi_backends`` imports
``roadsurf`` first), and, in those console
scripts only, makes an uncaught Ctrl-C end the process as the command does: one line
``prog: interrupted`` on stderr and status 130 (128 + SIGINT).
"""

from __future__ import annotations

import os
import sys
from types import TracebackType

__all__ = ["install"]

_SCRIPTS = ("roadsurf", "vbi")


def _program() -> str:
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return name[:-4] if name.lower().endswith(".exe") else name


def install() -> None:
    """In the ``roadsurf`` and ``vbi`` console scripts, an uncaught
    :class:`KeyboardInterrupt` prints ``prog: interrupted`` and exits with status 130
    (no traceback); elsewhere (a library import, ``python -m``, tests) nothing changes."""
    prog = _program()
    if prog not in _SCRIPTS or getattr(sys.excepthook, "interrupt_hook", False):
        return
    previous = sys.excepthook

    def hook(exc_type: type[BaseException], exc: BaseException,
             tb: TracebackType | None) -> None:
        if issubclass(exc_type, KeyboardInterrupt):
            try:
                print(f"{prog}: interrupted", file=sys.stderr, flush=True)
            finally:
                os._exit(130)
        previous(exc_type, exc, tb)

    hook.interrupt_hook = True  # type: ignore[attr-defined]
    sys.excepthook = hook


install()
