"""Vehicle models: a generic linear multibody builder and a library of standard vehicles.

* :mod:`.model`: :class:`Vehicle` (assembled matrices ``M, K, C``, wheel map ``W``,
  tyres ``kt, ct``, wheel positions, static loads, ``planar()``/``vertical()``
  reductions, ``eigenfrequencies()``) and its data :class:`VehicleSpec`
  (bodies, springs, wheels).
* :mod:`.library`: ``h20_44()``, ``moving_force(P)``, ``sprung_mass(m=, k=, c=)``,
  ``quarter_car(...)``, ``half_car(...)``, ``hs20_44(rear_spacing)``,
  ``load(name_or_toml)`` (also ``tractor_3s2``, ``hl93_truck``, ``hl93_tandem``), shipped
  as TOML data in ``vbi_backends/vehicles/data``.
"""

from __future__ import annotations

from .library import (
    available,
    from_dict,
    h20_44,
    half_car,
    hs20_44,
    load,
    moving_force,
    quarter_car,
    sprung_mass,
)
from .model import BodySpec, HitchSpec, SpringSpec, Vehicle, VehicleSpec, WheelSpec, build

__all__ = [
    "BodySpec",
    "HitchSpec",
    "SpringSpec",
    "Vehicle",
    "VehicleSpec",
    "WheelSpec",
    "available",
    "build",
    "from_dict",
    "h20_44",
    "half_car",
    "hs20_44",
    "load",
    "moving_force",
    "quarter_car",
    "sprung_mass",
]
