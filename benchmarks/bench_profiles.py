"""Benchmark of 1D profile generation (run by hand: ``python benchmarks/bench_profiles.py``).

Measures, in the same run and process:

1. A 10 km ISO 8608 class-C profile at dx = 0.01 m (1 000 001 points) with
   ``roadsurf.profile(method="fft")`` against numpy's bare inverse real FFT of
   the same length plus drawing its random phases (the floor of any FFT
   method): ``phi = rng.random(n//2 + 1); np.fft.irfft(np.exp(2j*pi*phi), n)``.
   Target: ratio <= 3.
2. The same 20 000-point profile (dx = 0.05 m, 999.95 m, band 0.011-2.83
   cycles/m) with the PyPI package ``roadprofile`` (``RoadProfile.generate``,
   a Python loop over points of a harmonic sum) and with ``roadsurf`` (fft and
   harmonic): time ratios.
3. Peak traced memory (``tracemalloc``, numpy allocations included) of the 10 km
   profile, against the 16 MB of its own x and z arrays.

Times are the best of several repeats (``time.perf_counter``), the usual
estimate of the cost without interference from other processes. The results
replace this script's section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import scipy
from _common import best, replace_section

import roadsurf as rs
from roadsurf.profiles import fft_grid, fft_synthesize, spectral_noise

RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench_profiles:start -->", "<!-- bench_profiles:end -->"


def bench_10km(repeat: int = 7) -> dict:
    psd = rs.ISO8608("C")
    length, dx = 10_000.0, 0.01
    nx = round(length / dx) + 1
    rng = np.random.default_rng(0)

    n_bare = 1_000_000  # 1e6 = 2^6 5^6: the fast length next to nx (nx itself = 101 x 9901)

    def bare():
        phi = rng.random(n_bare // 2 + 1)
        return np.fft.irfft(np.exp(2j * np.pi * phi), n=n_bare)

    def bare_nx():
        phi = rng.random(nx // 2 + 1)
        return np.fft.irfft(np.exp(2j * np.pi * phi), n=nx)

    seeds = iter(range(10_000))
    ours = lambda: rs.profile(psd, length, dx, seed=next(seeds))  # noqa: E731
    bare(), ours()  # warm-up (imports, FFT plans)
    # interleave to share any load variation fairly
    tb, to = [], []
    for _ in range(repeat):
        tb.append(best(bare, 1)[0])
        to.append(best(ours, 1)[0])
    t_bare_nx = best(bare_nx, 3)[0]
    # worst case for us: dx at the aliasing bound, every bin up to Nyquist is in the band
    dx_b = 1.0 / (2.0 * psd.n_max)
    len_b = (nx - 1) * dx_b
    tw = []
    for _ in range(repeat):
        tw.append(best(lambda: rs.profile(psd, len_b, dx_b, seed=1), 1)[0])
    g_b = fft_grid(psd, len_b, dx_b)
    g = fft_grid(psd, length, dx)
    t_grid = best(lambda: fft_grid(psd, length, dx), repeat)[0]
    xi = spectral_noise(np.random.default_rng(1), g.nf)
    t_noise = best(lambda: spectral_noise(np.random.default_rng(1), g.nf), repeat)[0]
    t_synth = best(lambda: fft_synthesize(g, g.amplitude * xi), repeat)[0]
    tracemalloc.start()
    p = rs.profile(psd, length, dx, seed=1)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"nx": nx, "n_fft": g.n_fft, "nf": g.nf, "bare": min(tb), "bare_nx": t_bare_nx,
            "worst": min(tw), "worst_med": statistics.median(tw), "worst_dx": dx_b,
            "worst_nf": g_b.nf, "worst_nfft": g_b.n_fft,
            "bare_med": statistics.median(tb), "ours": min(to),
            "ours_med": statistics.median(to), "grid": t_grid,
            "noise": t_noise, "synth": t_synth, "peak_mb": peak / 2**20,
            "arrays_mb": (p.x.nbytes + p.z.nbytes) / 2**20}


def bench_roadprofile(repeat: int = 3) -> dict:
    from roadprofile import RoadProfile

    nx, dx = 20_000, 0.05
    length = (nx - 1) * dx
    psd = rs.ISO8608("C")
    rp = RoadProfile(Gdn0=psd.gd0)
    rp.n_min, rp.n_max = psd.n_min, psd.n_max  # same band as ours
    np.random.seed(0)  # noqa: NPY002 (roadprofile draws from the legacy global state)
    out = rp.generate(L=length, dx=dx)
    assert out.x.size == nx, out.x.size
    t_rp = best(lambda: rp.generate(L=length, dx=dx), repeat)[0]
    t_fft = best(lambda: rs.profile(psd, length, dx, seed=1), 10)[0]
    t_harm = best(lambda: rs.profile(psd, length, dx, seed=1, method="harmonic"), repeat)[0]
    assert rs.profile(psd, length, dx, seed=1).nx == nx
    m = rs.profile(psd, length, dx, seed=1, method="harmonic").meta["n_harmonics"]
    return {"nx": nx, "dx": dx, "roadprofile": t_rp, "fft": t_fft, "harmonic": t_harm,
            "n_harmonics": m, "rp_components": int(length / dx / 2)}


def section(a: dict, b: dict) -> str:
    import roadprofile

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return f"""{START}
## 1D profiles (`benchmarks/bench_profiles.py`)

Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.machine()},
{os.cpu_count()} cores (load average {load[0]:.1f} during the run: the machine was shared,
so times are best of several repeats), Python {platform.python_version()},
numpy {np.__version__}, scipy {scipy.__version__}, roadprofile {roadprofile.__version__}.

**10 km class-C profile, dx = 0.01 m ({a['nx']:,} points)**, `rs.profile(method="fft")`
(FFT length {a['n_fft']:,}, {a['nf']:,} band bins) vs numpy's bare `irfft` of 10^6
points plus drawing its random phases (`np.exp(2j*pi*rng.random(n//2+1))`), same run:

| | best (s) | median (s) |
|---|---|---|
| numpy bare irfft + phases, n = 10^6 | {a['bare']:.4f} | {a['bare_med']:.4f} |
| `rs.profile` (fft) | {a['ours']:.4f} | {a['ours_med']:.4f} |
| **ratio** | **{a['ours'] / a['bare']:.2f}** (target <= 3) | {a['ours_med'] / a['bare_med']:.2f} |
| `rs.profile`, same nx at dx = 1/(2 n_max) = {a['worst_dx']:.4f} m | {a['worst']:.4f} \
| {a['worst_med']:.4f} |
| ratio at the aliasing bound (worst case) | **{a['worst'] / a['bare']:.2f}** \
| {a['worst_med'] / a['bare_med']:.2f} |

At the aliasing bound every bin up to Nyquist is in the band ({a['worst_nf']:,} bins,
FFT length {a['worst_nfft']:,}), so the cost is the bare one plus the exact bin
variances.

(The bare transform of exactly n = nx = 1,000,001 = 101 x 9901 points takes
{a['bare_nx']:.3f} s: numpy falls back to Bluestein's algorithm for the large prime
factor, so it is not used as the reference.)

Breakdown of `rs.profile`: grid with exact bin variances {a['grid'] * 1e3:.1f} ms, noise
{a['noise'] * 1e3:.1f} ms, synthesis (irfft of the padded period) {a['synth'] * 1e3:.1f} ms.
Only the in-band bins are drawn and exponentiated ({a['nf']:,} of
{a['n_fft'] // 2 + 1:,}; the rest of the spectrum is zero), so with this fine dx the
padded 5-smooth transform costs less than the bare one, whose 500,001 phases dominate.
Peak traced memory: **{a['peak_mb']:.1f} MB** (the profile's own x and z arrays:
{a['arrays_mb']:.1f} MB).

**Against PyPI `roadprofile` on the same {b['nx']:,}-point profile** (dx = {b['dx']} m,
band 0.011-2.83 cycles/m set on both; `roadprofile` sums {b['rp_components']:,}
harmonics point by point in a Python loop):

| | best (s) | ratio to `roadprofile` |
|---|---|---|
| `roadprofile.RoadProfile.generate` | {b['roadprofile']:.3f} | 1 |
| `rs.profile` (fft) | {b['fft']:.5f} | {b['roadprofile'] / b['fft']:.0f}x faster |
| `rs.profile` (harmonic, {b['n_harmonics']:,} harmonics) | {b['harmonic']:.4f} \
| {b['roadprofile'] / b['harmonic']:.0f}x faster |

Note: `roadprofile`'s class table uses the upper limit of each ISO class band
(class A = 32e-6 m^3); ours uses the geometric mean (16e-6). The timing uses the same
`Gd(n0)` for both.
{END}"""


def write_results(text: str) -> None:
    replace_section(START, END, text, RESULTS)


def main() -> int:
    a = bench_10km()
    b = bench_roadprofile()
    text = section(a, b)
    print(text)
    write_results(text)
    print(f"\nwrote {RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
