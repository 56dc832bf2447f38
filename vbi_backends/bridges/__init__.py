"""Bridge models: beams, plate/shell decks, girder decks, imported matrices.

Every model is a :class:`~vbi_backends.bridges.base.Bridge` (see its module
docstring for the contract the backends rely on).
"""

from __future__ import annotations

from .base import Bridge, rayleigh_coefficients
from .beam import BeamBridge, beam

__all__ = ["BeamBridge", "Bridge", "beam", "rayleigh_coefficients"]
