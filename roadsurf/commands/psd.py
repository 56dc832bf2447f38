"""``roadsurf psd``: estimate and classify the PSD of a measured profile."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..files import FORMATS, write_columns
from ..io import ROAD_FORMATS, read_road
from ..paths import atomic_paths
from ..profiles import Profile
from ..psd import ISO_BAND, iso_class_label
from ..tracks import Tracks
from ._common import check_outputs

NAME = "psd"
HELP = """Estimate the PSD of a measured profile and classify it by ISO 8608.

Reads a profile file (.csv with columns x_m,z_m; .npz, .json or .erd as written
by 'roadsurf profile -o'), or a tracks file (e.g. a measured left/right pair as
ERD), prints the fitted class, Gd(n0) and waviness w of each line, and
optionally plots the Welch estimate over the ISO class bands (--plot) and
writes it as columns n_cpm,gd_m3 (-o; for several lines gd_m3 is their mean and
gd0_m3, gd1_m3, ... each line's).

example:
  roadsurf psd measured.csv --plot psd.png
  roadsurf psd pair.erd -o pair_psd.csv
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``psd`` options."""
    parser.add_argument("input", type=Path,
                        help="profile or tracks file (.csv, .npz, .json or .erd)")
    parser.add_argument("--plot", type=Path, default=None, help="figure file (.png, .pdf, ...)")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="write the PSD estimate (.csv, .npz or .json; columns n_cpm,gd_m3)")
    parser.add_argument("--nperseg", type=int, default=None,
                        help="Welch segment length in samples (default: largest power of 2 "
                             "<= nx/2)")
    parser.add_argument("--n-min", type=float, default=ISO_BAND[0],
                        help=f"lowest frequency of the fit, cycles/m (default {ISO_BAND[0]})")
    parser.add_argument("--n-max", type=float, default=ISO_BAND[1],
                        help=f"highest frequency of the fit, cycles/m (default {ISO_BAND[1]})")


def run(args: argparse.Namespace) -> int:
    """Read, estimate, classify, report."""
    check_outputs(args.output, args.plot, FORMATS)
    road = read_road(args.input)
    if isinstance(road, Tracks):
        lines = [(f"track {i} (y = {y:g} m) ", road.track(i)) for i, y in enumerate(road.y)]
    elif isinstance(road, Profile):
        lines = [("", road)]
    else:
        raise ValueError(f"input {str(args.input)!r} is a 2D surface: give a profile or tracks "
                         f"file ({', '.join(f for f in ROAD_FORMATS if f != '.crg')}); "
                         "'roadsurf plot' shows a surface")
    est = [p.estimate_psd(nperseg=args.nperseg) for _, p in lines]
    n, gd = est[0][0], np.mean([g for _, g in est], axis=0)
    fits = [p.classify(n_min=args.n_min, n_max=args.n_max, nperseg=args.nperseg)
            for _, p in lines]
    cols = {"n_cpm": n, "gd_m3": gd}
    if len(lines) > 1:
        cols.update({f"gd{i}_m3": g for i, (_, g) in enumerate(est)})
    with atomic_paths(args.output, args.plot) as (tmp_out, tmp_plot):
        if tmp_out is not None:
            write_columns(tmp_out, cols, {"source": str(args.input), "nperseg": args.nperseg},
                          fmt=None)
        if tmp_plot is not None:
            from ..plot import plot_psd, save_figure

            c = fits[0]
            ax = plot_psd(n, gd, target=c.psd().with_band(args.n_min, args.n_max))
            ax.lines[-1].set_label(f"fit{' of track 0' if len(lines) > 1 else ''}: class "
                                   f"{iso_class_label(c.gd0)}, w = {c.w:.3g}")
            ax.legend(loc="lower left", fontsize="small")
            save_figure(ax.figure, tmp_plot)
    for (label, p), c in zip(lines, fits):
        print(f"{label}class {iso_class_label(c.gd0)}")
        print(f"{label}gd0 {c.gd0:.6g} m^3 (Gd at n0 = {c.n0:g} cycles/m)")
        print(f"{label}w {c.w:.4f}")
        print(f"{label}rms {float(np.std(p.z)) * 1e3:.4g} mm over {p.length:g} m ({p.nx} "
              f"points, dx {p.dx:g} m)")
    for f in (args.output, args.plot):
        if f is not None:
            print(f"wrote {f}")
    return 0
