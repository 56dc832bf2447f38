"""Run the whole validation and write ``REPORT.md`` with its figures.

Usage::

    python validation/run_all.py [--quick] [--out validation] [--workers N] [--jobs N]
                                 [--scheduler tcp://HOST:PORT] [--cases ID ...]
                                 [--no-study] [--no-performance]

The cases run in ``--jobs`` processes (default: the cores available, at most 8), then the study
(``--workers`` processes), then the performance table alone (its rows are timings).

``--quick`` uses few samples and coarse meshes (under 10 minutes on 2 cores); the
full mode runs the study with 30 samples, 6 speeds and classes A-C (hours on 2
cores: run it on a cluster with ``--scheduler``). The report states the runtime.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from validation import (  # noqa: F401
    cases_coherence,
    cases_driveby,
    cases_fem,
    cases_refs,
    cases_roads,
    cases_vbi,
)
from validation import harness as H
from validation import report as R
from vbi_backends.study.pool import default_workers


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status (0 = report written)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few samples, coarse meshes")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent),
                    help="output folder for REPORT.md and figures/ (default: validation/)")
    ap.add_argument("--workers", type=int, default=None, help="study worker processes")
    ap.add_argument("--jobs", type=int, default=None,
                    help="processes running the cases (default: the cores, at most 8)")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address for the study")
    ap.add_argument("--cases", nargs="*", default=None, help="run only these case ids")
    ap.add_argument("--no-study", action="store_true", help="skip the seed paper's study")
    ap.add_argument("--no-performance", action="store_true", help="skip the performance table")
    args = ap.parse_args(argv)
    for name in ("workers", "jobs"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1; got {getattr(args, name)}")
    out = Path(args.out)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ctx = H.Context(quick=args.quick, figures=figures)
    cases = [c for c in H.CASES if args.cases is None or c.id in args.cases]
    results = _run_cases(cases, ctx, args.jobs or min(default_workers(), MAX_DEFAULT_JOBS))
    parts_study = ["## The seed paper's study\n"]
    if args.no_study:
        parts_study.append("Not run (`--no-study`).\n")
    else:
        parts_study += _study(args, out, figures)
        gd = next((r for r in results if r.case.id == "opensees-girder-deck"), None)
        if gd is not None and gd.status == "fail" and gd.outcome is not None:
            parts_study.append(
                f"**Caveat on the girder bridge:** its 3D deck model did not pass the OpenSees "
                f"comparison ([opensees-girder-deck](#opensees-girder-deck): largest "
                f"frequency difference {100 * gd.outcome.error:.1f} % over the first 6 modes, "
                f"against a 2 % tolerance). Its coupled-fem and modal results carry that "
                f"model uncertainty; the continuous slab "
                f"passed ([opensees-deck](#opensees-deck)).\n")
    parts_perf = ["## Performance\n"]
    if args.no_performance:
        parts_perf.append("Not run (`--no-performance`).\n")
    else:
        print("[validation] performance ...", flush=True)
        try:
            from validation import performance

            parts_perf.append(performance.run(args.quick)["markdown"])
        except Exception as exc:
            parts_perf.append(f"**ERROR:** {type(exc).__name__}: {exc}\n\n```\n"
                              f"{traceback.format_exc(limit=-3)}```\n")
    runtime = time.perf_counter() - t0
    R.write(out / "REPORT.md", [R.header(args.quick, runtime), R.summary(results),
                                R.case_sections(results), *parts_study, *parts_perf])
    print(f"[validation] wrote {out / 'REPORT.md'} in {runtime:.0f} s")
    return 0


#: Default cap of ``--jobs`` (each case process holds its own models: ~0.3-1.5 GB).
MAX_DEFAULT_JOBS = 8


def _run_cases(cases: list[H.Case], ctx: H.Context, jobs: int) -> list[H.CaseResult]:
    """Run the cases, in ``jobs`` processes when more than one (results in case order).

    The cases are independent (each writes its own figure); a worker runs one case at a
    time with one MKL thread (``MKL_NUM_THREADS``, unless set), so ``jobs`` processes
    use ``jobs`` cores. A case's runtime is its own process's wall time.
    """
    if jobs <= 1 or len(cases) <= 1:
        results = []
        for c in cases:
            print(f"[validation] {c.id} ...", end="", flush=True)
            results.append(H.run_case(c, ctx))
            print(f" {results[-1].status} ({results[-1].seconds:.1f} s)", flush=True)
        return results
    print(f"[validation] {len(cases)} cases in {jobs} processes ...", flush=True)
    saved = os.environ.get("MKL_NUM_THREADS")
    os.environ.setdefault("MKL_NUM_THREADS", "1")   # inherited by the spawned workers
    try:
        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
            futures = [ex.submit(_case_by_id, c.id, ctx) for c in cases]
            results = []
            for c, f in zip(cases, futures):
                results.append(f.result())
                print(f"[validation] {c.id} {results[-1].status} "
                      f"({results[-1].seconds:.1f} s)", flush=True)
    finally:
        if saved is None:
            os.environ.pop("MKL_NUM_THREADS", None)
    return results


def _case_by_id(case_id: str, ctx: H.Context) -> H.CaseResult:
    """:func:`validation.harness.run_case` of the registered case ``case_id`` (a worker
    process: the case modules are imported with this module)."""
    return H.run_case(next(c for c in H.CASES if c.id == case_id), ctx)


def _study(args: argparse.Namespace, out: Path, figures: Path) -> list[str]:
    from validation import paper_study as P

    parts: list[str] = []
    executor, client = None, None
    try:
        parts.append("### Setup\n")
        parts.append(P.bridges_table())
        if args.scheduler:
            from distributed import Client

            client = Client(args.scheduler)
            executor = client.get_executor()
        print("[validation] study ...", flush=True)
        st = P.run(out, figures, quick=args.quick, workers=args.workers, executor=executor)
        parts.append(
            f"H20-44 at lane offset 0 (wheel tracks at y = +-0.915 m), ISO 8608 class(es) "
            f"{', '.join(st['classes'])}, speeds {', '.join(f'{s:g}' for s in st['speeds'])} "
            f"m/s, descriptions {', '.join(P.DESCRIPTIONS)}, backends "
            f"{', '.join(P.BACKENDS)}, {st['samples']} samples per cell, study seed 20130801; "
            f"run through `vbi_backends.study.run_study` "
            f"({'Dask scheduler ' + args.scheduler if args.scheduler else 'local process pool'}"
            f"); study files in `{out.name}/study-runs/*/study.toml` (not committed). "
            f"Study runtime **{st['runtime']:.0f} s**.\n")
        secs = st["task_seconds"]
        mean = {b: (sum(v) / len(v) if v else 0.0) for b, v in secs.items()}
        # the full grid's crossings per backend (the tyre sub-grid: paper_study.full_grid)
        grid = P.full_grid()
        proj = sum(mean[b] * n for b, n in grid.items())
        if args.quick:
            parts.append(f"Full mode ({sum(grid.values())} crossings: 2 bridges x 3 classes "
                         f"x 6 speeds x {len(P.DESCRIPTIONS)} descriptions x 30 samples, "
                         f"classes {', '.join(P.TYRE_CLASSES)} also with point contact on "
                         f"{', '.join(P.TYRE_BACKENDS)}) projected from the measured mean "
                         f"task times: {proj / 3600:.1f} core-hours, ~{proj / 7200:.1f} h on "
                         f"2 cores.\n")
        parts.append("### Results\n")
        parts.append(st["markdown"])
        print("[validation] lift-off demonstration ...", flush=True)
        lo = P.liftoff_demo(figures)
        st["liftoff"] = lo
        parts.append("### Lift-off demonstration: a bump on the deck\n")
        parts.append(f"![liftoff](figures/{lo['figure']})\n")
        parts.append(lo["table"] + "\n")
        parts.append(R.study_conclusions(st))
    except H.NotRun as exc:
        parts.append(f"**Not run:** {exc}\n")
    except Exception as exc:
        parts.append(f"**ERROR:** {type(exc).__name__}: {exc}\n\n```\n"
                     f"{traceback.format_exc(limit=-4)}```\n")
    finally:
        if client is not None:
            client.close()
    return parts


if __name__ == "__main__":
    sys.exit(main())
