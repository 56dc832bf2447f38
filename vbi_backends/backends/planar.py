"""The ``planar`` backend: pitch-plane vehicles fully coupled with a beam.

Every vehicle is reduced with :meth:`Vehicle.planar` (roll removed, left and
right lumped; each lumped wheel reads the average of the road under the wheels
it replaces); the bridge is a beam (``dimension == 1``) or a deck's
``equivalent_beam()``. Integration, contact and the quasi-static reference:
:mod:`vbi_backends.backends._solver`.

Options
-------
alpha : float, default 0.0
    HHT-alpha in ``[-1/3, 0]`` (0 = Newmark average acceleration).
contact_stiffness : float or None, default None
    Penalty contact spring in series with each tyre, N/m; also accepted as
    ``penalty``, its name on ``coupled-fem`` / ``modal`` (the default differs: exact
    contact here, ``"auto"`` there; ``"auto"`` is refused here).
store_dofs : bool or "auto", default "auto"
    Keep the full bridge DOF history (any deck point can then be queried).
max_iter : int, default 50
    Active-set iterations per step.
influence_cache : bool or "auto", default "auto"
    Solve ``Kb*^-1 e_k`` for every DOF the wheels touch before the time loop (True), or
    lazily as the wheels reach them (False); "auto" chooses by memory. One
    back-substitution per step either way (:func:`~vbi_backends.backends._solver.solve_coupled`).
"""

from __future__ import annotations

from typing import Any, ClassVar

from roadsurf.checks import check_hht_alpha

from ..scenario import Scenario
from ..vehicles.model import Vehicle
from ._solver import solve_coupled_batch
from .base import Backend, SimulationOutput

__all__ = ["PlanarBackend"]


class PlanarBackend(Backend):
    """Pitch-plane vehicle(s) on a beam, fully coupled, unilateral tyre contact."""

    name: ClassVar[str] = "planar"
    description: ClassVar[str] = "2D pitch-plane vehicles fully coupled with a beam (Newmark)"
    bridge_dimensions: ClassVar[tuple[int, ...]] = (1,)
    #: ``penalty`` (the coupled-fem / modal name) is accepted for ``contact_stiffness``
    option_aliases: ClassVar[dict[str, str]] = {"penalty": "contact_stiffness"}
    default_options: ClassVar[dict[str, Any]] = {
        "alpha": 0.0, "contact_stiffness": None, "store_dofs": "auto", "max_iter": 50,
        "influence_cache": "auto"}

    def reduce(self, vehicle: Vehicle) -> Vehicle:
        """The vehicle model this backend simulates."""
        return vehicle.planar()

    def _check_options(self) -> None:
        check_hht_alpha("option alpha", self.options["alpha"])
        kc = self.options["contact_stiffness"]
        if kc is not None and not (isinstance(kc, (int, float)) and kc > 0):
            raise ValueError(f"option contact_stiffness (alias penalty) must be > 0 (N/m) or "
                             f"None; got {kc!r}")
        mi = self.options["max_iter"]
        if not isinstance(mi, int) or mi < 1:
            raise ValueError(f"option max_iter must be an integer >= 1; got {mi!r}")

    def _simulate(self, scenario: Scenario) -> SimulationOutput:
        return self._simulate_batch([scenario])[0]

    def _simulate_batch(self, scenarios: list[Scenario]) -> list[SimulationOutput]:
        """Crossings of one cell advanced together (:func:`solve_coupled_batch`)."""
        if not scenarios:
            return []
        vehicles = [self.reduce(p.vehicle) for p in scenarios[0].passes]
        o = self.options
        outs = solve_coupled_batch(scenarios, vehicles, alpha=float(o["alpha"]),
                                   contact_stiffness=o["contact_stiffness"],
                                   store_dofs=o["store_dofs"], max_iter=o["max_iter"],
                                   influence_cache=o["influence_cache"])
        for out in outs:
            out["metadata"]["reduced_vehicles"] = [v.name for v in vehicles]
        return outs
