"""Options and checks shared by the ``roadsurf`` subcommands (not a subcommand itself)."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path

from ..cli import check_output_path
from ..psd import ISO8608, ISO_BAND, RoadPSD

__all__ = ["add_spectrum_arguments", "check_outputs", "spectrum_from_args"]


def add_spectrum_arguments(parser: argparse.ArgumentParser,
                           title: str = "spectrum") -> argparse._ArgumentGroup:
    """Add ``--class``/``--gd0``/``--w``/``--n-min``/``--n-max`` as an argument group."""
    g = parser.add_argument_group(title)
    g.add_argument("--class", dest="road_class", metavar="A-H", default=None,
                   help="ISO 8608 class (default C unless --gd0 is given)")
    g.add_argument("--gd0", type=float, default=None,
                   help="Gd(n0) in m^3 instead of a class (n0 = 0.1 cycles/m)")
    g.add_argument("--w", type=float, default=2.0, help="waviness w > 1 (default 2)")
    g.add_argument("--n-min", type=float, default=ISO_BAND[0],
                   help=f"lowest spatial frequency, cycles/m (default {ISO_BAND[0]})")
    g.add_argument("--n-max", type=float, default=ISO_BAND[1],
                   help=f"highest spatial frequency, cycles/m (default {ISO_BAND[1]})")
    return g


def spectrum_from_args(args: argparse.Namespace) -> RoadPSD:
    """The ISO 8608 spectrum described by ``--class``/``--gd0``/``--w``/``--n-min``/``--n-max``."""
    if args.road_class is not None and args.gd0 is not None:
        raise ValueError(f"give only one of --class or --gd0; got --class {args.road_class} "
                         f"and --gd0 {args.gd0}")
    if args.gd0 is not None:
        return ISO8608(gd0=args.gd0, w=args.w, n_min=args.n_min, n_max=args.n_max)
    return ISO8608(args.road_class or "C", w=args.w, n_min=args.n_min, n_max=args.n_max)


def check_outputs(output: Path | None, plot: Path | None, formats: Iterable[str]) -> None:
    """Validate output paths before any work: folders writable, ``output`` suffix one of
    ``formats`` (e.g. ``(".csv", ".npz")``), ``plot`` with a suffix, the two distinct."""
    formats = tuple(formats)
    if output is not None:
        check_output_path(output, "-o/--output")
        if output.suffix.lower() not in formats:
            raise ValueError(f"-o/--output must end with one of {', '.join(formats)}; "
                             f"got {str(output)!r}")
    if plot is not None:
        check_output_path(plot, "--plot")
        if not plot.suffix:
            raise ValueError(f"--plot needs a file suffix such as .png or .pdf; got {str(plot)!r}")
    if output is not None and plot is not None and output.resolve() == plot.resolve():
        raise ValueError(f"-o/--output and --plot must be different files; both are {output}")
