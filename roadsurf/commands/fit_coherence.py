"""``roadsurf fit-coherence``: fit a closed-form coherence model, save it as JSON."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..coherence import coherence_models, fit_coherence
from ..files import read_columns
from ..paths import atomic_paths, check_output_path, check_suffix
from ..psd import psd_from_dict
from ._common import (
    NEGATIVE_LIST,
    add_float_list,
    add_spectrum_arguments,
    check_plot_path,
    spectrum_from_args,
)

NAME = "fit-coherence"
HELP = """Fit a closed-form coherence model gamma(2 pi n b) by least squares.

Either to the semi-analytical coherence of an isotropic ISO 8608 road
(--class/--gd0/--w and the band) at the separations --b, or to the Welch
coherence of a measured pair of parallel profiles (--measured FILE with
columns x_m,z0_m,z1_m, e.g. written by 'roadsurf tracks'), weighted by its
confidence. Prints the parameters and errors; writes the fit as JSON with -o
(read it back with CoherenceFit.read, or pass it to
'roadsurf tracks --coherence fit.json') and a figure with --plot.
--model: default bessel (as the API's fit_coherence). A parameter that a
--measured fit cannot determine (c0, c1, c2 of edge-matern act only through
n/n_max, and a measured pair has no band limit) is printed as "not fitted".
--list-models prints the registered models.

example:
  roadsurf fit-coherence --class C --b 0.5,1.83,3 -o fit.json --plot fit.png
  roadsurf fit-coherence --list-models
  roadsurf fit-coherence --measured pair.csv --b 1.8 --model exp-power -o measured_fit.json
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``fit-coherence`` options."""
    parser._negative_number_matcher = NEGATIVE_LIST  # "-1,2" is a (bad) value, not an option
    add_spectrum_arguments(parser, "spectrum (semi-analytical fit)")
    f = parser.add_argument_group("fit")
    add_float_list(f, "--b", default=None, metavar="B",
                   help_text="separation(s) in m (required; one value with --measured, "
                             "default there: the offsets in the file)")
    f.add_argument("--model", default="bessel",
                   help=f"model name: {', '.join(coherence_models())} (default bessel, "
                        f"as fit_coherence)")
    f.add_argument("--measured", type=Path, default=None,
                   help="fit the coherence of the pair z0_m, z1_m in this file instead")
    f.add_argument("--nperseg", type=int, default=None,
                   help="--measured: Welch segment length in samples")
    f.add_argument("--list-models", action="store_true", help="list the models and exit")
    o = parser.add_argument_group("output")
    o.add_argument("-o", "--output", type=Path, default=None, help="fit file (.json)")
    o.add_argument("--plot", type=Path, default=None, help="figure file (.png, .pdf, ...)")


def run(args: argparse.Namespace) -> int:
    """Fit, print, write."""
    if args.list_models:
        for name, formula in coherence_models().items():
            print(f"{name}: {formula}")
        return 0
    if args.output is not None:
        check_output_path(args.output, "-o/--output")
        check_suffix(args.output, (".json",), "-o/--output")
    if args.plot is not None:
        check_plot_path(args.plot)
    if args.nperseg is not None and args.measured is None:
        raise ValueError(f"--nperseg {args.nperseg} applies only with --measured (the Welch "
                         f"segment of a measured pair); the semi-analytical fit has none")
    if args.measured is not None:
        spec = (("--class", args.road_class), ("--gd0", args.gd0))
        given = [flag for flag, v in spec if v is not None]
        if given:
            raise ValueError(f"{' and '.join(given)} describe the spectrum of a semi-analytical "
                             f"fit and cannot be combined with --measured (the measured pair "
                             f"is fitted as it is)")
        c = read_columns(args.measured, required=("x_m", "z0_m", "z1_m"))
        if args.b is None:
            off = c.meta.get("offsets_m")
            if not (isinstance(off, list) and len(off) >= 2):
                raise ValueError(f"--b is required: {args.measured} has no offsets_m metadata")
            b = [abs(float(off[1]) - float(off[0]))]
        else:
            b = args.b
        # a generated pair records its spectrum: fit inside its band (no power outside)
        band = None
        if isinstance(c.meta.get("psd"), dict):
            p = psd_from_dict(c.meta["psd"])
            band = [p.n_min, p.n_max]
        fit = fit_coherence(b=b, model=args.model, measured=(c["x_m"], c["z0_m"], c["z1_m"]),
                            nperseg=args.nperseg, n=band)
    else:
        if args.b is None:
            raise ValueError("--b is required: separation(s) in m, e.g. --b 0.5,1.83,3")
        psd = spectrum_from_args(args)
        fit = fit_coherence(psd, args.b, model=args.model)
    with atomic_paths(args.output, args.plot) as (tmp_out, tmp_plot):
        if tmp_out is not None:
            tmp_out.write_text(fit.to_json() + "\n", encoding="utf-8")
        if tmp_plot is not None:
            from ..plot import plot_coherence_fit, save_figure

            save_figure(plot_coherence_fit(fit).figure, tmp_plot)
    print(repr(fit))
    for k, v in fit.values.items():
        err = fit.stderr[k]
        if not fit.params[k].vary:
            print(f"  {k} = {v:.6g} (not fitted: acts only through n/n_max, and a measured "
                  f"pair has no band limit)")
            continue
        print(f"  {k} = {v:.6g}" + ("" if err is None else f" +/- {err:.2g}"))
    print(f"  max |error| {fit.max_error:.4g}, rms {fit.rms_error:.4g} over "
          f"{fit.n.size} frequencies x {fit.b.size} separation(s)")
    for p in (args.output, args.plot):
        if p is not None:
            print(f"wrote {p}")
    return 0

