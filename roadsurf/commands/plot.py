"""``roadsurf plot``: redraw the figure of a saved profile, set of wheel tracks or surface."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..files import SURFACE_FORMATS, read_columns
from ..io import is_surface_file, read_road
from ..paths import atomic_path
from ..profiles import Profile
from ..surface import Surface
from ._common import check_plot_path

NAME = "plot"
HELP = """Plot a saved profile, wheel tracks (.csv, .npz, .json, .erd) or surface (.crg, .npz).

A file with columns x_m,z_m is a profile; x_m,z0_m,z1_m,... are tracks (one
line each, labelled with the '# offsets_m' metadata when present); an OpenCRG
file or an NPZ with arrays x_m,y_m,z_m is a 2D surface (what 'roadsurf surface'
writes: the same figure as its --plot).
--kind summary (default): heights and their PSD over the ISO class bands;
profile: heights only (a surface: its plan view); psd: the PSD panel only (a
surface: its centre line).

example:
  roadsurf plot profile.csv -o profile.png --kind summary
  roadsurf plot road.crg -o road.png
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``plot`` options."""
    parser.add_argument("input", type=Path,
                        help="profile or tracks file (.csv, .npz, .json, .erd) or surface "
                             "(.crg, .npz)")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="figure file (.png, .pdf, .svg, ...)")
    parser.add_argument("--kind", choices=("summary", "profile", "psd"), default="summary",
                        help="what to draw (default summary)")


def load_lines(path: Path) -> list[tuple[str, Profile]]:
    """``(label, Profile)`` for each height column of a profile or tracks file."""
    c = read_columns(path)
    if "z_m" in c.columns:
        return [("z", Profile.from_dict(c["x_m"], c["z_m"], c.meta))]
    tracks = [k for k in c.names if k != "x_m" and k.startswith("z") and k.endswith("_m")]
    if not tracks:
        raise ValueError(f"{path}: no height column: expected z_m (profile) or z0_m, z1_m, "
                         f"... (tracks); found {', '.join(c.names)}")
    offsets = c.meta.get("offsets_m")
    meta = {k: v for k, v in c.meta.items() if k in ("psd", "method", "amplitudes", "seed")}
    out = []
    for i, k in enumerate(tracks):
        label = k[:-2]
        if isinstance(offsets, list) and len(offsets) == len(tracks):
            label = f"{label} (y = {offsets[i]:+g} m)"
        out.append((label, Profile.from_dict(c["x_m"], c[k], meta)))
    return out


def run(args: argparse.Namespace) -> int:
    """Read and draw."""
    from ..plot import new_figure, plot_profile, plot_psd, save_figure

    check_plot_path(args.output, "-o/--output")
    if args.input.suffix.lower() in SURFACE_FORMATS and is_surface_file(args.input):
        return _plot_surface(args, read_road(args.input))
    lines = load_lines(args.input)
    many = len(lines) > 1
    if args.kind == "summary":
        fig, axes = new_figure(2, 1, figsize=(7.0, 7.0))
    else:
        fig, ax = new_figure()
        axes = [ax, ax]
    for i, (label, p) in enumerate(lines):
        if args.kind in ("summary", "profile"):
            plot_profile(p, ax=axes[0], label=label)
        if args.kind in ("summary", "psd"):
            n, gd = p.estimate_psd()
            last = i == len(lines) - 1  # the last call draws bands + target and frames all
            plot_psd(n, gd, target=p.psd if last else None, ax=axes[1], bands=last,
                     frame=last, label=label if many else "estimate")
    if many and args.kind in ("summary", "profile"):
        axes[0].legend(loc="upper right", fontsize="small")
        cls = getattr(lines[0][1].psd, "road_class", None)
        axes[0].set_title(f"{len(lines)} tracks" + (f", ISO 8608 class {cls}" if cls else ""),
                          fontsize="medium")
    with atomic_path(args.output, "-o/--output") as tmp:
        save_figure(fig, tmp)
    print(f"wrote {args.output}")
    return 0


def _plot_surface(args: argparse.Namespace, s: Surface) -> int:
    """Draw a surface: the figure of ``roadsurf surface --plot`` (summary), its plan view
    (profile) or the PSD of its centre line (psd)."""
    from ..plot import (
        new_figure,
        plot_surface,
        plot_surface_psd,
        plot_surface_summary,
        save_figure,
    )

    if args.kind == "summary":
        fig = plot_surface_summary(s)
    else:
        fig, ax = new_figure(figsize=(9.0, 4.0) if args.kind == "profile" else (7.0, 4.0))
        (plot_surface if args.kind == "profile" else plot_surface_psd)(s, ax=ax)
    with atomic_path(args.output, "-o/--output") as tmp:
        save_figure(fig, tmp)
    print(f"wrote {args.output}")
    return 0
