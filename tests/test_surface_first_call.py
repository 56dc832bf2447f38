"""First call of the 2D-surface code in a process (issue 16, goal 5): one compiled
specialisation per randomization kernel, whatever arrays the caller passes, so that a
fresh process only loads the on-disk cache; and the FFT plan's cell variances, computed
by blocks of rows for speed, unchanged (same bits for any block size; surfaces equal to
values saved before the change); the kernels' values the same under any numba threading
layer.

Speed itself is measured in ``benchmarks/bench_scale.py numba``, not here.
"""

from __future__ import annotations

import numpy as np
import pytest

import roadsurf as rs
from roadsurf.isotropic import isotropic_spectrum
from roadsurf.surface import fft as surface_fft
from roadsurf.surface import randomization
from roadsurf.surface.randomization import evaluate_modes as evaluate


def _read_only(a: np.ndarray) -> np.ndarray:
    b = np.array(a)
    b.setflags(write=False)
    return b


@pytest.fixture(scope="module")
def modes() -> randomization.Modes:
    return randomization.random_modes(rs.ISO8608("C"), 64, seed=3)


def test_kernels_have_one_specialisation_whatever_the_inputs(modes):
    # read-only arrays (those of a Surface / Profile / Tracks), float32, lists, strided
    # and broadcast views all reach the kernels as C-contiguous writeable float64
    x = np.arange(0.0, 12.8, 0.1)
    xn = np.sort(np.random.default_rng(0).uniform(0.0, 12.8, x.size))
    y = np.array([-0.9, 0.0, 0.9])
    ro = randomization.Modes(*(_read_only(getattr(modes, f)) for f in ("k1", "k2", "a", "b")))
    ref_rows = evaluate(modes, x, y)
    ref_grid = evaluate(modes, xn, y)
    ref_pts = evaluate(modes, x, np.full(x.size, 0.3), grid=False)
    for m in (modes, ro):
        # the same float64 values in other containers: the same bits
        for xx, yy in ((x, y), (_read_only(x), _read_only(y)), (x, list(y)),
                       (np.repeat(x, 2)[::2], np.repeat(y, 2)[::2])):
            np.testing.assert_array_equal(evaluate(m, xx, yy), ref_rows)
        np.testing.assert_array_equal(evaluate(m, _read_only(xn), y), ref_grid)
        pts = evaluate(m, _read_only(x), np.broadcast_to(0.3, x.shape), grid=False)
        np.testing.assert_array_equal(pts, ref_pts)
        # other dtypes: converted before the kernels (values of float32 x differ, not checked)
        evaluate(m, x.astype(np.float32), y.astype(np.float32))
        evaluate(m, xn.astype(np.float32), np.arange(3))
        evaluate(m, x.astype(np.float32), np.zeros(x.size, np.float32), grid=False)
    # a Surface's own (read-only) grid, as a user would pass it
    surf = rs.surface(rs.ISO8608("C"), 12.7, 1.8, 0.1, seed=1, method="randomization")
    assert not surf.x.flags.writeable
    np.testing.assert_array_equal(evaluate(modes, surf.x, surf.y),
                                  evaluate(modes, np.array(surf.x), np.array(surf.y)))
    for kernel in (randomization._sum_rows, randomization._sum_grid,
                   randomization._sum_points):
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)


# ----------------------------------------------------------------------------
# The FFT plan's cell variances, computed by blocks of rows
# ----------------------------------------------------------------------------

SPECTRA = {"iso_c": rs.ISO8608("C"), "two_slope": rs.TwoSlopePSD(gd0=1e-4),
           "tabulated": rs.TabulatedPSD([0.01, 0.05, 0.3, 3.0], [1e-2, 1e-3, 1e-5, 1e-8])}


@pytest.mark.parametrize("name", sorted(SPECTRA))
def test_cell_variances_same_bits_whatever_the_blocks(name, monkeypatch):
    # one block = the whole grid (the former single pass); one row per block; ragged
    # blocks. The grid holds the origin, the n_min cut, the kink rings of the two-slope
    # and tabulated spectra and the singular n_outer ring (all cell classes)
    psd = SPECTRA[name]
    iso = isotropic_spectrum(psd)
    lx, ly = 291.0, 99.0
    e1 = (np.arange(0, int(psd.n_max * lx) + 2) - 0.5) / lx
    e1[-1] = min(e1[-1], psd.n_max)
    e2 = (np.arange(-300, 302) - 0.5) / ly
    whole = None
    for block in (10**9, 1, 7777):
        monkeypatch.setattr(surface_fft, "_BLOCK_CELLS", block)
        v = surface_fft.cell_variances(iso, e1, e2)
        if whole is None:
            whole = v
        np.testing.assert_array_equal(v, whole)
    assert np.count_nonzero(whole) > 0.9 * whole.size


#: Values of ``rs.surface(psd, length, width, dx, seed=seed)`` (method "fft") computed
#: before the plan was blocked (commit 289c174): z[0, :3], z[-1, -3:], sum(z^2)
SAVED = [
    ("iso_c", 10.0, 2.0, 0.1, 1, (21, 101),
     [0.017863296607924593, 0.019749500517417567, 0.020664852636537296],
     [-0.012621346721389082, -0.01472873341136725, -0.015995847358447154],
     0.45415933035983214),
    ("tabulated", 20.0, 1.0, 0.1, 1, (11, 201),
     [-0.011390141953597418, -0.010969281907289855, -0.010737810824978829],
     [0.024501241188282164, 0.024146824933691535, 0.0234971297184502],
     0.808799070253805),
]


@pytest.mark.parametrize("case", SAVED, ids=[c[0] for c in SAVED])
def test_fft_surface_unchanged(case):
    name, length, width, dx, seed, shape, head, tail, sum_sq = case
    surface_fft.clear_plan_cache()
    z = rs.surface(SPECTRA[name], length, width, dx, seed=seed).z
    # bit-identical on the machine that saved them (checked there); rtol 1e-12 leaves
    # room for another CPU's libm / SIMD rounding (1e-16 per operation, ~1e3 terms),
    # far below what any change of the cell variances or the draw order would move
    assert z.shape == shape
    np.testing.assert_allclose(z[0, :3], head, rtol=1e-12)
    np.testing.assert_allclose(z[-1, -3:], tail, rtol=1e-12)
    np.testing.assert_allclose(np.sum(z * z), sum_sq, rtol=1e-12)


_LAYER_CHILD = """
import hashlib, numpy as np, numba, roadsurf as rs
from roadsurf.surface.randomization import evaluate_modes, random_modes
m = random_modes(rs.ISO8608("C"), 64, seed=3)
x = np.arange(0.0, 60.0, 0.1)
xn = np.sort(np.random.default_rng(0).uniform(0.0, 60.0, x.size))
y = np.linspace(-1.0, 1.0, 7)
h = hashlib.sha256()
for z in (evaluate_modes(m, x, y), evaluate_modes(m, xn, y),
          evaluate_modes(m, x, np.full(x.size, 0.3), grid=False)):
    h.update(z.tobytes())
print(numba.threading_layer(), h.hexdigest())
"""


def test_grid_values_do_not_depend_on_the_threading_layer(tmp_path):
    # numba picks tbb when installed (the MKL extra brings it), else omp, else workqueue;
    # each parallel iteration writes its own outputs (no reduction across threads), so
    # every layer must give the same bits: the default against workqueue (always there)
    import os
    import subprocess
    import sys

    def run(env_extra: dict[str, str]) -> list[str]:
        env = {**os.environ, **env_extra}
        return subprocess.run([sys.executable, "-c", _LAYER_CHILD], check=True, env=env,
                              capture_output=True, text=True, cwd=tmp_path).stdout.split()

    env = {"PYTHONPATH": os.pathsep.join(sys.path)}
    default = run(env)
    queue = run({**env, "NUMBA_THREADING_LAYER": "workqueue"})
    assert queue[0] == "workqueue"
    assert default[1] == queue[1], (default, queue)
