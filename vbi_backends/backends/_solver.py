"""The shared coupled vehicle-bridge time integrator (any Bridge, any Vehicle).

Used by every backend (``planar``, ``vertical``, ``modal`` and ``coupled-fem``): call
:func:`solve_coupled` (or :func:`solve_coupled_batch` for crossings that differ only in
their road) with the scenario and the vehicles, already reduced as the backend wants.
The deck ``Mb u'' + Cb u' + Kb u = -sum_w N_w^T P_w`` and the vehicles are integrated
together by Newmark or HHT-alpha; the bridge effective matrix is factorised once
(:mod:`~vbi_backends.backends.factors`), the wheels couple through a low-rank Schur
complement from the influence columns of the DOFs they touch, contact is unilateral (an
active set per step), and the time loop is compiled with numba
(:mod:`~vbi_backends.backends._solver_kernel`, first compile:
:mod:`~vbi_backends.backends._compile`). Options: ``alpha``, ``contact_stiffness``
(penalty in series with the tyre), ``store_dofs``, ``influence_cache``, ``solver``;
known deck loads (``scenario.deck_loads``) and the static correction of a reduced
bridge are supported.

The equations, the integrator, the penalty contact, the deck loads, the quasi-static
reference and the static correction: ``docs/backends.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from roadsurf.checks import check_hht_alpha

from ..bridges.base import default_output_points
from ..scenario import Scenario
from ..vehicles.model import Vehicle
from ._compile import prepare_run
from .base import SimulationOutput
from .factors import Factor, check_solver, factorise

__all__ = ["solve_coupled", "solve_coupled_batch"]

_STORE_LIMIT = 2_000_000  # bridge DOF history kept when nt * n_dof is below this
_CACHE_LIMIT = 25_000_000  # whole-run influence columns when n_touched * n_dof is below this
_CHUNK_STEPS = 32  # steps per kernel call when the influence entries are computed lazily
# skip the bridge work of a step while the bridge is exactly at rest and no wheel is on the
# deck (bit-identical results; False only to test that against the full path)
_SKIP_AT_REST = True


def _kernel():
    """The numba kernel module (compiled once, cached on disk; see
    :mod:`vbi_backends.backends._solver_kernel`); imported on first use."""
    from . import _solver_kernel

    return _solver_kernel


def _block_diag(mats: Sequence[np.ndarray], n: int) -> np.ndarray:
    out = np.zeros((n, n))
    i = 0
    for m in mats:
        k = m.shape[0]
        out[i:i + k, i:i + k] = m
        i += k
    return out


# ---- stages of solve_coupled ------------------------------------------------------------
@dataclass
class _Wheels:
    """Every wheel of every pass (columns ``nw``), the stacked vehicles (``nv`` DOFs)."""

    x: np.ndarray            # (nt, nw) road coordinate
    y: np.ndarray            # (nw,) lateral position
    road: np.ndarray         # (nt, nw) road elevation under the wheel, m
    road_rate: np.ndarray    # (nt, nw) its rate, m/s
    kt: np.ndarray           # (nw,) tyre stiffness (penalty in series), N/m
    ct: np.ndarray           # (nw,) tyre damping, N s/m
    P0: np.ndarray           # (nw,) static wheel loads, N
    is_force: np.ndarray     # (nw,) moving force (no DOFs)
    wpass: np.ndarray        # (nw,) pass index
    W: np.ndarray            # (nw, nv) wheel map
    VM: np.ndarray
    VC: np.ndarray
    VK: np.ndarray
    FV: np.ndarray           # (nt, nv) external vehicle loads
    dof_names: tuple[str, ...]
    comfort: np.ndarray
    tyre_wheel: np.ndarray
    tyre_share: np.ndarray


def _tyre(veh: Vehicle, j: int, kc: float | None) -> tuple[float, float]:
    """Tyre stiffness and damping of wheel ``j``, with a penalty spring in series."""
    if veh.is_force:
        return 0.0, 0.0
    k, c = float(veh.kt[j]), float(veh.ct[j])
    if kc is not None:
        c = c * (kc / (k + kc)) ** 2
        k = k * kc / (k + kc)
    return k, c


def _wheels(scenario: Scenario, vehicles: Sequence[Vehicle], t: np.ndarray,
            kc: float | None) -> _Wheels:
    """Stack the wheels of every pass: positions, road, tyres, vehicle matrices."""
    cols: dict[str, list] = {k: [] for k in ("x", "y", "r", "rd", "kt", "ct", "P0", "f", "p")}
    names, comfort, tw, ts, fext = [], [], [], [], []
    nv = sum(v.n_dof for v in vehicles)
    W = np.zeros((sum(v.n_wheels for v in vehicles), nv))
    iv = iw = 0
    for ip, (p, veh) in enumerate(zip(scenario.passes, vehicles)):
        x_w = p.wheel_road_x(veh, t)  # (nt, k), either travel direction
        fext.append(scenario.vehicle_loads(p, veh, t))  # (nt, n_dof): braking pitch moment
        p0 = veh.static_wheel_loads(scenario.gravity)
        zr, zrate = scenario.wheel_road(p, veh, t)
        for j in range(veh.n_wheels):
            k, c = _tyre(veh, j, kc)
            for key, val in (("x", x_w[:, j]), ("y", p.lane_offset + veh.wheel_y[j]),
                             ("r", zr[:, j]), ("rd", zrate[:, j]), ("kt", k), ("ct", c),
                             ("P0", p0[j]), ("f", veh.is_force), ("p", ip)):
                cols[key].append(val)
        for j, shares in enumerate(veh.wheel_tyre_shares):
            tw += [iw + j] * len(shares)
            ts += list(shares)
        W[iw:iw + veh.n_wheels, iv:iv + veh.n_dof] = veh.W
        names += [f"{ip}:{d}" for d in veh.dof_names]
        comfort.append(iv + veh.comfort_dof if veh.comfort_dof is not None else -1)
        iv += veh.n_dof
        iw += veh.n_wheels
    return _Wheels(
        x=np.stack(cols["x"], axis=1), y=np.array(cols["y"]),
        road=np.ascontiguousarray(np.stack(cols["r"], axis=1)),
        road_rate=np.ascontiguousarray(np.stack(cols["rd"], axis=1)),
        kt=np.array(cols["kt"]), ct=np.array(cols["ct"]), P0=np.array(cols["P0"]),
        is_force=np.array(cols["f"], dtype=bool), wpass=np.array(cols["p"]), W=W,
        VM=_block_diag([v.M for v in vehicles], nv), VC=_block_diag([v.C for v in vehicles], nv),
        VK=_block_diag([v.K for v in vehicles], nv),
        FV=np.ascontiguousarray(np.concatenate(fext, axis=1)) if nv else np.zeros((len(t), 0)),
        dof_names=tuple(names), comfort=np.array(comfort, dtype=int),
        tyre_wheel=np.array(tw, dtype=int), tyre_share=np.array(ts))


@dataclass
class _DeckRows:
    """Interpolation rows of the wheels (every step), outputs and moment sections."""

    xb: np.ndarray           # (nt, nw) bridge coordinate of the wheels
    yb: np.ndarray           # (nt, nw)
    on_deck: np.ndarray      # (nt, nw)
    N: sp.csr_matrix         # (nt * nw, n_dof), zero rows off the deck
    ox: np.ndarray           # (n_out,) output points
    oy: np.ndarray
    Nout: sp.csr_matrix      # (n_out, n_dof)
    mx: np.ndarray           # (n_mom,) moment sections
    Nmom: sp.csr_matrix      # (n_mom, n_dof)


def _deck_rows(scenario: Scenario, wh: _Wheels) -> _DeckRows:
    """The deck interpolation rows of every wheel at every step, of the outputs and of the
    moment sections (default output points plus the scenario's)."""
    br = scenario.bridge
    xb = scenario.to_bridge_x(wh.x)
    on_deck = (xb >= br.x_start - 1e-12) & (xb <= br.x_end + 1e-12)
    yb = np.broadcast_to(wh.y[None, :], xb.shape)
    N = br.deck_interpolation(xb.ravel(), yb.ravel()).tocsr()
    N = (sp.diags(on_deck.ravel().astype(float)) @ N).tocsr()
    N.eliminate_zeros()
    pts = default_output_points(br)
    for pnt in scenario.output_points:
        if all(abs(pnt[0] - a) + abs(pnt[1] - b) > 1e-9 for a, b in pts):
            pts.append(pnt)
    ox = np.array([p_[0] for p_ in pts])
    oy = np.array([p_[1] for p_ in pts])
    if br.has_moments:
        mx = np.unique(np.round(ox, 12))
        Nmom = br.moment_interpolation(mx).tocsr()
    else:
        mx = np.zeros(0)
        Nmom = sp.csr_matrix((0, br.n_dof))
    return _DeckRows(xb=xb, yb=yb, on_deck=on_deck, N=N, ox=ox, oy=oy,
                     Nout=br.deck_interpolation(ox, oy).tocsr(), mx=mx, Nmom=Nmom)


def _deck_loads(scenario: Scenario, t: np.ndarray, n_dof: int) -> sp.csr_matrix | None:
    """The scenario's known deck loads ``(nt, n_dof)`` (N), or None (module docstring)."""
    fn = getattr(scenario, "deck_loads", None)
    f = fn(t) if callable(fn) else None
    if f is None:
        return None
    if not sp.issparse(f) or f.shape != (t.size, n_dof):
        raise ValueError(f"scenario.deck_loads(t) must return None or a scipy.sparse matrix "
                         f"of shape (n_steps + 1, n_bridge_dofs) = ({t.size}, {n_dof}); got "
                         f"{type(f).__name__} of shape {getattr(f, 'shape', None)}")
    f = sp.csr_matrix(f, dtype=float)
    if not np.all(np.isfinite(f.data)):
        raise ValueError("scenario.deck_loads(t) returned non-finite loads")
    f.eliminate_zeros()
    return f


@dataclass
class _Correction:
    """Static-correction terms of a reduced bridge (module docstring), or none."""

    r_w: np.ndarray | None       # (nt, nw, nw)
    r_disp: np.ndarray | None    # (nt, n_out, nw)
    r_mom: np.ndarray | None     # (nt, n_mom, nw)
    r_contact: np.ndarray        # (nt, nw, nw) through the tyre spring; (1, 1, 1) if none


def _static_correction(br: Any, rows: _DeckRows, wh: _Wheels, alpha: float,
                       dt: float) -> _Correction:
    if not getattr(br, "static_correction", False):
        return _Correction(None, None, None, np.zeros((1, 1, 1)))
    r_w, r_disp, r_mom = br.static_correction_terms(rows.xb, rows.yb, rows.on_deck, rows.ox,
                                                    rows.oy, rows.mx)
    ke = wh.kt + wh.ct * (0.5 - alpha) / ((1.0 - alpha) ** 2 / 4.0 * dt)
    ratio = np.divide(wh.kt, ke, out=np.zeros_like(wh.kt), where=ke > 0)
    return _Correction(r_w, r_disp, r_mom, np.ascontiguousarray(r_w * ratio[None, :, None]))


def _effective_matrix(br: Any, dt: float, alpha: float) -> sp.csr_matrix:
    beta = (1.0 - alpha) ** 2 / 4.0
    gamma = 0.5 - alpha
    return (br.M.tocsr() / (beta * dt**2) + (1 + alpha) * gamma / (beta * dt) * br.C.tocsr()
            + (1 + alpha) * br.K.tocsr()).tocsr()


class _InfluenceBlocks:
    """Influence columns ``Khat^-1 e_k`` of the DOFs that the wheel rows touch in a range
    of steps, each solved once: a column is kept until the last step whose rows touch its
    DOF (so the rear axle reuses the front axle's columns).

    The columns live in one pool array (a row per kept DOF, ``slot[k]`` its row, -1 when
    not kept): a block writes only its new columns into free rows (the pool doubles when
    full), so the kept columns are never copied."""

    def __init__(self, fac: Factor, Npc: sp.csr_matrix, nw: int) -> None:
        self.fac, self.N, self.nw = fac, Npc, nw
        self.n = fac.n
        steps = np.repeat(np.arange(Npc.shape[0]) // max(nw, 1), np.diff(Npc.indptr))
        self.last = np.full(self.n, -1, dtype=np.int64)
        np.maximum.at(self.last, Npc.indices, steps)
        self.slot = np.full(self.n, -1, dtype=np.int64)
        self.pool = np.zeros((1, self.n))
        self.free: list[int] = [0]
        self.solved = 0
        self.seconds = 0.0

    def touched(self, n0: int, n1: int) -> np.ndarray:
        """DOFs (factor order, sorted) of the wheel rows of steps ``n0 .. n1``."""
        a, b = self.N.indptr[n0 * self.nw], self.N.indptr[(n1 + 1) * self.nw]
        return np.unique(self.N.indices[a:b]).astype(np.int64)

    def _rows(self, m: int) -> np.ndarray:
        """``m`` free rows of the pool (growing it by doubling when needed)."""
        if len(self.free) < m:
            old = self.pool.shape[0]
            size = max(2 * old, old + m - len(self.free))
            pool = np.zeros((size, self.n))
            pool[:old] = self.pool
            self.pool = pool
            self.free.extend(range(old, size))
        rows, self.free = self.free[:m], self.free[m:]
        return np.asarray(rows, dtype=np.int64)

    def block(self, dofs: np.ndarray, n1: int) -> tuple[np.ndarray, np.ndarray]:
        """``(Z, Zmap)`` for the rows up to step ``n1``: ``Z[Zmap[k]] = Khat^-1 e_k`` for
        every ``k`` in ``dofs``; then drops the columns no row after ``n1`` touches."""
        new = dofs[self.slot[dofs] < 0]
        if new.size:
            t0 = time.perf_counter()
            rows = self._rows(new.size)
            self.pool[rows] = self.fac.columns(new)
            self.slot[new] = rows
            self.solved += int(new.size)
            self.seconds += time.perf_counter() - t0
        zmap = self.slot.copy()
        kept = np.flatnonzero(self.slot >= 0)
        done = kept[self.last[kept] <= n1]
        self.free.extend(self.slot[done].tolist())
        self.slot[done] = -1
        return self.pool, zmap


def _static_solver(a: sp.spmatrix, kind: str, name: str) -> Any:
    """``b -> a^-1 b`` (``a`` = M or K, original DOF order), factorised once: SuperLU with
    its default ordering next to a band factor of ``Khat`` (as before the sparse kinds
    existed, so the band path's results are unchanged), else the sparse factor of the
    same kind (cached)."""
    if kind == "band":
        return spla.splu(sp.csc_matrix(a)).solve
    return factorise(a, kind, name).solve_original


def _initial_state(br: Any, wh: _Wheels, N: sp.csr_matrix, fac: Factor,
                   loads: sp.csr_matrix | None) -> tuple[np.ndarray, ...]:
    """Static equilibrium of the vehicles on the road at ``t = 0`` on an unloaded deck:
    ``(u, v, a, q, qd, qdd, P, contact)``, bridge vectors in the factor's order."""
    nb, nv = br.n_dof, wh.W.shape[1]
    q = np.zeros(nv)
    ktw = np.where(wh.is_force, 0.0, wh.kt)
    if nv:
        ks = wh.VK + wh.W.T @ (ktw[:, None] * wh.W)
        q = np.linalg.solve(ks, wh.W.T @ (ktw * wh.road[0]) + wh.FV[0])
    P = np.where(wh.is_force, wh.P0, np.maximum(
        0.0, wh.P0 + ktw * (wh.road[0] - wh.W @ q) + wh.ct * wh.road_rate[0]))
    contact = wh.is_force | (P > 0)
    qdd = (np.linalg.solve(wh.VM, wh.W.T @ (P - wh.P0) - wh.VK @ q + wh.FV[0]) if nv
           else np.zeros(0))
    f0 = -(N[:wh.P0.size].T @ P)
    if loads is not None:
        f0 = f0 + loads[0].toarray().ravel()
    a = (_static_solver(br.M, fac.kind, "the bridge mass matrix M")(
        np.asarray(f0, dtype=float)) if np.any(f0) else np.zeros(nb))
    return (np.zeros(nb), np.zeros(nb), np.ascontiguousarray(a[fac.perm]), q, np.zeros(nv),
            qdd, P, contact)


def _vehicle_operators(wh: _Wheels, beta: float, gamma: float, alpha: float,
                       dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The inverse vehicle effective matrix and ``H = Kv*^-1 W^T`` (nv, nw)."""
    nv, nw = wh.W.shape[1], wh.W.shape[0]
    if not nv:
        return np.zeros((0, 0)), np.zeros((0, nw))
    vkhat = (wh.VM / (beta * dt**2) + (1 + alpha) * gamma / (beta * dt) * wh.VC
             + (1 + alpha) * wh.VK)
    vkinv = np.linalg.inv(vkhat)
    return vkinv, np.ascontiguousarray(vkinv @ wh.W.T)


def _run_steps(kern: Any, fac: Factor, dk: Any, rows: Any, veh: Any, prm: Any, st: Any,
               infl: Any, out: Any, n0: int, n1: int) -> int:
    """:func:`~vbi_backends.backends._solver_kernel.run` for a factor held outside numba
    (a sparse solver): the same stages (``begin``, ``predict``, ``correct``), with the
    block solve of each step from Python. Returns the steps skipped at rest."""
    ws = kern.workspace(st.u.shape[0], st.u.shape[1], st.q.shape[1], st.P.shape[1])
    if n0 == 0:
        kern.begin(rows, veh, prm, st, out)
    n_quiet = 0
    for n in range(n0, n1):
        quiet = kern.predict(dk, rows, veh, prm, st, out, n, ws)
        if quiet:
            n_quiet += 1
        else:
            fac.solve(ws[3])
        kern.correct(rows, veh, prm, st, infl, out, n, quiet, ws)
    return n_quiet


def _time_loop(kern: Any, fac: Factor, dk: Any, rows: Any, veh: Any, prm: Any, st: Any,
               out: Any, infl: _InfluenceBlocks, rc: np.ndarray, nsteps: int,
               whole: bool) -> int:
    """Run the kernel over every step with the influence columns of the whole run, or per
    block of :data:`_CHUNK_STEPS` steps (the DOFs touched by the rows of steps
    ``n0 + 1 .. n1``). Returns the steps skipped at rest."""
    chunk = max(nsteps, 1) if whole else _CHUNK_STEPS
    quiet = 0
    for n0 in range(0, nsteps, chunk):
        n1 = min(n0 + chunk, nsteps)
        Z, zmap = infl.block(infl.touched(n0 + 1, n1), n1)
        ki = kern.Influence(Z, zmap, rc)
        if fac.kind == "band":
            if n0 == 0:
                prepare_run(kern, dk, rows, veh, prm, st, ki, out)
            quiet += int(kern.run(dk, rows, veh, prm, st, ki, out, n0, n1))
        else:
            quiet += _run_steps(kern, fac, dk, rows, veh, prm, st, ki, out, n0, n1)
    return quiet


def _quasi_static(br: Any, rows: _DeckRows, P0: np.ndarray, nt: int,
                  loads: sp.csr_matrix | None, solver: str) -> tuple[np.ndarray, np.ndarray]:
    """The quasi-static reference (module docstring): deflection (nt, n_out) and moment
    (nt, n_mom) under the static wheel loads (and the known deck loads)."""
    nw = P0.size
    out = []
    solve_k = None
    for rows_out in (rows.Nout, rows.Nmom):
        if rows_out.shape[0] == 0:
            out.append(np.zeros((nt, 0)))
            continue
        solve_k = solve_k or _static_solver(br.K, solver, "the bridge stiffness matrix K")
        g = solve_k(np.asarray(rows_out.T.toarray(), dtype=float))
        s = -np.einsum("twk,w->tk", np.asarray(rows.N @ g).reshape(nt, nw, -1), P0)
        if loads is not None:
            s += np.asarray(loads @ g)
        out.append(s)
    return out[0], out[1]


def _check_options(alpha: float, contact_stiffness: float | None, store_dofs: Any,
                   influence_cache: Any, solver: Any) -> None:
    check_hht_alpha("alpha (HHT)", alpha)
    if contact_stiffness is not None and not (contact_stiffness > 0):
        raise ValueError(f"contact_stiffness must be > 0 (N/m) or None; got "
                         f"{contact_stiffness!r}")
    if influence_cache not in (True, False, "auto"):
        raise ValueError(f"influence_cache must be True, False or 'auto'; got "
                         f"{influence_cache!r}")
    if store_dofs not in (True, False, "auto"):
        raise ValueError(f"store_dofs must be True, False or 'auto'; got {store_dofs!r}")
    check_solver(solver)


def solve_coupled(scenario: Scenario, vehicles: Sequence[Vehicle], *, alpha: float = 0.0,
                  contact_stiffness: float | None = None, store_dofs: bool | str = "auto",
                  max_iter: int = 50, influence_cache: bool | str = "auto",
                  solver: str | Sequence[str] = "auto") -> SimulationOutput:
    """Integrate the coupled system of ``scenario`` with the given (reduced) vehicles.

    Parameters
    ----------
    scenario : Scenario
        Bridge, passes (their vehicles are replaced by ``vehicles``), road, bumps, dt;
        optionally a method ``deck_loads(t)`` (module docstring).
    vehicles : sequence of Vehicle
        One per pass, the models to simulate (e.g. ``p.vehicle.planar()``).
    alpha : float
        HHT-alpha parameter in ``[-1/3, 0]``; 0 = Newmark average acceleration.
    contact_stiffness : float, optional
        Penalty contact stiffness in series with each tyre, N/m (module docstring).
    store_dofs : bool or "auto"
        Keep every bridge DOF at every step ("auto": when ``nt * n_dof <= 2e6``).
    max_iter : int
        Maximum active-set iterations per step.
    influence_cache : bool or "auto"
        Solve the influence columns ``Khat^-1 e_k`` of every DOF a wheel row touches
        during the run at once (``n_touched * n_dof`` doubles; "auto": when that is
        <= 2.5e7); otherwise lazily per block of 32 steps, for the DOFs touched in it
        (a column is kept until the last step that touches its DOF; memory: the
        columns of the DOFs between the first and the last axle). Each column is solved
        once either way; the results are the same to round-off.
    solver : str or sequence of str
        The factorisation of the bridge effective matrix (:mod:`~vbi_backends.backends.
        factors`): ``"auto"`` (default: the band on small decks, then PARDISO when the
        extra ``pardiso`` is installed, else SuperLU on large decks), ``"band"``, ``"superlu"``,
        ``"pardiso"``, or names in order of preference. The results agree to round-off.

    Returns
    -------
    SimulationOutput
        Every :class:`~vbi_backends.result.Result` field, plus metadata
        (``dt``, ``dt_max``, ``n_steps``, ``bandwidth``, ``solver``, ``factor_nnz``,
        ``timings``, ``active_set_iterations_max``, ``steps_at_rest``,
        ``influence_columns``).
    """
    return solve_coupled_batch([scenario], vehicles, alpha=alpha,
                               contact_stiffness=contact_stiffness, store_dofs=store_dofs,
                               max_iter=max_iter, influence_cache=influence_cache,
                               solver=solver)[0]


def solve_coupled_batch(scenarios: Sequence[Scenario], vehicles: Sequence[Vehicle], *,
                        alpha: float = 0.0, contact_stiffness: float | None = None,
                        store_dofs: bool | str = "auto", max_iter: int = 50,
                        influence_cache: bool | str = "auto",
                        solver: str | Sequence[str] = "auto") -> list[SimulationOutput]:
    """:func:`solve_coupled` for crossings that differ only in their road, advanced together.

    The scenarios must share the bridge (the same object), the passes (vehicles, speeds,
    lanes, starts), ``dt``, the duration, the output points and the deck loads; their
    roads (and bumps) may differ. One factorisation, one set of influence columns and
    one quasi-static reference serve every crossing; per step, one back-substitution
    for the block of right-hand sides (the factor is read once for all of them); each
    crossing keeps its own contact active set and lift-off. The results equal
    one-at-a-time runs to round-off.

    Parameters
    ----------
    scenarios : sequence of Scenario
        ``k >= 1`` crossings of one study cell (same bridge, vehicle, speed), different
        roads.
    vehicles : sequence of Vehicle
        One per pass (shared by every scenario).
    alpha, contact_stiffness, store_dofs, max_iter, influence_cache, solver
        As :func:`solve_coupled`.

    Returns
    -------
    list of SimulationOutput
        One per scenario, in order (the ``timings`` metadata are those of the batch).

    Raises
    ------
    ValueError
        An empty batch, or scenarios that differ in more than their road (the first
        difference is named).
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    _check_options(alpha, contact_stiffness, store_dofs, influence_cache, solver)
    if len(scenarios) == 0:
        raise ValueError("scenarios must hold at least one scenario; got none")
    sc0 = scenarios[0]
    if len(vehicles) != len(sc0.passes):
        raise ValueError(f"need one vehicle per pass ({len(sc0.passes)}); got "
                         f"{len(vehicles)}")
    br = sc0.bridge
    dt, dt_max = sc0.time_step(vehicles)
    nsteps = math.ceil(sc0.duration / dt - 1e-9)
    t = np.arange(nsteps + 1) * dt
    kc = None if contact_stiffness is None else float(contact_stiffness)
    whs = [_wheels(sc0, vehicles, t, kc)]
    loads = _deck_loads(sc0, t, br.n_dof)
    for i, sc in enumerate(scenarios[1:], start=1):
        _check_same_cell(sc0, sc, i, vehicles, dt, t.size)
        whs.append(_wheels(sc, vehicles, t, kc))
        _check_same_wheels(whs[0], whs[-1], i)
        _check_same_loads(loads, _deck_loads(sc, t, br.n_dof), i)
    rows = _deck_rows(sc0, whs[0])
    timings["setup"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    corr = _static_correction(br, rows, whs[0], alpha, dt)
    if corr.r_w is not None:
        timings["static_correction"] = time.perf_counter() - t1

    t1 = time.perf_counter()
    beta, gamma = (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha
    fac = factorise(_effective_matrix(br, dt, alpha), solver)
    timings["factorise"] = time.perf_counter() - t1

    outs = _run(br, whs, rows, loads, corr, fac, t, dict(
        beta=beta, gamma=gamma, alpha=float(alpha), dt=float(dt), max_iter=int(max_iter),
        store_dofs=store_dofs, influence_cache=influence_cache), timings)
    for out in outs:
        out["metadata"].update(dt=dt, dt_max=dt_max, n_steps=nsteps, alpha=alpha,
                               contact_stiffness=contact_stiffness, batch_size=len(outs))
    return outs


def _check_same_cell(sc0: Scenario, sc: Scenario, i: int, vehicles: Sequence[Vehicle],
                     dt: float, nt: int) -> None:
    """``ValueError`` unless ``sc`` (``scenarios[i]``) shares ``sc0``'s bridge, passes,
    time grid and outputs."""
    diffs = []
    if sc.bridge is not sc0.bridge:
        diffs.append("bridge (must be the same object)")
    if len(sc.passes) != len(sc0.passes):
        diffs.append("number of passes")
    elif not all(_same_vehicle(p.vehicle, p0.vehicle)
                 for p, p0 in zip(sc.passes, sc0.passes)):
        diffs.append("vehicles")
    if sc.time_step(vehicles)[0] != dt or math.ceil(sc.duration / dt - 1e-9) + 1 != nt:
        diffs.append("time step or duration")
    if list(sc.output_points) != list(sc0.output_points):
        diffs.append("output_points")
    if sc.gravity != sc0.gravity:
        diffs.append("gravity")
    if diffs:
        raise ValueError(f"scenarios[{i}] differs from scenarios[0] in its {diffs[0]}: a "
                         "batch shares everything but the road")


_VEHICLE_ARRAYS = ("M", "C", "K", "W", "wheel_x", "wheel_y", "kt", "ct", "gravity_load",
                   "patch_length", "patch_width")


def _same_vehicle(a: Vehicle, b: Vehicle) -> bool:
    """Whether two vehicles are the same model (the same object, or equal matrices,
    wheels, tyres and road positions): a batch simulates ``scenarios[0]``'s."""
    if a is b:
        return True
    if a.dof_names != b.dof_names or a.wheel_road_y != b.wheel_road_y:
        return False
    for name in _VEHICLE_ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        if (x is None) != (y is None) or (x is not None and not np.array_equal(x, y)):
            return False
    return True


def _check_same_wheels(a: _Wheels, b: _Wheels, i: int) -> None:
    for name in ("x", "y", "kt", "ct", "P0", "is_force", "W", "VM", "VC", "VK", "FV"):
        if not np.array_equal(getattr(a, name), getattr(b, name)):
            raise ValueError(f"scenarios[{i}] differs from scenarios[0] in its wheels "
                             f"({name}): a batch shares everything but the road")


def _check_same_loads(a: sp.csr_matrix | None, b: sp.csr_matrix | None, i: int) -> None:
    same = (a is None and b is None) or (
        a is not None and b is not None and (a != b).nnz == 0)
    if not same:
        raise ValueError(f"scenarios[{i}] differs from scenarios[0] in its deck loads: a "
                         "batch shares everything but the road")


def _kernel_inputs(kern: Any, br: Any, whs: list[_Wheels], rows: _DeckRows,
                   loads: sp.csr_matrix | None, fac: Factor, o: dict[str, Any],
                   use_rc: bool, store: bool) -> tuple[Any, ...]:
    """The kernel's namedtuples: deck, rows, vehicles (roads stacked), params, state."""
    nt = whs[0].road.shape[0]
    wh = whs[0]
    vkinv, H = _vehicle_operators(wh, o["beta"], o["gamma"], o["alpha"], o["dt"])
    Dl = loads if loads is not None else sp.csr_matrix((nt, br.n_dof))
    arrays = fac.kernel_csr((br.M, br.C, br.K), (rows.N, rows.Nout, rows.Nmom, Dl))
    dk = kern.Deck(fac.LT, *arrays[:9])
    krows = kern.Rows(*arrays[9:])
    veh = kern.Vehicles(wh.VM, wh.VC, wh.VK, vkinv, np.ascontiguousarray(wh.W), H, wh.kt,
                        wh.ct, wh.P0, wh.is_force, np.stack([w.road for w in whs]),
                        np.stack([w.road_rate for w in whs]), wh.FV)
    prm = kern.Params(o["beta"], o["gamma"], o["alpha"], o["dt"], o["max_iter"],
                      bool(_SKIP_AT_REST), use_rc, store)
    init = [_initial_state(br, w, rows.N, fac, loads) for w in whs]
    u, v, a, q, qd, qdd, P, contact = (np.stack(z) for z in zip(*init))
    st = kern.State(u, v, a, q, qd, qdd, P, contact, P.copy(), np.zeros(1, dtype=bool))
    return dk, krows, veh, prm, st


def _run(br: Any, whs: list[_Wheels], rows: _DeckRows, loads: sp.csr_matrix | None,
         corr: _Correction, fac: Factor, t: np.ndarray, o: dict[str, Any],
         timings: dict[str, float]) -> list[SimulationOutput]:
    """Initial states, time loop and quasi-static reference of :func:`solve_coupled_batch`."""
    kern = _kernel()
    ns, nt, nb = len(whs), t.size, br.n_dof
    nw, nv = whs[0].P0.size, whs[0].W.shape[1]
    nsteps = nt - 1
    store = (o["store_dofs"] is True) or (o["store_dofs"] == "auto"
                                          and nt * nb <= _STORE_LIMIT)
    dk, krows, veh, prm, st = _kernel_inputs(kern, br, whs, rows, loads, fac, o,
                                             corr.r_w is not None, store)
    res = kern.Outputs(np.zeros((ns, nt, rows.ox.size)), np.zeros((ns, nt, rows.mx.size)),
                       np.zeros((ns, nt, nw)), np.zeros((ns, nt, nw), dtype=bool),
                       np.zeros((ns, nt, nv)), np.zeros((ns, nt, nv)),
                       np.zeros((ns, nt if store else 1, nb)),
                       np.zeros((ns, max(nsteps, 1)), dtype=np.int64))
    infl = _InfluenceBlocks(fac, fac.permute_columns(rows.N).tocsr(), nw)
    whole = (o["influence_cache"] is True) or (
        o["influence_cache"] == "auto" and infl.touched(0, nsteps).size * nb <= _CACHE_LIMIT)
    t2 = time.perf_counter()
    n_quiet = _time_loop(kern, fac, dk, krows, veh, prm, st, res, infl, corr.r_contact,
                         nsteps, whole)
    timings["time_loop"] = time.perf_counter() - t2 - infl.seconds
    timings["influence_columns"] = infl.seconds
    if int(res.n_iter.max(initial=0)) >= o["max_iter"]:
        raise RuntimeError(f"the contact active set did not converge in {o['max_iter']} "
                           "iterations within a step; reduce dt")
    t3 = time.perf_counter()
    static_disp, static_mom = _quasi_static(br, rows, whs[0].P0, nt, loads, fac.kind)
    if corr.r_w is not None:
        res.disp[:] -= np.einsum("tow,stw->sto", corr.r_disp, res.P)
        static_disp -= np.einsum("tow,w->to", corr.r_disp, whs[0].P0)
        if rows.mx.size:
            res.mom[:] -= np.einsum("tow,stw->sto", corr.r_mom, res.P)
            static_mom -= np.einsum("tow,w->to", corr.r_mom, whs[0].P0)
    timings["quasi_static"] = time.perf_counter() - t3
    meta = {"bandwidth": fac.bandwidth, "n_bridge_dofs": nb, "solver": fac.kind,
            "factor_nnz": fac.nnz,
            "influence_cache": bool(whole), "influence_columns": int(infl.solved),
            "steps_at_rest": n_quiet, "timings": timings}
    return [_sample_output(whs[s], rows, t, res, s, static_disp, static_mom,
                           res.hist[s][:, fac.inv] if store else None, meta)
            for s in range(ns)]


def _sample_output(wh: _Wheels, rows: _DeckRows, t: np.ndarray, res: Any, s: int,
                   static_disp: np.ndarray, static_mom: np.ndarray,
                   dof_hist: np.ndarray | None, meta: dict[str, Any]) -> SimulationOutput:
    """The :class:`SimulationOutput` of sample ``s`` of a batch."""
    has_m = rows.mx.size > 0
    return SimulationOutput(
        t=t, wheel_x=wh.x, wheel_y=wh.y, on_deck=rows.on_deck, contact_force=res.P[s],
        in_contact=res.contact[s], static_wheel_load=wh.P0, wheel_pass=wh.wpass,
        vehicle_dofs=wh.dof_names, vehicle_displacement=res.q[s],
        vehicle_acceleration=res.qdd[s], comfort_dofs=wh.comfort,
        output_x=rows.ox, output_y=rows.oy, displacement=res.disp[s],
        static_displacement=static_disp.copy(), moment_x=rows.mx,
        moment=res.mom[s] if has_m else None,
        static_moment=static_mom.copy() if has_m else None, dof_history=dof_hist,
        tyre_wheel=wh.tyre_wheel, tyre_share=wh.tyre_share,
        metadata={**meta, "timings": dict(meta["timings"]),
                  "active_set_iterations_max": int(res.n_iter[s].max(initial=0))})
