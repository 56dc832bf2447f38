"""``vbi backends``: list the available interaction backends."""

from __future__ import annotations

import argparse

NAME = "backends"
HELP = """List the available interaction backends (built-in and plug-ins).

Plug-ins register in the entry-point group 'vbi_backends'. A registered backend
that cannot be imported is reported with --all.

example:
  vbi backends
"""


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--all", action="store_true",
                        help="also list registered backends that cannot be loaded, and why")


def run(args: argparse.Namespace) -> int:
    import importlib

    # (the package attribute vbi_backends.backends is the backends() function)
    backend_registry = importlib.import_module("vbi_backends.backends")

    for name in backend_registry.backends():
        cls = backend_registry.get_backend(name)
        print(f"{name:14s} {cls.description}")
    if args.all:
        for name, why in backend_registry.unavailable().items():
            print(f"{name:14s} NOT AVAILABLE: {why}")
    return 0
