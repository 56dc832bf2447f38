"""``vbi measured``: analyse a measured left/right pair as a study would."""

from __future__ import annotations

import argparse
import json

NAME = "measured"
HELP = """Analyse a measured left/right profile pair (ERD, CSV, NPZ or JSON tracks).

Prints what a study with [road] measured = FILE uses (roadsurf.analyse_measured):
the content band and the tabulated spectrum, the ISO 8608 class, IRI of each
line, HRI and MRI (m/km), and the coherence model fitted over the content band.
--fit writes the coherence fit (a study description file or 'roadsurf tracks
--coherence'); --psd writes the spectrum table, which a scenario's or a study's
[road] psd = "FILE" reads (or roadsurf.psd_from_dict).

example:
  vbi measured pair.erd --fit pair_fit.json --psd pair_psd.json
"""


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="measured pair: ERD, CSV, NPZ or JSON tracks file")
    parser.add_argument("--offsets", type=float, nargs=2, default=None,
                        metavar=("Y_RIGHT", "Y_LEFT"),
                        help="lateral offsets of the two lines, m, right first (Y_RIGHT < "
                             "Y_LEFT, y positive to the left; if the file has none)")
    parser.add_argument("--model", default="bessel",
                        help="coherence model to fit (roadsurf fit-coherence --list-models)")
    parser.add_argument("--fit", default=None, help="write the coherence fit (.json)")
    parser.add_argument("--psd", default=None, help="write the spectrum table (.json)")


def _check_json(path: str | None, name: str) -> None:
    from roadsurf.paths import check_output_path

    if path is None:
        return
    if not path.lower().endswith(".json"):
        raise ValueError(f"{name} {path!r}: must end in .json")
    check_output_path(path, name)


def run(args: argparse.Namespace) -> int:
    from roadsurf.measured import analyse_measured
    from roadsurf.paths import atomic_path
    from vbi_backends.builders import read_measured

    _check_json(args.fit, "--fit")
    _check_json(args.psd, "--psd")
    road = read_measured(args.file, args.offsets, "file")
    m = analyse_measured(road, model=args.model)
    lo, hi = m.psd.band
    print(f"{args.file}: 2 lines at y = {road.y.tolist()} m (separation {m.separation:g} m), "
          f"{road.x[-1] - road.x[0]:g} m at dx = {road.dx:g} m")
    print(f"content band [{lo:.5g}, {hi:.5g}] cycles/m, Welch segments of {m.nperseg} samples")
    for i, c in enumerate(m.classification):
        print(f"line {i}: ISO 8608 class {c.road_class} (Gd(n0) = {c.gd0:.4g} m^3, "
              f"w = {c.w:.3g}), IRI {m.iri[i]:.4f} m/km")
    print(f"HRI {m.hri:.4f} m/km, MRI {m.mri:.4f} m/km")
    vals = ", ".join(f"{k} = {v:.5g}" for k, v in m.coherence.values.items())
    print(f"coherence fit ({m.coherence.model}): {vals}; max |error| "
          f"{m.coherence.max_error:.3g}, rms {m.coherence.rms_error:.3g} (Welch scatter)")
    if args.fit:
        with atomic_path(args.fit, "--fit") as tmp:
            tmp.write_text(m.coherence.to_json(), encoding="utf-8")
    if args.psd:
        with atomic_path(args.psd, "--psd") as tmp:
            tmp.write_text(json.dumps(m.psd.to_dict(), indent=1), encoding="utf-8")
    return 0
