"""Benchmarks of the 2D surface generators (run by hand, not in the test suite).

1. ``randomization`` (``roadsurf.surface_at``) against GSTools' randomization
   method (``gstools.SRF(model, generator="RandMeth")``) with the same number
   of modes on the same points, same 2 threads; the summation only (modes
   drawn beforehand on both sides) and our whole call.
2. A 200 m x 8 m surface at 0.02 m (4e6 points) by ``fft``: time and peak
   traced memory against a bare numpy ``rfft2`` of the padded grid that a
   textbook 2D FFT synthesis would transform.

3. ``rs.surface`` (fft, cold plan) on spectra without a closed form: a user
   ``RoadPSD`` subclass overriding only ``_shape`` (tabulated in 1024 pieces)
   and a 300-row ``TabulatedPSD``, against ISO C at the same size.

``python benchmarks/bench_surface.py`` replaces this script's sections of
``benchmarks/RESULTS.md``; ``--spectra`` runs (and replaces) item 3 only.
"""

from __future__ import annotations

import os
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _common import replace_section

import roadsurf as rs
from roadsurf.surface import (
    DEFAULT_PAD,
    evaluate_modes,
    fft_plan,
    fft_surface,
    random_modes,
    surface,
    surface_at,
)
from roadsurf.surface.fft import clear_plan_cache

RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench_surface:start -->", "<!-- bench_surface:end -->"
SPEC_START, SPEC_END = "<!-- bench_surface_spectra:start -->", "<!-- bench_surface_spectra:end -->"
THREADS = 2


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times))


def peak_mb(fn):
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    try:
        fn()
        return (tracemalloc.get_traced_memory()[1] - base) / 1e6
    finally:
        tracemalloc.stop()


def bench_randomization(n_modes=1000):
    import gstools as gs

    gs.config.NUM_THREADS = THREADS
    psd = rs.ISO8608("C")
    x = np.arange(0.0, 100.0 + 1e-9, 0.05)
    y = np.arange(-2.0, 2.0 + 1e-9, 0.05)
    xx, yy = np.meshgrid(x, y)
    px, py = xx.ravel(), yy.ravel()
    model = gs.Exponential(dim=2, var=1.0, len_scale=10.0)
    srf = gs.SRF(model, generator="RandMeth", mode_no=n_modes, seed=1)
    srf((px[:10], py[:10]), mesh_type="unstructured")         # warm up, draws the modes
    modes = random_modes(psd, n_modes, seed=1)
    evaluate_modes(modes, x[:10], y[:2])                      # compile / load cache
    evaluate_modes(modes, px[:10], py[:10], grid=False)
    g_best, g_med = best(lambda: srf((px, py), mesh_type="unstructured"))
    p_best, p_med = best(lambda: evaluate_modes(modes, px, py, grid=False))
    r_best, r_med = best(lambda: evaluate_modes(modes, x, y))
    f_best, f_med = best(lambda: surface_at(psd, x, y, seed=1, n_modes=n_modes))
    m_best, _ = best(lambda: random_modes(psd, n_modes, seed=1))
    return {"n_points": px.size, "n_modes": n_modes, "nx": x.size, "ny": y.size,
            "gstools": g_best, "gstools_med": g_med, "points": p_best, "points_med": p_med,
            "rows": r_best, "rows_med": r_med, "full": f_best, "full_med": f_med,
            "modes": m_best, "gs_version": gs.__version__}


def bench_fft():
    psd = rs.ISO8608("C")
    length, width, d = 200.0, 8.0, 0.02
    nx = round(length / d) + 1
    ny = round(width / d) + 1
    y = (np.arange(ny) - 0.5 * (ny - 1)) * d
    clear_plan_cache()
    t = time.perf_counter()
    plan = fft_plan(psd, nx, d, width, DEFAULT_PAD)
    t_plan = time.perf_counter() - t
    s_best, s_med = best(lambda: fft_surface(plan, y, np.random.default_rng(1)))

    def cold():
        clear_plan_cache()
        surface(psd, length, width, d, seed=1)

    c_best, c_med = best(cold, repeat=2)
    c_peak = peak_mb(cold)
    # the padded grid of a textbook 2D FFT synthesis: both periods padded by pad / n_min
    ny_pad = int(np.ceil((width + DEFAULT_PAD / psd.n_min) / d))
    n_fft = plan.n_fft
    rng = np.random.default_rng(0)

    def bare():
        a = rng.standard_normal((ny_pad, n_fft))
        np.fft.rfft2(a)

    b_peak = peak_mb(bare)
    b_best, b_med = best(bare, repeat=2)
    return {"nx": nx, "ny": ny, "n_fft": n_fft, "ny_pad": ny_pad, "i_max": plan.i_max,
            "j_max": plan.j_max, "plan": t_plan, "synth": s_best, "synth_med": s_med,
            "cold": c_best, "cold_med": c_med, "cold_peak": c_peak, "bare": b_best,
            "bare_med": b_med, "bare_peak": b_peak, "z_mb": nx * ny * 8 / 1e6}


class UserRoad(rs.RoadPSD):
    """A user spectrum as the docs describe it: only ``_shape`` (and the band)."""

    def __init__(self) -> None:
        self._set_band(0.011, 2.83)

    def _shape(self, n):
        return 64e-6 * (n / 0.1) ** -2 / np.sqrt(1.0 + n**2)


def bench_spectra(length=50.0, width=4.0, d=0.05):
    nt = np.geomspace(0.011, 2.83, 300)
    cases = [("ISO 8608 class C (closed forms)", rs.ISO8608("C")),
             ("user `RoadPSD` subclass, `_shape` only (1024 tabulated pieces)", UserRoad()),
             ("`TabulatedPSD`, 300 rows", rs.TabulatedPSD(nt, UserRoad()(nt)))]
    rows = []
    for label, psd in cases:
        def cold(psd=psd):
            clear_plan_cache()
            surface(psd, length, width, d, seed=1)

        rows.append((label, *best(cold, repeat=2)))
    return {"length": length, "width": width, "d": d, "rows": rows}


def spectra_section(c):
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    ref = c["rows"][0][1]
    lines = "\n".join(f"| {label} | {b:.2f} | {m:.2f} | {b / ref:.2f} |"
                      for label, b, m in c["rows"])
    return f"""{SPEC_START}
## 2D surfaces on spectra without closed forms (`benchmarks/bench_surface.py --spectra`)

Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {load[0]:.1f} (shared
machine: best of 2). `rs.surface(psd, {c['length']:g}, {c['width']:g}, {c['d']:g}, seed=1)`,
`method="fft"`, cold (plan cache cleared before each call). Before the quadrature route
(`IsotropicSpectrum` integrals over `Gd_ext` in `t = acosh(n / k)`, panels split at real
kinks only) the user spectrum took 60-257 s at comparable sizes.

| spectrum | best (s) | median (s) | ratio to ISO C |
|---|---|---|---|
{lines}
{SPEC_END}"""


def section(a, b):
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    import numba
    import scipy

    return f"""{START}
## 2D surfaces (`benchmarks/bench_surface.py`)

Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.machine()},
{os.cpu_count()} cores (load average {load[0]:.1f} during the run: the machine was shared,
so times are best of 2-3 repeats), Python {platform.python_version()}, numpy
{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}, GSTools
{a['gs_version']} ({THREADS} threads on both sides).

**Randomization vs GSTools `SRF(model, generator="RandMeth")`**, {a['n_modes']:,} modes,
the same {a['n_points']:,} points (a {a['nx']} x {a['ny']} grid, 100 m x 4 m at 0.05 m,
passed to both as an unstructured point set); modes drawn beforehand on both sides:

| | best (s) | median (s) | ratio to GSTools |
|---|---|---|---|
| GSTools RandMeth, `srf(pos, mesh_type="unstructured")` | {a['gstools']:.3f} \
| {a['gstools_med']:.3f} | 1 |
| `evaluate_modes(..., grid=False)` (point kernel, vectorised sin/cos per point and mode) \
| {a['points']:.3f} | {a['points_med']:.3f} | **{a['gstools'] / a['points']:.2f}x faster** |
| `evaluate_modes(x, y)` (grid, phase rotation along x) | {a['rows']:.4f} \
| {a['rows_med']:.4f} | **{a['gstools'] / a['rows']:.0f}x faster** |
| `surface_at(psd, x, y, seed)` (grid, including drawing the modes) | {a['full']:.4f} \
| {a['full_med']:.4f} | {a['gstools'] / a['full']:.0f}x faster |

Drawing {a['n_modes']:,} modes (radial strata, inverse CDF): {a['modes'] * 1e3:.1f} ms.
The point kernel reduces each phase exactly to one period and evaluates sin and cos by
a branch-free degree-19 polynomial, so that numba/LLVM vectorises the loop over the modes
(numba has no SVML here: a libm `sin`/`cos` per point and mode was only ~1.2x faster
than GSTools). Wheel tracks (`grid=True`, uniform x) use the rotation kernel: each mode's phase is
advanced by one complex multiplication per sample and re-anchored exactly every 256
samples (vectorised over the modes), instead of one `sin` and `cos` per point and mode.

**200 m x 8 m at 0.02 m by `fft`** ({b['ny']} x {b['nx']:,} = {b['ny'] * b['nx'] / 1e6:.1f}e6
points, `pad = {DEFAULT_PAD:g}`: periods {b['n_fft']:,} x 0.02 m and 8 + {DEFAULT_PAD:g}/n_min m):

| | best (s) | median (s) | peak traced memory (MB) |
|---|---|---|---|
| bare numpy: draw + `rfft2` of the padded grid ({b['ny_pad']:,} x {b['n_fft']:,}) \
| {b['bare']:.2f} | {b['bare_med']:.2f} | {b['bare_peak']:.0f} |
| `rs.surface(..., method="fft")` (cold: plan + synthesis) | {b['cold']:.2f} \
| {b['cold_med']:.2f} | {b['cold_peak']:.0f} |
| synthesis only (plan cached) | {b['synth']:.2f} | {b['synth_med']:.2f} | |
| **ratio bare / ours (cold)** | **{b['bare'] / b['cold']:.1f}x** | | \
**{b['bare_peak'] / b['cold_peak']:.0f}x less memory** |

Plan (cell variances of the {2 * b['j_max'] + 1:,} x {b['i_max'] + 1:,} cells of the disc
|k| <= n_max): {b['plan']:.2f} s. The output array itself is {b['z_mb']:.0f} MB. The
spectrum lives in the disc |k| <= n_max = 2.83 cycles/m, far inside the grid's Nyquist
square (25 cycles/m at 0.02 m): the lateral transform is a matrix DFT evaluated at the
{b['ny']} returned rows only, and the padded lateral grid is never formed.
{END}"""


def main():
    c = bench_spectra()
    print(c, file=sys.stderr)
    replace_section(SPEC_START, SPEC_END, spectra_section(c), RESULTS)
    if "--spectra" in sys.argv[1:]:
        return
    a = bench_randomization()
    print(a, file=sys.stderr)
    b = bench_fft()
    print(b, file=sys.stderr)
    text = section(a, b)
    replace_section(START, END, text, RESULTS)
    print(text)
    print(f"\nwrote {RESULTS}", file=sys.stderr)


if __name__ == "__main__":
    main()
