"""Performance table: every row a ratio to a peer code or to a bare-metal limit, one run.

All rows are measured in the same process, one after the other, best of ``repeat``
(``time.perf_counter``). The machine is shared, so the load average is recorded.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .harness import md_table


def best(fn: Callable[[], Any], repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls, s."""
    t = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def _row(rows: list, what: str, ours: str, t_ours: float, peer: str, t_peer: float,
         note: str = "") -> None:
    rows.append([what, ours, t_ours, peer, t_peer, t_ours / t_peer, note])


def run(quick: bool) -> dict[str, Any]:
    """Measure the table; returns ``{"markdown": ..., "rows": ...}``."""
    import roadsurf as rs

    rows: list[list[Any]] = []
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    psd = rs.ISO8608("C")
    # 1. profile generation vs a bare irfft of the same number of points (+ its phases)
    length, dx = (2000.0, 0.01) if quick else (10000.0, 0.01)
    nx = round(length / dx) + 1
    n_fft = 1 << (nx - 1).bit_length()
    rng = np.random.default_rng(0)
    t_p = best(lambda: rs.profile(psd, length, dx, seed=1))
    t_b = best(lambda: np.fft.irfft(np.exp(2j * np.pi * rng.random(n_fft // 2 + 1)), n_fft))
    _row(rows, f"1D profile, {nx:,} points", "rs.profile (fft)", t_p,
         f"bare numpy irfft of 2^{n_fft.bit_length() - 1} + phases", t_b)
    try:
        from roadprofile import RoadProfile

        nxr = 2000 if quick else 20000
        rp = RoadProfile(Gdn0=psd.gd0)
        rp.n_min, rp.n_max = psd.n_min, psd.n_max
        np.random.seed(0)  # noqa: NPY002 - roadprofile uses the legacy global state
        t_rp = best(lambda: rp.generate(L=(nxr - 1) * 0.05, dx=0.05), 1 if not quick else 2)
        t_o = best(lambda: rs.profile(psd, (nxr - 1) * 0.05, 0.05, seed=1), 5)
        _row(rows, f"1D profile, {nxr:,} points", "rs.profile (fft)", t_o,
             "roadprofile.RoadProfile.generate", t_rp, "same band and Gd(n0)")
    except ImportError as exc:
        rows.append(["1D profile vs roadprofile", "-", math.nan, "-", math.nan, math.nan,
                     f"not run: {exc}"])
    # 2. surface randomization vs GSTools RandMeth, same modes and points
    n_modes = 1000
    npts = 20000 if quick else 200000
    pts = np.random.default_rng(1).uniform(0, 100, size=(2, npts))
    try:
        import gstools as gs

        model = gs.Exponential(dim=2, var=1.0, len_scale=10.0)
        srf = gs.SRF(model, generator="RandMeth", mode_no=n_modes, seed=1)
        t_g = best(lambda: srf((pts[0], pts[1]), mesh_type="unstructured"), 2)
        rs.surface_at(psd, pts[0][:10], pts[1][:10], seed=1, n_modes=n_modes,
                      grid=False)  # JIT warm-up
        t_s = best(lambda: rs.surface_at(psd, pts[0], pts[1], seed=1, n_modes=n_modes,
                                            grid=False), 2)
        _row(rows, f"2D randomization, {n_modes} modes, {npts:,} points",
             "rs.surface_at", t_s, "gstools SRF RandMeth (unstructured)", t_g,
             f"numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'default')}")
    except ImportError as exc:
        rows.append(["2D randomization vs GSTools", "-", math.nan, "-", math.nan, math.nan,
                     f"not run: {exc}"])
    # 3. coherence evaluation vs direct quadrature of the 2D spectrum
    try:
        from roadsurf.coherence import coherence

        from .cases_roads import _reference_coherence

        nq = np.geomspace(0.011, 2.8, 20)
        t_c = best(lambda: coherence(psd, nq, 1.83), 3)
        t_q = best(lambda: _reference_coherence(psd, nq, 1.83), 1)
        _row(rows, "coherence, 20 frequencies, b = 1.83 m", "rs.coherence (J1 route)", t_c,
             "scipy quad of S2r (validation reference)", t_q, "both accurate to ~1e-12")
    except ImportError as exc:
        rows.append(["coherence", "-", math.nan, "-", math.nan, math.nan, f"not run: {exc}"])
    # 4. coupled-FEM crossing vs OpenSees transient on the same mesh, and vs 2 back-subs/step
    _fem_rows(rows, quick)
    # 5. study parallel efficiency (synthetic CPU-bound tasks, 1 vs 2 workers)
    _study_rows(rows, quick)
    load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    md = md_table(["what", "ours", "ours (s)", "peer / limit", "peer (s)", "ratio ours/peer",
                   "note"], rows)
    md += (f"\n\nLoad average (1 min) {load0:.1f} at the start and {load1:.1f} at the end on "
           f"{os.cpu_count()} cores: the machine was shared, times are best of repeats.\n")
    return {"markdown": md, "rows": rows}


def _fem_rows(rows: list, quick: bool) -> None:
    try:
        import scipy.sparse.linalg as spla

        import vbi_backends as vbi
        from vbi_backends.bridges import presets
        from vbi_backends.scenario import Scenario
    except ImportError as exc:
        rows.append(["coupled-FEM crossing", "-", math.nan, "-", math.nan, math.nan,
                     f"not run: {exc}"])
        return
    if "coupled-fem" not in vbi.backends():
        rows.append(["coupled-FEM crossing", "-", math.nan, "-", math.nan, math.nan,
                     "not run: backend 'coupled-fem' not registered"])
        return
    br = presets.continuous_slab()
    sc = Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0, approach=10.0)
    vbi.simulate(sc, backend="coupled-fem")  # warm-up (numba compile)
    res = {}

    def go() -> None:
        res["r"] = vbi.simulate(sc, backend="coupled-fem")

    t_c = best(go, 2)
    r = res["r"]
    nt, dt = r.t.size, r.dt
    # bare-metal limit: 2 back-substitutions per step with the factorised effective matrix
    keff = (br.M / (0.25 * dt**2) + br.C * (0.5 / (0.25 * dt)) + br.K).tocsc()
    lu = spla.splu(keff)
    b = np.ones((br.n_dof,))
    t_bs = best(lambda: [lu.solve(b) for _ in range(2 * nt)], 1)
    _row(rows, f"coupled-FEM crossing, slab {br.n_dof} DOF, H20-44, {nt} steps",
         "simulate(coupled-fem)", t_c, f"{2 * nt} back-substitutions (scipy splu)", t_bs)
    try:
        import openseespy.opensees as ops
    except Exception as exc:
        rows.append(["coupled-FEM vs OpenSees", "-", math.nan, "-", math.nan, math.nan,
                     f"not run: openseespy ({exc})"])
        return

    def opensees() -> None:
        from .cases_fem import build_opensees_slab

        build_opensees_slab(ops, br)
        ops.timeSeries("Linear", 1)
        ops.pattern("Plain", 1, 1)
        mid = _mid_node(br)
        ops.load(mid, 0, 0, -1.0e5, 0, 0, 0)
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandSPD")
        ops.integrator("Newmark", 0.5, 0.25)
        ops.algorithm("Linear", "-factorOnce")
        ops.analysis("Transient")
        ops.analyze(nt, dt)
        ops.wipe()

    t_o = best(opensees, 1)
    _row(rows, f"same deck, {nt} Newmark steps", "simulate(coupled-fem) (with truck, contact)",
         t_c, "OpenSees transient (one nodal load, no vehicle, BandSPD)", t_o,
         "OpenSees: model build + Linear -factorOnce")


def _mid_node(br) -> int:
    i = int(np.argmin(np.abs(br.x_nodes - 25.0)))
    j = int(np.argmin(np.abs(br.y_nodes)))
    return 1 + j * br.x_nodes.size + i


def _study_rows(rows: list, quick: bool) -> None:
    try:
        import tempfile

        from vbi_backends.study import load_study, run_study, synthetic_task
    except ImportError as exc:
        rows.append(["study parallel efficiency", "-", math.nan, "-", math.nan, math.nan,
                     f"not run: {exc}"])
        return
    import functools

    study = load_study(None)
    fn = functools.partial(synthetic_task, work=50 if quick else 150)
    times = {}
    for w in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            run_study(study, d, task_fn=fn, workers=w, write_outputs=False, progress=False)
            times[w] = time.perf_counter() - t0
    eff = times[1] / (2 * times[2])
    rows.append([f"study runner, {study.n_tasks} CPU-bound synthetic tasks", "2 workers",
                 times[2], "1 worker / 2 (ideal)", times[1] / 2, times[2] / (times[1] / 2),
                 f"parallel efficiency {100 * eff:.0f} %"])
