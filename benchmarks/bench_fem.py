"""Benchmark of the ``coupled-fem`` and ``modal`` backends (run by hand:
``python benchmarks/bench_fem.py``; add ``--no-opensees`` to skip the comparison).

1. The H20-44 (3D, 7 DOF, 4 wheels) crossing a 50 m x 10 m MITC4 slab deck of
   9,429 DOFs (mesh 150 x 20), 3 s of simulated time at dt = 1 ms (3,000 steps),
   fully coupled, unilateral contact, penalty default. Target < 10 s.
2. The cost of one step against two back-substitutions with the factorised
   deck matrix (the kernel's compiled banded substitution, same factor).
   Target: within 5x.
3. ``modal`` backend, 30 modes, the same crossing (eigen-solution included).
   Target < 1 s.
4. The ``modal`` static correction (residual flexibility, default on) against
   the plain truncated modal model: per-crossing cost on the two preset decks
   and the 9,429-DOF slab (target: at most 2x the uncorrected crossing), the
   one-time cost of the flexibility block, and the convergence with the mode
   count against ``coupled-fem`` (quasi-static moment / deflection, DAF).
   Its own section of RESULTS.md; ``--modal-only`` runs only this part.
5. OpenSees (``openseespy``): the same mesh as ShellMITC4 elements
   (``ElasticMembranePlateSection``), the same supports, lumped mass (as
   OpenSees' ShellMITC4), the same Rayleigh damping, the H20-44's static wheel
   loads moving at 20 m/s on their wheel tracks (nodal loads from the same
   bilinear shape functions, ``Path`` time series), Newmark average
   acceleration with the same dt, ``Linear -factorOnce``, UmfPack. Reported:
   wall-time ratio and the difference of the midspan deflection histories
   against ``coupled-fem`` with the same moving forces.

Times are the best of a few repeats after a warm-up (numba kernel cached on
disk). The results replace this script's section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla
from _common import replace_section

import vbi_backends as vbi
from vbi_backends.bridges.deck import slab
from vbi_backends.bridges.plate import shape_functions
from vbi_backends.vehicles import VehicleSpec, WheelSpec, build, h20_44

RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench_fem:start -->", "<!-- bench_fem:end -->"
MSTART, MEND = "<!-- bench_fem_modal:start -->", "<!-- bench_fem_modal:end -->"
MODE_COUNTS = (5, 10, 20, 40, 80, 150)
SPEED, DT, LANE = 20.0, 1e-3, 1.5


def deck(mass: str = "consistent"):
    return slab(50.0, 10.0, 0.85, E=3.2e10, nu=0.2, density=2500.0, mesh=(150, 20), mass=mass,
                damping=0.02)


def scenario(br, vehicle):
    # rear wheel from road x = 0 to the deck exit (54.27 m) = 2.71 s, + 0.29 s free vibration
    approach = h20_44().length
    dur = (approach + br.length) / SPEED
    return vbi.Scenario(bridge=br, vehicle=vehicle, speed=SPEED, lane_offset=LANE, dt=DT,
                        approach=approach, extra_time=3.0 - dur)


def best(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def backsubstitution_time(br) -> float:
    """One banded back-substitution (forward + backward) with the kernel's routine."""
    from vbi_backends.backends._solver_kernel import band_solve
    from vbi_backends.backends.factors import band_order
    beta, gamma = 0.25, 0.5
    khat = (br.M / (beta * DT**2) + gamma / (beta * DT) * br.C + br.K).tocsr()
    p, bw = band_order(khat)
    kp = khat[p][:, p].tocoo()
    low = kp.row >= kp.col
    ab = np.zeros((bw + 1, kp.shape[0]))
    ab[kp.row[low] - kp.col[low], kp.col[low]] = kp.data[low]
    lt = np.ascontiguousarray(sla.cholesky_banded(ab, lower=True).T)
    b = np.random.default_rng(0).standard_normal(kp.shape[0])
    out = np.empty_like(b)
    band_solve(lt, b, out)
    t, _ = best(lambda: [band_solve(lt, b, out) for _ in range(100)], 3)
    return t / 100


def force_vehicle():
    """The H20-44's static wheel loads as moving forces on the same wheel tracks."""
    v = h20_44()
    p0 = v.static_wheel_loads()
    wheels = tuple(WheelSpec("", float(x), float(y), np.inf, 0.0)
                   for x, y in zip(v.wheel_x, v.wheel_y))
    return build(VehicleSpec(name="H20-44 static loads", bodies=(), springs=(), wheels=wheels,
                             forces=tuple(float(f) for f in p0)))


def opensees_run(br, sc, res):
    """The same deck and moving loads in OpenSees; returns (midspan w history, wall s)."""
    import openseespy.opensees as ops

    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    t = res.t
    nt = t.size - 1
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    X, Y = np.meshgrid(xg, yg)
    for k, (x, y) in enumerate(zip(X.ravel(), Y.ravel())):
        ops.node(k + 1, float(x), float(y), 0.0)
    m = br.material
    ops.section("ElasticMembranePlateSection", 1, m["E"], m["nu"], m["thickness"],
                m["density"])
    e = 1
    for j in range(yg.size - 1):
        for i in range(nxn - 1):
            n1 = j * nxn + i
            ops.element("ShellMITC4", e, n1 + 1, n1 + 2, n1 + nxn + 2, n1 + nxn + 1, 1)
            e += 1
    sup = {int(np.argmin(np.abs(xg - s))) for s in br.support_stations}
    for k in range(X.size):
        # plate problem: in-plane DOFs and drilling fixed; hard simple support on the lines
        if k % nxn in sup:
            ops.fix(k + 1, 1, 1, 1, 1, 0, 1)
        else:
            ops.fix(k + 1, 1, 1, 0, 0, 0, 1)
    a0, a1 = br.rayleigh
    ops.rayleigh(a0, a1, 0.0, 0.0)
    # nodal load histories: the wheels' static loads through the bilinear shape functions
    hist: dict[int, np.ndarray] = {}
    xb = sc.to_bridge_x(res.wheel_x)
    for w in range(xb.shape[1]):
        xw = xb[:, w]
        on = (xw >= br.x_start) & (xw <= br.x_end)
        i, j, r, s, _ = br.locate(xw, np.full_like(xw, res.wheel_y[w]))
        n, _, _ = shape_functions(r, s)
        corners = np.stack([j * nxn + i, j * nxn + i + 1, (j + 1) * nxn + i + 1,
                            (j + 1) * nxn + i], axis=1)
        for a in range(4):
            for node in np.unique(corners[on, a]):
                sel = on & (corners[:, a] == node)
                h = hist.setdefault(int(node), np.zeros(nt + 1))
                h[sel] -= res.static_wheel_load[w] * n[sel, a]
    for tag, (node, h) in enumerate(hist.items(), start=1):
        ops.timeSeries("Path", tag, "-dt", DT, "-values", *h.tolist())
        ops.pattern("Plain", tag, tag)
        ops.load(node + 1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.test("NormDispIncr", 1e-10, 10)
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    xm, ym = float(res.output_x[0]), float(res.output_y[0])
    i, j, r, s, _ = br.locate(np.array([xm]), np.array([ym]))
    n, _, _ = shape_functions(r, s)
    cn = [int(j[0] * nxn + i[0]), int(j[0] * nxn + i[0] + 1),
          int((j[0] + 1) * nxn + i[0] + 1), int((j[0] + 1) * nxn + i[0])]
    w = np.zeros(nt + 1)
    log(f"OpenSees model built ({len(hist)} load histories); transient analysis")
    t0 = time.perf_counter()
    for step in range(1, nt + 1):
        if step % 500 == 0:
            log(f"  step {step}")
        ops.analyze(1, DT)
        w[step] = sum(n[0, a] * ops.nodeDisp(cn[a] + 1, 3) for a in range(4))
    wall = time.perf_counter() - t0
    ops.wipe()
    return w, wall


def log(msg: str) -> None:
    print(f"[bench_fem {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def write_results(text: str) -> None:
    replace_section(START, END, f"{START}\n{text.rstrip()}\n{END}", RESULTS)


def crossing_cost(br, veh, repeat: int = 15) -> dict[str, float]:
    """One modal crossing (``Backend.run``, 20 modes, the eigen-solution and the flexibility
    block cached as in a study), corrected or not: best of ``repeat`` INTERLEAVED runs
    (plain, corrected, plain, ...) of the process CPU time and of the wall time, so that
    both variants see the same machine load; plus the one-time cost of the flexibility
    block (first corrected crossing minus a cached one, wall)."""
    from vbi_backends.backends import get_backend

    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=SPEED)
    plain = get_backend("modal")(static_correction=False)
    corr = get_backend("modal")()
    plain.run(sc)                                   # eigen-solution (shared by both)
    t_first, _ = best(lambda: corr.run(sc), 1)      # builds the flexibility block
    cpu = {"plain": [], "corrected": []}
    wall = {"plain": [], "corrected": []}
    r = None
    for _ in range(repeat):
        for key, b in (("plain", plain), ("corrected", corr)):
            c0, w0 = time.process_time(), time.perf_counter()
            out = b.run(sc)
            cpu[key].append(time.process_time() - c0)
            wall[key].append(time.perf_counter() - w0)
            if key == "corrected":
                r = out
    return {"plain": min(cpu["plain"]), "corrected": min(cpu["corrected"]),
            "plain_wall": min(wall["plain"]), "corrected_wall": min(wall["corrected"]),
            "setup": t_first - min(wall["corrected"]),
            "correction": r.metadata["timings"].get("static_correction", 0.0),
            "n_steps": r.metadata["n_steps"]}


def convergence_rows(br, veh) -> list[str]:
    """Markdown rows: modal (corrected / not) against coupled-fem vs the mode count, at
    SPEED on a smooth road (first output point and first moment section)."""
    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=SPEED)
    rf = vbi.simulate(sc, "coupled-fem")
    m_ref = rf.static_moment[:, 0].max()
    w_ref = rf.static_displacement[:, 0].min()
    rows = []
    for k in MODE_COUNTS:
        r0 = vbi.simulate(sc, "modal", n_modes=k, static_correction=False)
        r1 = vbi.simulate(sc, "modal", n_modes=k)
        e_m = 100 * (r0.static_moment[:, 0].max() / m_ref - 1)
        e_w = 100 * (r0.static_displacement[:, 0].min() / w_ref - 1)
        e_m1 = 100 * (r1.static_moment[:, 0].max() / m_ref - 1)
        rows.append(
            f"| {k} | {r1.metadata['f_modes_max']:.1f} | {e_m:+.2f} / {e_w:+.2f} | "
            f"{e_m1:+.1e} | {r0.daf('moment') - rf.daf('moment'):+.4f} / "
            f"{r0.daf() - rf.daf():+.4f} | {r1.daf('moment') - rf.daf('moment'):+.4f} / "
            f"{r1.daf() - rf.daf():+.4f} |")
    return [f"coupled-fem: quasi-static midspan moment {m_ref / 1e3:.1f} kN m, deflection "
            f"{1e3 * w_ref:.3f} mm, DAF moment {rf.daf('moment'):.4f}, deflection "
            f"{rf.daf():.4f}.", "",
            "| modes | up to (Hz) | plain: quasi-static M / w error (%) | corrected: M error "
            "(%) | plain: DAF M / w - coupled-fem | corrected: DAF M / w - coupled-fem |",
            "|---|---|---|---|---|---|", *rows]


def modal_section() -> str:
    """The static-correction section of RESULTS.md (item 4 of the module docstring)."""
    from vbi_backends.bridges.presets import continuous_slab, girder_bridge

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    veh = h20_44()
    lines = [
        "## modal: the static correction (`benchmarks/bench_fem.py`, item 4)", "",
        f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.machine()}, "
        f"{os.cpu_count()} cores (load average {load:.1f} at the start: shared machine).", "",
        f"H20-44 at {SPEED:g} m/s, smooth road, 20 modes; one crossing = `Backend.run` with "
        "the eigen-solution and the flexibility block cached (as in a study: both are kept "
        "on the bridge object); best of 15 interleaved runs (plain, corrected, ...) of the "
        "process CPU time (the ratio; wall time in brackets: the machine is shared):", "",
        "| deck | DOFs | steps | plain modal, CPU (wall) ms | corrected, CPU (wall) ms | "
        "correction terms (ms) | **ratio CPU** (target <= 2) | ratio wall | one-time "
        "flexibility block (s) |",
        "|---|---|---|---|---|---|---|---|---|"]
    decks = [("girder_bridge()", girder_bridge()), ("continuous_slab()", continuous_slab()),
             ("slab 150 x 20 (item 1)", deck())]
    for name, br in decks:
        log(f"modal cost: {name}")
        c = crossing_cost(br, veh)
        lines.append(f"| {name} | {br.n_dof:,} | {c['n_steps']:,} | {1e3 * c['plain']:.1f} "
                     f"({1e3 * c['plain_wall']:.1f}) | {1e3 * c['corrected']:.1f} "
                     f"({1e3 * c['corrected_wall']:.1f}) | {1e3 * c['correction']:.1f} | "
                     f"**{c['corrected'] / c['plain']:.2f}** | "
                     f"{c['corrected_wall'] / c['plain_wall']:.2f} | {c['setup']:.2f} |")
    lines += ["", "Convergence with the mode count against `coupled-fem` (same integrator, "
              "full model), H20-44 at 20 m/s, smooth road, first output point / moment "
              "section:", ""]
    for name, br in decks[:2]:
        log(f"modal convergence: {name}")
        rows = convergence_rows(br, veh)
        lines += [f"**{name}**: " + rows[0], "", *rows[2:], ""]
    return "\n".join(lines)


def main() -> int:
    if "--modal-only" in sys.argv:
        text = modal_section()
        print(text)
        replace_section(MSTART, MEND, f"{MSTART}\n{text.rstrip()}\n{MEND}", RESULTS)
        return 0
    use_ops = "--no-opensees" not in sys.argv
    lines = []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    br = deck()
    veh = h20_44()
    sc = scenario(br, veh)
    # warm-up (kernel cache load) on a small deck
    vbi.simulate(scenario(slab(50.0, 10.0, 0.85, mesh=(30, 4)), veh), "coupled-fem")
    log("coupled-fem crossing")
    t_fem, res = best(lambda: vbi.simulate(sc, "coupled-fem"), 2)
    log(f"coupled-fem {t_fem:.2f} s")
    tm = res.metadata["timings"]
    nsteps = res.metadata["n_steps"]
    t_bs = backsubstitution_time(br)
    per_step = tm["time_loop"] / nsteps
    log("modal")
    t_modal, resm = best(lambda: vbi.simulate(sc, "modal", n_modes=30), 3)
    # modal without the (cached) eigen-solution of a repeated run on the same bridge
    br2 = deck()
    t_modal_cold, _ = best(lambda: vbi.simulate(scenario(br2, veh), "modal", n_modes=30), 1)
    lines += [
        "## FE decks: coupled-fem and modal (`benchmarks/bench_fem.py`)",
        "",
        f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.machine()}, "
        f"{os.cpu_count()} cores (load average {load:.1f} at the start: shared machine), "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}.",
        "",
        f"**H20-44 on a 50 m x 10 m MITC4 slab, {br.n_dof:,} DOFs (mesh 150 x 20, "
        f"half-bandwidth {res.metadata['bandwidth']} after RCM), {nsteps:,} steps of 1 ms "
        f"(3 s)**, 4 wheels on 2 tracks, penalty 1000 kt:",
        "",
        "| | time (s) | target |",
        "|---|---|---|",
        f"| `coupled-fem`, whole `simulate` (best of 2) | {t_fem:.2f} | < 10 |",
        f"| - of which time loop | {tm['time_loop']:.2f} | |",
        f"| - factorisation / influence columns / quasi-static | {tm['factorise']:.2f} / "
        f"{tm.get('influence_columns', 0.0):.2f} / {tm['quasi_static']:.2f} | |",
        f"| one step | {1e3 * per_step:.2f} ms | |",
        f"| one banded back-substitution (same factor, compiled) | {1e3 * t_bs:.2f} ms | |",
        f"| **step / (2 back-substitutions)** | **{per_step / (2 * t_bs):.2f}** | <= 5 |",
        f"| `modal`, 30 modes, whole `simulate`, eigen-solution cached | {t_modal:.3f} | < 1 |",
        f"| `modal`, 30 modes, first run (shift-invert Lanczos included) | "
        f"{t_modal_cold:.3f} | |",
        "",
        f"DAF coupled-fem {res.daf():.4f}, modal (30 modes, up to "
        f"{resm.metadata['f_modes_max']:.1f} Hz) {resm.daf():.4f}; max midspan deflection "
        f"{1e3 * res.displacement[:, 0].min():.3f} mm vs {1e3 * resm.displacement[:, 0].min():.3f}"
        " mm.",
        "",
    ]
    if use_ops:
        try:
            import openseespy.opensees  # noqa: F401
            have = True
        except Exception as exc:  # report any import failure
            have = False
            lines += [f"OpenSees comparison skipped: `openseespy` not importable ({exc}).", ""]
        if have:
            brl = deck(mass="lumped")
            scf = scenario(brl, force_vehicle())
            log("moving forces, ours")
            vbi.simulate(scf, "coupled-fem")
            t_ours, rf = best(lambda: vbi.simulate(scf, "coupled-fem"), 2)
            log(f"ours {t_ours:.2f} s; OpenSees")
            w_ops, t_ops = opensees_run(brl, scf, rf)
            log(f"OpenSees {t_ops:.2f} s")
            w_ours = rf.displacement[:, 0]
            diff = np.max(np.abs(w_ops - w_ours)) / np.max(np.abs(w_ours))
            peak = (w_ops.min() / w_ours.min()) - 1
            lines += [
                "**Against OpenSees** (`openseespy`, ShellMITC4, same 150 x 20 mesh, lumped "
                "mass, Rayleigh 2 %, the H20-44's static wheel loads moving at 20 m/s, "
                "Newmark average acceleration, dt = 1 ms, 3,000 steps):",
                "",
                "| | time (s) |",
                "|---|---|",
                f"| OpenSees transient loop (`analyze(1)` x {len(w_ops) - 1}, factor once, "
                f"UmfPack) | {t_ops:.2f} |",
                f"| `coupled-fem` (moving forces), whole `simulate` | {t_ours:.2f} |",
                f"| **time ratio OpenSees / coupled-fem** | **{t_ops / t_ours:.1f}** |",
                "",
                f"Midspan deflection: peak {1e3 * w_ours.min():.4f} mm (ours) vs "
                f"{1e3 * w_ops.min():.4f} mm (OpenSees), peak difference {100 * peak:+.3f} %; "
                f"max |difference| over the history = {100 * diff:.3f} % of the peak.",
                "",
                f"OpenSees spends ~{t_ops / (len(w_ops) - 1):.2f} s per step: with `Linear "
                "-factorOnce` it still assembles the ShellMITC4 tangents and evaluates the "
                "nodal `Path` load patterns every step (and each `analyze(1)` "
                "is a Python call), so the ratio mostly measures that per-step overhead, not "
                "the back-substitution.",
                "",
            ]
    text = "\n".join(lines)
    print(text)
    write_results(text)
    mtext = modal_section()
    print(mtext)
    replace_section(MSTART, MEND, f"{MSTART}\n{mtext.rstrip()}\n{MEND}", RESULTS)
    print(f"\nwrote {RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
