"""``roadsurf surface``: generate a 2D isotropic road surface; export (OpenCRG, NPZ); plot."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..files import CRG_FORMATS, SURFACE_FORMATS
from ..isotropic import isotropic_spectrum
from ..paths import atomic_paths
from ..psd import ISO8608, iso_class_label
from ..surface import DEFAULT_MODES, DEFAULT_PAD, METHODS, Surface, surface
from ._common import (
    NEGATIVE_LIST,
    add_float_list,
    add_spectrum_arguments,
    check_outputs,
    spectrum_from_args,
)

NAME = "surface"
HELP = """Generate a homogeneous isotropic 2D road surface from an ISO 8608 spectrum.

Every straight line of the surface has the ISO spectrum on [n_min, n_max];
wheel tracks taken from it have the physical coherence. Prints a summary;
writes the surface with -o (.crg = OpenCRG through pyopencrg, read by
CarMaker, VTD, Simpack, Adams...; .npz = numpy arrays x_m, y_m, z_m + JSON
metadata) and a figure with --plot (plan view with a colour bar, and the PSDs
of the lines at --offsets against the target). Lateral positions y are
centred on the road axis, positive to the left.

example:
  roadsurf surface --class C --length 100 --width 4 --dx 0.05 --seed 1 -o road.crg --plot road.png
  roadsurf surface --class B --length 50 --width 3.5 --dx 0.02 --method randomization -o b.npz
  roadsurf surface --class C --length 60 --offsets -0.9,0.9 -o road.crg --crg-format KDBI
"""

#: Default lines of the PSD panel: the two wheel tracks of a 1.83 m gauge.
DEFAULT_OFFSETS = (-0.915, 0.915)


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``surface`` options."""
    parser._negative_number_matcher = NEGATIVE_LIST  # "-0.915,0.915" is a value
    add_spectrum_arguments(parser)
    s = parser.add_argument_group("sampling")
    s.add_argument("--length", type=float, default=100.0, help="length in m (default 100)")
    s.add_argument("--width", type=float, default=4.0, help="width in m (default 4)")
    s.add_argument("--dx", type=float, default=0.05,
                   help="longitudinal spacing in m, <= 1/(2 n_max) (default 0.05)")
    s.add_argument("--dy", type=float, default=None,
                   help="lateral spacing in m, <= 1/(2 n_max) (default: dx)")
    s.add_argument("--seed", type=int, default=None,
                   help="random seed, a non-negative integer (default: fresh entropy, "
                        "recorded in the output metadata)")
    s.add_argument("--method", default="fft", choices=METHODS, help="generator (default fft)")
    s.add_argument("--modes", type=int, default=None,
                   help=f"plane waves of --method randomization (default {DEFAULT_MODES})")
    s.add_argument("--pad", type=float, default=None,
                   help=f"FFT padding in units of 1/n_min, >= 1 (default {DEFAULT_PAD:g})")
    o = parser.add_argument_group("output")
    o.add_argument("-o", "--output", type=Path, default=None,
                   help=f"surface file ({', '.join(SURFACE_FORMATS)})")
    o.add_argument("--crg-format", default=None, choices=CRG_FORMATS,
                   help="OpenCRG data format, only with -o FILE.crg (default KRBI, binary "
                        "float32)")
    o.add_argument("--plot", type=Path, default=None,
                   help="figure file (.png, .pdf, .svg, ...)")
    add_float_list(o, "--offsets", default=None, metavar="Y",
                   help_text="lateral positions (m) of the lines in the PSD panel (default "
                             "-0.915,0.915 if the road is wide enough, else 0)")



def _offsets(args: argparse.Namespace) -> list[float]:
    """Validated PSD-panel offsets, before any generation work."""
    dy = args.dx if args.dy is None else args.dy
    if not (args.width > 0 and dy > 0):
        return [0.0]  # surface() reports the bad size with its own message
    half = 0.5 * round(args.width / dy) * dy
    if args.offsets is None:
        return list(DEFAULT_OFFSETS) if half >= DEFAULT_OFFSETS[1] else [0.0]
    bad = [y for y in args.offsets if not abs(y) <= half * (1 + 1e-9)]
    if bad:
        raise ValueError(f"--offsets {', '.join(f'{y:g}' for y in bad)} m lie outside the "
                         f"surface: the lines span [{-half:g}, {half:g}] m (--width "
                         f"{args.width:g}); give offsets within it or a wider road")
    return list(args.offsets)


def summary(s: Surface) -> str:
    """A few lines describing a generated surface."""
    psd = s.psd
    lines = []
    if isinstance(psd, ISO8608):
        lines.append(f"ISO 8608 class {iso_class_label(psd.gd0)}: Gd(n0) = {psd.gd0:.6g} m^3, "
                     f"w = {psd.w:g}, band {psd.n_min:g}-{psd.n_max:g} cycles/m")
    seed = (s.seed or {}).get("entropy", "generator")
    lines.append(f"length {s.length:g} m x width {s.width:g} m, dx {s.dx:g} m, dy {s.dy:g} m, "
                 f"{s.ny} x {s.nx} points, method {s.method}, seed {seed}")
    if psd is not None:
        iso = isotropic_spectrum(psd)
        lines.append(f"rms {s.rms() * 1e3:.4g} mm (ensemble target "
                     f"{np.sqrt(iso.line_variance) * 1e3:.4g} mm of a line along x: band "
                     f"{psd.rms() * 1e3:.4g} mm plus the leakage below n_min)")
    else:
        lines.append(f"rms {s.rms() * 1e3:.4g} mm")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Generate, summarise, write."""
    psd = spectrum_from_args(args)
    check_outputs(args.output, args.plot, SURFACE_FORMATS)
    if args.crg_format is not None and (args.output is None
                                        or args.output.suffix.lower() != ".crg"):
        raise ValueError(f"--crg-format {args.crg_format} applies to OpenCRG output only "
                         f"(-o FILE.crg); got -o {args.output}")
    offsets = _offsets(args)
    s = surface(psd, args.length, args.width, args.dx, dy=args.dy, seed=args.seed,
                method=args.method, n_modes=args.modes, pad=args.pad)
    text = summary(s)
    with atomic_paths(args.output, args.plot) as (tmp_out, tmp_plot):
        if tmp_out is not None:
            s.save(tmp_out, crg_format=args.crg_format)
        if tmp_plot is not None:
            from ..plot import plot_surface_summary, save_figure

            save_figure(plot_surface_summary(s, offsets=offsets), tmp_plot)
    print(text)
    for f in (args.output, args.plot):
        if f is not None:
            print(f"wrote {f}")
    return 0
