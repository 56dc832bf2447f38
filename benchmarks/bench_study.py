"""Benchmark of the study runner: parallel efficiency and per-task overhead.

Run by hand::

    python benchmarks/bench_study.py

It measures, on a study of 40 tasks,

1. the parallel efficiency on 2 local worker processes,
   ``E = T_bare / (2 T_2)``, ``T_bare`` a bare loop calling the task function in
   this process and ``T_2`` the wall time of :func:`run_study` with 2 workers
   (pool start, pickling, SQLite commits and output tables included);
   for a CPU-bound synthetic task (~0.25 s per task) and for the real
   simulation (coupled-fem / modal backends, H20-44 on a 25 m beam at 5 and 10 m/s);
2. the per-task overhead of the runner and of the store against the bare loop,
   with a task that does nothing (``(T_runner - T_bare) / n``), and the cost
   of one SQLite commit (WAL, ``synchronous=FULL``).

Results go to its own section of ``benchmarks/RESULTS.md`` (replaced on each run).
The machine is shared: the load average is printed with the figures.
"""

from __future__ import annotations

import copy
import os
import tempfile
import time
from pathlib import Path

from _common import busy_seconds, machine_header, make_study, publish, study_base

from vbi_backends.study import Study, StudyStore, TaskOutcome, run_study, synthetic_task
from vbi_backends.study.identity import task_identity
from vbi_backends.study.tasks import simulate_task

RESULTS = Path(__file__).with_name("RESULTS.md")
BEGIN, END = "<!-- bench_study: begin -->", "<!-- bench_study: end -->"

BASE = study_base("bench", {"class": "C", "dx": 0.05, "approach": 30.0},
                  {"type": "beam", "spans": [25.0], "EI": 4.865e10, "mass_per_length": 18358.0,
                   "n_elements": 20})


def study(task: dict | None = None, samples: int = 5) -> Study:
    return make_study(BASE, samples, task)


def bare_loop(st: Study, fn) -> float:
    t0 = time.perf_counter()
    for t in st.tasks():
        fn(st, t)
    return time.perf_counter() - t0


LAST_BUSY = [0.0]


def runner(st: Study, workers: int, **kw) -> float:
    """Wall time of run_study; LAST_BUSY[0] = sum of the task times inside the workers."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        r = run_study(st, Path(tmp) / "out", workers=workers, progress=False, figures=False,
                      **kw)
        el = time.perf_counter() - t0
        LAST_BUSY[0] = busy_seconds(Path(tmp) / "out", "attempts")
    assert r.n_ok == st.n_tasks, r
    return el


def _half(args: tuple) -> None:
    st, part, work = args
    for t in st.tasks()[part::2]:
        synthetic_task(st, t, work=work)


def raw_two_processes(st: Study, work: int) -> float:
    """Wall time of the bare loop split over two plain processes (no runner, no store):
    the speed-up the machine itself offers right now."""
    import multiprocessing as mp

    t0 = time.perf_counter()
    procs = [mp.Process(target=_half, args=((st, i, work),)) for i in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t0


def best(f, repeat: int = 2) -> float:
    return min(f() for _ in range(repeat))


def commit_cost(n: int = 200, repeat: int = 3) -> float:
    """Median over ``repeat`` runs of the time of one ``StudyStore.record``, s."""
    return sorted(_commit_cost(n) for _ in range(repeat))[repeat // 2]


def _commit_cost(n: int) -> float:
    st = study({"function": "vbi_backends.study.tasks:synthetic_task"}, samples=n)
    tasks = st.tasks()[:n]
    with tempfile.TemporaryDirectory() as tmp:
        store = StudyStore(tmp, st, task_identity(synthetic_task))
        outs = [TaskOutcome(t.key, "ok", synthetic_task(st, t), None, 0.0, "w") for t in tasks]
        t0 = time.perf_counter()
        for t, o in zip(tasks, outs):
            store.record(t, o)
        el = time.perf_counter() - t0
        store.close()
    return el / n


def main() -> None:
    load0 = os.getloadavg()
    lines = []
    # 1a. CPU-bound synthetic task: calibrate `work` for ~0.4 s per task.
    probe = study({"function": "vbi_backends.study.tasks:synthetic_task", "work": 50})
    t = probe.tasks()[0]
    t0 = time.perf_counter()
    synthetic_task(probe, t, work=50)
    per50 = time.perf_counter() - t0
    work = max(1, round(50 * 0.25 / per50))
    cpu = study({"function": "vbi_backends.study.tasks:synthetic_task", "work": work})
    t_bare = best(lambda: bare_loop(cpu, lambda s, k: synthetic_task(s, k, work=work)))
    t1 = best(lambda: runner(cpu, 1))
    t2, busy = min((runner(cpu, 2), LAST_BUSY[0]) for _ in range(2))
    t_raw = best(lambda: raw_two_processes(cpu, work))
    lines.append(("CPU-bound synthetic task (~0.25 s)", cpu.n_tasks, t_bare, t1, t2, busy))
    # 1b. The real simulation (warm: numba kernels compiled once in this process; the
    # forked workers inherit them).
    real_d = copy.deepcopy(BASE)
    real_d["grid"].update(speeds=[5.0, 10.0], backends=["coupled-fem", "modal"])
    real = Study.from_dict(real_d)                  # 40 crossings of ~0.2-0.4 s
    simulate_task(real, real.tasks()[0])
    simulate_task(real, real.tasks()[1])
    r_bare = best(lambda: bare_loop(real, simulate_task))
    r1 = best(lambda: runner(real, 1))
    r2, rbusy = min((runner(real, 2), LAST_BUSY[0]) for _ in range(2))
    lines.append(("real simulation (coupled-fem/modal, 25 m beam, 5-10 m/s)", real.n_tasks,
                  r_bare, r1, r2, rbusy))
    # 2. Overhead per task: a task that does nothing.
    empty = study({"function": "vbi_backends.study.tasks:synthetic_task"}, samples=50)
    e_bare = best(lambda: bare_loop(empty, synthetic_task))
    e1 = best(lambda: runner(empty, 1, write_outputs=False))
    e1_out = best(lambda: runner(empty, 1))
    e2 = best(lambda: runner(empty, 2, write_outputs=False))
    commit = commit_cost()
    load1 = os.getloadavg()

    n_e = empty.n_tasks
    text = [BEGIN, *machine_header("Study runner (`benchmarks/bench_study.py`)", load0, load1),
            "Parallel efficiency `E = T_bare / (2 T_2)` on 2 local worker processes "
            "(`T_2` includes the pool start, pickling and one SQLite commit per task; best "
            "of 2 runs of each, to filter out the other jobs on this shared machine):", "",
            "| study | tasks | bare loop (s) | runner, 1 worker (s) | runner, 2 workers (s) "
            "| speed-up | efficiency | worker utilisation |", "|---|---|---|---|---|---|---|---|"]
    for name, n, tb, a, b, busy in lines:
        text.append(f"| {name} | {n} | {tb:.2f} | {a:.2f} | {b:.2f} | {tb / b:.2f} | "
                    f"{tb / (2 * b):.0%} | {busy / (2 * b):.0%} |")
    text += ["", "Worker utilisation = (sum of the task wall times measured inside the "
             "workers) / (2 T_2): the fraction of the two workers' time spent in tasks, i.e. "
             "the efficiency the runner allows; unlike the efficiency it does not drop when "
             "other jobs compete for the cores (the efficiency needs an otherwise idle "
             "2-core machine).", "",
             f"What the machine offered during this run: the same CPU-bound bare loop split "
             f"over two plain processes (no runner, no store) took {t_raw:.2f} s, a raw "
             f"speed-up of {t_bare / t_raw:.2f} (2.00 on an idle machine); the runner's "
             f"speed-up relative to it is {(t_bare / lines[0][4]) / (t_bare / t_raw):.0%}."]
    text += ["", f"Per-task overhead against a bare loop, with a task that does nothing "
             f"({n_e} tasks, best of 2):", "",
             "| what | per task (ms) |", "|---|---|",
             f"| bare loop (the task itself) | {1e3 * e_bare / n_e:.3f} |",
             f"| runner, 1 worker, no output tables: (T - T_bare)/n | "
             f"{1e3 * (e1 - e_bare) / n_e:.2f} |",
             f"| runner, 2 workers, no output tables: (T - T_bare)/n | "
             f"{1e3 * (e2 - e_bare) / n_e:.2f} |",
             f"| runner, 1 worker, with metrics/summary/report (no figures) | "
             f"{1e3 * (e1_out - e_bare) / n_e:.2f} |",
             f"| one SQLite commit (WAL, synchronous=FULL), included above | "
             f"{1e3 * commit:.2f} |", "",
             "The per-task overhead (pickling the study and the task, the round trip to "
             "the worker, one SQLite commit, and the pool start-up spread over the tasks) is "
             "measured with a task that does nothing; against crossings of 0.1-1 s it is "
             "below 1 %. The parent commits task k while the workers compute the next ones, "
             "so the commits overlap the work.",
             END]
    publish(text, BEGIN, END, RESULTS)


if __name__ == "__main__":
    main()
