"""The ``vbi`` console script: ``vbi run``, ``vbi backends``, ``vbi study``.

Subcommands live in :mod:`vbi_backends.commands` (one module each); the
framework (discovery, one-line errors with exit status 2, atomic output) is
:func:`roadsurf.clitools.build_main`.
"""

from __future__ import annotations

from roadsurf.clitools import build_main

__all__ = ["MEMORY_HINT", "main"]

#: What to try after a real out-of-memory error in a crossing.
MEMORY_HINT = ("try a coarser bridge mesh, fewer modes (n_modes), a shorter run (duration, "
               "approach) or a larger dt; VBI_MEMORY_LIMIT checks a run before it starts")

main = build_main(
    "vbi", "vbi_backends.commands",
    "Vehicle-bridge interaction: run scenarios on pluggable backends, list the backends, "
    "run model-fidelity studies.\n\nexample:\n  vbi run scenario.toml --backend planar "
    "-o result.npz --plot result.png",
    memory_hint=MEMORY_HINT)

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
