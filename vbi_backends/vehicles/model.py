"""Linear multibody vehicle models: rigid bodies, spring-dashpots and tyres.

A vehicle is described by a :class:`VehicleSpec` (the data: bodies, spring-dashpot
connections, wheels, hitches) and assembled into a :class:`Vehicle` (the matrices the
backends integrate).

Vehicle frame: ``x`` (m) positive FORWARD from the FRONT axle (rear axles at negative
``x``), ``y`` (m) positive to the LEFT, vertical displacements positive UP. A rigid body
has a reference point ``(x_b, 0)`` (its centre of mass) and up to three DOFs, ``bounce``
(m), ``pitch`` (rad, nose-up) when it has a ``pitch_inertia`` and ``roll`` (rad, left side
up) when it has a ``roll_inertia``; a body point ``(x, y)`` moves
``u = bounce + (x - x_b) pitch + y roll``.

``M`` holds masses and inertias, ``K`` and ``C`` the SUSPENSION only (tyres are separate:
their contact is unilateral), ``W`` (shape ``(n_wheels, n_dof)``) maps the DOFs to the
wheels' hub displacements. DOFs are measured from the static equilibrium on a flat rigid
road: ``M q'' + C q' + K q = W.T @ (P - P0)`` with the tyre forces
``P = max(0, P0 + kt d + ct d')`` and the static wheel loads ``P0``
(:meth:`Vehicle.static_wheel_loads`). A vehicle with no DOFs is a set of moving constant
forces. A :class:`HitchSpec` (fifth wheel, and the pins of a walking-beam axle group) is
eliminated inside the vehicle: ``q_full = T q`` (:attr:`Vehicle.constraint_map`), so the
backends see ``M = T' M_full T``, ``K``, ``C``, ``W`` likewise.

Coordinates, the increment formulation, hitches and axle groups in full: docs/vbi.md,
sections "Coordinates and signs", "Vehicles" and "Articulated vehicles, axle groups and
the code vehicles".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from roadsurf.checks import check_positive

__all__ = ["BodySpec", "HitchSpec", "SpringSpec", "Vehicle", "VehicleSpec", "WheelSpec",
           "build"]


@dataclass(frozen=True)
class BodySpec:
    """A rigid body.

    Parameters
    ----------
    name : str
        Unique name; DOF names are ``"<name>.bounce"``, ``"<name>.pitch"``, ``"<name>.roll"``.
    mass : float
        kg, > 0.
    x : float
        Longitudinal position of the centre of mass, m (vehicle frame).
    pitch_inertia, roll_inertia : float or None
        kg m^2 about the centre of mass; ``None`` means no such DOF.
    """

    name: str
    mass: float
    x: float = 0.0
    pitch_inertia: float | None = None
    roll_inertia: float | None = None


@dataclass(frozen=True)
class SpringSpec:
    """A vertical spring-dashpot joining point ``(x, y)`` of body ``a`` (above)
    to the same point of body ``b`` (below).

    Parameters
    ----------
    a, b : str
        Body names.
    x, y : float
        Attachment point, m (vehicle frame).
    k : float
        Stiffness, N/m, > 0.
    c : float
        Viscous damping, N s/m, >= 0.
    """

    a: str
    b: str
    x: float
    y: float
    k: float
    c: float = 0.0


@dataclass(frozen=True)
class WheelSpec:
    """A tyre (vertical spring-dashpot, unilateral contact) under point ``(x, y)``
    of body ``body``.

    Parameters
    ----------
    body : str
        Body carrying the wheel (an axle, or the body itself for a sprung mass).
    x, y : float
        Contact point, m (vehicle frame).
    kt : float
        Tyre stiffness, N/m, > 0.
    ct : float
        Tyre damping, N s/m, >= 0.
    road_y : tuple of float, optional
        Lateral positions (vehicle frame) where the road is read for this wheel;
        the wheel sees their AVERAGE elevation. Default ``(y,)``. Lumped wheels of
        reduced vehicles keep the positions of the wheels they replace.
    patch_length, patch_width : float
        Tyre contact patch, m, >= 0 (0 = a point / a line): the road under the
        tyre is averaged over ``[x - L/2, x + L/2] x [y - W/2, y + W/2]`` when the
        scenario asks for the vehicles' patches (``Scenario(tyre_patch="vehicle")``).
    tyre_kt : tuple of float, optional
        Stiffnesses (N/m) of the physical tyres this wheel stands for (lumped wheels of
        reduced vehicles); default: the wheel is one tyre. Its force is split among
        them in proportion (:attr:`Vehicle.wheel_tyre_shares`).
    """

    body: str
    x: float
    y: float
    kt: float
    ct: float = 0.0
    road_y: tuple[float, ...] | None = None
    patch_length: float = 0.0
    patch_width: float = 0.0
    tyre_kt: tuple[float, ...] | None = None


@dataclass(frozen=True)
class HitchSpec:
    """A fifth-wheel (hitch) joint: point ``(x, 0)`` of the towed body ``b`` rides on
    point ``(x, 0)`` of the towing body ``a`` (see the module docstring).

    Parameters
    ----------
    a, b : str
        Towing body (tractor) and towed body (semitrailer); ``b``'s bounce (and roll)
        become dependent coordinates. A body can be the towed body of one hitch only.
    x : float
        Hitch (king-pin) position, m (vehicle frame).
    roll : bool
        ``True``: roll-rigid fifth wheel (``b.roll = a.roll`` when both bodies have a
        roll DOF; both or neither must have one). ``False``: ``b`` rolls freely.
    """

    a: str
    b: str
    x: float
    roll: bool = True


@dataclass(frozen=True)
class VehicleSpec:
    """The data of a vehicle: bodies, suspensions, wheels, hitches (see the module
    docstring).

    ``forces`` (N, one per wheel) is only used by vehicles without bodies
    (moving constant forces).
    """

    name: str
    bodies: tuple[BodySpec, ...]
    springs: tuple[SpringSpec, ...]
    wheels: tuple[WheelSpec, ...]
    forces: tuple[float, ...] | None = None
    description: str = ""
    hitches: tuple[HitchSpec, ...] = ()


def _check_spec(spec: VehicleSpec) -> None:
    names = [b.name for b in spec.bodies]
    if len(set(names)) != len(names):
        raise ValueError(f"vehicle body names must be unique; got {names}")
    for b in spec.bodies:
        check_positive(f"mass of body {b.name!r}", b.mass)
        if b.pitch_inertia is not None:
            check_positive(f"pitch_inertia of body {b.name!r}", b.pitch_inertia)
        if b.roll_inertia is not None:
            check_positive(f"roll_inertia of body {b.name!r}", b.roll_inertia)
    for s in spec.springs:
        for end in (s.a, s.b):
            if end not in names:
                raise ValueError(f"spring joins unknown body {end!r}; bodies are {names}")
        if s.a == s.b:
            raise ValueError(f"spring joins body {s.a!r} to itself")
        check_positive(f"suspension stiffness k ({s.a}-{s.b})", s.k)
        check_positive(f"suspension damping c ({s.a}-{s.b})", s.c, allow_zero=True)
    towed = []
    for i, h in enumerate(spec.hitches):
        for key in ("a", "b"):
            if getattr(h, key) not in names:
                raise ValueError(f"hitch[{i}]: key {key!r} names unknown body "
                                 f"{getattr(h, key)!r}; bodies are {names}")
        if h.a == h.b:
            raise ValueError(f"hitch[{i}]: keys 'a' and 'b' name the same body {h.a!r}")
        if h.b in towed:
            raise ValueError(f"hitch[{i}]: body {h.b!r} (key 'b') is already the towed body "
                             "of another hitch; a body can hang on one hitch only")
        towed.append(h.b)
    if not spec.wheels:
        raise ValueError(f"vehicle {spec.name!r} must have at least one wheel")
    for w in spec.wheels:
        if spec.bodies:
            if w.body not in names:
                raise ValueError(f"wheel on unknown body {w.body!r}; bodies are {names}")
            check_positive(f"tyre stiffness kt ({w.body})", w.kt)
            check_positive(f"tyre damping ct ({w.body})", w.ct, allow_zero=True)
        check_positive(f"patch_length ({w.body})", w.patch_length, allow_zero=True)
        check_positive(f"patch_width ({w.body})", w.patch_width, allow_zero=True)
    if not spec.bodies:
        if spec.forces is None or len(spec.forces) != len(spec.wheels):
            raise ValueError("a vehicle without bodies needs one force per wheel")
        for f in spec.forces:
            check_positive("moving force P", f)


@dataclass(eq=False)
class Vehicle:
    """An assembled linear vehicle (see the module docstring for the equations).

    Attributes
    ----------
    spec : VehicleSpec
        The data it was built from (used by the reductions).
    dof_names : tuple of str, length n_dof
    M, K, C : ndarray, shape (n_dof, n_dof)
        Mass (kg, kg m^2), suspension stiffness (N/m) and damping (N s/m).
    W : ndarray, shape (n_wheels, n_dof)
        Wheel-hub vertical displacement = ``W @ q``.
    wheel_x, wheel_y : ndarray, shape (n_wheels,)
        Contact points, m (x from the front axle, positive forward; y positive left).
    kt, ct : ndarray, shape (n_wheels,)
        Tyre stiffness (N/m; ``inf`` for a moving force) and damping (N s/m).
    wheel_road_y : tuple of tuple of float
        Per wheel, the lateral positions whose road elevations are averaged.
    patch_length, patch_width : ndarray, shape (n_wheels,)
        Tyre contact patch of each wheel, m (0 = point contact); a lumped wheel of a
        reduced vehicle reads every replaced position with this patch.
    comfort_dof : int or None
        Index of the DOF used for ride comfort (the bounce of the heaviest body whose
        bounce is an independent coordinate: the tractor of an articulated vehicle).
    gravity_load : ndarray, shape (n_dof,)
        Generalized weight per unit gravity, kg (kg m for pitch/roll): the gravity
        load is ``-g * gravity_load`` (the body masses on their bounce DOFs, mapped
        through the hitch constraints).
    constraint_map : ndarray, shape (n_full, n_dof)
        ``T``: the coordinates of every body (``full_dof_names``) from the independent
        ones, ``q_full = T @ q`` (the identity without hitches).
    full_dof_names : tuple of str, length n_full
        Bounce/pitch/roll names of every body, dependent ones included.
    """

    spec: VehicleSpec
    dof_names: tuple[str, ...]
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    W: np.ndarray
    wheel_x: np.ndarray
    wheel_y: np.ndarray
    kt: np.ndarray
    ct: np.ndarray
    wheel_road_y: tuple[tuple[float, ...], ...]
    comfort_dof: int | None
    _forces: np.ndarray | None = field(default=None, repr=False)
    patch_length: np.ndarray | None = None
    patch_width: np.ndarray | None = None
    gravity_load: np.ndarray | None = None
    constraint_map: np.ndarray | None = None
    full_dof_names: tuple[str, ...] | None = None
    _G: np.ndarray | None = field(default=None, repr=False)
    _Kfull: np.ndarray | None = field(default=None, repr=False)
    _mfull: np.ndarray | None = field(default=None, repr=False)
    _hitch_rows: list[int] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        nw = len(self.wheel_x)
        for name in ("patch_length", "patch_width"):
            v = getattr(self, name)
            setattr(self, name, np.zeros(nw) if v is None else np.asarray(v, dtype=float))
        if self.gravity_load is None:
            self.gravity_load = np.array([self.M[i, i] if n.endswith(".bounce") else 0.0
                                          for i, n in enumerate(self.dof_names)])
        if self.constraint_map is None:
            self.constraint_map = np.eye(self.n_dof)
        if self.full_dof_names is None:
            self.full_dof_names = self.dof_names

    @property
    def name(self) -> str:
        """Vehicle name."""
        return self.spec.name

    @property
    def n_dof(self) -> int:
        """Number of vehicle DOFs (0 for moving forces)."""
        return len(self.dof_names)

    @property
    def n_wheels(self) -> int:
        """Number of wheels (contact points)."""
        return len(self.wheel_x)

    @property
    def length(self) -> float:
        """Wheelbase: distance from the rearmost wheel to the front axle, m."""
        return float(np.max(self.wheel_x) - np.min(self.wheel_x))

    @property
    def wheel_tyre_shares(self) -> tuple[tuple[float, ...], ...]:
        """Per wheel, the share of its contact force carried by each physical tyre it
        stands for: ``(1.0,)`` for a tyre; ``kt_i / sum(kt)`` for the tyres a lumped
        wheel of :meth:`planar` / :meth:`vertical` replaces (the reduction rule: the
        lumped tyres deflect together, so each carries its stiffness share; equal
        halves for the two tyres of a symmetric axle)."""
        out = []
        for w in self.spec.wheels:
            k = np.asarray(w.tyre_kt if w.tyre_kt else (1.0,), dtype=float)
            out.append(tuple((k / k.sum()).tolist()))
        return tuple(out)

    @property
    def mass(self) -> float:
        """Total mass, kg (0 for moving forces)."""
        return float(sum(b.mass for b in self.spec.bodies))

    @property
    def is_force(self) -> bool:
        """True for a set of moving constant forces (no DOFs)."""
        return self.n_dof == 0

    def static_wheel_loads(self, gravity: float = 9.81) -> np.ndarray:
        """Static wheel loads ``P0`` (N, compressive positive), shape (n_wheels,).

        Solved on a flat rigid road: ``(K + W.T kt W) q_s = -g m`` and
        ``P0 = -kt * (W q_s)``. For moving forces, the given forces
        (independent of ``gravity``).
        """
        if self.is_force:
            return np.array(self._forces, dtype=float)
        qs = self.static_deflection(gravity)
        return -self.kt * (self.W @ qs)

    def static_deflection(self, gravity: float = 9.81) -> np.ndarray:
        """Static deflection under gravity on a flat rigid road from the unloaded springs,
        shape (n_dof,) (m, rad): ``(K + W.T kt W) q_s = -g gravity_load``."""
        g = check_positive("gravity", gravity)
        ktot = self.K + self.W.T @ (self.kt[:, None] * self.W)
        return np.linalg.solve(ktot, -g * self.gravity_load)

    def hitch_forces(self, gravity: float = 9.81) -> np.ndarray:
        """Static vertical force of each hitch, N (positive: the towed body presses down
        on the towing body), shape (n_hitches,): the Lagrange multiplier of the joint in
        the full-coordinate equilibrium ``K_full q_full = -g m_full + G' lambda``."""
        if not self.spec.hitches:
            return np.zeros(0)
        qf = self.constraint_map @ self.static_deflection(gravity)
        g = check_positive("gravity", gravity)
        lam = np.linalg.lstsq(self._G.T, self._Kfull @ qf + g * self._mfull, rcond=None)[0]
        return lam[self._hitch_rows]

    def eigenfrequencies(self) -> np.ndarray:
        """Undamped natural frequencies on a rigid road with all wheels in contact, Hz,
        ascending, shape (n_dof,). Empty for moving forces."""
        if self.is_force:
            return np.zeros(0)
        import scipy.linalg as sla

        ktot = self.K + self.W.T @ (self.kt[:, None] * self.W)
        lam = sla.eigh(ktot, self.M, eigvals_only=True)
        return np.sqrt(np.clip(lam, 0.0, None)) / (2 * math.pi)

    def decay_rates(self) -> np.ndarray:
        """Modal decay rates ``sigma = -Re(lambda)`` (1/s, ascending) of the damped
        vehicle on a rigid road with all wheels in contact (suspension and tyre
        dashpots): the free response of mode ``i`` decays as ``exp(-sigma_i t)``
        (``sigma = zeta omega`` for a lightly damped mode). Empty for moving forces."""
        if self.is_force:
            return np.zeros(0)
        import scipy.linalg as sla

        n = self.n_dof
        ktot = self.K + self.W.T @ (self.kt[:, None] * self.W)
        ctot = self.C + self.W.T @ (self.ct[:, None] * self.W)
        minv = np.linalg.inv(self.M)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ ktot, -minv @ ctot]])
        return np.sort(-sla.eigvals(a).real)

    def settling_time(self, tol: float = 0.01) -> float:
        """Time for the slowest free-vibration transient to decay to ``tol`` of its
        initial amplitude, s: ``ln(1/tol) / sigma_min`` (:meth:`decay_rates`); 0 for
        moving forces, ``inf`` for an undamped vehicle."""
        if not 0 < tol < 1:
            raise ValueError(f"tol must be in (0, 1); got {tol!r}")
        if self.is_force:
            return 0.0
        sigma = float(np.min(self.decay_rates()))
        return math.log(1.0 / tol) / sigma if sigma > 1e-12 else math.inf

    # ---- reductions -------------------------------------------------------
    def planar(self) -> Vehicle:
        """The pitch-plane (2D) model of this vehicle.

        Rule: every roll DOF is removed; springs and wheels with the same bodies
        and the same ``x`` (the left and right sides of an axle) are lumped into
        one at ``y = 0`` with summed stiffness and damping; the masses and the
        pitch inertias are unchanged. A lumped wheel reads the AVERAGE of the road
        under the wheels it replaces (the bounce input of the lumped axle), each
        position with the tyre patch of the wheel it replaces (the lumped wheels
        must share one patch size; dual tyres are lumped like any other). For a
        laterally symmetric vehicle the pitch-plane modes (bounce, pitch, axle
        hop) of the 3D model are reproduced exactly.
        """
        spec = self.spec
        bodies = tuple(replace(b, roll_inertia=None) for b in spec.bodies)
        springs: dict[tuple, list] = {}
        for s in spec.springs:
            key = (s.a, s.b, s.x)
            e = springs.setdefault(key, [0.0, 0.0])
            e[0] += s.k
            e[1] += s.c
        wheels: dict[tuple, list] = {}
        forces: dict[tuple, float] = {}
        for i, w in enumerate(spec.wheels):
            key = (w.body, w.x)
            e = wheels.setdefault(key, [0.0, 0.0, [], (w.patch_length, w.patch_width), []])
            if e[3] != (w.patch_length, w.patch_width):
                raise ValueError(
                    f"planar(): the wheels of {w.body!r} at x={w.x:g} m have different tyre "
                    f"patches {e[3]} and {(w.patch_length, w.patch_width)} (m); a lumped "
                    "wheel needs one patch size")
            e[0] += w.kt
            e[1] += w.ct
            e[2].extend(w.road_y if w.road_y is not None else (w.y,))
            e[4].extend(w.tyre_kt if w.tyre_kt else
                        ((w.kt if math.isfinite(w.kt) else 1.0),))
            if spec.forces is not None:
                forces[key] = forces.get(key, 0.0) + spec.forces[i]
        new = VehicleSpec(
            name=f"{spec.name} (planar)",
            bodies=bodies,
            springs=tuple(SpringSpec(a, b, x, 0.0, k, c) for (a, b, x), (k, c) in springs.items()),
            wheels=tuple(WheelSpec(b, x, 0.0, kt, ct, tuple(ry), *patch, tuple(tk))
                         for (b, x), (kt, ct, ry, patch, tk) in wheels.items()),
            forces=tuple(forces.values()) if spec.forces is not None else None,
            description=f"pitch-plane reduction of {spec.name}",
            hitches=spec.hitches,
        )
        return build(new)

    def vertical(self, gravity: float = 9.81) -> Vehicle:
        """The vertical-only (1D) model of this vehicle.

        Rule (applied to the :meth:`planar` model): every pitch DOF is removed
        by SPLITTING each pitching body into one sprung mass per suspension
        line, the mass share of a line being its static suspension force
        divided by ``gravity``; each share keeps the suspension (summed left and
        right) of its line. So the static axle loads are exactly those of the 3D
        vehicle, every DOF is a bounce (sprung-mass bounce per axle + axle
        bounces), and a multi-axle vehicle becomes independent quarter cars that
        interact only through the bridge. The pitch inertia is dropped (exact when
        the dynamic index ``I_pitch / (m a b)`` is 1). Bodies without pitch and
        vehicles without pitching bodies are unchanged.

        Vehicles with hitches (articulated, walking-beam axle groups): the same rule
        stated per AXLE, which gives the same model for the vehicles above: every axle
        becomes a quarter car whose sprung mass is its static axle load / g minus its
        unsprung mass (exact static axle loads; the hitch load reaches the tractor's
        axles). An axle of a walking-beam group takes the share ``s`` of the group it
        carries statically (lever rule): unsprung mass = axle + ``s`` x beam mass,
        suspension = ``s`` x the group's springs (summed stiffness and damping).
        """
        pl = self.planar()
        if self.spec.hitches:
            return _vertical_by_axle(pl, self.spec.name, check_positive("gravity", gravity))
        spec = pl.spec
        pitching = [b for b in spec.bodies if b.pitch_inertia is not None]
        if not pitching:
            return build(replace(spec, name=f"{self.spec.name} (vertical)"))
        g = check_positive("gravity", gravity)
        # static suspension forces of the planar model
        ktot = pl.K + pl.W.T @ (pl.kt[:, None] * pl.W)
        fg = np.array([-pl.M[i, i] * g if n.endswith(".bounce") else 0.0
                       for i, n in enumerate(pl.dof_names)])
        qs = np.linalg.solve(ktot, fg)
        index = {n: i for i, n in enumerate(pl.dof_names)}
        bodymap = {b.name: b for b in spec.bodies}

        def point_disp(bname: str, x: float) -> float:
            b = bodymap[bname]
            u = qs[index[f"{bname}.bounce"]]
            if b.pitch_inertia is not None:
                u += (x - b.x) * qs[index[f"{bname}.pitch"]]
            return u

        bodies = [b for b in spec.bodies if b.pitch_inertia is None]
        springs = [s for s in spec.springs
                   if bodymap[s.a].pitch_inertia is None and bodymap[s.b].pitch_inertia is None]
        for b in pitching:
            lines = [s for s in spec.springs if b.name in (s.a, s.b)]
            total = 0.0
            shares = []
            for s in lines:
                if s.a != b.name:
                    raise ValueError(
                        f"vertical(): body {b.name!r} must sit ABOVE its springs (spring "
                        f"{s.a}-{s.b}); this topology has no vertical reduction")
                if bodymap[s.b].pitch_inertia is not None:
                    raise ValueError("vertical(): two pitching bodies joined by a spring "
                                     "have no vertical reduction")
                # compression force in the spring (positive when it carries weight)
                force = s.k * (point_disp(s.b, s.x) - point_disp(s.a, s.x))
                shares.append(force / g)
                total += force / g
            if not math.isclose(total, b.mass, rel_tol=1e-6):
                raise ValueError(
                    f"vertical(): body {b.name!r} is not carried by its springs alone "
                    f"(shares {total:.6g} kg vs mass {b.mass:.6g} kg)")
            for s, m in zip(lines, shares):
                if m <= 0:
                    raise ValueError(
                        f"vertical(): suspension line at x={s.x} of body {b.name!r} carries a "
                        f"non-positive static load ({m * g:.6g} N)")
                sub = f"{b.name}@{s.b}"
                bodies.append(BodySpec(sub, m, s.x))
                springs.append(SpringSpec(sub, s.b, s.x, 0.0, s.k, s.c))
        wheels = tuple(w for w in spec.wheels)
        if any(bodymap[w.body].pitch_inertia is not None for w in wheels):
            raise ValueError("vertical(): wheels directly on a pitching body have no "
                             "vertical reduction")
        new = VehicleSpec(name=f"{self.spec.name} (vertical)", bodies=tuple(bodies),
                          springs=tuple(springs), wheels=wheels,
                          description=f"vertical-only reduction of {self.spec.name}")
        return build(new)

    def describe(self) -> str:
        """A short multi-line text description (DOFs, wheels, frequencies)."""
        lines = [f"{self.name}: {self.n_dof} DOF, {self.n_wheels} wheels, "
                 f"mass {self.mass:.6g} kg"]
        if not self.is_force:
            lines.append("DOFs: " + ", ".join(self.dof_names))
            f = ", ".join(f"{v:.3g}" for v in self.eigenfrequencies())
            lines.append(f"frequencies (Hz): {f}")
        p0 = self.static_wheel_loads()
        for i in range(self.n_wheels):
            lines.append(f"wheel {i}: x={self.wheel_x[i]:+.4g} m y={self.wheel_y[i]:+.4g} m "
                         f"P0={p0[i]:.6g} N")
        return "\n".join(lines)


def build(spec: VehicleSpec) -> Vehicle:
    """Assemble a :class:`Vehicle` from its :class:`VehicleSpec`.

    Raises
    ------
    ValueError
        On non-positive masses, inertias or stiffnesses, negative damping,
        unknown body names, or a vehicle that is not supported by its tyres
        (singular static stiffness).
    """
    _check_spec(spec)
    names: list[str] = []
    col: dict[tuple[str, str], int] = {}
    mdiag: list[float] = []
    for b in spec.bodies:
        for dof, inertia in (("bounce", b.mass), ("pitch", b.pitch_inertia),
                             ("roll", b.roll_inertia)):
            if inertia is None:
                continue
            col[(b.name, dof)] = len(names)
            names.append(f"{b.name}.{dof}")
            mdiag.append(float(inertia))
    n = len(names)
    bodymap = {b.name: b for b in spec.bodies}

    def row(bname: str, x: float, y: float) -> np.ndarray:
        r = np.zeros(n)
        b = bodymap[bname]
        r[col[(bname, "bounce")]] = 1.0
        if (bname, "pitch") in col:
            r[col[(bname, "pitch")]] = x - b.x
        if (bname, "roll") in col:
            r[col[(bname, "roll")]] = y
        return r

    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for s in spec.springs:
        d = row(s.a, s.x, s.y) - row(s.b, s.x, s.y)
        K += s.k * np.outer(d, d)
        C += s.c * np.outer(d, d)
    nw = len(spec.wheels)
    W = np.zeros((nw, n))
    if n:
        for i, w in enumerate(spec.wheels):
            W[i] = row(w.body, w.x, w.y)
        kt = np.array([w.kt for w in spec.wheels], dtype=float)
        ct = np.array([w.ct for w in spec.wheels], dtype=float)
    else:
        kt = np.full(nw, np.inf)
        ct = np.zeros(nw)
    mfull = np.array([mdiag[i] if nm.endswith(".bounce") else 0.0
                      for i, nm in enumerate(names)])
    G, dep, hitch_rows = _hitch_constraints(spec, col, row, n)
    T = _constraint_map(G, dep, n, spec.name)
    indep = [i for i in range(n) if i not in dep]
    Kfull = K + W.T @ (kt[:, None] * W) if n else K
    M = T.T @ np.diag(mdiag) @ T if n else np.zeros((0, 0))
    K, C, W = T.T @ K @ T, T.T @ C @ T, W @ T
    names_r = [names[i] for i in indep]
    comfort = None
    if n:
        free = [b for b in spec.bodies if col[(b.name, "bounce")] in indep]
        heaviest = free[int(np.argmax([b.mass for b in free]))].name
        comfort = names_r.index(f"{heaviest}.bounce")
    veh = Vehicle(
        spec=spec,
        dof_names=tuple(names_r),
        M=M,
        K=K,
        C=C,
        W=W,
        wheel_x=np.array([w.x for w in spec.wheels], dtype=float),
        wheel_y=np.array([w.y for w in spec.wheels], dtype=float),
        kt=kt,
        ct=ct,
        wheel_road_y=tuple(tuple(float(v) for v in (w.road_y if w.road_y else (w.y,)))
                           for w in spec.wheels),
        comfort_dof=comfort,
        _forces=np.array(spec.forces, dtype=float) if spec.forces is not None else None,
        patch_length=np.array([w.patch_length for w in spec.wheels], dtype=float),
        patch_width=np.array([w.patch_width for w in spec.wheels], dtype=float),
        gravity_load=T.T @ mfull,
        constraint_map=T,
        full_dof_names=tuple(names),
        _G=G, _Kfull=Kfull, _mfull=mfull, _hitch_rows=hitch_rows,
    )
    if n:
        ktot = K + W.T @ (kt[:, None] * W)
        if np.linalg.matrix_rank(ktot) < len(names_r):
            raise ValueError(f"vehicle {spec.name!r} is not fully supported by its springs "
                             "and tyres (singular stiffness): check the connections")
    if abs(np.max(veh.wheel_x)) > 1e-9:
        raise ValueError(f"wheel x positions are measured from the FRONT axle (the front-most "
                         f"wheel must be at x = 0, the others behind it at x < 0); got "
                         f"{veh.wheel_x.tolist()}")
    return veh


def _hitch_constraints(spec: VehicleSpec, col: dict[tuple[str, str], int], row: Any,
                       n: int) -> tuple[np.ndarray, list[int], list[int]]:
    """Constraint rows ``G q_full = 0`` of the hitches, the dependent DOF of each row
    (the towed body's bounce, its roll for a roll-rigid hitch) and the row of each
    hitch's vertical constraint."""
    rows, dep, hitch_rows = [], [], []
    for i, h in enumerate(spec.hitches):
        hitch_rows.append(len(rows))
        rows.append(row(h.b, h.x, 0.0) - row(h.a, h.x, 0.0))
        dep.append(col[(h.b, "bounce")])
        ra, rb = (h.a, "roll") in col, (h.b, "roll") in col
        if h.roll and ra != rb:
            raise ValueError(
                f"hitch[{i}]: key 'roll' is true (roll-rigid fifth wheel) but only one of "
                f"{h.a!r}, {h.b!r} has a roll DOF (roll_inertia); give both or set roll = false")
        if h.roll and ra:
            r = np.zeros(n)
            r[col[(h.b, "roll")]], r[col[(h.a, "roll")]] = 1.0, -1.0
            rows.append(r)
            dep.append(col[(h.b, "roll")])
    return np.array(rows).reshape(len(rows), n), dep, hitch_rows


def _constraint_map(G: np.ndarray, dep: list[int], n: int, name: str) -> np.ndarray:
    """``T`` (n x (n - len(dep))) with ``q_full = T q``: the null space of ``G`` in
    which the ``dep`` coordinates follow from the others."""
    indep = [i for i in range(n) if i not in dep]
    T = np.zeros((n, len(indep)))
    T[indep, np.arange(len(indep))] = 1.0
    if dep:
        gd = G[:, dep]
        if abs(np.linalg.det(gd)) < 1e-12:
            raise ValueError(f"vehicle {name!r}: the hitches form a loop (a body towed, "
                             "directly or not, by itself); check the hitch keys 'a' and 'b'")
        T[dep] = -np.linalg.solve(gd, G[:, indep])
    return T


def _vertical_by_axle(pl: Vehicle, name: str, g: float) -> Vehicle:
    """The vertical model of a planar vehicle with hitches: one quarter car per axle
    (see :meth:`Vehicle.vertical`)."""
    spec = pl.spec
    bodymap = {b.name: b for b in spec.bodies}
    p0 = pl.static_wheel_loads(g)
    load: dict[str, float] = {}
    for w, p in zip(spec.wheels, p0):
        if bodymap[w.body].pitch_inertia is not None:
            raise ValueError("vertical(): wheels directly on a pitching body have no "
                             "vertical reduction")
        load[w.body] = load.get(w.body, 0.0) + p
    pins = {h.b: h for h in spec.hitches if bodymap[h.b].pitch_inertia is None}
    bodies, springs = [], []
    for axle, p in load.items():
        m_u, share = bodymap[axle].mass, 1.0
        direct = [s for s in spec.springs if s.b == axle]
        if not direct and axle in pins:           # an axle of a walking-beam group
            beam = pins[axle].a
            group = [h.b for h in spec.hitches if h.a == beam]
            carried = {a: load[a] - bodymap[a].mass * g for a in group}
            share = carried[axle] / sum(carried.values())
            m_u += share * bodymap[beam].mass
            direct = [s for s in spec.springs if s.b == beam]
        if not direct:
            raise ValueError(f"vertical(): axle {axle!r} hangs on no suspension spring; this "
                             "topology has no vertical reduction")
        m_s = p / g - m_u
        if m_s <= 0:
            raise ValueError(f"vertical(): axle {axle!r} carries no sprung load "
                             f"({m_s * g:.6g} N)")
        sprung = f"{direct[0].a}@{axle}"
        x = bodymap[axle].x
        bodies += [BodySpec(sprung, m_s, x), BodySpec(axle, m_u, x)]
        springs.append(SpringSpec(sprung, axle, x, 0.0, share * sum(s.k for s in direct),
                                  share * sum(s.c for s in direct)))
    new = VehicleSpec(name=f"{name} (vertical)", bodies=tuple(bodies), springs=tuple(springs),
                      wheels=spec.wheels, description=f"vertical-only reduction of {name}")
    return build(new)
