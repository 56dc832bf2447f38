"""``vbi study``: run (or resume) a model-fidelity comparison study."""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10 (the tomli dependency)
    import tomli as tomllib

NAME = "study"
HELP = """Run a paired Monte Carlo study: samples x speeds x road descriptions x backends.

Every finished task is committed at once to <output>/study.sqlite; rerunning the
same command resumes and computes only the missing (and failed) tasks. Writes
metrics.csv (one row per task), summary.csv (mean, std, percentiles, paired
differences against the reference description with confidence intervals) and
report.md with figures. Without a study file, runs the small built-in demo study.
A file with a [driveby] table is a drive-by benchmark: it runs exactly as
`vbi driveby FILE` (store in <output>/study/, dataset and score card in <output>/).

Output files that you edited since the study wrote them (e.g. report.md) are
kept: the new content goes to report.new.md etc. (--overwrite replaces them).
A failed task prints one line; its traceback is kept in the store
(--show-failures prints them).

examples:
  vbi study --template > my_study.toml        # a commented study file to edit
  vbi study                                   # the built-in demo study
  vbi study study.toml -o results/ --workers 2
  vbi study study.toml -o results/ --scheduler tcp://10.0.0.5:8786
  vbi study -o results/ --show-failures       # the full tracebacks of failed tasks
"""


def add_runner_arguments(parser: argparse.ArgumentParser, what: str, default: str) -> None:
    """The options of every command that runs a grid through the study runner.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    what : str
        What the file holds, for the help texts (``"study"``, ``"benchmark"``).
    default : str
        What runs without a file, for the help text.
    """
    parser.add_argument("file", nargs="?", default=None,
                        help=f"{what} TOML file (default: {default})")
    parser.add_argument("-o", "--output", default=None,
                        help="output folder (default: ./<study name>-results)")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="run on a Dask cluster, e.g. tcp://HOST:8786 (extra 'dask')")
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="seconds to wait for the Dask scheduler (default 10)")
    parser.add_argument("--samples", type=int, default=None,
                        help=f"override the number of samples (a grown {what} resumes)")
    parser.add_argument("--force", action="store_true",
                        help=f"discard an output folder that holds a different {what} or "
                             "results of other code")


def register(parser: argparse.ArgumentParser) -> None:
    add_runner_arguments(parser, "study", "the built-in demo study")
    parser.add_argument("--batch", type=int, default=None, metavar="N",
                        help="tasks per executor call (default: 4 with --scheduler, which "
                             "amortises Dask's per-call round trip; locally 16 for the "
                             "default simulation, whose crossings of one cell then advance "
                             "together, else 1)")
    parser.add_argument("--keep-other-code", action="store_true",
                        help="resume results that another version of the code (or of the "
                             "task function's module) computed (default: refused)")
    parser.add_argument("--progress", dest="progress", action="store_true", default=None,
                        help="always show the progress bar (default: only on a terminal)")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="never show the progress bar")
    parser.add_argument("--no-figures", dest="figures", action="store_false",
                        help="write the tables and report without the PNG figures")
    parser.add_argument("--dry-run", action="store_true",
                        help="validate the study and print the grid, run nothing")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace output files edited since the study wrote them "
                             "(default: keep them, write <name>.new<suffix>)")
    parser.add_argument("--show-failures", action="store_true",
                        help="print the failed tasks of the output folder with their full "
                             "tracebacks, run nothing")
    parser.add_argument("--template", action="store_true",
                        help="print a commented template study file (runs as is), run nothing")


@contextlib.contextmanager
def _interrupt_handlers() -> Iterator[None]:
    """Ctrl-C and SIGTERM stop the run cleanly in this process only.

    Both raise :class:`KeyboardInterrupt` here (so the pool is stopped and every
    committed task stays). A worker process forked before it resets its own
    handlers inherits these: there SIGINT is ignored (the parent stops the
    pool) and SIGTERM ends the process quietly, never with a traceback.
    """
    owner = os.getpid()

    def handler(signum: int, frame: Any) -> None:
        if os.getpid() == owner:
            raise KeyboardInterrupt
        if signum == signal.SIGTERM:      # pragma: no cover - runs in a starting worker
            os._exit(128 + signum)

    sigs = (signal.SIGINT, signal.SIGTERM)
    try:
        old = [signal.signal(s, handler) for s in sigs]
    except ValueError:  # not in the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in zip(sigs, old):
            signal.signal(s, h)


#: A Dask scheduler address: ``[protocol://]host[:port]`` (checked before connecting).
SCHEDULER_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ws|wss|ucx|inproc)://)?(?:[A-Za-z0-9._-]+|\[[0-9A-Fa-f:.]+\])"
    r"(?::[0-9]{1,5})?/?$")


def connect_scheduler(address: str, timeout: float) -> Any:
    """Connect a ``dask.distributed`` client; a clear :class:`ValueError` if unreachable.

    The address form (:data:`SCHEDULER_ADDRESS`, e.g. ``tcp://10.0.0.5:8786``) is
    checked first, so a malformed one is refused at once (no connection attempt).
    """
    from vbi_backends.study import StudyError

    if not isinstance(address, str) or not SCHEDULER_ADDRESS.match(address):
        raise StudyError(f"--scheduler {address!r} is not a Dask scheduler address: give "
                         f"[protocol://]host[:port], e.g. tcp://10.0.0.5:8786 (protocols "
                         f"tcp, tls, ws, wss, ucx, inproc)")
    try:
        from distributed import Client
    except ImportError:
        raise StudyError("--scheduler needs dask.distributed: pip install "
                         "'roadsurf-vbi[dask]'") from None
    if timeout <= 0:
        raise StudyError(f"--timeout must be > 0 seconds; got {timeout!r}")
    try:
        return Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise StudyError(f"--scheduler {address!r}: cannot reach the Dask scheduler within "
                         f"{timeout:g} s ({type(exc).__name__}: {msg})") from None


def template_path() -> Path:
    """Path of the shipped template study (``vbi study --template`` prints it)."""
    from importlib import resources

    return Path(str(resources.files("vbi_backends") / "data" / "studies" / "template.toml"))


def show_failures(out: Path) -> int:
    """Print the failed tasks stored in ``out`` (or in ``out/study``, the store of a
    drive-by benchmark) with their full tracebacks; exit status."""
    from vbi_backends.study.store import STORE_NAME, read_failures

    if not (out / STORE_NAME).exists() and (out / "study" / STORE_NAME).exists():
        out = out / "study"                  # a drive-by benchmark's folder
    failures = read_failures(out)
    if not failures:
        print(f"no failed task in {out}")
        return 0
    for f in failures:
        print(f"=== task {f['key']} (attempts: {f['attempts']}, worker: {f['worker']})")
        print((f["error"] or "").rstrip("\n"))
    print(f"{len(failures)} failed task(s) in {out}; rerun the study to retry them")
    return 0


def run_on_executor(args: argparse.Namespace, study: Any, store: Path, *, prog: str,
                    saved: Path, cluster_limit: bool = True, **options: Any) -> Any:
    """:func:`vbi_backends.study.run_study` of ``study`` into ``store`` on local workers
    (``--workers``) or a Dask cluster (``--scheduler``); ``None`` if interrupted.

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`add_runner_arguments`.
    study : Study
    store : Path
        The study's folder.
    prog, saved : str, Path
        The command and what holds the finished tasks, for the interruption message.
    cluster_limit : bool
        On a cluster, keep at most twice its threads in flight (and say when it has
        no worker yet).
    **options
        Further keywords of ``run_study``.
    """
    from vbi_backends.study import run_study

    client = None
    if args.scheduler:
        client = connect_scheduler(args.scheduler, args.timeout)
        options["executor"] = client.get_executor(pure=False)  # every task is distinct
        if cluster_limit:
            nthreads = sum(client.nthreads().values())
            if nthreads == 0:
                print(f"vbi study: the Dask cluster at {args.scheduler} has no workers yet; "
                      "tasks wait until workers join", file=sys.stderr)
            options["max_in_flight"] = 2 * max(nthreads, 1)
    try:
        with _interrupt_handlers():
            return run_study(study, store, workers=args.workers, force=args.force,
                             failure_stream=sys.stderr, **options)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; finished tasks are saved in {saved}; rerun the same "
              "command to resume", file=sys.stderr)
        return None
    finally:
        if client is not None:
            client.close()


def run_benchmark(args: argparse.Namespace, study: Any, cfg: Any, *, prog: str = "vbi driveby",
                  **runner: Any) -> int:
    """Run a drive-by benchmark with the options of :func:`add_runner_arguments`, write
    its dataset and score card; the exit status (``vbi driveby FILE`` and ``vbi study
    FILE`` of a file with a ``[driveby]`` table).

    Parameters
    ----------
    args : argparse.Namespace
        ``output``, ``workers``, ``scheduler``, ``timeout``, ``force``, ``figures``
        (``workers`` and ``samples`` are applied by the caller).
    study : Study
        :func:`vbi_backends.driveby.benchmark.driveby_study` of the file.
    cfg : DrivebyConfig
        Its ``[driveby]`` table.
    prog : str
        The command, for the messages.
    **runner
        Further keywords of :func:`run_on_executor` (``progress``, ``batch``, ...: how
        the tasks run, not what they compute).
    """
    from vbi_backends.driveby.dataset import long_table, write_dataset, write_scorecard
    from vbi_backends.study import read_metrics
    from vbi_backends.study.plan import study_bridge

    out = Path(args.output) if args.output else Path(f"{study.name}-results")
    res = run_on_executor(args, study, out / "study", prog=prog, saved=out / "study",
                          figures=False, **runner)
    if res is None:
        return 130
    f_healthy = float(study_bridge(study).eigen(1)[0][0])
    table = long_table(read_metrics(out / "study"), cfg.classes, cfg.labels, f_healthy)
    write_dataset(out, table)
    write_scorecard(out, table, classes=cfg.classes, labels=cfg.labels, f_healthy=f_healthy,
                    seed=study.seed, figures=args.figures)
    n = len(table["sample"])
    print(f"{study.name}: {res.n_tasks} tasks x {len(cfg.classes)} classes x "
          f"{len(cfg.labels)} damage states = {n} crossings ({res.n_skipped} tasks already "
          f"done, {res.n_ran} run now, {res.n_failed_total} failed) in {res.elapsed:.1f} s")
    print(f"results in {out}/: dataset.csv, dataset.npz, data_dictionary.md, report.md"
          + (", figures/" if args.figures else ""))
    return 1 if res.n_failed_total else 0


def driveby_data(path: str | None) -> dict[str, Any] | None:
    """The parsed study file at ``path`` if it has a ``[driveby]`` table, else ``None``
    (also for no file, an unreadable file or invalid TOML: :func:`load_study` reports
    those)."""
    if path is None:
        return None
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    return data if "driveby" in data else None


def _load(path: str | None) -> tuple[Any, Any]:
    """The study of ``path`` and its drive-by configuration (``None`` without a
    ``[driveby]`` table)."""
    from vbi_backends.study import load_study

    data = driveby_data(path)
    if data is None:
        return load_study(path), None
    from vbi_backends.driveby.benchmark import driveby_study

    return driveby_study(data, source=str(path))


def run(args: argparse.Namespace) -> int:
    from vbi_backends.study import StudyError

    if args.template:
        if args.file is not None:
            raise StudyError(f"--template prints the template study and reads no file; "
                             f"got {args.file!r} (write it with: vbi study --template > "
                             f"{args.file})")
        sys.stdout.write(template_path().read_text(encoding="utf-8"))
        return 0
    if args.show_failures and args.output:
        return show_failures(Path(args.output))
    study, cfg = _load(args.file)
    if args.samples is not None:
        study = study.with_overrides(samples=args.samples)
    if args.workers is not None and args.workers < 1:
        raise StudyError(f"--workers must be >= 1; got {args.workers}")
    if args.batch is not None and args.batch < 1:
        raise StudyError(f"--batch must be >= 1; got {args.batch}")
    out = Path(args.output) if args.output else Path(f"{study.name}-results")
    store = out if cfg is None else out / "study"    # a benchmark: dataset and score card
    if args.show_failures:                           # in out/, its study in out/study/
        return show_failures(store)
    if args.dry_run:
        from vbi_backends.study.runner import check_grid_size, prepare_task

        check_grid_size(study, store)  # from the grid's size alone: instant at any size
        prepare_task(study)            # the models are checked too
        states = ("" if cfg is None else
                  f" x {len(cfg.classes)} classes x {len(cfg.labels)} damage states")
        print(f"study {study.name!r}: {study.grid_text()}{states} -> {out}")
        return 0
    opts = {"progress": args.progress, "overwrite": args.overwrite,
            "batch": args.batch or (4 if args.scheduler else None),
            "keep_other_code": args.keep_other_code}
    if cfg is not None:
        return run_benchmark(args, study, cfg, prog="vbi study", **opts)
    res = run_on_executor(args, study, out, prog="vbi study", saved=out / "study.sqlite",
                          figures=args.figures, **opts)
    if res is None:
        return 130
    n_failed_total = res.n_failed_total
    print(f"{study.name}: {res.n_tasks} tasks ({res.n_skipped} already done, {res.n_ran} run "
          f"now: {res.n_ok} ok, {res.n_failed} failed) in {res.elapsed:.1f} s")
    figs = ", figures/" if args.figures else ""
    print(f"results in {out}/: metrics.csv, summary.csv, report.md{figs}")
    for key, kept in res.outputs.items():
        if key.startswith("kept:"):
            new = kept.with_name(f"{kept.stem}.new{kept.suffix}")
            print(f"vbi study: {kept} was edited since this study wrote it: kept; the new "
                  f"version is {new} (--overwrite replaces it)", file=sys.stderr)
    if n_failed_total:
        print(f"vbi study: {n_failed_total} task(s) failed (see {out / 'failures.csv'}; "
              f"tracebacks: vbi study -o {out} --show-failures); rerun the same command to "
              "retry them", file=sys.stderr)
        return 1
    return 0
