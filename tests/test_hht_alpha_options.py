"""Every backend checks its HHT-alpha with the shared ``roadsurf.checks.check_hht_alpha``:
the same accepted range ``[-1/3, 0]`` (``-1/3`` typed to 16 digits included) and the
same message form."""

from __future__ import annotations

import pytest

import vbi_backends as vbi
from vbi_backends.backends._solver import solve_coupled


@pytest.fixture(scope="module")
def sc():
    br = vbi.bridges.beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0, n_elements=8)
    return vbi.Scenario(bridge=br, vehicle=vbi.vehicles.sprung_mass(), speed=20.0)


@pytest.mark.parametrize("backend", ["planar", "vertical", "coupled-fem", "modal"])
@pytest.mark.parametrize("bad", [0.1, -0.34, "x", True])
def test_backends_refuse_alpha_out_of_range(sc, backend, bad):
    with pytest.raises(ValueError, match=r"option alpha must be a number in "
                                         r"\[-0.333333, 0\][;,] got"):
        vbi.simulate(sc, backend, alpha=bad)


def test_solver_refuses_alpha_out_of_range(sc):
    with pytest.raises(ValueError, match=r"alpha \(HHT\) must be a number in \[-0.333333, 0\]"):
        solve_coupled(sc, [sc.vehicle], alpha=0.2)


@pytest.mark.parametrize("backend", ["planar", "coupled-fem"])
def test_one_third_typed_to_16_digits_is_accepted(sc, backend):
    res = vbi.simulate(sc, backend, alpha=-0.3333333333333333)
    assert res.metadata["options"]["alpha"] == -0.3333333333333333
