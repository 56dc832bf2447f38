"""The ``vbi`` console script: ``vbi run``, ``vbi backends``, ``vbi study``.

Subcommands live in :mod:`vbi_backends.commands` (one module each); the
framework (discovery, one-line errors with exit status 2, atomic output) is
:func:`roadsurf.clitools.build_main`.
"""

from __future__ import annotations

from roadsurf.clitools import build_main

__all__ = ["main"]

main = build_main(
    "vbi", "vbi_backends.commands",
    "Vehicle-bridge interaction: run scenarios on pluggable backends, list the backends, "
    "run model-fidelity studies.\n\nexample:\n  vbi run scenario.toml --backend planar "
    "-o result.npz --plot result.png")

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
