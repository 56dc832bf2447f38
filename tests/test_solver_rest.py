"""The coupled solver skips the bridge work of steps while the bridge is exactly at rest.

On a long rigid-road run-in no wheel is on the deck and the bridge state is exactly zero,
so a full step (right-hand side, back-substitution, update) reproduces zeros bit for bit:
skipping it must give IDENTICAL results (``array_equal``, no tolerance), on every backend
that runs on the shared solver and with every solver feature that adds deck terms (HHT
weighting of the previous contact forces, moving forces, the modal static correction).
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from vbi_backends.backends import _solver, simulate
from vbi_backends.bridges.beam import beam
from vbi_backends.bridges.deck import slab
from vbi_backends.motion import VehiclePass
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import h20_44, moving_force

FIELDS = ("contact_force", "in_contact", "vehicle_displacement", "vehicle_acceleration",
          "displacement", "static_displacement", "moment", "static_moment", "dof_history")


def _road(length: float = 140.0, start: float = 0.0):
    """A deterministic rough-looking road: two incommensurate harmonics (m)."""
    x = np.arange(start, length, 0.02)
    z = 0.003 * np.sin(2 * math.pi * x / 3.1) + 0.002 * np.sin(2 * math.pi * x / 7.3 + 0.4)
    return types.SimpleNamespace(x=x, z=z)


def _both(monkeypatch, sc: Scenario, backend: str, **opts):
    monkeypatch.setattr(_solver, "_SKIP_AT_REST", False)
    full = simulate(sc, backend=backend, **opts)
    monkeypatch.setattr(_solver, "_SKIP_AT_REST", True)
    fast = simulate(sc, backend=backend, **opts)
    return full, fast


def _assert_identical(full, fast):
    for name in FIELDS:
        a, b = getattr(full, name), getattr(fast, name)
        if a is None:
            assert b is None, name
            continue
        assert np.array_equal(a, b), name


def _slab():
    return slab(20.0, 2.5, 0.6, 3.5e10, 0.0, 2500.0, mesh=(20, 4), damping=0.02)


@pytest.mark.parametrize("alpha", [0.0, -0.1])
def test_coupled_fem_rest_skip_identical(monkeypatch, alpha):
    sc = Scenario(bridge=_slab(), vehicle=h20_44(), speed=20.0, road=_road(), approach=40.0,
                  dt=2e-3)
    full, fast = _both(monkeypatch, sc, "coupled-fem", alpha=alpha)
    _assert_identical(full, fast)
    assert full.metadata["steps_at_rest"] == 0
    # the truck's front axle reaches the deck after (40 - truck length) / 20 s: every
    # earlier step is skipped
    n_rest = fast.metadata["steps_at_rest"]
    first_on = int(np.argmax(np.any(fast.on_deck, axis=1)))
    assert n_rest == first_on - 1


def test_planar_moving_force_and_truck_rest_skip_identical(monkeypatch):
    # a moving force enters the deck long before the truck: the skip ends with it
    br = beam(25.0, damping=0.02)
    pa = VehiclePass(moving_force(1e5), 20.0)
    pb = VehiclePass(h20_44(), 20.0, start=-30.0)
    sc = Scenario(bridge=br, passes=[pa, pb], road=_road(start=-40.0), approach=20.0,
                  dt=5e-4)
    full, fast = _both(monkeypatch, sc, "planar", alpha=-0.05)
    _assert_identical(full, fast)
    n_rest = fast.metadata["steps_at_rest"]
    assert n_rest > 0
    first_on = int(np.argmax(np.any(fast.on_deck, axis=1)))
    # (a force exactly over the support has an empty interpolation row: one more step)
    assert first_on - 1 <= n_rest <= first_on


def test_modal_static_correction_rest_skip_identical(monkeypatch):
    sc = Scenario(bridge=_slab(), vehicle=h20_44(), speed=25.0, road=_road(), approach=50.0,
                  dt=2e-3)
    full, fast = _both(monkeypatch, sc, "modal", n_modes=6)
    assert fast.metadata["static_correction"]
    _assert_identical(full, fast)
    assert fast.metadata["steps_at_rest"] > 0


def test_no_skip_when_starting_on_the_deck(monkeypatch):
    # the bridge is loaded at t = 0 (a moving force already on the deck): nothing skipped
    sc = Scenario(bridge=_slab(), passes=[VehiclePass(moving_force(1e5), 20.0, start=5.0),
                                          VehiclePass(h20_44(), 20.0, start=-30.0)],
                  road=_road(start=-40.0), approach=5.0, dt=2e-3)
    full, fast = _both(monkeypatch, sc, "coupled-fem")
    assert np.any(fast.on_deck[0])
    _assert_identical(full, fast)
    assert fast.metadata["steps_at_rest"] == 0
