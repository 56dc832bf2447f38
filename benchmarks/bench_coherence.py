"""Benchmark of the coherence and wheel-track code (run by hand).

``python benchmarks/bench_coherence.py`` measures, in one process:

1. ``rs.coherence`` of a two-slope class-C spectrum (band 0.011-2.83
   cycles/m) at 200 log-spaced frequencies x 5 separations (0.5-3 m), J1 route.
   Target: < 1 s.
2. ``rs.tracks`` with two isotropic tracks of 1 000 001 points (dx = 0.05 m,
   50 km) against one ``rs.profile`` of the same length. Target: ratio <= 3.
   Reported both for the first isotropic call (which builds the interpolation
   table of the isotropic coherence, ~1300 frequencies on the vectorised J1
   route; measured after the profiles, so the FFT plans are warm) and for a
   repeated call (table cached, the usual Monte-Carlo case).
3. ``IsotropicSpectrum.cell_integral`` on a 284 x 284 grid covering the disc
   ``|k| <= n_outer`` (default outer band, 8 n_max; the exact route of the
   surfaces' FFT cell variances).
4. The first ``rs.tracks`` call (two isotropic tracks, 200 m, dx = 0.05 m, b = 1.83 m)
   on a ``TabulatedPSD`` of 25 points (a measured pair's 1/3-octave table: spline
   tables) and of 1025 points (what ``to_dict`` writes for a user spectrum: more than
   ``DIRECT_KINKS`` kinks, the coherence evaluated at the bins). Not repeated: each is
   the first call with its caches empty.

Times are the best of several repeats (``time.perf_counter``). The results
replace this script's section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import scipy
from _common import best, replace_section

import roadsurf as rs
from roadsurf.isotropic import isotropic_spectrum

RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench_coherence:start -->", "<!-- bench_coherence:end -->"


def bench_coherence() -> dict:
    psd = rs.TwoSlopePSD(road_class="C")
    n = np.geomspace(psd.n_min, psd.n_max, 200)[:, None]
    b = np.linspace(0.5, 3.0, 5)
    t_best, t_med = best(lambda: rs.coherence(psd, n, b), 5)
    _, err = rs.cross_psd(psd, n, b, full_output=True)
    rel = float(np.max(err / psd(n)))
    return {"best": t_best, "median": t_med, "err": rel}


def bench_tracks() -> dict:
    psd = rs.ISO8608("C")
    length, dx = 50_000.0, 0.05
    from roadsurf.tracks import _iso_table

    prof_best, prof_med = best(lambda: rs.profile(psd, length, dx, seed=1), 5)
    _iso_table.cache_clear()  # first isotropic call: builds the coherence table
    t0 = time.perf_counter()
    t = rs.tracks(psd, [-0.915, 0.915], length, dx, seed=1)
    first = time.perf_counter() - t0
    nx = t.nx
    tr_best, tr_med = best(lambda: rs.tracks(psd, [-0.915, 0.915], length, dx, seed=1), 5)
    ind_best, _ = best(lambda: rs.tracks(psd, [-0.915, 0.915], length, dx,
                                         coherence="independent", seed=1), 5)
    return {"nx": nx, "first": first, "prof": prof_best, "prof_med": prof_med,
            "tracks": tr_best, "tracks_med": tr_med, "indep": ind_best}


def bench_cells() -> dict:
    iso = isotropic_spectrum(rs.ISO8608("C"))
    # a grid covering the disc |k| <= n_outer = 22.64 with 0.16 cycles/m cells (284 x 284)
    e = np.linspace(-22.72, 22.72, 285)
    t_best, _ = best(lambda: iso.cell_integral(e, e), 3)
    ci = iso.cell_integral(e, e)
    return {"best": t_best, "shape": ci.shape, "sum": float(ci.sum()), "var": iso.variance}


def bench_tabulated() -> dict:
    from roadsurf.tracks import _iso_direct, _iso_table

    out = {}
    for k in (25, 1025):
        knots = np.geomspace(0.011, 2.83, k)
        psd = rs.TabulatedPSD(knots, 256e-6 * (0.1**2 + 0.05**2) / (knots**2 + 0.05**2),
                              n_min=0.011, n_max=2.83)
        _iso_table.cache_clear()
        _iso_direct.cache_clear()
        t0 = time.perf_counter()
        rs.tracks(psd, [-0.915, 0.915], 200.0, 0.05, seed=1)
        out[k] = time.perf_counter() - t0
    return out


def section(c: dict, t: dict, g: dict, tab: dict) -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    ratio = t["tracks"] / t["prof"]
    ratio_first = t["first"] / t["prof"]
    return f"""{START}
## Coherence and wheel tracks (`benchmarks/bench_coherence.py`)

Run {stamp} on {platform.machine()}, {os.cpu_count()} cores (load average {load:.1f}
during the run: shared machine, times are best of several repeats), Python
{sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}.

**Semi-analytical coherence**, two-slope class C, 200 frequencies x 5 separations
(J1 route, composite Gauss-Legendre): best **{c['best']:.3f} s** (median
{c['median']:.3f} s; target < 1 s); largest error estimate {c['err']:.1e} of Gd.

**Two isotropic tracks of {t['nx']:,} points** (50 km at dx = 0.05 m) vs one profile
of the same length:

| | best (s) | median (s) |
|---|---|---|
| `rs.profile` | {t['prof']:.4f} | {t['prof_med']:.4f} |
| `rs.tracks`, isotropic, table cached | {t['tracks']:.4f} | {t['tracks_med']:.4f} |
| `rs.tracks`, independent | {t['indep']:.4f} | |
| `rs.tracks`, isotropic, first call (builds the table) | {t['first']:.4f} | |
| **ratio tracks / profile** | **{ratio:.2f}** (target <= 3) | first call {ratio_first:.2f} |

**Cell integrals** of the isotropic class-C spectrum on a {g['shape'][1]} x {g['shape'][0]}
wavenumber grid covering the disc |k| <= n_outer (0.16 cycles/m cells): best {g['best']:.3f} s;
sum {g['sum']:.8e} m^2 vs total 2D variance {g['var']:.8e} m^2 (relative difference
{abs(g['sum'] / g['var'] - 1):.1e}).

**First isotropic `rs.tracks` call on a `TabulatedPSD`** (two tracks, 200 m, dx = 0.05 m,
b = 1.83 m, caches empty): 25 points (spline tables) {tab[25]:.2f} s; 1025 points (the
`to_dict` table of a user spectrum, coherence at the bins) {tab[1025]:.2f} s.
{END}"""


def write_results(text: str) -> None:
    replace_section(START, END, text, RESULTS)


def main() -> int:
    c = bench_coherence()
    t = bench_tracks()
    g = bench_cells()
    text = section(c, t, g, bench_tabulated())
    print(text)
    write_results(text)
    print(f"\nwrote {RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
