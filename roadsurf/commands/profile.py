"""``roadsurf profile``: generate a random road profile, save it and/or plot it."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..files import FORMATS
from ..paths import atomic_paths
from ..profiles import AMPLITUDES, METHODS, Profile, profile
from ..psd import ISO8608, iso_class_label
from ._common import add_spectrum_arguments, check_outputs, spectrum_from_args
from .iri import add_iri_option, apply_iri_target, print_iri  # --iri

NAME = "profile"
HELP = """Generate a random road profile from an ISO 8608 spectrum.

Prints a summary (rms, fitted class); writes the profile with -o (.csv, .npz
or .json, format from the suffix) and a figure (profile + PSD over the ISO
class bands) with --plot. Without -o and --plot nothing is written.

example:
  roadsurf profile --class C --length 200 --dx 0.05 --seed 1 -o profile.csv --plot profile.png
  roadsurf profile --plot profile.png          # class C, 200 m, dx 0.05 m
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``profile`` options."""
    add_spectrum_arguments(parser)
    add_iri_option(parser)
    s = parser.add_argument_group("sampling")
    s.add_argument("--length", type=float, default=200.0, help="length in m (default 200)")
    s.add_argument("--dx", type=float, default=0.05,
                   help="spacing in m, <= 1/(2 n_max) (default 0.05)")
    s.add_argument("--seed", type=int, default=None,
                   help="random seed, a non-negative integer (default: fresh entropy, "
                        "recorded in the output metadata)")
    s.add_argument("--method", default="fft", choices=METHODS, help="generator (default fft)")
    s.add_argument("--amplitudes", default="deterministic", choices=AMPLITUDES,
                   help="amplitude model (default deterministic: random phases only)")
    s.add_argument("--harmonics", type=int, default=None,
                   help="--method harmonic: use this many log-spaced harmonics "
                        "(default: log-then-linear bins, see docs/profiles.md)")
    o = parser.add_argument_group("output")
    o.add_argument("-o", "--output", type=Path, default=None,
                   help=f"profile file ({', '.join(FORMATS)})")
    o.add_argument("--plot", type=Path, default=None,
                   help="figure file (.png, .pdf, .svg, ...)")




def summary(p: Profile) -> str:
    """A few lines describing a generated profile."""
    psd = p.psd
    lines = []
    if isinstance(psd, ISO8608):
        lines.append(f"ISO 8608 class {iso_class_label(psd.gd0)}: Gd(n0) = {psd.gd0:.6g} m^3, "
                     f"w = {psd.w:g}, band {psd.n_min:g}-{psd.n_max:g} cycles/m")
    seed = p.seed or {}
    seed_s = seed.get("entropy", "generator")
    lines.append(f"length {p.length:g} m, dx {p.dx:g} m, {p.nx} points, method {p.method}, "
                 f"amplitudes {p.amplitudes}, seed {seed_s}")
    target = f" (ensemble target {psd.rms() * 1e3:.4g} mm)" if psd is not None else ""
    lines.append(f"rms {p.rms() * 1e3:.4g} mm{target}")
    try:
        c = p.classify()
        lines.append(f"fitted: class {iso_class_label(c.gd0)}, Gd(n0) = {c.gd0:.4g} m^3, "
                     f"w = {c.w:.3f}")
    except ValueError as exc:
        lines.append(f"fitted: not classified ({exc})")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Generate, summarise, write."""
    psd = apply_iri_target(args, spectrum_from_args(args))  # --iri
    check_outputs(args.output, args.plot, FORMATS)
    p = profile(psd, args.length, args.dx, seed=args.seed, method=args.method,
                amplitudes=args.amplitudes, n_harmonics=args.harmonics)
    text = summary(p)
    with atomic_paths(args.output, args.plot) as (tmp_out, tmp_plot):
        if tmp_out is not None:
            p.save(tmp_out)
        if tmp_plot is not None:
            from ..plot import plot_profile_summary, save_figure

            save_figure(plot_profile_summary(p), tmp_plot)
    print(text)
    print_iri(args, p, psd)
    for f in (args.output, args.plot):
        if f is not None:
            print(f"wrote {f}")
    return 0
