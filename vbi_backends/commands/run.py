"""``vbi run``: simulate one scenario file."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "run"
HELP = """Simulate one scenario (TOML) and write the result.

The scenario format is documented in docs/vbi.md and in
vbi_backends.scenario_io; examples ship in vbi_backends/data/scenarios
(--example NAME runs one). Prints a JSON summary (DAF, DLC, lift-offs, body
acceleration RMS) on stdout.

examples:
  vbi run scenario.toml --backend planar -o result.npz --plot result.png
  vbi run --example h20_bump -o result.npz
  vbi run deck.toml -o result.npz --forces forces.npz --elements 101,102

--forces writes the section forces (docs/imports.md): an imported OpenSees /
ospgrillage bridge's element forces (--elements, default every element with
recorded forces) and support reactions, or a girder deck's girder moments at
--section (default the first midspan); the summary gains their peaks. It needs
the coupled-fem backend (the DOF history is then kept) or modal.
"""


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default=None, help="scenario TOML file")
    parser.add_argument("--example", default=None,
                        help="run a shipped example scenario instead (name without .toml)")
    parser.add_argument("--backend", default=None,
                        help="backend name (default: the file's 'backend', else planar)")
    parser.add_argument("-o", "--output", default=None,
                        help="result file; must end in .npz (the Result format)")
    parser.add_argument("--plot", default=None,
                        help="figure file; the suffix picks the format (.png, .pdf, .svg, ...)")
    parser.add_argument("--forces", default=None,
                        help="section-force file (.npz): element forces and reactions of an "
                             "imported bridge, girder moments of a girder deck")
    parser.add_argument("--elements", default=None,
                        help="with --forces: comma-separated element tags of an imported "
                             "bridge (default: every element with recorded forces)")
    parser.add_argument("--section", type=float, default=None,
                        help="with --forces on a girder deck: section x of the girder "
                             "moments, m (default: the first midspan)")


#: Suffix of the ``-o`` result file (:meth:`vbi_backends.Result.to_npz`).
RESULT_SUFFIXES = (".npz",)


def check_suffix(path: str, allowed: tuple[str, ...] | list[str], name: str) -> None:
    """Refuse an output file whose suffix is not one of ``allowed`` (roadsurf's rule).

    Raises
    ------
    ValueError
        Naming the option, the file and the allowed suffixes.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        raise ValueError(f"{name} {path!r}: unknown file type {suffix or '(none)'!r}; "
                         f"allowed: {', '.join(allowed)}")


def _figure_suffixes() -> list[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(f".{k}" for k in FigureCanvasBase.get_supported_filetypes())


def _example_path(name: str):
    from importlib import resources

    folder = resources.files("vbi_backends.data").joinpath("scenarios")
    names = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
    if name not in names:
        raise ValueError(f"--example must be one of {names}; got {name!r}")
    return folder.joinpath(f"{name}.toml")


def _element_tags(text: str | None) -> list[int] | None:
    """``--elements "1,2,5"`` as ints (None: not given)."""
    if text is None:
        return None
    try:
        tags = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        tags = []
    if not tags:
        raise ValueError(f"--elements must be comma-separated element tags (integers); "
                         f"got {text!r}")
    return tags


def _check_forces(args: argparse.Namespace, sc, backend: str, options: dict) -> dict:
    """Check the ``--forces`` request before the run; the backend options it needs."""
    from roadsurf.paths import check_output_path
    from vbi_backends.section_forces import FORCE_BACKENDS, check_elements, has_section_forces

    if args.forces is None:
        if args.elements is not None or args.section is not None:
            raise ValueError("--elements and --section go with --forces FILE")
        return options
    check_suffix(args.forces, RESULT_SUFFIXES, "--forces")
    check_output_path(args.forces, "--forces")
    if not has_section_forces(sc.bridge):
        raise ValueError(f"--forces needs an imported bridge (opensees / ospgrillage) or a "
                         f"girder deck; got {sc.bridge.name!r}")
    if backend not in FORCE_BACKENDS:
        raise ValueError(f"--forces needs backend {' or '.join(FORCE_BACKENDS)}; "
                         f"got {backend!r}")
    tags = _element_tags(args.elements)
    if tags is not None:
        check_elements(sc.bridge, tags, "--elements")
    if backend == "coupled-fem":
        return {**options, "store_dofs": True}
    return options


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from roadsurf.paths import atomic_path, check_output_path
    from vbi_backends import simulate
    from vbi_backends.scenario_io import load_scenario
    from vbi_backends.section_forces import peaks, section_forces

    if (args.scenario is None) == (args.example is None):
        raise ValueError("give a scenario file or --example NAME (exactly one)")
    path = args.scenario if args.scenario is not None else _example_path(args.example)
    if args.output:
        check_suffix(args.output, RESULT_SUFFIXES, "-o/--output")
        check_output_path(args.output, "-o/--output")
    if args.plot:
        check_suffix(args.plot, _figure_suffixes(), "--plot")
        check_output_path(args.plot, "--plot")
    sc, backend, options = load_scenario(path)
    backend = args.backend or backend
    options = _check_forces(args, sc, backend, options)
    res = simulate(sc, backend=backend, **options)
    summary = res.summary()
    forces = None
    if args.forces:
        forces = section_forces(res, sc, _element_tags(args.elements), args.section)
        summary.update(peaks(forces))
    if args.output:
        with atomic_path(args.output, "-o/--output") as tmp:
            res.to_npz(tmp)
    if args.plot:
        with atomic_path(args.plot, "--plot") as tmp:
            res.plot(tmp)
    if forces is not None:
        with atomic_path(args.forces, "--forces") as tmp:
            np.savez_compressed(tmp, **forces)
    print(json.dumps(summary, indent=2))
    return 0
