"""Command-line framework shared by the ``roadsurf`` and ``vbi`` console scripts.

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
an argument-parsing error. Output files are written through
:func:`atomic_path` (a temporary file in the same folder, renamed over the
target only when writing succeeded), so a failed command leaves no partial
file behind.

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
import contextlib
import importlib
import os
import pkgutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import ModuleType
from typing import NoReturn

__all__ = [
    "CLIError",
    "atomic_path",
    "atomic_paths",
    "build_main",
    "build_parser",
    "check_output_path",
    "discover_commands",
    "main",
]


class CLIError(ValueError):
    """Bad command-line usage (reported like any other ``ValueError``)."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors raise :class:`CLIError` instead of exiting.

    ``main`` then prints them as one line ``prog: error: <message>`` (plus a
    hint to ``--help``) and returns 2, like every other bad input.
    """

    def error(self, message: str) -> NoReturn:
        raise CLIError(f"{message} (see '{self.prog} --help')")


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


def build_main(prog: str, commands_package: str,
               description: str) -> Callable[[Sequence[str] | None], int]:
    """Return a ``main(argv=None) -> int`` entry point for a console script.

    Parameters
    ----------
    prog : str
        Program name shown in usage and error messages (``"roadsurf"``, ``"vbi"``).
    commands_package : str
        Dotted package holding one module per subcommand (see the module docstring).
    description : str
        Top-level help text; should end with an example command line.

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
        except MemoryError:
            print(f"{prog}: error: out of memory (try a shorter length or a coarser "
                  f"spacing)", file=sys.stderr)
            return 2
        except (ValueError, OSError) as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
                msg = f"{msg}: {exc.filename}"
            print(f"{prog}: error: {msg}", file=sys.stderr)
            return 2

    main.__doc__ = f"Entry point of the ``{prog}`` command (see :func:`roadsurf.cli.build_main`)."
    return main


# ----------------------------------------------------------------------------
# Atomic output
# ----------------------------------------------------------------------------

def check_output_path(path: str | os.PathLike[str], name: str = "output") -> Path:
    """Check early that ``path`` can be written: its folder exists and is writable.

    Parameters
    ----------
    path : path-like
        Output file.
    name : str
        Parameter name for the error message (e.g. ``"-o/--output"``).

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If the folder does not exist or is not writable, or ``path`` is a folder.
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ValueError(f"{name} {str(p)!r} is a folder; give a file path")
    if not folder.is_dir():
        raise ValueError(f"{name} {str(p)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {str(p)!r}: folder {str(folder)!r} is not writable")
    return p


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], name: str = "output") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it over ``path`` on success.

    The temporary file is in the same folder (so :func:`os.replace` is atomic)
    and has the same suffix (so writers that infer the format from the suffix,
    e.g. ``savefig`` or ``numpy.savez``, behave the same). If the body raises,
    the temporary file is removed and ``path`` is left untouched: no partial
    output file. The final file gets the usual permissions (``0o666 & ~umask``).

    Parameters
    ----------
    path : path-like
        Final output file.
    name : str
        Parameter name used in error messages.

    Raises
    ------
    ValueError
        Before anything is written, if the folder does not exist or is not writable.

    Examples
    --------
    >>> with atomic_path("out.csv") as tmp:          # doctest: +SKIP
    ...     write_csv(tmp, x, z)
    """
    p = check_output_path(path, name)
    folder = p.parent if str(p.parent) else Path(".")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=p.suffix, dir=folder)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str] | None) -> Iterator[list[Path | None]]:
    """Several :func:`atomic_path` at once: all files appear only if every write succeeds.

    ``None`` entries are passed through (an optional output that was not asked for).
    All folders are checked before anything is written.
    """
    for q in paths:
        if q is not None:
            check_output_path(q)
    with contextlib.ExitStack() as stack:
        tmps: list[Path | None] = [
            None if q is None else stack.enter_context(atomic_path(q)) for q in paths
        ]
        yield tmps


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


main: Callable[[Sequence[str] | None], int] = build_main(
    "roadsurf", "roadsurf.commands", _describe()
)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
