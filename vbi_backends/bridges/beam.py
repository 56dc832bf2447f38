"""Euler-Bernoulli beam bridges: simply supported or continuous, with support springs.

Model
-----
Two-node Hermite (cubic) Euler-Bernoulli elements, DOFs per node: vertical
displacement ``w`` (m, positive up) and rotation ``theta = dw/dx`` (rad);
consistent mass matrices; sparse (CSR) global matrices on the free DOFs, nodes
numbered along x so the matrices are banded (half-bandwidth 3). Each span is
meshed with an even number of elements so every midspan is a node.

Supports (one per span end, ``n_spans + 1`` of them), each one of:
``"pinned"`` (vertical restraint, free rotation; the default: simply supported
/ continuous beam), ``"fixed"`` (vertical and rotational restraint), ``"free"``,
a number ``kv`` (vertical spring, N/m) or a pair ``(kv, kr)`` (vertical N/m and
rotational N m/rad springs; use ``math.inf`` for a rigid restraint).

Damping: ``0`` (none), a ratio ``zeta`` or a pair ``(zeta1, zeta2)`` for
Rayleigh damping ``C = a0 M + a1 K`` matching the ratios at modes 1 and 2, a
dict ``{"zeta": z or (z1, z2), "modes": (i, j)}`` for other target modes,
``{"a0": ..., "a1": ...}`` for given coefficients (1/s and s), or
``{"modal": z}`` for the same ratio ``z`` in EVERY mode,
``C = M Phi diag(2 z w) Phi^T M`` (a dense matrix: fine for beams, whose
matrices are small; the banded solver then uses the full band).

Deck interpolation: the Hermite shape functions (displacement exact at the
nodes for static point loads). Bending moment ``EI w''`` from the curvature of
the shape functions: linear in each element, so at a node the average of the
two adjacent element values is used (second-order accurate in the element
size, h); use enough elements (e.g. >= 20 per span) for accurate moments. The
deck runs from ``x_start = 0`` to ``x_end = sum(spans)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from roadsurf.checks import check_finite_array, check_int, check_positive

from .base import Bridge, check_damping_ratio, rayleigh_coefficients

__all__ = ["BeamBridge", "beam"]


@dataclass(eq=False)
class BeamBridge(Bridge):
    """A (multi-span) Euler-Bernoulli beam; build it with :func:`beam`.

    Extra attributes
    ----------------
    spans : ndarray, shape (n_spans,)
        Span lengths, m.
    x_nodes : ndarray, shape (n_nodes,)
        Node coordinates, m.
    EI_elements : ndarray, shape (n_elements,)
        Bending stiffness per element, N m^2.
    mass_elements : ndarray, shape (n_elements,)
        Mass per length per element, kg/m.
    dof_map : ndarray of int, shape (n_nodes, 2)
        Free-DOF index of (w, theta) of each node, -1 where restrained.
    supports_x : ndarray, shape (n_spans + 1,)
        Support positions, m.
    """

    spans: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    EI_elements: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mass_elements: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dof_map: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    supports_x: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def midspans(self) -> np.ndarray:
        """Midspan coordinates of each span, m, shape (n_spans,)."""
        return self.supports_x[:-1] + 0.5 * self.spans

    @property
    def n_elements(self) -> int:
        """Number of beam elements."""
        return len(self.x_nodes) - 1

    def _locate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xn = self.x_nodes
        e = np.clip(np.searchsorted(xn, x, side="right") - 1, 0, len(xn) - 2)
        h = xn[e + 1] - xn[e]
        xi = (x - xn[e]) / h
        return e, xi, h

    def _rows(self, x: np.ndarray, shape_fn) -> sp.csr_matrix:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        m = len(x)
        on = (x >= self.x_start - 1e-12) & (x <= self.x_end + 1e-12)
        e, xi, h = self._locate(np.clip(x, self.x_start, self.x_end))
        vals = shape_fn(xi, h, e)  # (m, 4)
        dofs = np.stack([self.dof_map[e, 0], self.dof_map[e, 1],
                         self.dof_map[e + 1, 0], self.dof_map[e + 1, 1]], axis=1)
        rows = np.repeat(np.arange(m), 4)
        keep = (dofs.ravel() >= 0) & np.repeat(on, 4)
        return sp.csr_matrix((vals.ravel()[keep], (rows[keep], dofs.ravel()[keep])),
                             shape=(m, self.n_dof))

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray | None = None) -> sp.csr_matrix:
        """Hermite interpolation rows of the vertical displacement at ``x`` (m);
        ``y`` is ignored (a beam has no width). Shape (m, n_dof); zero rows off the deck."""

        def fn(xi, h, e):
            return np.stack([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                             3 * xi**2 - 2 * xi**3, h * (-xi**2 + xi**3)], axis=1)

        return self._rows(x, fn)

    def slope_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Rows mapping the DOFs to the deck slope ``dw/dx`` at ``x`` (m), shape (m, n_dof)."""

        def fn(xi, h, e):
            return np.stack([(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2,
                             (6 * xi - 6 * xi**2) / h, -2 * xi + 3 * xi**2], axis=1)

        return self._rows(x, fn)

    def moment_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Rows mapping the DOFs to the bending moment ``EI w''`` (N m, sagging
        positive) at sections ``x`` (m), shape (m, n_dof). At a node the two
        adjacent elements are averaged (see the module docstring)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))

        def curv(ei):
            def fn(xi, h, e):
                return ei[:, None] * np.stack(
                    [(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2,
                     (-2 + 6 * xi) / h], axis=1)
            return fn

        xn = self.x_nodes
        idx = np.searchsorted(xn, x)
        idx_c = np.clip(idx, 0, len(xn) - 1)
        at_node = np.isclose(xn[idx_c], x, rtol=0, atol=1e-9 * max(1.0, self.length))
        ei_e = self.EI_elements
        # element to the right of each section (side="right"), averaged at inner nodes
        # with the element to the left
        out = self._rows(x, lambda xi, h, e: curv(ei_e[e])(xi, h, e))
        inner = at_node & (idx_c > 0) & (idx_c < len(xn) - 1)
        if np.any(inner):
            xl = x[inner] - 1e-9 * max(1.0, self.length)
            left = self._rows(xl, lambda xi, h, e: curv(ei_e[e])(np.ones_like(xi), h, e))
            right = self._rows(x[inner], lambda xi, h, e: curv(ei_e[e])(xi, h, e))
            avg = 0.5 * (left + right)
            out = out.tolil()
            out[np.flatnonzero(inner)] = avg
            out = out.tocsr()
        return out

    def equivalent_beam(self) -> BeamBridge:
        """A beam is its own equivalent beam."""
        return self


def _support_springs(s: Any, i: int) -> tuple[float, float]:
    if isinstance(s, str):
        table = {"pinned": (math.inf, 0.0), "roller": (math.inf, 0.0),
                 "fixed": (math.inf, math.inf), "free": (0.0, 0.0)}
        if s not in table:
            raise ValueError(f"supports[{i}] must be one of {sorted(table)}, a vertical spring "
                             f"stiffness kv (N/m) or a pair (kv, kr); got {s!r}")
        return table[s]
    if _is_number(s):
        return check_positive(f"supports[{i}] (vertical spring, N/m)", s, allow_inf=True), 0.0
    if isinstance(s, Sequence) and len(s) == 2:
        return (check_positive(f"supports[{i}][0] (kv, N/m)", s[0], allow_zero=True,
                               allow_inf=True),
                check_positive(f"supports[{i}][1] (kr, N m/rad)", s[1], allow_zero=True,
                               allow_inf=True))
    raise ValueError(f"supports[{i}] must be 'pinned', 'fixed', 'free', a spring kv (N/m) or "
                     f"a pair (kv, kr); got {s!r}")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)


def _support_list(supports: Any, ns: int) -> list[Any]:
    """The ``ns + 1`` support specs of ``supports``: one spec (a name, a number ``kv`` or
    a pair ``(kv, kr)`` of numbers) for every support, or a list of one spec per
    support. On one span a pair of numbers could be either: refused."""
    if isinstance(supports, str) or _is_number(supports):
        return [supports] * (ns + 1)
    if not isinstance(supports, Sequence):
        raise ValueError(f"supports must be 'pinned', 'fixed', 'free', a spring kv (N/m), a "
                         f"pair (kv, kr) or a list of {ns + 1} of them; got {supports!r}")
    sup = list(supports)
    pair = len(sup) == 2 and all(_is_number(v) for v in sup)
    if pair and ns == 1:
        kv, kr = sup
        raise ValueError(
            f"supports={supports!r} is ambiguous on one span: one (kv, kr) pair for both "
            f"ends, or a vertical spring at each end? Write [({kv!r}, {kr!r}), ({kv!r}, "
            f"{kr!r})] for the pair at both ends, or [({kv!r}, 0.0), ({kr!r}, 0.0)] for two "
            f"vertical springs (in a TOML file: [[kv, kr], [kv, kr]] or [[kv1, 0], [kv2, 0]])")
    if pair:
        return [tuple(sup)] * (ns + 1)
    if len(sup) != ns + 1:
        raise ValueError(f"supports must be one spec or {ns + 1} specs (one per span end); "
                         f"got {len(sup)}")
    return sup


def beam(spans: float | Sequence[float] = (25.0,), *, EI: float | Sequence[float] = 4.865e10,
         mass_per_length: float | Sequence[float] = 18358.0, n_elements: int = 50,
         supports: str | Sequence[Any] = "pinned",
         damping: float | tuple[float, float] | dict[str, Any] = 0.0,
         name: str | None = None) -> BeamBridge:
    """Euler-Bernoulli beam bridge (see the module docstring).

    Parameters
    ----------
    spans : float or sequence of float
        Span lengths, m, > 0 (several = continuous beam).
    EI : float or sequence of float
        Bending stiffness, N m^2, scalar or one per span.
    mass_per_length : float or sequence of float
        kg/m, scalar or one per span.
    n_elements : int
        Total number of elements (>= 2 per span), distributed over the spans in
        proportion to their lengths, rounded to an even number per span.
    supports : str, float, (float, float) or sequence
        One spec for every support, or a list of ``n_spans + 1`` specs:
        ``"pinned"`` | ``"fixed"`` | ``"free"`` | ``kv`` | ``(kv, kr)``. On one span a
        pair of numbers is ambiguous (one ``(kv, kr)`` for both ends, or ``kv`` at each
        end) and refused: write ``[(kv, kr), (kv, kr)]`` or ``[(kv1, 0), (kv2, 0)]``.
    damping : float, tuple or dict
        See the module docstring. ``0`` = undamped.
    name : str, optional

    Returns
    -------
    BeamBridge

    Examples
    --------
    >>> br = beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0, n_elements=50)
    >>> f, _ = br.eigen(1)   # pi/(2 L^2) sqrt(EI/m) = 4.12 Hz
    """
    L = np.atleast_1d(check_finite_array("spans", spans))
    if L.ndim != 1 or len(L) == 0:
        raise ValueError(f"spans must be a non-empty list of lengths (m); got {spans!r}")
    for i, v in enumerate(L):
        check_positive(f"spans[{i}]", v)
    ns = len(L)

    def per_span(name_: str, v: Any) -> np.ndarray:
        a = np.atleast_1d(check_finite_array(name_, v))
        if a.size == 1:
            a = np.full(ns, float(a[0]))
        if a.shape != (ns,):
            raise ValueError(f"{name_} must be a scalar or one value per span ({ns}); got {v!r}")
        for i, x in enumerate(a):
            check_positive(f"{name_}[{i}]", x)
        return a

    ei = per_span("EI", EI)
    mu = per_span("mass_per_length", mass_per_length)
    check_int("n_elements (>= 2 per span)", n_elements, minimum=2 * ns)
    ne_span = np.maximum(2, 2 * np.round(n_elements * L / L.sum() / 2)).astype(int)
    sup = _support_list(supports, ns)
    springs = [_support_springs(s, i) for i, s in enumerate(sup)]

    xs = np.concatenate([[0.0], np.cumsum(L)])
    xn = [0.0]
    ei_e, mu_e = [], []
    for i in range(ns):
        pts = np.linspace(xs[i], xs[i + 1], ne_span[i] + 1)[1:]
        xn.extend(pts.tolist())
        ei_e += [ei[i]] * ne_span[i]
        mu_e += [mu[i]] * ne_span[i]
    xn = np.array(xn)
    xn[np.cumsum(np.concatenate([[0], ne_span]))] = xs  # exact support coordinates
    ei_e = np.array(ei_e)
    mu_e = np.array(mu_e)
    nn = len(xn)
    ne = nn - 1
    support_nodes = np.cumsum(np.concatenate([[0], ne_span]))

    restrained = np.zeros((nn, 2), dtype=bool)
    spring_k = np.zeros((nn, 2))
    for node, (kv, kr) in zip(support_nodes, springs):
        for j, kk in enumerate((kv, kr)):
            if math.isinf(kk):
                restrained[node, j] = True
            else:
                spring_k[node, j] = kk
    dof_map = -np.ones((nn, 2), dtype=int)
    free = ~restrained.ravel()
    dof_map.ravel()[free] = np.arange(int(free.sum()))
    nf = int(free.sum())

    # element matrices, vectorised over elements
    h = np.diff(xn)
    ke = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    # scale: K_ij = EI/h^3 * ke_ij * h^(p_i + p_j), p = (0, 1, 0, 1)
    p = np.array([0, 1, 0, 1])
    hp = p[:, None] + p[None, :]
    me = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22],
                   [-13, -3, -22, 4]], float)
    Ke = (ei_e / h**3)[:, None, None] * ke[None] * h[:, None, None] ** hp[None]
    Me = (mu_e * h / 420.0)[:, None, None] * me[None] * h[:, None, None] ** hp[None]
    gd = np.stack([2 * np.arange(ne), 2 * np.arange(ne) + 1, 2 * np.arange(ne) + 2,
                   2 * np.arange(ne) + 3], axis=1)  # global (unreduced) dofs
    red = dof_map.ravel()[gd]  # (ne, 4)
    ii = np.repeat(red[:, :, None], 4, axis=2)
    jj = np.repeat(red[:, None, :], 4, axis=1)
    keep = (ii >= 0) & (jj >= 0)
    K = sp.coo_matrix((Ke[keep], (ii[keep], jj[keep])), shape=(nf, nf)).tocsr()
    M = sp.coo_matrix((Me[keep], (ii[keep], jj[keep])), shape=(nf, nf)).tocsr()
    ks = spring_k.ravel()[free]
    if np.any(ks > 0):
        K = (K + sp.diags(ks)).tocsr()
    br = BeamBridge(M=M, K=K, C=sp.csr_matrix((nf, nf)), x_start=0.0, x_end=float(xs[-1]),
                    name=name or f"beam {'+'.join(f'{v:g}' for v in L)} m", dimension=1,
                    spans=L, x_nodes=xn, EI_elements=ei_e, mass_elements=mu_e,
                    dof_map=dof_map, supports_x=xs)
    # stability: a mechanism gives a singular K
    try:
        import scipy.sparse.linalg as spla
        lu = spla.splu(K.tocsc())
        if not np.all(np.isfinite(lu.U.diagonal())) or np.min(np.abs(lu.U.diagonal())) < \
                1e-12 * np.max(np.abs(lu.U.diagonal())):
            raise RuntimeError
    except RuntimeError:
        raise ValueError(f"supports {sup!r} leave the beam unstable (a mechanism); add "
                         "restraints or support springs") from None
    _apply_damping(br, damping)
    return br


def _apply_damping(br: BeamBridge, damping: Any) -> None:
    if isinstance(damping, dict) and "modal" in damping:
        extra = set(damping) - {"modal"}
        if extra:
            raise ValueError(f"damping: unknown key(s) {sorted(extra)} with 'modal'")
        z = check_damping_ratio("damping modal ratio", damping["modal"])
        import scipy.linalg as sla

        lam, ph = sla.eigh(br.K.toarray(), br.M.toarray())
        w = np.sqrt(np.clip(lam, 0.0, None))
        mph = br.M @ ph
        br.C = sp.csr_matrix(mph @ np.diag(2 * z * w) @ mph.T)
        return
    if isinstance(damping, dict):
        if "a0" in damping or "a1" in damping:
            extra = set(damping) - {"a0", "a1"}
            if extra:
                raise ValueError(f"damping: unknown key(s) {sorted(extra)} with a0/a1")
            a0 = check_positive("damping a0", damping.get("a0", 0.0), allow_zero=True)
            a1 = check_positive("damping a1", damping.get("a1", 0.0), allow_zero=True)
            br.C = (a0 * br.M + a1 * br.K).tocsr()
            return
        extra = set(damping) - {"zeta", "modes"}
        if extra or "zeta" not in damping:
            raise ValueError(f"damping dict must have 'zeta' (and optional 'modes') or "
                             f"'a0'/'a1'; got keys {sorted(damping)}")
        z = damping["zeta"]
        modes = tuple(damping.get("modes", (1, 2)))
    else:
        z = damping
        modes = (1, 2)
    zz = (z, z) if np.isscalar(z) else tuple(z)
    if len(zz) != 2:
        raise ValueError(f"damping ratios must be one value or a pair; got {z!r}")
    z1 = check_damping_ratio("damping ratio", zz[0])
    z2 = check_damping_ratio("damping ratio", zz[1])
    if z1 == 0 and z2 == 0:
        return
    if len(modes) != 2 or modes[0] == modes[1] or min(modes) < 1:
        raise ValueError(f"damping modes must be two distinct 1-based indices; got {modes!r}")
    f, _ = br.eigen(max(modes))
    a0, a1 = rayleigh_coefficients(f[modes[0] - 1], f[modes[1] - 1], z1, z2)
    br.C = (a0 * br.M + a1 * br.K).tocsr()
