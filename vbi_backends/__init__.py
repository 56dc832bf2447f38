"""vbi_backends: vehicle-bridge interaction on roadsurf road profiles.

Pluggable interaction backends (coupled FEM deck + 3D truck, modal, planar
pitch-plane, vertical-only) behind one ``Scenario -> Result`` contract.
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import bridges

__all__ = ["bridges"]
