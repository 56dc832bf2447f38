"""``roadsurf iri``: International Roughness Index (ASTM E1926) of a profile or tracks file.

Also the ``--iri`` target option shared by ``roadsurf profile`` and ``roadsurf tracks``
(:func:`add_iri_option`, :func:`apply_iri_target`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..files import FORMATS, read_columns, write_columns
from ..iri import hri, iri, mri
from ..paths import atomic_path
from ..psd import RoadPSD

NAME = "iri"
HELP = """International Roughness Index (ASTM E1926, m/km) of a measured or generated road.

Reads a profile file (columns x_m,z_m) or a tracks file (x_m,z0_m,z1_m,...;
.csv, .npz, .json or .erd, format from the suffix) and prints the IRI of
each track, and for two or more tracks the MRI (mean of the IRI of tracks 0
and 1) and the HRI (IRI of their average). With --segment L the values are
reported per segment of L m (start, end, IRI); -o writes that table
(columns start_m,end_m,iri0_m_per_km,...).

The Golden Car at 80 km/h, 250 mm moving average when dx < 0.25 m, 11 m
lead-in slope initialisation, exact state-transition discretisation; see
docs/iri.md.

example:
  roadsurf iri profile.csv
  roadsurf iri tracks.erd --segment 100 -o iri.csv
"""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the ``iri`` options."""
    parser.add_argument("input", type=Path, help=f"profile or tracks file ({', '.join(FORMATS)})")
    parser.add_argument("--segment", type=float, default=None,
                        help="report per segment of this length, m (e.g. 100)")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="write the per-segment table (.csv, .npz or .json; needs --segment)")


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``x`` (nx,) and ``z`` (n_tracks, nx) from a profile or tracks file."""
    c = read_columns(path)
    if "z_m" in c.columns:
        return c["x_m"], c["z_m"][None, :]
    zs = []
    while f"z{len(zs)}_m" in c.columns:
        zs.append(c[f"z{len(zs)}_m"])
    if not zs:
        raise ValueError(f"{path}: needs a z_m column (profile) or z0_m, z1_m, ... (tracks); "
                         f"found {', '.join(c.names)}")
    return c["x_m"], np.vstack(zs)


class _Road:
    """Duck-typed (x, z) holder for :func:`roadsurf.iri.hri`."""

    def __init__(self, x: np.ndarray, z: np.ndarray) -> None:
        self.x, self.z = x, z


def run(args: argparse.Namespace) -> int:
    """Compute and print the indices; optionally write the segment table."""
    if args.output is not None:
        if args.segment is None:
            raise ValueError("-o/--output writes the per-segment table: give --segment too")
        if args.output.suffix.lower() not in (".csv", ".npz", ".json"):
            raise ValueError(f"-o/--output must end with .csv, .npz or .json; "
                             f"got {str(args.output)!r}")
    x, z = _read(args.input)
    road = _Road(x, z)
    if args.segment is None:
        vals = iri(z, x=x)
        for i, v in enumerate(vals):
            print(f"IRI track {i}: {v:.4f} m/km")
        if z.shape[0] >= 2:
            print(f"MRI (tracks 0, 1): {mri(road):.4f} m/km")
            print(f"HRI (tracks 0, 1): {hri(road):.4f} m/km")
        return 0
    seg = iri(z, x=x, segment=args.segment)
    heads = [f"IRI{i}" for i in range(z.shape[0])]
    print("start_m  end_m  " + "  ".join(heads) + "   (m/km)")
    for row in seg.rows():
        print(f"{row[0]:8.2f} {row[1]:8.2f} " + " ".join(f"{v:8.4f}" for v in row[2:]))
    if args.output is not None:
        cols = {"start_m": seg.start, "end_m": seg.end}
        cols.update({f"iri{i}_m_per_km": v for i, v in enumerate(np.atleast_2d(seg.iri))})
        with atomic_path(args.output, "-o/--output") as tmp:
            write_columns(tmp, cols, {"source": str(args.input), "segment_m": args.segment})
        print(f"wrote {args.output}")
    return 0


# ----------------------------------------------------------------------------
# --iri for `roadsurf profile` and `roadsurf tracks`
# ----------------------------------------------------------------------------

def add_iri_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--iri TARGET`` (m/km): scale the spectrum to that expected IRI."""
    parser.add_argument("--iri", type=float, default=None, metavar="M_PER_KM",
                        help="target expected IRI in m/km: Gd(n0) of the ISO spectrum "
                             "(waviness --w, band --n-min/--n-max) is set so that the "
                             "ensemble-mean IRI is this value; not with --class/--gd0")


def apply_iri_target(args: argparse.Namespace, psd: RoadPSD) -> RoadPSD:
    """``psd`` scaled to ``args.iri`` (unchanged when ``--iri`` is not given)."""
    if getattr(args, "iri", None) is None:
        return psd
    if args.road_class is not None or args.gd0 is not None:
        raise ValueError("give only one of --class, --gd0 or --iri")
    return psd.scaled_to_iri(args.iri)


def print_iri(args: argparse.Namespace, road: object, psd: RoadPSD) -> None:
    """With ``--iri``: print the generated road's IRI per track and the ensemble target."""
    if getattr(args, "iri", None) is None:
        return
    vals = np.atleast_1d(iri(road))
    shown = ", ".join(f"{v:.3f}" for v in vals)
    print(f"IRI (m/km): {shown} (ensemble target {float(psd.expected_iri()):.3f}, "
          f"Gd(n0) = {psd(np.array([0.1]))[0]:.4g} m^3)")
