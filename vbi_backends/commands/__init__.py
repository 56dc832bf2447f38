"""Subcommands of the ``vbi`` console script (``run``, ``backends``, ``study``).

One module per subcommand, discovered by :func:`roadsurf.clitools.build_main`.
Each module defines ``NAME``, ``HELP`` (ending with an example command line),
``register(parser)`` and ``run(args) -> int``; outputs are written through
:func:`roadsurf.paths.atomic_path` and bad input raises ``ValueError``.
"""
