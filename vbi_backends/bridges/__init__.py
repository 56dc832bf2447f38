"""Bridge models: beams, plate/shell decks, girder decks, imported matrices.

Every model is a :class:`~vbi_backends.bridges.base.Bridge` (see its module
docstring for the contract the backends rely on).
"""

from __future__ import annotations

from .base import Bridge, rayleigh_coefficients

__all__ = ["Bridge", "rayleigh_coefficients"]
