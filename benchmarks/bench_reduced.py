"""Benchmark of the reduced backends (run by hand: ``python benchmarks/bench_reduced.py``).

A crossing of a 100-element simply supported beam (200 free DOFs, banded,
half-bandwidth 3) with 20 000 time steps, fully coupled with unilateral contact:

1. ``planar`` backend, H20-44 (pitch-plane: 4 DOF, 2 wheels);
2. ``vertical`` backend, H20-44 (split sprung masses: 4 DOF, 2 wheels);
3. ``planar`` backend, a moving constant force.

Reported: the time loop (numba kernel) and the whole ``simulate`` call (setup,
factorisation, quasi-static reference, Result), the cost per step, and that
cost against ONE banded solve of the same matrix: LAPACK
(:func:`scipy.linalg.cho_solve_banded`, called from Python, so it includes the
Python call overhead) and the kernel's compiled substitution. Target: the
crossing in under 1 s. Times are the best of several repeats after a warm-up
(numba compilation excluded: it is cached on disk). The results replace this
script's section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla
from _common import replace_section

import vbi_backends as vbi

RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench_reduced:start -->", "<!-- bench_reduced:end -->"
N_STEPS = 20_000


def best(fn, repeat: int) -> tuple[float, float, object]:
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts), out


def crossing(vehicle, backend: str, repeat: int = 5) -> dict:
    br = vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0,
                          n_elements=100, damping=0.02)
    L, v = 25.0, 20.0
    approach = vehicle.length
    duration = (approach + L) / v
    dt = duration / N_STEPS
    sc = vbi.Scenario(bridge=br, vehicle=vehicle, speed=v, approach=approach, dt=dt)
    vbi.simulate(sc, backend)  # warm-up (kernel compile / cache load)
    tb, tm, res = best(lambda: vbi.simulate(sc, backend), repeat)
    loops = []
    for _ in range(repeat):
        loops.append(vbi.simulate(sc, backend).metadata["timings"]["time_loop"])
    return {"n_dof": br.n_dof, "n_steps": res.metadata["n_steps"], "total_best": tb,
            "total_median": tm, "loop_best": min(loops), "loop_median": statistics.median(loops),
            "daf": res.daf(), "bandwidth": res.metadata["bandwidth"], "bridge": br, "dt": dt}


def banded_solve_cost(br, dt: float, repeat: int = 2000) -> dict:
    """One banded solve of Kb* (same matrix as the integrator): LAPACK from Python, and
    the compiled substitution used inside the kernel (timed in a compiled loop)."""
    beta, gamma = 0.25, 0.5
    khat = (br.M / (beta * dt**2) + gamma / (beta * dt) * br.C + br.K).tocoo()
    n = br.n_dof
    bw = int(np.max(np.abs(khat.row - khat.col)))
    ab = np.zeros((bw + 1, n))
    low = khat.row >= khat.col
    ab[khat.row[low] - khat.col[low], khat.col[low]] = khat.data[low]
    lb = sla.cholesky_banded(ab, lower=True)
    b = np.random.default_rng(0).standard_normal(n)
    t_lapack, _, _ = best(lambda: [sla.cho_solve_banded((lb, True), b)
                                   for _ in range(repeat)], 5)
    out = {"lapack_python": t_lapack / repeat}
    try:
        import numba as nb

        from vbi_backends.backends import _solver_kernel as kern

        lt = np.ascontiguousarray(lb.T)
        res = np.empty(n)
        kern.band_solve(lt, b, res)
        np.testing.assert_allclose(res, sla.cho_solve_banded((lb, True), b), rtol=1e-10)

        @nb.njit
        def many(lt, b, res, k):
            for _ in range(k):
                kern.band_solve(lt, b, res)

        many(lt, b, res, 1)
        k = 100_000
        t_nb, _, _ = best(lambda: many(lt, b, res, k), 5)
        out["compiled"] = t_nb / k
    except (ImportError, AttributeError):  # kernel layout changed: report LAPACK only
        pass
    return out


def write_results(text: str) -> None:
    replace_section(START, END, f"{START}\n{text.rstrip()}\n{END}", RESULTS)


def main() -> None:
    cases = [("planar", "H20-44 (planar, 4 DOF, 2 wheels)", vbi.vehicles.h20_44()),
             ("vertical", "H20-44 (vertical, 4 DOF, 2 wheels)", vbi.vehicles.h20_44()),
             ("planar", "moving force 100 kN", vbi.vehicles.moving_force(1e5))]
    rows = []
    solve = None
    for backend, label, veh in cases:
        r = crossing(veh, backend)
        if solve is None:
            solve = banded_solve_cost(r["bridge"], r["dt"])
        rows.append((backend, label, r))
        print(f"{label}: loop {r['loop_best']:.4f} s, simulate {r['total_best']:.4f} s",
              file=sys.stderr)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "## Reduced backends (`benchmarks/bench_reduced.py`)",
        "",
        f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.machine()}, "
        f"{os.cpu_count()} cores (load average {load:.1f}: shared machine, best of 5), "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
        f"{scipy.__version__}.",
        "",
        f"**One crossing of a 100-element simply supported beam** ({rows[0][2]['n_dof']} "
        f"free DOFs, half-bandwidth {rows[0][2]['bandwidth']}, Rayleigh 2 %), "
        f"{rows[0][2]['n_steps']:,} time steps, 20 m/s, fully coupled with unilateral "
        "contact (active set checked every step):",
        "",
        "| case | time loop best (s) | `simulate` best (s) | per step (us) | "
        "per step / one banded solve (LAPACK via Python) |",
        "|---|---|---|---|---|",
    ]
    for backend, label, r in rows:
        per = r["loop_best"] / r["n_steps"]
        lines.append(f"| `{backend}`: {label} | {r['loop_best']:.3f} | {r['total_best']:.3f} | "
                     f"{per * 1e6:.2f} | {per / solve['lapack_python']:.2f} |")
    lines += ["",
              f"One banded solve of the same {rows[0][2]['n_dof']}-DOF effective matrix: "
              f"`scipy.linalg.cho_solve_banded` called from Python "
              f"{solve['lapack_python'] * 1e6:.2f} us"]
    if "compiled" in solve:
        per = rows[0][2]["loop_best"] / rows[0][2]["n_steps"]
        lines[-1] += (f"; the kernel's compiled banded substitution "
                      f"{solve['compiled'] * 1e6:.3f} us, so a coupled `planar` H20-44 step "
                      f"costs {per / solve['compiled']:.1f} compiled banded solves (it does "
                      "1 + n_wheels solves or cached influence columns, sparse M/C/K "
                      "products, the contact Schur complement and the output rows).")
    else:
        lines[-1] += "."
    target = max(r["total_best"] for _, _, r in rows)
    lines += ["", f"Target (crossing with 20,000 steps in under 1 s): "
              f"{'met' if target < 1.0 else 'NOT met'} (slowest whole `simulate` "
              f"{target:.3f} s)."]
    text = "\n".join(lines)
    print(text)
    write_results(text)
    print(f"\nwrote {RESULTS}", file=sys.stderr)


if __name__ == "__main__":
    main()
