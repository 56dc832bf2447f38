"""Known deck loads (``Scenario.deck_loads(t)``) in the coupled solver.

References computed here, outside the solver: the static response ``K^-1 f`` by a sparse
direct solve, and the superposition of a linear system (moving forces only, so the deck
response to the loads is the difference of two runs).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vbi_backends.backends import simulate
from vbi_backends.bridges.deck import slab
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import moving_force

RAMP = 2.0  # s, the load rises linearly over this time, then is held


def _slab():
    # first mode ~2.6 Hz (w ~ 16 rad/s); 20 % Rayleigh damping (modes 1, 2; more above):
    # the ramp's residual vibration (<= 2 / (w t_ramp) ~ 6 % of the static response)
    # decays by exp(-0.2 w 3.9 s) ~ 4e-6 when it is checked (t = 5.9 s)
    return slab(20.0, 2.5, 0.6, E=3.5e10, nu=0.0, density=2500.0, mesh=(20, 4), damping=0.2)


def _nodal_load(br, x: float, y: float, value: float) -> np.ndarray:
    """A vertical load ``value`` (N, downwards) at a deck point, as a DOF vector."""
    return -value * np.asarray(br.deck_interpolation(np.array([x]), np.array([y]))
                               .toarray()).ravel()


class _Loaded(Scenario):
    """A scenario with a known deck load: ``f`` (n_dof) times a ramp in time."""

    def deck_loads(self, t):
        ramp = np.minimum(t / RAMP, 1.0)
        return sp.csr_matrix(ramp[:, None] * self.__dict__["_f"][None, :])


def _pair(f, alpha=0.0, backend="coupled-fem", **opts):
    br = f["bridge"]
    kw = dict(bridge=br, vehicle=moving_force(8e4), speed=10.0, approach=60.0, dt=1e-3)
    plain = Scenario(**kw)
    loaded = _Loaded(**kw)
    loaded.__dict__["_f"] = f["f"]
    return (simulate(plain, backend=backend, alpha=alpha, **opts),
            simulate(loaded, backend=backend, alpha=alpha, **opts))


@pytest.fixture(scope="module")
def load_case():
    br = _slab()
    return {"bridge": br, "f": _nodal_load(br, 7.0, 0.5, 5e4)}


@pytest.mark.parametrize("alpha", [0.0, -0.2])
def test_held_load_settles_to_static_deflection(load_case, alpha):
    # the force-free part of the response (difference of two runs) settles on K^-1 f while
    # the moving force is still on the approach (60 m at 10 m/s = 6 s > ramp + decay);
    # a wrong HHT weighting of the load ((1 + a) F[n+1] - a F[n]) leaves a steady error
    # of order |a| (20 % at a = -0.2)
    plain, loaded = _pair(load_case, alpha)
    br = load_case["bridge"]
    ref = br.deck_interpolation(loaded.output_x, loaded.output_y) @ spla.spsolve(
        sp.csc_matrix(br.K), load_case["f"])
    n = round(5.9 / 1e-3)
    assert not np.any(loaded.on_deck[: n + 1])
    diff = loaded.displacement[n] - plain.displacement[n]
    np.testing.assert_allclose(diff, ref, rtol=1e-3)
    assert loaded.metadata["steps_at_rest"] == 0


def test_load_in_quasi_static_reference(load_case):
    # the quasi-static reference gains N_out K^-1 f(t) exactly (a linear solve: round-off)
    plain, loaded = _pair(load_case)
    br = load_case["bridge"]
    g = br.deck_interpolation(loaded.output_x, loaded.output_y) @ spla.spsolve(
        sp.csc_matrix(br.K), load_case["f"])
    ramp = np.minimum(loaded.t / RAMP, 1.0)
    np.testing.assert_allclose(loaded.static_displacement - plain.static_displacement,
                               ramp[:, None] * g[None, :], rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(g)))


def test_bad_deck_loads_shape(load_case):
    class Bad(Scenario):
        def deck_loads(self, t):
            return sp.csr_matrix((t.size, 3))

    sc = Bad(bridge=load_case["bridge"], vehicle=moving_force(8e4), speed=10.0,
             approach=30.0, dt=1e-3)
    with pytest.raises(ValueError, match="deck_loads"):
        simulate(sc, backend="coupled-fem")


def test_none_deck_loads_is_no_load(load_case):
    class NoLoad(Scenario):
        def deck_loads(self, t):
            return None

    kw = dict(bridge=load_case["bridge"], vehicle=moving_force(8e4), speed=10.0,
              approach=30.0, dt=1e-3)
    a = simulate(Scenario(**kw), backend="coupled-fem")
    b = simulate(NoLoad(**kw), backend="coupled-fem")
    assert np.array_equal(a.displacement, b.displacement)
