"""First call of the 2D-surface code in a process (issue 16, goal 5): one compiled
specialisation per randomization kernel, whatever arrays the caller passes, so that a
fresh process only loads the on-disk cache; and the values unchanged by the changes
made for speed (same bits).

Speed itself is measured in ``benchmarks/bench_scale.py numba``, not here.
"""

from __future__ import annotations

import numpy as np
import pytest

import roadsurf as rs
from roadsurf import randomization
from roadsurf.randomization import evaluate_modes as evaluate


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
    np.testing.assert_array_equal(evaluate(ro, _read_only(x), _read_only(y)),
                                  ref_rows)
    for kernel in (randomization._sum_rows, randomization._sum_grid,
                   randomization._sum_points):
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)
