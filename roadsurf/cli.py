"""The ``roadsurf`` console script (``python -m roadsurf.cli``).

The command framework (:func:`~roadsurf.clitools.build_main`, also used by
``vbi``) lives in :mod:`roadsurf.clitools`, the atomic-output helpers in
:mod:`roadsurf.paths`; the subcommands in :mod:`roadsurf.commands`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from .clitools import build_main
from .progress import enable_for_cli

__all__ = ["main"]


def _describe() -> str:
    return (
        "Stochastic road surfaces: ISO 8608 spectra, 1D profiles, 2D surfaces,\n"
        "coherent wheel tracks, and their figures.\n\n"
        "example:\n"
        "  roadsurf profile --class C --length 200 --dx 0.05 --seed 1 "
        "-o profile.csv --plot profile.png\n"
        "  roadsurf psd profile.csv --plot psd.png\n\n"
        "Run 'roadsurf COMMAND --help' for the options of each command."
    )


_main: Callable[[Sequence[str] | None], int] = build_main(
    "roadsurf", "roadsurf.commands", _describe()
)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``roadsurf`` command (:func:`roadsurf.clitools.build_main`).

    Long work prints progress lines on stderr when stderr is a terminal
    (``ROADSURF_PROGRESS=1`` forces them, ``=0`` silences them; see
    :mod:`roadsurf.progress`).
    """
    with enable_for_cli():
        return _main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
