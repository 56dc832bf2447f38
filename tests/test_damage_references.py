"""The drive-by damage references of the validation (validation/cases_driveby.py): the
exact stepped-beam frequencies and the second-order perturbation check."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from validation.cases_driveby import (
    EI,
    MU,
    L,
    local_damage_check,
    perturbation_shifts,
    stepped_beam_frequencies,
)

SEED = 20261222


def test_transfer_matrix_uniform_and_split_beam_equal_closed_form():
    # f_n = n^2 pi / (2 L^2) sqrt(EI / mu); Brent's method to round-off (n * eps-level)
    ref = np.arange(1, 4) ** 2 * math.pi / (2 * L**2) * math.sqrt(EI / MU)
    np.testing.assert_allclose(stepped_beam_frequencies([(L, EI, MU)], 3), ref, rtol=1e-12)
    split = [(7.0, EI, MU), (11.0, EI, MU), (L - 18.0, EI, MU)]
    np.testing.assert_allclose(stepped_beam_frequencies(split, 3), ref, rtol=1e-12)
    # a softer middle third lowers every frequency, a stiffer one raises them
    soft = stepped_beam_frequencies([(L / 3, EI, MU), (L / 3, 0.5 * EI, MU), (L / 3, EI, MU)])
    assert np.all(soft < ref)


def test_second_order_perturbation_error_is_third_order():
    # a seeded SPD pencil: the first-order error is O(alpha^2), the second-order one
    # O(alpha^3); halving alpha divides them by 4 and 8 (within 15 %: the next term)
    rng = np.random.default_rng(SEED)
    a = rng.standard_normal((8, 8))
    k = a @ a.T + 8 * np.eye(8)
    m = np.diag(rng.uniform(1.0, 2.0, 8))
    b = rng.standard_normal((8, 3))
    dk = -(b @ b.T)
    err1, err2 = [], []
    for eps in (0.02, 0.01):
        exact, first, second = perturbation_shifts(k, m, eps * dk, 3)
        err1.append(np.abs(first - exact))
        err2.append(np.abs(second - exact))
    np.testing.assert_allclose(err1[0] / err1[1], 4.0, rtol=0.15)
    np.testing.assert_allclose(err2[0] / err2[1], 8.0, rtol=0.15)
    assert np.all(err2[1] < 0.1 * err1[1])


def test_beam_segment_first_order_fails_second_order_holds():
    # the case's claim: at alpha = 0.1 on a 3.75 m segment the first-order Rayleigh
    # quotient misses the exact shift by more than 5 % (measured 9.2 %), the second order
    # is within 1 % (measured 0.85 %), and the toolkit's damaged FE beam is within
    # 0.1 % of the exact continuous beam (Hermite elements: O(h^4), measured 0.0064 %)
    (c,) = local_damage_check(alphas=(0.1,))
    assert c["first"].max() > 0.05
    assert c["second"].max() < 0.01
    assert c["fe"].max() < 1e-3


@pytest.mark.parametrize("alpha", [0.02])
def test_small_loss_first_order_within_five_percent(alpha):
    (c,) = local_damage_check(alphas=(alpha,))
    assert c["first"].max() < 0.05 and c["second"].max() < 1e-3
