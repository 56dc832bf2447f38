"""The shared validators of roadsurf: one "strictly increasing" message, one uniform rule.

``roadsurf.checks.check_increasing`` words every non-increasing sequence the same way
(parameter, unit, first bad index and both values), and ``roadsurf.checks.uniform_step``
is the one test of uniform sampling behind the files, the spectral estimates, the IRI
and the randomization surface's row kernel.
"""

from __future__ import annotations

import numpy as np
import pytest

import roadsurf as rs
from roadsurf import checks
from roadsurf.surface import evaluate_modes, random_modes

SEED = 20261222
DX = 0.05


def test_check_increasing_message_names_parameter_index_and_values():
    x = checks.check_increasing("x", [0, 1, 2])
    assert x.dtype == float and x.tolist() == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match=r"^n must be strictly increasing \(cycles/m\); "
                                         r"n\[2\] = 0\.2 follows 0\.2; sort it$"):
        checks.check_increasing("n", [0.1, 0.2, 0.2, 0.1], unit="cycles/m", hint="; sort it")
    with pytest.raises(ValueError, match=r"^y must be strictly increasing; y\[1\] = -1\.0 "
                                         r"follows 1\.0$"):
        checks.check_increasing("y", [1.0, -1.0])
    checks.check_increasing("x", [3.0])  # one value is increasing (nothing to compare)


@pytest.mark.parametrize("call, name", [
    (lambda: rs.Profile(x=[0.0, 0.1, 0.1], z=[0.0, 0.0, 0.0]), "x"),
    (lambda: rs.Tracks(x=[0.0, 0.1, 0.2], y=[0.9, -0.9], z=np.zeros((2, 3))), "y"),
    (lambda: rs.Surface(x=[0.0, 0.1, 0.2], y=[0.5, 0.0], z=np.zeros((2, 3))), "y"),
    (lambda: rs.TabulatedPSD([0.1, 0.05, 0.2], [1e-5, 1e-6, 1e-7]), "n"),
    (lambda: rs.iri([0.0, 0.0, 0.0], x=[0.0, 0.25, 0.25]), "x"),
    (lambda: rs.tracks(rs.ISO8608("C"), [0.9, -0.9], 10.0, DX, seed=SEED), "offsets"),
])
def test_roadsurf_sites_use_the_one_increasing_message(call, name):
    with pytest.raises(ValueError, match=rf"^{name} must be strictly increasing \(.*\); "
                                         rf"{name}\[\d+\] = .* follows "):
        call()


def _jittered(frac: float) -> np.ndarray:
    """``x = i DX`` with sample 500 moved by ``frac`` uniform tolerances (UNIFORM_RTOL DX)."""
    x = np.arange(2048) * DX
    x[500] += frac * checks.UNIFORM_RTOL * DX
    return x


@pytest.mark.parametrize("frac, uniform", [(0.5, True), (2.0, False)])
def test_estimates_follow_the_one_uniform_rule(frac, uniform):
    x = _jittered(frac)
    assert (checks.uniform_step(x) is not None) is uniform
    z = rs.profile(rs.ISO8608("C"), (x.size - 1) * DX, DX, seed=SEED).z
    if uniform:
        n, gd = rs.estimate_psd(x, z)
        n0, gd0 = rs.estimate_psd(np.arange(x.size) * DX, z)
        # the mean step moves by frac * UNIFORM_RTOL * DX / (nx - 1): n and gd by that ratio
        np.testing.assert_allclose(n, n0, rtol=1e-9)
        np.testing.assert_allclose(gd, gd0, rtol=1e-9)
        rs.estimate_coherence(x, z, z[::-1].copy())
    else:
        with pytest.raises(ValueError, match=r"x must be uniformly spaced .* x\[500\]"):
            rs.estimate_psd(x, z)
        with pytest.raises(ValueError, match=r"x must be uniformly spaced .* x\[500\]"):
            rs.estimate_coherence(x, z, z[::-1].copy())


def test_randomization_row_kernel_within_the_uniform_rule():
    # x within the uniform rule takes the row kernel (heights at x[0] + i dx); the point
    # kernel evaluates at the given x. They differ by at most |dz/dx| * |x - x_grid|, and
    # |dz/dx| <= sum_m 2 pi |k_m| sqrt(a_m^2 + b_m^2) (a closed-form bound of the waves)
    modes = random_modes(rs.ISO8608("C"), 256, seed=SEED)
    x = _jittered(0.9)
    rows = evaluate_modes(modes, x, [0.0])[0]
    points = evaluate_modes(modes, x, np.zeros_like(x), grid=False)
    slope = float(np.sum(2 * np.pi * np.hypot(modes.k1, modes.k2) * np.hypot(modes.a, modes.b)))
    dev = np.abs(x - (x[0] + np.arange(x.size) * (x[-1] - x[0]) / (x.size - 1)))
    bound = slope * dev + 1e-12 * np.abs(points).max()  # + round-off of the sums
    assert np.all(np.abs(rows - points) <= bound)
    # and outside the rule the grid call falls back to the point kernel: the same values
    x = _jittered(2.0)
    np.testing.assert_allclose(evaluate_modes(modes, x, [0.0])[0],
                               evaluate_modes(modes, x, np.zeros_like(x), grid=False),
                               rtol=0, atol=1e-12 * np.abs(points).max())



def _vbi_speed_profile() -> None:
    from vbi_backends.motion import SpeedProfile

    SpeedProfile(t=[0.0, 1.0, 1.0], v=[10.0, 9.0, 8.0])


def _vbi_road(y: list[float] | None) -> None:
    import types

    from vbi_backends.contact import road_kind

    x = [0.0, 0.2, 0.1] if y is None else [0.0, 0.1, 0.2]
    z = np.zeros(3) if y is None else np.zeros((len(y), 3))
    road_kind(types.SimpleNamespace(x=x, z=z) if y is None
              else types.SimpleNamespace(x=x, y=y, z=z))


def _vbi_offsets_road() -> None:
    from vbi_backends.scenario_io import scenario_from_dict

    scenario_from_dict({"bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10,
                                   "mass_per_length": 15000.0, "n_elements": 10},
                        "passes": [{"type": "h20_44", "speed": 18.0}],
                        "road": {"class": "C", "seed": 4, "offsets": [0.9, -0.9]}})


def _vbi_backward_axle() -> None:
    import types

    from vbi_backends.driveby.signals import axle_residual

    t = np.linspace(0.0, 1.0, 11)
    x = np.column_stack([10.0 - t, 6.0 - t])              # both axles move backwards (-x)
    axle_residual(types.SimpleNamespace(t=t, wheel_x=x), np.zeros((t.size, 2)), 0, 1)


@pytest.mark.parametrize("call, name", [
    (_vbi_speed_profile, "SpeedProfile t"),
    (lambda: _vbi_road(None), "road.x"),
    (lambda: _vbi_road([0.9, -0.9]), "road.y"),
    (_vbi_offsets_road, "offsets"),
    (_vbi_backward_axle, r"res.wheel_x\[:, rear\]"),
])
def test_vbi_backends_sites_use_the_one_increasing_message(call, name):
    with pytest.raises(ValueError, match=rf"{name} must be strictly increasing \(.*\); "
                                         r".*\[\d+\] = .* follows "):
        call()
