"""Two documented preset decks for studies.

* :func:`girder_bridge` - a simply supported 25 m beam-and-slab bridge: 0.22 m
  concrete deck, 9.6 m wide (two 3.6 m lanes + shoulders), four AASHTO Type IV
  precast girders at 2.4 m acting compositely (rigid offsets), end diaphragms,
  2 % Rayleigh damping.
* :func:`continuous_slab` - a three-span continuous solid slab bridge, spans
  15 + 20 + 15 m, 0.85 m thick, 10 m wide, on full-width line supports,
  2 % Rayleigh damping.

Their first natural frequencies (default meshes) are listed in ``docs/fem.md``
and checked by ``tests/test_fem_deck.py``.
"""

from __future__ import annotations

from .deck import DeckBridge, girder_deck, slab
from .frame import FrameSection

__all__ = ["AASHTO_TYPE_IV", "AASHTO_TYPE_IV_YB", "continuous_slab", "girder_bridge"]

IN = 0.0254
#: AASHTO Type IV precast I-girder (A = 789 in^2, I = 260 730 in^4, depth 54 in,
#: centroid 24.73 in above the soffit; lateral I ~ 24 800 in^4, J ~ 30 000 in^4),
#: C40/50 concrete E = 34 GPa.
AASHTO_TYPE_IV = FrameSection(area=789 * IN**2, Iy=260730 * IN**4, Iz=24800 * IN**4,
                              J=30000 * IN**4, E=3.4e10, density=2500.0, nu=0.2)
#: Height of the AASHTO Type IV centroid above the soffit, 24.73 in = 0.628 m (the standard
#: section properties, e.g. PCI Bridge Design Manual, AASHTO I-beam table: yb = 24.73 in):
#: the ``bearing_offset`` that puts the longitudinal restraint at the girder soffit.
AASHTO_TYPE_IV_YB = 24.73 * IN


def girder_bridge(*, mesh: tuple[int, int] = (40, 16), mass: str = "consistent",
                  damping: float = 0.02, bearing_offset: float | None = None) -> DeckBridge:
    """Simply supported 25 m girder bridge (see the module docstring).

    Girder centroid ``54 - 24.73 in = 0.743 m`` below the top of the girder,
    plus half the 0.22 m deck: offset 0.853 m. Deck concrete E = 30 GPa,
    nu = 0.2, 2500 kg/m^3 (self-weight of surfacing not included). Diaphragms
    0.3 m x 1.2 m over both supports.

    Parameters
    ----------
    mesh : (int, int)
        Shell elements along / across the deck.
    mass : {"consistent", "lumped"}
    damping : float
        Rayleigh damping ratio of modes 1 and 2.
    bearing_offset : float, optional
        Height of the longitudinal restraint below the girder centroid, m
        (:func:`~vbi_backends.bridges.deck.girder_deck`). ``AASHTO_TYPE_IV_YB`` (0.628 m)
        puts it at the girder soffit, where the bearings are: the lever arm of a braking
        force at the deck surface is then 0.11 + 0.853 + 0.628 = 1.59 m. Default None: at
        the deck mid-surface (lever 0.11 m; the preset's validated frequencies). At the
        soffit the restraint also ties the girders' end rotations to the deck's
        longitudinal motion: on mesh (20, 8) the first frequency falls by 1.4 % (the
        deck's longitudinal inertia joins the bending mode) and the 2nd and 3rd (torsion
        and lateral) rise by 12 % and 16 %.
    """
    t = 0.22
    offset = (54 - 24.73) * IN + t / 2
    return girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                       deck_thickness=t, girder_offset=offset, E=3.0e10, nu=0.2,
                       density=2500.0, mesh=mesh,
                       diaphragm=FrameSection.rectangle(0.3, 1.2, E=3.0e10, density=2500.0),
                       mass=mass, damping=damping, bearing_offset=bearing_offset,
                       name="preset: simply supported 25 m, 4 AASHTO IV girders, 9.6 m deck")


def continuous_slab(*, mesh: tuple[int, int] = (50, 10), mass: str = "consistent",
                    damping: float = 0.02) -> DeckBridge:
    """Three-span continuous slab bridge 15 + 20 + 15 m (see the module docstring).

    Concrete E = 32 GPa, nu = 0.2, 2500 kg/m^3; thickness 0.85 m; width 10 m.
    """
    return slab(length=50.0, width=10.0, thickness=0.85, E=3.2e10, nu=0.2, density=2500.0,
                spans=[15.0, 20.0, 15.0], mesh=mesh, supports="lines", mass=mass,
                damping=damping, name="preset: continuous slab 15 + 20 + 15 m, 10 m x 0.85 m")
