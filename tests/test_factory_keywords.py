"""Bridge and vehicle factories: the geometry is positional, every other argument by keyword."""
from __future__ import annotations

import inspect

import pytest

from vbi_backends import bridges, vehicles

# factory -> names that may be passed by position (the geometry, or the force of a moving
# force); every other parameter must be keyword-only
POSITIONAL = {
    bridges.beam: ("spans",),
    bridges.slab: ("length", "width", "thickness"),
    bridges.girder_deck: ("spans", "width"),
    bridges.girder_bridge: (),
    bridges.continuous_slab: (),
    bridges.from_opensees_script: ("script",),
    vehicles.moving_force: ("P",),
    vehicles.sprung_mass: (),
    vehicles.quarter_car: (),
    vehicles.half_car: (),
    vehicles.h20_44: (),
    vehicles.hs20_44: ("rear_spacing",),
    vehicles.load: ("name_or_path",),
}


@pytest.mark.parametrize("factory", list(POSITIONAL), ids=lambda f: f.__name__)
def test_only_the_geometry_is_positional(factory):
    params = inspect.signature(factory).parameters.values()
    positional = tuple(p.name for p in params if p.kind is p.POSITIONAL_OR_KEYWORD)
    assert positional == POSITIONAL[factory]
    others = [p for p in params if p.name not in POSITIONAL[factory]]
    assert others and all(p.kind is p.KEYWORD_ONLY for p in others)


def test_a_material_by_position_is_refused():
    # slab(length, width, thickness, E, ...): E by position is a TypeError, by keyword it builds
    with pytest.raises(TypeError, match="positional"):
        bridges.slab(10.0, 2.0, 0.3, 3.5e10)
    br = bridges.slab(10.0, 2.0, 0.3, E=3.5e10, nu=0.2, density=2500.0, mesh=(4, 2))
    assert br.n_dof > 0
    with pytest.raises(TypeError, match="positional"):
        vehicles.sprung_mass(5750.0, 1.595e6)
    assert vehicles.sprung_mass(m=5750.0, k=1.595e6, c=0.0).n_dof == 1
