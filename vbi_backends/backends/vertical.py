"""The ``vertical`` backend: vertical-only vehicles fully coupled with a beam.

Every vehicle is reduced with :meth:`Vehicle.vertical` (pitch and roll removed:
each pitching body split into sprung masses per axle line by its static load
share, so the static axle loads are those of the full vehicle); otherwise
identical to the ``planar`` backend (same solver, options and road rule).
"""

from __future__ import annotations

from typing import ClassVar

from ..vehicles.model import Vehicle
from .planar import PlanarBackend

__all__ = ["VerticalBackend"]


class VerticalBackend(PlanarBackend):
    """Vertical-only (1D) vehicle(s) on a beam, fully coupled, unilateral tyre contact."""

    name: ClassVar[str] = "vertical"
    description: ClassVar[str] = "1D vertical-only vehicles fully coupled with a beam (Newmark)"

    def reduce(self, vehicle: Vehicle) -> Vehicle:
        """The vehicle model this backend simulates."""
        return vehicle.vertical()
