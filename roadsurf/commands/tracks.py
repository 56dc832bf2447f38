"""``roadsurf tracks``: parallel wheel-track profiles with a prescribed coherence."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..coherence import CoherenceFit
from ..files import FORMATS
from ..paths import atomic_paths
from ..profiles import AMPLITUDES
from ..tracks import COHERENCE_OPTIONS, tracks
from ._common import (
    NEGATIVE_LIST,
    add_float_list,
    add_spectrum_arguments,
    check_outputs,
    spectrum_from_args,
)
from .iri import add_iri_option, apply_iri_target, print_iri

NAME = "tracks"
HELP = """Generate parallel wheel-track profiles on one road with a prescribed coherence.

--coherence: isotropic (semi-analytical, default), identical, independent,
surface (the wheel-path lines of the isotropic surface, as rs.surface_strip
gives them: the same tracks as 'isotropic' for the same seed), or a fit file
written by 'roadsurf fit-coherence -o fit.json'. For one --seed, track 0 is
the profile 'roadsurf profile' gives with that seed (every option). Writes
columns x_m,z0_m,z1_m,... with the offsets in the header (-o .csv/.npz/.json)
and a figure of the tracks and their estimated coherence vs the target (--plot).

example:
  roadsurf tracks --class C --offsets -0.915,0.915 --coherence isotropic --length 200 --dx 0.05 -o tracks.csv --plot tracks.png
  roadsurf tracks --class B --offsets -0.9 0.9 --coherence fit.json --seed 3 -o t.npz
"""  # noqa: E501

def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``tracks`` options."""
    parser._negative_number_matcher = NEGATIVE_LIST  # "-0.915,0.915" is a value
    add_spectrum_arguments(parser)
    add_iri_option(parser)
    t = parser.add_argument_group("tracks")
    add_float_list(t, "--offsets", default=[-0.915, 0.915], metavar="Y",
                   help_text="lateral offsets in m, positive to the left, strictly "
                             "increasing (default -0.915,0.915)")
    t.add_argument("--coherence", default="isotropic",
                   help=f"{', '.join(COHERENCE_OPTIONS)}, or a fit .json file "
                        "(default isotropic)")
    t.add_argument("--length", type=float, default=200.0, help="length in m (default 200)")
    t.add_argument("--dx", type=float, default=0.05, help="spacing in m (default 0.05)")
    t.add_argument("--seed", type=int, default=None, help="random seed (non-negative integer)")
    t.add_argument("--amplitudes", default="deterministic", choices=AMPLITUDES,
                   help="amplitude model (default deterministic)")
    t.add_argument("--n-modes", type=int, default=None,
                   help=argparse.SUPPRESS)  # no option uses it since 'surface' is paired
                                            # with 'isotropic'; kept so old scripts get
                                            # tracks' one-line explanation, not a usage error
    o = parser.add_argument_group("output")
    o.add_argument("-o", "--output", type=Path, default=None,
                   help="tracks file (.csv, .npz, .json)")
    o.add_argument("--plot", type=Path, default=None, help="figure file (.png, .pdf, ...)")


def read_fit(path: Path, name: str = "--coherence") -> CoherenceFit:
    """A coherence fit file (:meth:`CoherenceFit.read`); errors name the option and the file."""
    if path.suffix.lower() != ".json" or not path.is_file():
        raise ValueError(f"{name} must be one of {', '.join(COHERENCE_OPTIONS)} or an "
                         f"existing fit .json file; got {str(path)!r}")
    try:
        return CoherenceFit.read(path)
    except ValueError as exc:
        raise ValueError(f"{name} {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Generate, summarise, write."""
    psd = apply_iri_target(args, spectrum_from_args(args))
    check_outputs(args.output, args.plot, FORMATS)
    coh: object = args.coherence
    if args.coherence not in COHERENCE_OPTIONS:
        coh = read_fit(Path(args.coherence))
    t = tracks(psd, args.offsets, args.length, args.dx, coherence=coh, seed=args.seed,
               amplitudes=args.amplitudes, n_modes=args.n_modes)
    with atomic_paths(args.output, args.plot) as (tmp_out, tmp_plot):
        if tmp_out is not None:
            t.save(tmp_out)
        if tmp_plot is not None:
            from ..plot import plot_tracks, save_figure

            save_figure(plot_tracks(t), tmp_plot)
    print(repr(t))
    rms = ", ".join(f"{v * 1e3:.4g}" for v in t.z.std(axis=1))
    print(f"rms per track (mm): {rms} (ensemble target {psd.rms() * 1e3:.4g} mm)")
    print_iri(args, t, psd)
    for p in (args.output, args.plot):
        if p is not None:
            print(f"wrote {p}")
    return 0
