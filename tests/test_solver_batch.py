"""Crossings of one study cell advanced together (``solve_coupled_batch``,
``Backend.simulate_batch``): equal to one-at-a-time runs.

The batch shares the factorisation, the influence columns and the quasi-static reference
and solves the block of right-hand sides column by column in the same arithmetic order,
so the required 1e-12 relative agreement is round-off; each sample keeps its own active
set (the rough roads below make some wheels lift off in some samples only).
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest

from vbi_backends.backends import get_backend
from vbi_backends.bridges.beam import beam
from vbi_backends.bridges.deck import slab
from vbi_backends.features import Bump
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import h20_44

FIELDS = ("contact_force", "in_contact", "vehicle_displacement", "vehicle_acceleration",
          "displacement", "static_displacement", "moment", "dof_history")


def _road(seed: int, amplitude: float, start: float = -10.0, length: float = 120.0):
    """A seeded random sum of harmonics (wavelengths 0.5-10 m), m."""
    rng = np.random.default_rng(seed)
    x = np.arange(start, length, 0.02)
    lam = rng.uniform(0.5, 10.0, 12)
    ph = rng.uniform(0.0, 2 * math.pi, 12)
    z = amplitude * np.sum(np.sin(2 * math.pi * x[:, None] / lam + ph) * lam / 10.0, axis=1)
    return types.SimpleNamespace(x=x, z=z)


def _scenarios(bridge, amplitudes, dt=1e-3, **kw):
    return [Scenario(bridge=bridge, vehicle=h20_44(), speed=20.0, road=_road(i, a),
                     approach=10.0, dt=dt, **kw) for i, a in enumerate(amplitudes)]


def _assert_close(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x is None:
            assert y is None, name
            continue
        if x.dtype == bool:
            assert np.array_equal(x, y), name
        else:
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * np.max(np.abs(y)),
                                       err_msg=name)


@pytest.mark.parametrize("backend, opts", [
    ("coupled-fem", {}), ("modal", {"n_modes": 8}),
    ("coupled-fem", {"alpha": -0.1}),   # HHT: the alpha terms of the block right-hand side
    ("planar", {}), ("vertical", {})])  # the deck's equivalent beam, one per batch
def test_batch_equals_one_at_a_time(backend, opts):
    br = slab(20.0, 2.5, 0.6, 3.5e10, 0.0, 2500.0, mesh=(20, 4), damping=0.02)
    scs = _scenarios(br, [0.002, 0.02, 0.006], bumps=[Bump(x=15.0, height=0.03,
                                                           length=0.3)])
    be = get_backend(backend)(**opts)
    batch = be.simulate_batch(scs)
    singles = [be.run(sc) for sc in scs]
    lift = [int(np.sum(~r.in_contact)) for r in singles]
    assert lift[1] > 0 and lift[0] != lift[1]   # the samples' active sets differ
    for a, b in zip(batch, singles):
        _assert_close(a, b)
        assert a.metadata["batch_size"] == 3
    if backend in ("planar", "vertical"):   # one equivalent beam for the batch
        assert batch[0]._bridge.dimension == 1
        assert batch[0]._bridge is batch[1]._bridge is batch[2]._bridge


def test_batch_influence_blocks_equal_whole_run():
    # lazily solved influence columns (per block of steps) = columns of the whole run
    br = beam(25.0, damping=0.02)
    scs = _scenarios(br, [0.003, 0.01], dt=5e-4)
    a = get_backend("planar")(influence_cache=True).simulate_batch(scs)
    b = [get_backend("planar")(influence_cache=False).run(sc) for sc in scs]
    # each column is solved once in both modes (the rear axle reuses the front's columns)
    assert a[0].metadata["influence_cache"] and not b[0].metadata["influence_cache"]
    assert b[0].metadata["influence_columns"] == a[0].metadata["influence_columns"] > 0
    for x, y in zip(a, b):
        np.testing.assert_allclose(x.contact_force, y.contact_force, rtol=1e-10)
        np.testing.assert_allclose(x.displacement, y.displacement, rtol=1e-10,
                                   atol=1e-12 * np.max(np.abs(y.displacement)))


def test_batch_refuses_a_different_cell():
    br = slab(20.0, 2.5, 0.6, 3.5e10, 0.0, 2500.0, mesh=(20, 4), damping=0.02)
    a, b = _scenarios(br, [0.002, 0.004])
    c = Scenario(bridge=br, vehicle=h20_44(), speed=25.0, road=_road(2, 0.002),
                 approach=10.0, dt=1e-3)
    be = get_backend("coupled-fem")()
    with pytest.raises(ValueError, match=r"scenarios\[1\] differs .* duration"):
        be.simulate_batch([a, c])
    other = slab(20.0, 2.5, 0.6, 3.5e10, 0.0, 2500.0, mesh=(20, 4), damping=0.02)
    d = Scenario(bridge=other, vehicle=h20_44(), speed=20.0, road=_road(3, 0.002),
                 approach=10.0, dt=1e-3)
    with pytest.raises(ValueError, match=r"scenarios\[2\] differs .* bridge"):
        be.simulate_batch([a, b, d])
    e = Scenario(bridge=br, vehicle=h20_44(), speed=20.0, road=_road(4, 0.002),
                 approach=10.0, dt=1e-3, lane_offset=0.2)
    with pytest.raises(ValueError, match=r"scenarios\[1\] differs .* wheels \(y\)"):
        be.simulate_batch([a, e])
    assert be.simulate_batch([]) == []
    # another truck with the same wheels (stiffer tyres): not simulated as the first one's
    v0 = h20_44()
    stiff = dataclasses.replace(v0, kt=1.5 * v0.kt)
    f = Scenario(bridge=br, vehicle=stiff, speed=20.0, road=_road(5, 0.002),
                 approach=10.0, dt=1e-3)
    for name in ("coupled-fem", "planar"):
        with pytest.raises(ValueError, match=r"scenarios\[1\] differs .* vehicles"):
            get_backend(name)().simulate_batch([a, f])
    # an equal vehicle built again is the same model: the batch runs
    g = Scenario(bridge=br, vehicle=h20_44(), speed=20.0, road=_road(6, 0.002),
                 approach=10.0, dt=1e-3)
    assert len(be.simulate_batch([a, g])) == 2
