"""``vbi driveby``: run (or resume) a drive-by monitoring benchmark."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .study import add_runner_arguments, run_benchmark

try:  # Python >= 3.11
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10 (the tomli dependency)
    import tomli as tomllib

NAME = "driveby"
HELP = """Run a drive-by bridge-monitoring benchmark: damage states x roughness classes x
road descriptions x speeds x samples, an instrumented vehicle crossing a deck.

The file is a study file with a [driveby] table (classes, damage states, sensor,
search band; docs/driveby.md). It runs through the study runner (resumable: rerun the
same command; the same results whatever the number of workers) into <output>/study/,
then writes <output>/dataset.csv + dataset.npz (one row per crossing, labelled),
data_dictionary.md and the score card report.md with figures/. Without a file it runs
the shipped template (48 crossings, well under a minute on 2 cores). `vbi study FILE`
runs the same file the same way.

examples:
  vbi driveby --template > driveby.toml         # a commented benchmark file to edit
  vbi driveby driveby.toml -o driveby-results --workers 2
  vbi driveby driveby.toml -o results --scheduler tcp://10.0.0.5:8786
"""


def register(parser: argparse.ArgumentParser) -> None:
    add_runner_arguments(parser, "benchmark", "the shipped template")
    parser.add_argument("--no-figures", dest="figures", action="store_false",
                        help="write the score card without the PNG figure")
    parser.add_argument("--template", action="store_true",
                        help="print the commented template benchmark file, run nothing")


def template_path() -> Path:
    """Path of the shipped drive-by template (``vbi driveby --template`` prints it)."""
    from importlib import resources

    return Path(str(resources.files("vbi_backends") / "data" / "studies" / "driveby.toml"))


def load(path: str | None) -> tuple[Any, Any]:
    """The study and drive-by configuration of a benchmark file (default the template)."""
    from vbi_backends.driveby.benchmark import driveby_study

    p = template_path() if path is None else Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not valid TOML ({exc})") from None
    return driveby_study(data, source=str(p))


def run(args: argparse.Namespace) -> int:
    if args.template:
        sys.stdout.write(template_path().read_text(encoding="utf-8"))
        return 0
    if args.workers is not None and args.workers < 1:
        from vbi_backends.study import StudyError

        raise StudyError(f"--workers must be >= 1; got {args.workers}")
    study, cfg = load(args.file)
    if args.samples is not None:
        study = study.with_overrides(samples=args.samples)
    return run_benchmark(args, study, cfg, cluster_limit=False)
