"""Options and checks shared by the ``roadsurf`` subcommands (not a subcommand itself)."""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..clitools import NEGATIVE_NUMBER
from ..paths import check_output_path, check_suffix
from ..psd import ISO8608, ISO_BAND, RoadPSD

__all__ = ["NEGATIVE_LIST", "add_float_list", "add_spectrum_arguments", "check_outputs",
           "check_plot_path", "float_list", "spectrum_from_args"]

#: Lets argparse take "-0.915,0.915", "-0.9" and "-1e-4" as values, not options
#: (:data:`roadsurf.clitools.NEGATIVE_NUMBER`, set on every parser of the CLIs).
NEGATIVE_LIST = NEGATIVE_NUMBER


def float_list(text: str) -> list[float]:
    """Numbers separated by commas and/or spaces: ``"-0.9,0.9"``, ``"-0.9 0.9"``."""
    try:
        return [float(v) for v in re.split(r"[,\s]+", text.strip()) if v]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected numbers separated by commas or spaces, got {text!r}") from None


class _FloatList(argparse.Action):
    """One or more tokens of numbers (commas or spaces); the option may be given once only."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        if getattr(namespace, "_given_" + self.dest, False):
            raise argparse.ArgumentError(self, "given more than once; list all values in "
                                               "one option, e.g. --b 0.5,1.83")
        setattr(namespace, "_given_" + self.dest, True)
        tokens = values if isinstance(values, list) else [values]
        try:
            out = [v for t in tokens for v in float_list(str(t))]
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        if not out:
            raise argparse.ArgumentError(self, "needs at least one number")
        if len(set(out)) != len(out):
            dup = sorted({v for v in out if out.count(v) > 1})
            raise argparse.ArgumentError(self, f"values must be distinct; got "
                                               f"{', '.join(map(str, dup))} more than once")
        setattr(namespace, self.dest, out)


def add_float_list(group: Any, flag: str, *, default: Sequence[float] | None,
                   help_text: str, metavar: str = "X") -> None:
    """Add an option taking numbers separated by commas and/or spaces (given once, distinct).

    ``--offsets -0.915,0.915`` and ``--offsets -0.915 0.915`` are the same.
    """
    group.add_argument(flag, nargs="+", action=_FloatList, metavar=metavar,
                       default=None if default is None else list(default),
                       help=help_text + " (separated by commas or spaces; distinct)")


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
    road_class = "C" if args.road_class is None else args.road_class  # "" is refused
    return ISO8608(road_class, w=args.w, n_min=args.n_min, n_max=args.n_max)


def check_plot_path(plot: Path, name: str = "--plot") -> None:
    """A figure path: writable folder and a suffix matplotlib can write (``.png``, ``.pdf``...)."""
    check_output_path(plot, name)
    if not plot.suffix:
        raise ValueError(f"{name} needs a file suffix such as .png or .pdf; got {str(plot)!r}")
    from matplotlib.backend_bases import FigureCanvasBase

    kinds = tuple(sorted("." + k for k in FigureCanvasBase.get_supported_filetypes()))
    check_suffix(plot, kinds, name)


def check_outputs(output: Path | None, plot: Path | None, formats: Iterable[str]) -> None:
    """Validate output paths before any work: folders writable, ``output`` suffix one of
    ``formats`` (e.g. ``(".csv", ".npz")``, :func:`roadsurf.paths.check_suffix`), ``plot``
    with a figure suffix, the two distinct."""
    formats = tuple(formats)
    if output is not None:
        check_output_path(output, "-o/--output")
        check_suffix(output, formats, "-o/--output")
    if output is not None and plot is not None and output.resolve() == plot.resolve():
        raise ValueError(f"-o/--output and --plot must be different files; both are {output}")
    if plot is not None:
        check_plot_path(plot)
