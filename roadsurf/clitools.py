"""Command-line framework shared by the ``roadsurf`` and ``vbi`` console scripts (public).

A CLI is built from a package of subcommand modules with :func:`build_main`.
Each module of the package (names starting with ``_`` are skipped) defines:

``NAME``
    The subcommand name, e.g. ``"profile"``.
``HELP``
    A one-paragraph help text that ends with an example command line.
``register(parser)``
    Adds the subcommand's arguments to an :class:`argparse.ArgumentParser`.
``run(args) -> int``
    Does the work and returns the exit status (0 on success).

Error contract: a :class:`ValueError` (bad input) or :class:`OSError` (a path
that cannot be read or written) raised by ``run`` is printed as ONE line on
stderr, ``prog: error: <message>``, with exit status 2 and no traceback; so is
an argument-parsing error (also one raised by an option's own action). Ctrl-C
prints ``prog: interrupted`` and returns 130; a closed output pipe (``... |
head``) ends the command quietly (status 141). Output files are written through
:func:`roadsurf.paths.atomic_path` (a temporary file in the same folder,
renamed over the target only when writing succeeded), so a failed command
leaves no partial file behind. Warnings raised while a command runs are
printed as ONE line each, ``prog: warning: <message>`` (no source line).

Example
-------
``roadsurf`` itself is::

    main = build_main("roadsurf", "roadsurf.commands", "Stochastic road surfaces ...")

and a subcommand module looks like::

    NAME = "hello"
    HELP = "Say hello.  Example: roadsurf hello --name Ada"

    def register(parser):
        parser.add_argument("--name", default="world")

    def run(args):
        print(f"hello {args.name}")
        return 0
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import signal
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from types import ModuleType
from typing import Any, NoReturn

__all__ = ["NEGATIVE_NUMBER", "ROAD_MEMORY_HINT", "CLIError", "build_main", "build_parser",
           "discover_commands", "one_line_warnings"]


class CLIError(ValueError):
    """Bad command-line usage (reported like any other ``ValueError``)."""


#: Tokens argparse must read as (negative) numbers, not options: ``-3``, ``-0.9``,
#: ``-1e-4``, ``-2.5E+3``, ``-.5`` and comma lists ``-0.915,0.915`` (argparse's own
#: matcher, ``^-\d+$|^-\d*\.\d+$`` in Python 3.11, misses exponents and lists).
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$"
                             r"|^-[\d.eE+-]*(,[-+]?[\d.eE+-]+)+$")


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors raise :class:`CLIError` instead of exiting.

    ``main`` then prints them as one line ``prog: error: <message>`` (plus a
    hint to ``--help``) and returns 2, like every other bad input. Negative
    numbers in any form (:data:`NEGATIVE_NUMBER`) are values, not options.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        raise CLIError(f"{message} (see '{self.prog} --help')")


#: The default hint after a real out-of-memory error (the roadsurf commands).
ROAD_MEMORY_HINT = "try a shorter length or a coarser spacing"


def discover_commands(commands_package: str) -> list[ModuleType]:
    """Import and return the subcommand modules of ``commands_package``, sorted by ``NAME``.

    Parameters
    ----------
    commands_package : str
        Dotted name of a package whose modules each define ``NAME``, ``HELP``,
        ``register(parser)`` and ``run(args)``. Modules whose name starts
        with ``_`` are skipped.

    Raises
    ------
    ValueError
        If a module lacks one of the four required attributes, or two modules
        declare the same ``NAME``.
    """
    pkg = importlib.import_module(commands_package)
    mods: dict[str, ModuleType] = {}
    for info in pkgutil.iter_modules(getattr(pkg, "__path__", [])):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{commands_package}.{info.name}")
        missing = [a for a in ("NAME", "HELP", "register", "run") if not hasattr(mod, a)]
        if missing:
            raise ValueError(
                f"command module {mod.__name__} must define NAME, HELP, register and run; "
                f"missing {', '.join(missing)}"
            )
        if mod.NAME in mods:
            raise ValueError(
                f"command name {mod.NAME!r} is defined by both {mods[mod.NAME].__name__} "
                f"and {mod.__name__}"
            )
        mods[mod.NAME] = mod
    return [mods[k] for k in sorted(mods)]


def build_parser(prog: str, commands_package: str, description: str) -> argparse.ArgumentParser:
    """Build the argument parser with one subparser per discovered command module.

    Each subparser stores its module's ``run`` in ``args._run``.
    """
    parser = _Parser(prog=prog, description=description,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    try:
        from importlib.metadata import version

        ver = version("roadsurf-vbi")
    except Exception:  # pragma: no cover - not installed as a distribution
        ver = "unknown"
    parser.add_argument("--version", action="version", version=f"{prog} {ver}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)
    for mod in discover_commands(commands_package):
        first_line = mod.HELP.strip().splitlines()[0]
        p = sub.add_parser(mod.NAME, help=first_line, description=mod.HELP,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.register(p)
        p.set_defaults(_run=mod.run)
    return parser


def build_main(prog: str, commands_package: str, description: str, *,
               memory_hint: str = ROAD_MEMORY_HINT
               ) -> Callable[[Sequence[str] | None], int]:
    """Return a ``main(argv=None) -> int`` entry point for a console script.

    Parameters
    ----------
    prog : str
        Program name shown in usage and error messages (``"roadsurf"``, ``"vbi"``).
    commands_package : str
        Dotted package holding one module per subcommand (see the module docstring).
    description : str
        Top-level help text; should end with an example command line.
    memory_hint : str, optional
        What to try after a real out-of-memory error, printed as ``out of memory
        (<hint>)`` (default: :data:`ROAD_MEMORY_HINT`).

    Returns
    -------
    callable
        ``main(argv=None)``: parses ``argv`` (default ``sys.argv[1:]``), runs
        the subcommand and returns its exit status. ``ValueError`` and
        ``OSError`` (and ``MemoryError``) become one line ``prog: error:
        <message>`` on stderr and status 2; ``--help``/``--version`` return 0.
    """

    def main(argv: Sequence[str] | None = None) -> int:
        # Figures are always written to files: never open a window.
        os.environ.setdefault("MPLBACKEND", "Agg")
        argv = list(sys.argv[1:] if argv is None else argv)
        with one_line_warnings(prog):
            return _run(prog, commands_package, description, argv, memory_hint)

    main.__doc__ = (f"Entry point of the ``{prog}`` command "
                    f"(see :func:`roadsurf.clitools.build_main`).")
    return main


def _run(prog: str, commands_package: str, description: str, argv: list[str],
         memory_hint: str) -> int:
    """Parse ``argv``, run the subcommand; bad input -> one line on stderr, status 2.

    Ctrl-C -> ``prog: interrupted``, status 130 (128 + SIGINT; output files
    are atomic, so none is left half-written); a closed stdout pipe (``... |
    head``) ends the command quietly with status 141 (128 + SIGPIPE), as Unix
    tools do.
    """
    try:
        return _run_command(prog, commands_package, description, argv, memory_hint)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    except BrokenPipeError:
        _silence_stdout()
        return 128 + 13  # SIGPIPE (not in the signal module on Windows)


def _silence_stdout() -> None:
    """Point stdout at devnull: the reader went away; flushing at exit must not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass


def _run_command(prog: str, commands_package: str, description: str, argv: list[str],
                 memory_hint: str) -> int:
    try:
        parser = build_parser(prog, commands_package, description)
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help / --version
            return int(exc.code or 0)
        run = getattr(args, "_run", None)
        if run is None:
            parser.print_help(sys.stderr)
            return 2
        status = run(args)
        return 0 if status is None else int(status)
    except BrokenPipeError:
        raise
    except (ValueError, OSError, argparse.ArgumentError,
            argparse.ArgumentTypeError) as exc:  # before MemoryError: MemoryLimitError is both
        msg = " ".join(str(exc).split()) or type(exc).__name__
        if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
            msg = f"{msg}: {exc.filename}"
        print(f"{prog}: error: {msg}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{prog}: error: out of memory ({memory_hint})", file=sys.stderr)
        return 2


@contextmanager
def one_line_warnings(prog: str) -> Iterator[None]:
    """Print each warning raised in the block as one line ``prog: warning: <message>``.

    Python's default format echoes the source line of the ``warn`` call
    (meaningless to a command-line user); this keeps the message and the
    category only. The previous warning filters and printer are restored on exit.
    """

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        text = " ".join(str(message).split())
        kind = "" if category is UserWarning else f" ({category.__name__})"
        print(f"{prog}: warning: {text}{kind}", file=sys.stderr if file is None else file)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
