"""``roadsurf plot``: redraw the figure of a saved profile."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..cli import atomic_path
from ..io import read_profile

NAME = "plot"
HELP = """Plot a saved profile (.csv, .npz or .json).

--kind summary (default): profile and its PSD over the ISO class bands;
profile: heights only; psd: the PSD panel only.

example:
  roadsurf plot profile.csv -o profile.png --kind summary
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``plot`` options."""
    parser.add_argument("input", type=Path, help="profile file (.csv, .npz or .json)")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="figure file (.png, .pdf, .svg, ...)")
    parser.add_argument("--kind", choices=("summary", "profile", "psd"), default="summary",
                        help="what to draw (default summary)")


def run(args: argparse.Namespace) -> int:
    """Read and draw."""
    from ..plot import plot_profile, plot_profile_summary, plot_psd, save_figure

    if not args.output.suffix:
        raise ValueError(f"-o/--output needs a suffix such as .png; got {str(args.output)!r}")
    with atomic_path(args.output, "-o/--output") as tmp:
        p = read_profile(args.input)
        if args.kind == "summary":
            fig = plot_profile_summary(p)
        elif args.kind == "profile":
            fig = plot_profile(p).figure
        else:
            n, gd = p.estimate_psd()
            fig = plot_psd(n, gd, target=p.psd).figure
        save_figure(fig, tmp)
    print(f"wrote {args.output}")
    return 0
