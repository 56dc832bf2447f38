"""The ``coupled-fem`` backend: FE deck + 3D multibody vehicles + penalty contact.

The seed paper's model: the deck is the full finite-element model (MITC4
plate / flat shell + frame girders, or any :class:`~vbi_backends.bridges.base.Bridge`,
e.g. imported matrices), the vehicles are the 3D multibody models of the
vehicle library (left and right wheels on their own tracks, several
vehicles in several lanes), and each wheel touches the deck at a moving
point ``(x(t), lane_offset + y_wheel)``: the gap uses the deck displacement
interpolated with the element shape functions (``deck_interpolation``) plus
the road profile of that wheel's track and any bump; the contact force goes
back through the same rows. Contact is unilateral (never tensile): wheels
lift off and land again, the active set iterated to consistency within each
step. Integration: Newmark average acceleration or HHT-alpha on the coupled
system, the bridge effective matrix factorised once, the contacts coupled by
a low-rank Schur complement (:mod:`vbi_backends.backends._solver`, shared with
``planar``, ``vertical`` and ``modal``).

Penalty contact (``penalty``, the linear contact stiffness in series with the tyre,
``"auto"`` = 1000 times the stiffest tyre) and the optional contact mass are described
in ``docs/backends.md``.

Options
-------
alpha : float, default 0.0
    HHT-alpha in ``[-1/3, 0]`` (0 = Newmark average acceleration).
penalty : "auto", float or None, default "auto"
    Penalty contact stiffness, N/m (see above); also accepted as
    ``contact_stiffness``, its name on ``planar`` / ``vertical``.
contact_mass : float or None, default None
    Mass of each wheel's contact point, kg (see above).
store_dofs : bool or "auto", default "auto"
    Keep the full bridge DOF history (small models).
max_iter : int, default 50
    Active-set iterations per step.
min_elements_per_span : int, default 8
    Mesh check: fewer deck elements along a span gives a ``UserWarning``
    (bilinear elements: midspan deflection error ~ a few % below 8).
solver : str or list of str, default "auto"
    Factorisation of the deck's effective matrix (:mod:`vbi_backends.backends.factors`):
    ``"band"`` (banded Cholesky, the fastest on small decks), ``"superlu"`` (scipy's
    fill-reducing sparse LU), ``"pardiso"`` (MKL's supernodal Cholesky, extra
    ``pardiso``), a list in order of preference (the first installed is used), or
    ``"auto"``: with the ``pardiso`` extra the band while its factor has <= 5e5 entries
    (~3k DOF), else PARDISO; without it the band up to 4e6 entries (~10k DOF), else
    SuperLU. The results agree to round-off.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

import numpy as np

from roadsurf.checks import check_hht_alpha

from ..scenario import Scenario
from ..vehicles.model import BodySpec, SpringSpec, Vehicle, VehicleSpec, WheelSpec, build
from ._solver import solve_coupled, solve_coupled_batch
from .base import Backend, SimulationOutput
from .factors import check_solver

__all__ = ["AUTO_PENALTY_FACTOR", "CoupledFEMBackend", "check_mesh", "with_contact_masses"]

#: default penalty stiffness relative to the stiffest tyre
AUTO_PENALTY_FACTOR = 1000.0
#: a penalty below this multiple of kt is "soft" (warning)
SOFT_PENALTY_FACTOR = 100.0


#: damping ratio of the contact body on its penalty spring (contact damping)
CONTACT_DAMPING_RATIO = 0.5


def with_contact_masses(vehicle: Vehicle, mass: float, penalty: float,
                        damping_ratio: float = CONTACT_DAMPING_RATIO) -> Vehicle:
    """The vehicle with a contact body of ``mass`` (kg) under every tyre.

    Each tyre (``kt``, ``ct``) becomes a bilateral spring-dashpot between its
    axle and a new bounce-only body ``contact<i>``; that body touches the road
    through a unilateral penalty spring ``penalty`` (N/m) with the contact
    damping ``2 damping_ratio sqrt(penalty mass)`` (without it the contact body
    would chatter, practically undamped, at ``sqrt(penalty / mass)``).
    """
    if vehicle.is_force:
        return vehicle
    spec = vehicle.spec
    bodies = list(spec.bodies)
    springs = list(spec.springs)
    wheels = []
    for i, w in enumerate(spec.wheels):
        name = f"contact{i}"
        bodies.append(BodySpec(name, float(mass), w.x))
        springs.append(SpringSpec(w.body, name, w.x, w.y, w.kt, w.ct))
        cc = 2 * damping_ratio * math.sqrt(float(penalty) * float(mass))
        wheels.append(WheelSpec(name, w.x, w.y, float(penalty), cc,
                                w.road_y if w.road_y is not None else (w.y,),
                                w.patch_length, w.patch_width, w.tyre_kt))
    return build(VehicleSpec(name=f"{spec.name} (+contact masses)", bodies=tuple(bodies),
                             springs=tuple(springs), wheels=tuple(wheels),
                             description=f"{spec.name} with {mass} kg contact bodies",
                             hitches=spec.hitches))


def check_mesh(bridge: Any, min_elements: int = 8) -> None:
    """Warn when a deck span has fewer than ``min_elements`` elements along x."""
    xn = getattr(bridge, "x_nodes", None)
    spans = getattr(bridge, "spans", None)
    if xn is None or not spans:
        return
    stations = bridge.x_start + np.concatenate([[0.0], np.cumsum(spans)])
    for i in range(len(spans)):
        n_el = int(np.sum((xn > stations[i] + 1e-9) & (xn <= stations[i + 1] + 1e-9)))
        if n_el < min_elements:
            warnings.warn(
                f"mesh too coarse for the midspan output: span {i} ({spans[i]:g} m) has "
                f"{n_el} elements along x (element length {spans[i] / n_el:.3g} m); use >= "
                f"{min_elements} (bilinear elements: deflection error O((h/L)^2), a few % "
                f"below {min_elements})", UserWarning, stacklevel=4)


class CoupledFEMBackend(Backend):
    """FE deck + 3D vehicles, fully coupled, penalty contact with lift-off."""

    name: ClassVar[str] = "coupled-fem"
    description: ClassVar[str] = ("FE deck (plate/shell/girders or imported matrices) + 3D "
                                  "multibody vehicles, penalty contact with lift-off")
    bridge_dimensions: ClassVar[tuple[int, ...]] = (1, 2)
    #: ``contact_stiffness`` (the planar / vertical name) is accepted for ``penalty``
    option_aliases: ClassVar[dict[str, str]] = {"contact_stiffness": "penalty"}
    default_options: ClassVar[dict[str, Any]] = {
        "alpha": 0.0, "penalty": "auto", "contact_mass": None, "store_dofs": "auto",
        "max_iter": 50, "min_elements_per_span": 8, "solver": "auto"}

    def _check_options(self) -> None:
        o = self.options
        check_hht_alpha("option alpha", o["alpha"])
        kc = o["penalty"]
        if not (kc is None or kc == "auto" or (isinstance(kc, (int, float))
                                                and math.isfinite(kc) and kc > 0)):
            raise ValueError(f"option penalty must be 'auto', a stiffness > 0 (N/m) or None; "
                             f"got {kc!r}")
        m = o["contact_mass"]
        if m is not None:
            if not (isinstance(m, (int, float)) and math.isfinite(m) and m > 0):
                raise ValueError(f"option contact_mass must be a mass > 0 (kg) or None; "
                                 f"got {m!r}")
            if kc is None:
                raise ValueError("option contact_mass needs a penalty stiffness (penalty="
                                 "'auto' or N/m); got penalty=None")
        mi = o["max_iter"]
        if not isinstance(mi, int) or mi < 1:
            raise ValueError(f"option max_iter must be an integer >= 1; got {mi!r}")
        me = o["min_elements_per_span"]
        if not isinstance(me, int) or me < 1:
            raise ValueError(f"option min_elements_per_span must be an integer >= 1; "
                             f"got {me!r}")
        check_solver(o["solver"], "option solver")

    # ---- the vehicles and the penalty ---------------------------------------------------
    def reduce(self, vehicle: Vehicle) -> Vehicle:
        """The vehicle model simulated: the 3D model itself."""
        return vehicle

    def penalty_stiffness(self, vehicles: list[Vehicle], gravity: float) -> float | None:
        """The penalty stiffness (N/m) for these vehicles, with the soft-penalty warning."""
        kc = self.options["penalty"]
        kts = np.concatenate([v.kt for v in vehicles if not v.is_force] or [np.zeros(0)])
        if kc is None or kts.size == 0:
            return None
        if kc == "auto":
            return AUTO_PENALTY_FACTOR * float(np.max(kts))
        kc = float(kc)
        err = float(np.max(kts / (kts + kc)))
        if kc < SOFT_PENALTY_FACTOR * float(np.max(kts)):
            p0 = max(float(np.max(v.static_wheel_loads(gravity))) for v in vehicles
                     if not v.is_force)
            warnings.warn(
                f"penalty = {kc:.4g} N/m is soft against the tyre stiffness (max kt = "
                f"{np.max(kts):.4g} N/m): the contact lowers the tyre stiffness by "
                f"{100 * err:.3g} % (wheel-hop frequency ~{50 * err:.3g} % low) and the "
                f"static contact penetration is {1e3 * p0 / kc:.3g} mm; use >= "
                f"{SOFT_PENALTY_FACTOR:g} kt for < 1 %", UserWarning, stacklevel=4)
        return kc

    def _solver_inputs(self, scenario: Scenario) -> tuple[list[Vehicle], dict[str, Any],
                                                          dict[str, Any]]:
        """The simulated vehicles, the solver keywords and the metadata they add."""
        o = self.options
        if scenario.bridge.dimension == 2:
            check_mesh(scenario.bridge, o["min_elements_per_span"])
        vehicles = [self.reduce(p.vehicle) for p in scenario.passes]
        kc = self.penalty_stiffness(vehicles, scenario.gravity)
        m_c = o["contact_mass"]
        if m_c is not None and kc is not None:
            kts = np.concatenate([v.kt for v in vehicles if not v.is_force])
            f_c = math.sqrt((float(np.max(kts)) + kc) / m_c) / (2 * math.pi)
            if scenario.dt is not None and scenario.dt > 1 / (10 * f_c) * (1 + 1e-12):
                raise ValueError(
                    f"penalty = {kc:.4g} N/m with contact_mass = {m_c:g} kg gives a contact "
                    f"frequency of {f_c:.4g} Hz: dt = {scenario.dt:g} s must be <= "
                    f"1/(10 f_c) = {1 / (10 * f_c):.4g} s (lower the penalty, raise "
                    f"contact_mass or reduce dt)")
            vehicles = [with_contact_masses(v, m_c, kc) for v in vehicles]
            contact = None
        else:
            contact = kc
        kwargs = dict(alpha=float(o["alpha"]), contact_stiffness=contact,
                      store_dofs=o["store_dofs"], max_iter=o["max_iter"],
                      solver=o["solver"])
        meta = {"penalty": kc, "contact_mass": m_c,
                "vehicles_simulated": [v.name for v in vehicles]}
        return vehicles, kwargs, meta

    def _simulate(self, scenario: Scenario) -> SimulationOutput:
        vehicles, kwargs, meta = self._solver_inputs(scenario)
        out = solve_coupled(scenario, vehicles, **kwargs)
        out["metadata"].update(meta)
        return out

    def _simulate_batch(self, scenarios: list[Scenario]) -> list[SimulationOutput]:
        """Crossings of one cell advanced together (:func:`solve_coupled_batch`)."""
        if not scenarios:
            return []
        vehicles, kwargs, meta = self._solver_inputs(scenarios[0])
        outs = solve_coupled_batch(scenarios, vehicles, **kwargs)
        for out in outs:
            out["metadata"].update(meta)
        return outs
