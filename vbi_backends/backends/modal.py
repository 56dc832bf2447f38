"""The ``modal`` backend: the deck replaced by its lowest natural modes.

The classic literature method (e.g. Yang & Yau; Henchi et al.): the bridge is reduced to
a :class:`~vbi_backends.bridges.modal.ModalBridge` (its ``k`` lowest mass-normalised modes,
with the static correction of the dropped ones) and run on EXACTLY the same coupled time
integrator as ``coupled-fem`` (:mod:`vbi_backends.backends._solver`): unilateral tyre
contact with lift-off, penalty contact, several vehicles and lanes. Linear decks only.

Options: ``n_modes`` (int, default 20) or ``f_max`` (Hz, default None: every mode up to
it, ``n_modes`` then ignored); ``modal_damping`` (None: project the bridge's ``C``; a float
or an array of ratios: diagonal ``2 zeta omega``); ``static_correction`` (bool, default
True); plus every ``coupled-fem`` option (``penalty``, ``alpha``, ...). The reduction is
cached on the bridge object (:meth:`ModalBackend.modal_bridge`). The method, the static
correction and the convergence with the mode count: docs/fem.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from roadsurf.lru import lru_lookup

from ..bridges.base import Bridge, matrix_digest
from ..bridges.modal import ModalBridge
from ..scenario import Scenario
from .base import SimulationOutput
from .coupled_fem import CoupledFEMBackend, check_mesh

__all__ = ["ModalBackend"]

_MODAL_CACHE_ITEMS = 4  # reduced bridges kept per bridge object (least recently used out)


class ModalBackend(CoupledFEMBackend):
    """The deck reduced to its lowest modes, on the coupled-fem solver (module docstring)."""

    name: ClassVar[str] = "modal"
    description: ClassVar[str] = ("bridge by modal superposition (first modes or a frequency "
                                  "cut-off) + 3D vehicles, contact with lift-off")
    default_options: ClassVar[dict[str, Any]] = {
        **CoupledFEMBackend.default_options, "n_modes": 20, "f_max": None,
        "modal_damping": None, "static_correction": True}

    def _check_options(self) -> None:
        super()._check_options()
        n = self.options["n_modes"]
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"option n_modes must be an integer >= 1; got {n!r}")
        f = self.options["f_max"]
        if f is not None and not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise ValueError(f"option f_max must be a frequency > 0 (Hz) or None; got {f!r}")
        c = self.options["static_correction"]
        if not isinstance(c, (bool, np.bool_)):
            raise ValueError(f"option static_correction must be True or False; got {c!r}")

    def modal_bridge(self, bridge: Bridge) -> ModalBridge:
        """The reduced bridge for these options (cached on the bridge object).

        The cache key holds the options AND the content of the matrices the reduction
        reads (:func:`~vbi_backends.bridges.base.matrix_digest` of ``K`` and ``M``, and
        of ``C`` when the damping is projected): a bridge whose matrices changed in place
        (e.g. :meth:`Bridge.with_rayleigh_damping` after a first run) is reduced again.
        """
        o = self.options
        md = o["modal_damping"]
        key = (o["n_modes"] if o["f_max"] is None else None, o["f_max"],
               None if md is None else tuple(np.atleast_1d(md).tolist()),
               bool(o["static_correction"]), matrix_digest(bridge.K),
               matrix_digest(bridge.M), matrix_digest(bridge.C) if md is None else None)
        cache = bridge.__dict__.setdefault("_modal_cache", {})
        return lru_lookup(cache, key, lambda: ModalBridge.from_bridge(
            bridge, n_modes=o["n_modes"], f_max=o["f_max"], modal_damping=md,
            static_correction=bool(o["static_correction"])),
            nbytes=lambda mb: mb.shapes.nbytes, max_bytes=2**62, max_items=_MODAL_CACHE_ITEMS)

    def _simulate(self, scenario: Scenario) -> SimulationOutput:
        return self._simulate_batch([scenario])[0]

    def _simulate_batch(self, scenarios: list[Scenario]) -> list[SimulationOutput]:
        """The crossings on the modal bridge (one reduction per bridge, cached)."""
        if all(isinstance(sc.bridge, ModalBridge) for sc in scenarios):
            return super()._simulate_batch(scenarios)
        reduced, bridges = [], []
        seen: dict[int, ModalBridge] = {}     # a batch shares one bridge object: key it once
        for sc in scenarios:
            br = sc.bridge
            if br.dimension == 2:
                check_mesh(br, self.options["min_elements_per_span"])
            if id(br) not in seen:
                seen[id(br)] = br if isinstance(br, ModalBridge) else self.modal_bridge(br)
            mb = seen[id(br)]
            reduced.append(dataclasses.replace(sc, bridge=mb))
            bridges.append(mb)
        outs = super()._simulate_batch(reduced)
        for out, mb in zip(outs, bridges):
            out["_bridge"] = mb
            out["metadata"].update(n_modes=mb.n_modes, f_modes_max=float(mb.frequencies[-1]),
                                   static_correction=mb.static_correction)
        return outs
