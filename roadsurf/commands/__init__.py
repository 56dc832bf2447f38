"""Subcommands of the ``roadsurf`` console script.

One module per subcommand, discovered by :func:`roadsurf.clitools.build_main`.
Each module defines ``NAME``, ``HELP`` (ending with an example command line),
``register(parser)`` and ``run(args) -> int``; write outputs through
:func:`roadsurf.paths.atomic_path` and raise ``ValueError`` for bad input.
"""
