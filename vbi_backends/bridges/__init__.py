"""Bridge models: beams, plate/shell decks, girder decks, imported matrices.

Every model is a :class:`~vbi_backends.bridges.base.Bridge` (see its module
docstring for the contract the backends rely on); :class:`ModalBridge` is a bridge
reduced to its lowest modes (the ``modal`` backend's model).
"""

from __future__ import annotations

from .base import Bridge, rayleigh_coefficients
from .beam import BeamBridge, beam
from .deck import DeckBridge, girder_deck, slab
from .frame import FrameSection
from .matrices import MatrixBridge, from_matrices
from .modal import ModalBridge
from .opensees import OpenSeesBridge, from_opensees, from_opensees_script
from .ospgrillage import from_ospgrillage
from .presets import continuous_slab, girder_bridge

__all__ = [
    "BeamBridge",
    "Bridge",
    "DeckBridge",
    "FrameSection",
    "MatrixBridge",
    "ModalBridge",
    "OpenSeesBridge",
    "beam",
    "continuous_slab",
    "from_matrices",
    "from_opensees",
    "from_opensees_script",
    "from_ospgrillage",
    "girder_bridge",
    "girder_deck",
    "rayleigh_coefficients",
    "slab",
]
