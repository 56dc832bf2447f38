"""vbi_backends: vehicle-bridge interaction on roadsurf road profiles.

Pluggable interaction backends (coupled FEM deck + 3D truck, modal, planar
pitch-plane, vertical-only) behind one ``Scenario -> Result`` contract::

    import vbi_backends as vbi
    br = vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0)
    res = vbi.simulate(sc, backend="planar")
    res.daf()
"""

from __future__ import annotations

__version__ = "0.1.0"

import roadsurf  # noqa: F401  first: its start-up hook (Ctrl-C while importing, vbi CLI)

from . import bridges, codes, damage, fatigue, vehicles
from .backends import Backend, backends, get_backend, register, simulate, simulate_batch
from .features import Bump, JointGap, JointStep, RoadFeature, SettlementDip
from .motion import VehiclePass
from .result import Liftoff, Result
from .scenario import Scenario
from .scenario_io import load_scenario


def __getattr__(name: str):
    # ``vbi.study`` (the Monte Carlo runner) and ``vbi.registry`` (the compatibility face
    # of ``vbi.builders``) are imported on first use only.
    if name in ("study", "registry"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'vbi_backends' has no attribute {name!r}")


__all__ = [
    "Backend",
    "Bump",
    "JointGap",
    "JointStep",
    "Liftoff",
    "Result",
    "RoadFeature",
    "Scenario",
    "SettlementDip",
    "VehiclePass",
    "backends",
    "bridges",
    "codes",
    "damage",
    "fatigue",
    "get_backend",
    "load_scenario",
    "register",
    "simulate",
    "simulate_batch",
    "study",
    "vehicles",
]
