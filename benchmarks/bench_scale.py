"""Benchmarks of the coupled solver at scale (issue 16; run by hand, not a test module).

``python benchmarks/bench_scale.py rest [bridge] [backend] [speed]``
    One seed-paper study task (:func:`validation.paper_study.paper_task`, full-mode
    settings: class C, run-in approach for the study's top speed 35 m/s, tyre patch,
    the ``independent`` road; defaults ``girder_bridge coupled-fem 20``), whole task,
    best of 2 after a warm-up, with the solver's bridge-at-rest skip off and on (the
    metrics agree bit for bit).

``python benchmarks/bench_scale.py steps NX NY [SOLVER]``
    One H20-44 crossing (20 m/s, dt = 1 ms, point contact, moving on the deck from
    the start: approach = truck length) of the MITC4 slab 20 x 8 x 0.8 m with mesh
    ``NX x NY`` (issue 16's table: 40 x 16 = 2,023 DOF, 80 x 32 = 7,887, 160 x 64 =
    31,135, 240 x 96 = 69,743; 410 x 164 = 202,785) on ``coupled-fem`` with the
    factorisation ``SOLVER`` (band, superlu, pardiso; default band), in a fresh process
    per run: DOF, half-bandwidth, factor entries, factorisation, influence columns, time
    per step (time loop without the columns), one back-substitution (the same factor;
    for the band the kernel's routine), the crossing, peak resident memory. Recorded in
    ``benchmarks/scale_solvers.json``.

``python benchmarks/bench_scale.py plot [OUT]``
    The scaling figure from ``scale_solvers.json`` (default
    ``docs/figures/solver_scaling.png``).

``python benchmarks/bench_scale.py batch [K ...]``
    Crossings of one study cell advanced together (``Backend.simulate_batch``): the
    H20-44 at 20 m/s over the preset ``girder_bridge`` (4,168 DOF) on ``coupled-fem``,
    ISO 8608 class C roads (independent tracks, one seed per sample), approach 20 m,
    dt = 1 ms; wall time per crossing for batches of ``K`` (default 1 2 4 8) against
    ``K`` one-at-a-time runs (best of 2).

``python benchmarks/bench_scale.py numba``
    The first call of every numba kernel of the project in a FRESH process with a warm
    on-disk cache (a first process fills it): per public entry that runs the kernels,
    first-call time minus second-call time (= cache load + dispatch), with the kernels
    first in the process and after another group's kernel (numba's once-per-process
    start-up excluded); ``import numba`` (done before, printed on its own) excluded. Then
    the first ``method="fft"`` surface of a process (no numba: the cell-variance plan).

``python benchmarks/bench_scale.py cells [BACKEND ...]``
    One seed-paper study cell per preset bridge and backend (default all four): 16 tasks of
    :func:`validation.paper_study.paper_cell` (class B, the ``surface`` description, whose
    tyre patches read the most road lines) at 10 and 35 m/s, wall time per crossing, best
    of 2 after a warm-up (roads cached, as in a study worker; one MKL thread, as a study
    worker).

``python benchmarks/bench_scale.py pardiso``
    One back-substitution of the ``girder_bridge`` effective matrix (4,168 DOF) with 16
    right-hand sides: pypardiso's public ``solve`` against the direct phase-33 call of
    :func:`vbi_backends.backends.factors.factorise` (best of 30, one MKL thread).

The figures are written by hand into the ``bench_scale`` section of ``RESULTS.md``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from validation import paper_study as ps
from vbi_backends.backends import _solver
from vbi_backends.study import Study


def bench_rest(bridge: str = "girder_bridge", backend: str = "coupled-fem",
               speed: float = 20.0) -> None:
    """Print the task time (s) without and with the at-rest skip."""
    d = ps.study_dict(bridge, "C", 30, [10.0, 15.0, 20.0, 25.0, 30.0, 35.0])
    d["grid"].update(backends=[backend], descriptions=["independent"], speeds=[speed])
    d["summary"]["reference"] = "independent"
    study = Study.from_dict(d, source="benchmarks/bench_scale.py")
    task = study.tasks()[0]
    ps.paper_task(study, task)  # warm-up: numba, presets, modal reduction
    for skip in (False, True):
        _solver._SKIP_AT_REST = skip
        ts = []
        for _ in range(2):
            t0 = time.perf_counter()
            m = ps.paper_task(study, task)
            ts.append(time.perf_counter() - t0)
        print(f"{bridge} {backend} {speed:g} m/s skip={skip}: {min(ts):.3f} s, "
              f"DAF {m['daf_deflection']!r}")
    _solver._SKIP_AT_REST = True


#: the per-step records of ``steps`` (one per DOF and solver), read by ``plot``
SCALE_JSON = Path(__file__).with_name("scale_solvers.json")


def bench_steps(nx: int, ny: int, solver: str = "band") -> None:
    """Print (and record in :data:`SCALE_JSON`) the per-step figures of one crossing of
    the ``nx x ny`` slab with the factorisation ``solver``."""
    import json
    import resource
    import warnings

    import numpy as np

    import vbi_backends as vbi
    from vbi_backends.backends import factors
    from vbi_backends.backends._solver import _effective_matrix
    from vbi_backends.backends._solver_kernel import band_solve
    from vbi_backends.bridges.deck import slab

    br = slab(20.0, 8.0, 0.8, E=3.5e10, nu=0.2, density=2500.0, mesh=(nx, ny), damping=0.02)
    veh = vbi.vehicles.h20_44()
    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=20.0, dt=1e-3, approach=veh.length)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        res = vbi.simulate(sc, backend="coupled-fem", solver=solver)
        crossing = time.perf_counter() - t0
    m = res.metadata
    tm = m["timings"]
    fac = factors.factorise(_effective_matrix(br, 1e-3, 0.0), solver)
    b = np.random.default_rng(0).standard_normal((br.n_dof, 1))
    x = np.empty(br.n_dof)
    if fac.kind == "band":   # the kernel's own one-sample routine
        def one() -> None:
            band_solve(fac.LT, b[:, 0], x)
    else:
        def one() -> None:
            fac.solve(b.copy())
    one()
    reps = max(3, int(2e7 // max(fac.nnz, 1)))
    t0 = time.perf_counter()
    for _ in range(reps):
        one()
    bs = (time.perf_counter() - t0) / reps
    step = tm["time_loop"] / m["n_steps"]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rec = {"dof": br.n_dof, "mesh": [nx, ny], "solver": fac.kind, "bandwidth": m["bandwidth"],
           "factor_nnz": m["factor_nnz"], "factorise_s": tm["factorise"],
           "columns": m["influence_columns"], "columns_s": tm["influence_columns"],
           "step_ms": 1e3 * step, "backsub_ms": 1e3 * bs, "crossing_s": crossing,
           "peak_rss_mb": rss, "load": os.getloadavg()[0],
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    old = json.loads(SCALE_JSON.read_text()) if SCALE_JSON.exists() else []
    old = [r for r in old if (r["dof"], r["solver"]) != (rec["dof"], rec["solver"])]
    recs = sorted([*old, rec], key=lambda r: (r["solver"], r["dof"]))
    SCALE_JSON.write_text(json.dumps(recs, indent=1) + "\n")
    print(f"| {br.n_dof:,} | {fac.kind} | {m['bandwidth']} | {m['factor_nnz']:,} | "
          f"{tm['factorise']:.2f} | {m['influence_columns']} / {tm['influence_columns']:.2f} | "
          f"{1e3 * step:.2f} | {1e3 * bs:.2f} | {step / bs:.2f} | {crossing:.1f} | {rss:.0f} |")


def bench_plot(out: str = "docs/figures/solver_scaling.png") -> None:
    """Plot :data:`SCALE_JSON`: time per step and one back-substitution against the DOF
    count per factorisation, and the factor's memory."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = json.loads(SCALE_JSON.read_text())
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for kind, mk in (("band", "o"), ("superlu", "s"), ("pardiso", "^")):
        rs_ = [r for r in recs if r["solver"] == kind]
        if not rs_:
            continue
        n = [r["dof"] for r in rs_]
        line, = ax1.loglog(n, [r["step_ms"] for r in rs_], mk + "-", label=f"{kind}: step")
        ax1.loglog(n, [r["backsub_ms"] for r in rs_], mk + ":", color=line.get_color(),
                   label=f"{kind}: one back-substitution")
        bytes_per = 8 if kind == "band" else 12
        ax2.loglog(n, [bytes_per * r["factor_nnz"] / 2**20 for r in rs_], mk + "-",
                   color=line.get_color(), label=f"{kind}: factor")
        ax2.loglog(n, [r["peak_rss_mb"] for r in rs_], mk + ":", color=line.get_color(),
                   label=f"{kind}: peak RSS")
    ax1.set(xlabel="bridge DOF", ylabel="ms per time step",
            title="coupled-fem, H20-44 over a MITC4 slab")
    ax2.set(xlabel="bridge DOF", ylabel="MiB", title="memory")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    print("| DOF | solver | half-bandwidth | factor entries | factorise (s) | influence "
          "columns: count / s | step (ms) | one back-sub (ms) | step / back-sub | crossing "
          "(s) | peak RSS (MB) | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(recs, key=lambda r: (r["dof"], r["solver"])):
        print(f"| {r['dof']:,} | {r['solver']} | {r['bandwidth']} | {r['factor_nnz']:,} | "
              f"{r['factorise_s']:.2f} | {r['columns']} / {r['columns_s']:.2f} | "
              f"{r['step_ms']:.2f} | {r['backsub_ms']:.2f} | "
              f"{r['step_ms'] / r['backsub_ms']:.2f} | {r['crossing_s']:.1f} | "
              f"{r['peak_rss_mb']:.0f} | {r['load']:.1f} |")


def bench_batch(ks: list[int]) -> None:
    """Print the time per crossing of batches of ``k`` against one at a time."""
    import warnings

    import numpy as np

    import roadsurf as rs
    import vbi_backends as vbi
    from vbi_backends.backends import get_backend
    from vbi_backends.bridges.presets import girder_bridge

    br = girder_bridge()
    veh = vbi.vehicles.h20_44()
    paths = np.unique(np.round(np.asarray(veh.wheel_y, dtype=float), 12))
    length = 20.0 + br.length + veh.length + 2.0

    def scenario(i: int) -> vbi.Scenario:
        road = rs.tracks(rs.ISO8608("C"), paths, length, 0.05, coherence="independent",
                         seed=i)
        return vbi.Scenario(bridge=br, vehicle=veh, speed=20.0, road=road, approach=20.0,
                            dt=1e-3)

    be = get_backend("coupled-fem")()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        be.run(scenario(0))   # warm-up
        for k in ks:
            scs = [scenario(i) for i in range(k)]
            t_one = t_batch = float("inf")
            for _ in range(2):
                t0 = time.perf_counter()
                one = [be.run(sc) for sc in scs]
                t_one = min(t_one, time.perf_counter() - t0)
                t0 = time.perf_counter()
                batch = be.simulate_batch(scs)
                t_batch = min(t_batch, time.perf_counter() - t0)
            err = max(float(np.max(np.abs(a.displacement - b.displacement))
                            / np.max(np.abs(b.displacement))) for a, b in zip(batch, one))
            print(f"| {k} | {t_one / k:.3f} | {t_batch / k:.3f} | {t_one / t_batch:.2f} | "
                  f"{err:.1e} |")


def bench_cells(backends: list[str]) -> None:
    """Print the wall time per crossing of one paper-study cell per bridge and backend."""
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    for bridge in ("girder_bridge", "continuous_slab"):
        for backend in backends:
            d = ps.study_dict(bridge, "B", 16, [10.0, 35.0])
            d["grid"].update(backends=[backend], descriptions=["surface"])
            opts = d.get("backend_options", {})
            d["backend_options"] = {backend: opts[backend]} if backend in opts else {}
            study = Study.from_dict(d)
            row = []
            for speed in (10.0, 35.0):
                tasks = [t for t in study.tasks() if t.speed == speed]
                ps.paper_cell(study, tasks)   # warm-up: roads, factor, modes, kernels
                best = float("inf")
                for _ in range(2):
                    t0 = time.perf_counter()
                    ps.paper_cell(study, tasks)
                    best = min(best, (time.perf_counter() - t0) / len(tasks))
                row.append(best)
            print(f"| {bridge} | {backend} | {1e3 * row[0]:.1f} | {1e3 * row[1]:.1f} |",
                  flush=True)


def bench_pardiso(repeat: int = 30) -> None:
    """Print a 16-column PARDISO back-substitution: pypardiso's solve vs the direct call."""
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    import numpy as np
    import pypardiso
    import scipy.sparse as sp

    from vbi_backends.backends import factors

    khat = _solver._effective_matrix(ps._preset("girder_bridge"), 0.0025, 0.0)
    fac = factors.factorise(khat, "pardiso")
    upper = sp.triu(khat, format="csr")
    upper.sort_indices()
    ref = pypardiso.PyPardisoSolver(mtype=2)
    for i, v in factors._PARDISO_IPARM.items():
        ref.set_iparm(i, v)
    ref.factorize(upper)
    B = np.random.default_rng(0).standard_normal((fac.n, 16))

    def best(fn) -> float:
        t = float("inf")
        for _ in range(repeat):
            b = B.copy()
            t0 = time.perf_counter()
            fn(b)
            t = min(t, time.perf_counter() - t0)
        return t

    t_pub = best(lambda b: ref.solve(upper, b))
    t_direct = best(fac.solve)
    print(f"{fac.n} DOF, factor {fac.nnz:,} entries, 16 right-hand sides: pypardiso solve "
          f"{1e3 * t_pub:.2f} ms, direct phase 33 {1e3 * t_direct:.2f} ms "
          f"({t_pub / t_direct:.2f}x)")


#: (label, setup, call) of each kernel group: the call is timed twice in a fresh process
NUMBA_CASES = (
    ("coupled solver (`_solver_kernel`: run, sample, contact_step, band_solve, "
     "band_solve_multi, ...)",
     "import vbi_backends as vbi\n"
     "br = vbi.bridges.beam(20.0, damping=0.02)\n"
     "sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0)",
     "vbi.simulate(sc, backend='planar')"),
    ("IRI (`iri._relative_slope_kernel`)",
     "import roadsurf as rs\np = rs.profile(rs.ISO8608('C'), 200.0, 0.05, seed=1)",
     "rs.iri(p)"),
    ("harmonic synthesis (`profiles._harmonic_kernel_py`)",
     "import numpy as np\nfrom roadsurf.profiles import harmonic_synthesize\n"
     "x = np.linspace(0, 10, 100); f = np.linspace(0.1, 1, 8); c = np.ones(8) + 0j",
     "harmonic_synthesize(x, f, c)"),
    ("2D surface, points (`randomization._sum_points`, parallel)",
     "import numpy as np\nimport roadsurf as rs\n"
     "x = np.linspace(0, 10, 50); y = np.zeros(50)",
     "rs.surface_at(rs.ISO8608('C'), x, y, seed=1, grid=False)"),
    ("2D surface, grid, uniform x (`randomization._sum_rows`, parallel)",
     "import numpy as np\nimport roadsurf as rs\n"
     "x = np.arange(0.0, 10.0, 0.1); y = np.linspace(-1.0, 1.0, 5)",
     "rs.surface_at(rs.ISO8608('C'), x, y, seed=1)"),
    ("2D surface, grid, other x (`randomization._sum_grid`, parallel)",
     "import numpy as np\nimport roadsurf as rs\n"
     "x = np.sort(np.random.default_rng(0).uniform(0.0, 10.0, 100)); "
     "y = np.linspace(-1.0, 1.0, 5)",
     "rs.surface_at(rs.ISO8608('C'), x, y, seed=1)"),
)

_NUMBA_CHILD = """\
import time
import numba
{prior_setup}
{prior}
{setup}
t0 = time.perf_counter(); {call}; t1 = time.perf_counter()
{call}; t2 = time.perf_counter()
try:
    layer = numba.threading_layer()
except ValueError:   # no parallel kernel ran
    layer = "-"
print(t1 - t0, t2 - t1, layer)
"""


def _fresh_first_call(setup: str, call: str, prior: tuple[str, str] = ("", "")) -> list[str]:
    """``[first, second, threading layer]`` of ``call`` in a fresh process (after ``prior``)."""
    import subprocess

    code = _NUMBA_CHILD.format(setup=setup, call=call, prior_setup=prior[0], prior=prior[1])
    return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                          text=True).stdout.split()[-3:]


def bench_numba(repeat: int = 3) -> None:
    """Print the first-call overhead of each kernel group in a fresh process (best of ``repeat``).

    Two figures per group, each first call minus second call in a fresh process with
    a warm on-disk cache: the group's kernels called first in the process (so they pay
    numba's once-per-process start-up, the CPU target's typing and lowering registries,
    whichever kernel comes first), and after one other group's kernel (the marginal
    cost of loading this group's kernels from the cache and dispatching them). Then the
    ``method="fft"`` surface, which runs no numba kernel: its first call is the
    cell-variance plan (cached per spectrum and grid in the process).
    """
    import subprocess

    t_imp = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); "
                            "import numba; print(time.perf_counter() - t)"], check=True,
                           capture_output=True, text=True).stdout.split()[-1]
    print(f"import numba: {float(t_imp):.3f} s")
    print("| kernels | first call (s) | second call (s) | overhead, first kernel "
          "(s) | overhead after another kernel (s) | threading layer |")
    print("|---|---|---|---|---|---|")
    for i, (label, setup, call) in enumerate(NUMBA_CASES):
        other = NUMBA_CASES[2 if i == 1 else 1]
        _fresh_first_call(setup, call, other[1:])    # fills the on-disk caches
        alone = [_fresh_first_call(setup, call) for _ in range(repeat)]
        after = [_fresh_first_call(setup, call, other[1:]) for _ in range(repeat)]
        first, second, layer = min(alone, key=lambda r: float(r[0]) - float(r[1]))
        over_after = min(float(r[0]) - float(r[1]) for r in after)
        print(f"| {label} | {float(first):.3f} | {float(second):.3f} | "
              f"{float(first) - float(second):.3f} | {over_after:.3f} | {layer} |")
    bench_fft_first_call(repeat=repeat)


def bench_fft_first_call(length: float = 10.0, width: float = 2.0, dx: float = 0.1,
                         repeat: int = 3) -> None:
    """Print the first ``rs.surface(..., method="fft")`` call of a fresh process, split
    (the process with the fastest first call of ``repeat``).

    First call (plan + synthesis), the same call with the plan cache cleared (cold plan
    in a warm process), and with the plan cached; the plan's cells (ISO 8608 class C).
    """
    import subprocess

    code = ("import time\nimport numba\nimport roadsurf as rs\n"
            "from roadsurf.surface.fft import clear_plan_cache, fft_plan\n"
            f"a = (rs.ISO8608('C'), {length!r}, {width!r}, {dx!r})\n"
            "ts = []\n"
            "for clear in (False, True, False):\n"
            "    if clear:\n"
            "        clear_plan_cache()\n"
            "    t = time.perf_counter(); s = rs.surface(*a, seed=1)\n"
            "    ts.append(time.perf_counter() - t)\n"
            f"p = fft_plan(rs.ISO8608('C'), s.x.size, {dx!r}, {width!r})\n"
            "print(*ts, p.var.size)")
    runs = [subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                           text=True).stdout.split()[-4:] for _ in range(repeat)]
    first, cold, cached, cells = min(runs, key=lambda r: float(r[0]))
    print(f"rs.surface(ISO8608('C'), {length:g}, {width:g}, {dx:g}) (method='fft', no numba; "
          f"plan of {int(cells):,} cells): first call {float(first):.3f} s, cold plan again "
          f"{float(cold):.3f} s, cached plan {float(cached):.3f} s")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "numba":
        bench_numba()
    elif args and args[0] == "cells":
        bench_cells(args[1:] or ["coupled-fem", "modal", "planar", "vertical"])
    elif args and args[0] == "pardiso":
        bench_pardiso()
    elif args and args[0] == "batch":
        bench_batch([int(k) for k in args[1:]] or [1, 2, 4, 8])
    elif args and args[0] == "steps":
        bench_steps(int(args[1]), int(args[2]), *args[3:4])
    elif args and args[0] == "plot":
        bench_plot(*args[1:2])
    elif not args or args[0] == "rest":
        rest = args[1:]
        bench_rest(*rest[:2], *(float(s) for s in rest[2:3]))
