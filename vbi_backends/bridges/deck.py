"""Deck bridges: plate slabs and girder decks on structured rectangular meshes.

:func:`slab` builds a Reissner-Mindlin plate deck (MITC4, 3 DOFs per node);
:func:`girder_deck` a flat-shell deck (MITC4 + membrane, 6 DOFs per node)
acting compositely with frame girders hung below it on rigid offsets, with
optional diaphragms at the supports. Both return a :class:`DeckBridge`, a
:class:`~vbi_backends.bridges.base.Bridge` whose deck surface is the plate
mid-surface: ``deck_interpolation(x, y)`` uses the bilinear element shape
functions of ``w``, so the same rows give the deck displacement under a wheel
and distribute the wheel force consistently.

Mesh: nodes on a tensor grid ``x_nodes`` x ``y_nodes`` (``x`` from 0 to the
total length, support stations on grid lines; ``y`` from ``-width/2`` to
``width/2``), node ``k = j * nx_nodes + i``. Element assembly is vectorised
(stacked element matrices, one COO -> CSR conversion).

Bending moment (:meth:`DeckBridge.moment_interpolation`): the TOTAL
longitudinal sagging moment carried by the cross-section at ``x`` about the
deck mid-surface, ``M(x) = -int m_xx dy - sum_g My_g + sum_g e_g N_g`` (plate
moment resultants integrated over the width, plus each girder's own bending
moment and its axial force times its depth ``e_g`` below the deck). It is
evaluated at the centre of every element column (where the bilinear
elements' curvature is most accurate); at a point ``x`` of column ``k`` it is
the straight line through the centre of ``k`` and of the neighbouring column
on the side AWAY from the nearest node (averaged over both sides exactly at a
node). This reconstruction is second order where the moment is smooth and
exact for a moment diagram that is linear on each side of a node, so the
peaks over supports and under nodal point loads are not blunted.

Girder decks also give girder-level outputs (:meth:`DeckBridge.girder_points`,
:meth:`DeckBridge.girder_moment_interpolation`, :meth:`DeckBridge.bearing_reaction_rows`,
:meth:`DeckBridge.bearing_direct_load`; used by :meth:`vbi_backends.Result.girder_moment`
and :meth:`vbi_backends.Result.bearing_reactions`). The moment of girder ``g`` is the
part of ``M(x)`` carried by its tributary strip (the deck between the midlines to the
neighbouring girders, out to the deck edge for the outer girders), about the same
axis: ``M_g(x) = -int_strip m_xx dy - My_g + e_g N_g``. The strips partition the
width, so the girder moments add up to ``M(x)`` exactly; the plate resultants are
assigned to a strip per Gauss point of each element.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from roadsurf.checks import check_in, check_positive, is_number

from ..resources import check_deck
from .base import Bridge, check_damping_ratio, rayleigh_coefficients
from .frame import FrameSection, frame3d, frame_section_rows
from .plate import DRILLING_MODELS, MITC4, _plane_stress, flat_shell

__all__ = ["DeckBridge", "girder_deck", "slab"]


@dataclass(eq=False)
class DeckBridge(Bridge):
    """A plate or shell deck on a structured mesh (see the module docstring).

    Extra attributes (beyond :class:`~vbi_backends.bridges.base.Bridge`)
    ---------------------------------------------------------------------
    x_nodes, y_nodes : ndarray
        Grid lines of the mesh, m.
    dofs_per_node : int
        3 (plate: ``w, theta_x, theta_y``) or 6 (shell: ``u, v, w, theta_x,
        theta_y, theta_z``).
    free_index : ndarray of int, shape (n_nodes * dofs_per_node,)
        Free-DOF number of every mesh DOF, -1 for constrained ones.
    spans : tuple of float
        Span lengths, m; the supports are at their cumulative stations.
    rayleigh : (float, float)
        Rayleigh coefficients ``(a0, a1)`` of ``C = a0 M + a1 K`` (zeros: undamped).
    material : dict
        The generator's material and section data (``E``, ``nu``, ``thickness``,
        ``density``, ``mass``; girder data for girder decks).
    girder_y : ndarray, shape (n_girders,)
        Lateral positions of the girders, m (empty for a slab).
    girder_moment_rows : csr_matrix, shape (n_girders * n_columns, n_dof), or None
        Moment of each girder's strip at the element-column centres (row
        ``g * n_columns + k``), N m; see the module docstring.
    bearing_xy : ndarray, shape (n_bearings, 2)
        Bearing positions ``(x, y)``, m, support by support (girder decks).
    bearing_stiffness_rows, bearing_mass_rows : csr_matrix, shape (n_bearings, n_dof)
        Rigid bearings: the rows of the full K and M at each bearing's constrained
        ``w`` over the free DOFs; elastic bearings: ``-k_b`` on the bearing's ``w``
        (reaction ``-k_b w_b``, upward on the deck) and no mass.
    bearing_nodes : ndarray of int, shape (n_bearings,)
        Mesh node of each bearing.
    bearing_rigid : bool
        Whether the bearings are rigid (constrained ``w``).
    tie : csr_matrix, shape (n_nodes * dofs_per_node, n_dof), or None
        Mesh DOFs from free DOFs, ``u_mesh = tie @ u``, when some constrained DOFs are
        tied to free ones (the longitudinal restraint of a girder deck's bearings at
        bearing level, :func:`girder_deck` ``bearing_offset``); None: a constrained DOF
        is zero.
    bearing_depth : float
        Depth of the bearings' longitudinal restraint below the deck mid-surface, m
        (girder decks; 0: at the mid-surface).
    """

    x_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    y_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dofs_per_node: int = 3
    free_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    spans: tuple = ()
    moment_centres: np.ndarray = field(default_factory=lambda: np.zeros(0))
    moment_rows: sp.csr_matrix | None = None
    equivalent_EI: float = math.nan
    mass_per_length: float = math.nan
    rayleigh: tuple[float, float] = (0.0, 0.0)
    material: dict = field(default_factory=dict)
    dimension: int = 2
    girder_y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    girder_moment_rows: sp.csr_matrix | None = None
    bearing_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    bearing_stiffness_rows: sp.csr_matrix | None = None
    bearing_mass_rows: sp.csr_matrix | None = None
    bearing_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    bearing_rigid: bool = True
    tie: sp.csr_matrix | None = None
    bearing_depth: float = 0.0

    @property
    def w_position(self) -> int:
        """Position of ``w`` among a node's DOFs."""
        return 0 if self.dofs_per_node == 3 else 2

    @property
    def support_stations(self) -> np.ndarray:
        """Support stations ``x`` (m), shape (n_spans + 1,)."""
        return self.x_start + np.concatenate([[0.0], np.cumsum(self.spans)])

    @property
    def midspans(self) -> np.ndarray:
        """Midspan stations ``x`` (m), shape (n_spans,)."""
        st = self.support_stations
        return 0.5 * (st[:-1] + st[1:])

    def default_output_points(self) -> list[tuple[float, float]]:
        """Deck points recorded by default by the backends: every midspan on the
        centre line ``y = 0``."""
        return [(float(x), 0.0) for x in self.midspans]

    def mesh_dof(self, node: np.ndarray, local: int) -> np.ndarray:
        """Free-DOF numbers (``-1`` if constrained) of DOF ``local`` at mesh nodes."""
        return self.free_index[np.asarray(node) * self.dofs_per_node + local]

    def locate(self, x: np.ndarray, y: np.ndarray):
        """Element column/row and natural coordinates of deck points.

        Returns ``(i, j, r, s, inside)``: element indices along x and y (clipped
        to the mesh), natural coordinates in [-1, 1] and whether the point is on
        the deck (within 1e-9 m).
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.atleast_1d(np.asarray(y, dtype=float)), x.shape)
        xg, yg = self.x_nodes, self.y_nodes
        tol = 1e-9
        inside = ((x >= xg[0] - tol) & (x <= xg[-1] + tol) & (y >= yg[0] - tol)
                  & (y <= yg[-1] + tol) & np.isfinite(x) & np.isfinite(y))
        i = np.clip(np.searchsorted(xg, x, side="right") - 1, 0, xg.size - 2)
        j = np.clip(np.searchsorted(yg, y, side="right") - 1, 0, yg.size - 2)
        r = np.clip(2 * (x - xg[i]) / (xg[i + 1] - xg[i]) - 1, -1, 1)
        s = np.clip(2 * (y - yg[j]) / (yg[j + 1] - yg[j]) - 1, -1, 1)
        return i, j, r, s, inside

    def _corner_weights(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corner nodes (m, 4), counter-clockwise, of the element under each point and
        their bilinear weights (m, 4) (zero rows for points off the deck)."""
        from .plate import shape_functions

        i, j, r, s, inside = self.locate(x, y)
        nxn = self.x_nodes.size
        corners = np.stack([j * nxn + i, j * nxn + i + 1, (j + 1) * nxn + i + 1,
                            (j + 1) * nxn + i], axis=1)
        n, _, _ = shape_functions(r, s)
        return corners, n * inside[:, None]

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse rows (m, n_dof) of the vertical deck displacement at ``(x, y)``.

        Bilinear shape functions of ``w`` on the element containing each point
        (the MITC4 / shell displacement field). Points off the deck give zero
        rows; constrained DOFs are dropped (their displacement is zero).

        Parameters
        ----------
        x, y : ndarray, shape (m,)
            Deck points, m (``y`` broadcast against ``x``).
        """
        corners, n = self._corner_weights(x, y)
        m = corners.shape[0]
        cols = self.mesh_dof(corners, self.w_position)
        keep = (cols >= 0) & (n != 0)
        rows = np.broadcast_to(np.arange(m)[:, None], cols.shape)
        return sp.csr_matrix((n[keep], (rows[keep], cols[keep])), shape=(m, self.n_dof))

    def moment_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Sparse rows (m, n_dof) of the total sagging moment (N m) at sections ``x``.

        See the module docstring for the definition. Linear interpolation between
        the element-column centres ``moment_centres``, one-sided towards the
        nearest node so that kinks of the moment diagram at nodes (supports,
        nodal point loads) are reproduced.
        """
        return (self._column_interpolation(x) @ self.moment_rows).tocsr()

    def _column_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Sparse (m, n_columns) weights of the element-column centres that give a
        moment at sections ``x`` (see :meth:`moment_interpolation`)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        c = self.moment_centres
        if np.any((x < self.x_start - 1e-9) | (x > self.x_end + 1e-9) | ~np.isfinite(x)):
            raise ValueError(f"x must lie on the deck [{self.x_start}, {self.x_end}] m; "
                             f"got {x[(x < self.x_start) | (x > self.x_end)][:3]}")
        xg = self.x_nodes
        nc = c.size
        k = np.clip(np.searchsorted(xg, x, side="right") - 1, 0, nc - 1)
        xi = (x - xg[k]) / (xg[k + 1] - xg[k])

        def one_sided(k, left_half):
            # line through the column centre k and its neighbour away from the nearest node
            other = np.where(left_half, k + 1, k - 1)
            other = np.where(other > nc - 1, k - 1, other)
            other = np.where(other < 0, k + 1, other)
            w_other = (x - c[k]) / (c[other] - c[k])
            return k, other, 1 - w_other, w_other

        ka, oa, wa, woa = one_sided(k, xi < 0.5)
        # exactly on an interior node: average the two one-sided reconstructions
        on_node = (np.abs(xi) < 1e-9) & (k > 0)
        kb = np.where(on_node, k - 1, k)
        kb, ob, wb, wob = one_sided(kb, np.zeros_like(on_node))
        h = np.where(on_node, 0.5, 1.0)
        hb = np.where(on_node, 0.5, 0.0)
        m = x.size
        r = np.arange(m)
        interp = sp.csr_matrix((np.concatenate([h * wa, h * woa, hb * wb, hb * wob]),
                                (np.tile(r, 4), np.concatenate([ka, oa, kb, ob]))),
                               shape=(m, nc))
        return interp

    # ---- girder-level outputs (girder decks) ---------------------------------------------
    def _require_girders(self) -> None:
        if self.girder_moment_rows is None or self.girder_y.size == 0:
            raise ValueError(f"{self.name!r} has no girders (girder-level outputs need a "
                             "girder_deck, e.g. vbi.bridges.girder_bridge())")

    def girder_points(self, x: float) -> list[tuple[float, float]]:
        """Deck points ``(x, y_g)`` above every girder at section ``x`` (m), e.g. for
        ``Scenario(output_points=...)`` so that girder deflections (dynamic and
        quasi-static) are recorded by the backends."""
        self._require_girders()
        return [(float(x), float(y)) for y in self.girder_y]

    def girder_moment_interpolation(self, x: float) -> sp.csr_matrix:
        """Sparse rows (n_girders, n_dof) of each girder's sagging moment (N m) at
        section ``x`` (m): the tributary-strip split of :meth:`moment_interpolation`
        (module docstring); the rows add up to it exactly."""
        self._require_girders()
        w = self._column_interpolation(np.atleast_1d(float(x)))          # (1, nc)
        nc, ng = self.moment_centres.size, self.girder_y.size
        blocks = [w @ self.girder_moment_rows[g * nc:(g + 1) * nc] for g in range(ng)]
        return sp.vstack(blocks).tocsr()

    def bearing_reaction_rows(self) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        """Rows ``(K_b, C_b, M_b)``, each (n_bearings, n_dof), of the bearing reactions.

        The vertical reaction of bearing ``b`` (N, upward on the deck = compression in
        the bearing) is ``R_b = K_b u + C_b v + M_b a + (direct share of the wheel
        loads, :meth:`bearing_direct_load`)``: the equation of the constrained ``w``
        solved for its reaction (rigid bearings), or the spring force ``-k_b w_b``
        (elastic bearings). ``C_b = a0 M_b + a1 K_b`` with the deck's Rayleigh
        coefficients :attr:`rayleigh`.
        """
        if self.bearing_stiffness_rows is None:
            raise ValueError(f"{self.name!r} has no bearing data (bearing reactions need a "
                             "girder_deck, e.g. vbi.bridges.girder_bridge())")
        a0, a1 = self.rayleigh
        kb, mb = self.bearing_stiffness_rows, self.bearing_mass_rows
        return kb, (a0 * mb + a1 * kb).tocsr(), mb

    def bearing_direct_load(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse (m, n_bearings): the share of a unit vertical load at each deck point
        ``(x, y)`` that goes straight into a rigid bearing (the bilinear weight of a
        bearing node that is a corner of the loaded element; these weights are left
        out of :meth:`deck_interpolation` because the DOF is constrained). Zero for
        elastic bearings and for points off the deck."""
        if self.bearing_stiffness_rows is None:
            raise ValueError(f"{self.name!r} has no bearing data")
        corners, n = self._corner_weights(x, y)
        m, nb = corners.shape[0], self.bearing_nodes.size
        if not self.bearing_rigid:
            return sp.csr_matrix((m, nb))
        lookup = np.full(self.x_nodes.size * self.y_nodes.size, -1)
        lookup[self.bearing_nodes] = np.arange(nb)
        b = lookup[corners]
        keep = (b >= 0) & (n != 0)
        rows = np.broadcast_to(np.arange(m)[:, None], b.shape)
        return sp.csr_matrix((n[keep], (rows[keep], b[keep])), shape=(m, nb))

    def equivalent_beam_properties(self) -> tuple[float, float]:
        """Equivalent beam ``(EI, mass_per_length)`` (N m^2, kg/m) of the deck.

        Plate: ``EI = E t^3 W / 12`` (a beam-like strip with free edges; for
        ``nu = 0`` identical to ``D W``). Girder deck: the transformed composite
        section (deck membrane + girders) about its neutral axis, plus the own
        bending stiffness of the deck plate.
        """
        return self.equivalent_EI, self.mass_per_length

    def equivalent_beam(self, n_elements: int | None = None) -> Bridge:
        """The equivalent Euler-Bernoulli beam: same spans, the EI and mass per
        length of :meth:`equivalent_beam_properties`, the same Rayleigh
        coefficients ``(a0, a1)`` (so equal frequencies get equal damping).

        Parameters
        ----------
        n_elements : int, optional
            Beam elements (default: the deck's element count along ``x``, >= 20).
        """
        from .beam import beam
        ne = n_elements if n_elements is not None else max(self.x_nodes.size - 1, 20)
        a0, a1 = self.rayleigh
        return beam(spans=list(self.spans), EI=self.equivalent_EI,
                    mass_per_length=self.mass_per_length, n_elements=ne,
                    damping={"a0": a0, "a1": a1})

    def longitudinal_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix | None:
        """Sparse rows (m, n_dof) of the longitudinal displacement of the deck SURFACE.

        Shell decks (``dofs_per_node = 6``, :func:`girder_deck`): a point at height
        ``h = thickness / 2`` above the mid-surface moves by ``u + h theta_y``
        (small rotations, ``theta_y`` right-handed about ``+y``), with the bilinear
        shape functions of the element under ``(x, y)``. The transposed rows are the
        consistent nodal loads of a horizontal force in ``+x`` at the surface: ``F``
        on ``u`` and the moment ``F h`` on ``theta_y``, so the force also bends the
        deck and (through the offsets) the girders. Points off the deck give zero rows;
        constrained DOFs are dropped.

        Plate decks (``dofs_per_node = 3``, :func:`slab`) have no in-plane DOFs:
        ``None`` (they carry no longitudinal load).

        Parameters
        ----------
        x, y : ndarray, shape (m,)
            Deck points, m (``y`` broadcast against ``x``).
        """
        if self.dofs_per_node != 6:
            return None
        h = 0.5 * float(self.material["thickness"])
        corners, n = self._corner_weights(x, y)
        m = corners.shape[0]
        cols = np.concatenate([6 * corners + 0, 6 * corners + 4], axis=1)     # mesh DOFs
        vals = np.concatenate([n, h * n], axis=1)
        rows = np.broadcast_to(np.arange(m)[:, None], cols.shape)
        return self.free_rows(rows, cols, vals, m)

    def free_rows(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, m: int
                  ) -> sp.csr_matrix:
        """Sparse rows (m, n_dof) over the free DOFs from entries on MESH DOFs ``cols``:
        entries on constrained DOFs are dropped, those on tied DOFs (:attr:`tie`) go to
        the free DOFs they follow."""
        rows, cols, vals = (np.ravel(a) for a in np.broadcast_arrays(rows, cols, vals))
        if self.tie is None:
            fc = self.free_index[cols]
            keep = (fc >= 0) & (vals != 0)
            return sp.csr_matrix((vals[keep], (rows[keep], fc[keep])), shape=(m, self.n_dof))
        full = sp.csr_matrix((vals, (rows, cols)), shape=(m, self.tie.shape[0]))
        out = (full @ self.tie).tocsr()
        out.eliminate_zeros()
        return out


# ---------------------------------------------------------------------------------------------
# assembly helpers
def _assemble(edofs: np.ndarray, mats: np.ndarray, n: int) -> sp.csr_matrix:
    """COO -> CSR assembly of stacked element matrices ``mats`` (ne, d, d) at DOFs
    ``edofs`` (ne, d) into an (n, n) matrix."""
    d = edofs.shape[1]
    rows = np.repeat(edofs, d, axis=1).ravel()
    cols = np.tile(edofs, (1, d)).ravel()
    return sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def _grid_x(spans: Sequence[float], nx: int) -> tuple[np.ndarray, list[int]]:
    total = float(sum(spans))
    per = [max(1, round(nx * s / total)) for s in spans]
    xs = [np.array([0.0])]
    x0 = 0.0
    for s, k in zip(spans, per):
        xs.append(x0 + np.linspace(0, s, k + 1)[1:])
        x0 += s
    return np.concatenate(xs), per


def _check_spans(spans) -> tuple[float, ...]:
    if np.isscalar(spans):
        spans = [spans]
    out = tuple(check_positive("spans", s) for s in spans)
    if not out:
        raise ValueError("spans must contain at least one span length (m); got []")
    return out


def _check_nu(nu: Any) -> float:
    """Poisson's ratio as a float in the open interval (-1, 0.5) (``ValueError`` otherwise,
    also for a string or a bool)."""
    if not is_number(nu) or not -1.0 < float(nu) < 0.5:
        raise ValueError(f"nu must be a number in (-1, 0.5); got {nu!r}")
    return float(nu)


def _check_mesh(mesh) -> tuple[int, int]:
    try:
        nx, ny = (int(v) for v in mesh)
    except (TypeError, ValueError):
        raise ValueError(f"mesh must be a pair of integers (nx, ny); got {mesh!r}") from None
    if nx < 2 or ny < 1 or (nx, ny) != tuple(mesh):
        raise ValueError(f"mesh must be integers nx >= 2, ny >= 1; got {mesh!r}")
    return nx, ny


def _quads(nxn: int, nyn: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(nxn - 1), np.arange(nyn - 1))
    i, j = i.ravel(), j.ravel()
    return np.stack([j * nxn + i, j * nxn + i + 1, (j + 1) * nxn + i + 1, (j + 1) * nxn + i],
                    axis=1)


def _finish(K, M, fixed, ndof_full, spring_diag=None):
    """Reduce to free DOFs: returns K, M and the free index map."""
    if spring_diag is not None:
        K = (K + sp.diags(spring_diag)).tocsr()
    free_mask = np.ones(ndof_full, bool)
    free_mask[np.asarray(fixed, int)] = False
    free_index = np.full(ndof_full, -1, int)
    free_index[free_mask] = np.arange(int(free_mask.sum()))
    f = np.flatnonzero(free_mask)
    Kf = K[f][:, f].tocsr()
    Mf = M[f][:, f].tocsr()
    Kf = ((Kf + Kf.T) * 0.5).tocsr()
    Mf = ((Mf + Mf.T) * 0.5).tocsr()
    Kf.eliminate_zeros()
    Mf.eliminate_zeros()
    return Kf, Mf, free_index


def _bearing_rows(K: sp.csr_matrix, M: sp.csr_matrix, dofs: np.ndarray, free_index: np.ndarray,
                  spring: float | None) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Bearing reaction rows over the free DOFs (see
    :meth:`DeckBridge.bearing_reaction_rows`): the full-matrix rows of the constrained
    DOFs ``dofs`` (rigid, ``spring`` None), or ``-spring`` on the free bearing DOF (the
    spring pushes the deck up when the bearing node moves down)."""
    free = np.flatnonzero(free_index >= 0)
    n = free.size
    if spring is None:
        return K.tocsr()[dofs][:, free].tocsr(), M.tocsr()[dofs][:, free].tocsr()
    cols = free_index[dofs]
    kb = sp.csr_matrix((np.full(dofs.size, -spring), (np.arange(dofs.size), cols)),
                       shape=(dofs.size, n))
    return kb, sp.csr_matrix((dofs.size, n))


def _tributary(y: np.ndarray) -> np.ndarray:
    h = np.diff(y)
    t = np.zeros_like(y)
    t[:-1] += h / 2
    t[1:] += h / 2
    return t


def _apply_damping(br: DeckBridge, damping: float, damping_modes: tuple[int, int]) -> None:
    zeta = check_damping_ratio("damping", damping)
    if zeta > 0:
        f, _ = br.eigen(max(damping_modes))
        a0, a1 = rayleigh_coefficients(f[damping_modes[0] - 1], f[damping_modes[1] - 1], zeta)
        br.C = (a0 * br.M + a1 * br.K).tocsr()
        br.rayleigh = (a0, a1)


# ---------------------------------------------------------------------------------------------
def slab(length: float, width: float, thickness: float, *, E: float = 3.5e10, nu: float = 0.2,
         density: float = 2500.0, spans: Sequence[float] | None = None,
         mesh: tuple[int, int] = (20, 4), supports: str = "lines",
         bearing_stiffness: float | None = None, mass: str = "consistent",
         damping: float = 0.0, damping_modes: tuple[int, int] = (1, 2),
         name: str | None = None) -> DeckBridge:
    """Reissner-Mindlin (MITC4) plate deck on line supports.

    Parameters
    ----------
    length : float
        Total deck length, m (the sum of ``spans``).
    width : float
        Deck width, m; the deck spans ``y`` in ``[-width/2, width/2]``.
    thickness : float
        Plate thickness, m.
    E, nu, density : float
        Young's modulus (Pa), Poisson's ratio, density (kg/m^3).
    spans : sequence of float, optional
        Span lengths, m (default one span ``[length]``); supports at their
        cumulative stations, which are mesh lines.
    mesh : (int, int)
        Number of elements ``(nx, ny)`` along ``x`` (shared between spans in
        proportion to their lengths, at least one per span) and ``y``.
    supports : {"lines", "edges"}
        ``"lines"``: simply supported on full-width lines at the support
        stations (``w = 0`` and, for rigid supports, ``theta_x = 0`` along the
        line, the "hard" simple support), lateral edges free (a bridge slab).
        ``"edges"``: all four edges hard simply supported (Navier's plate;
        single span only).
    bearing_stiffness : float, optional
        Elastic line supports: vertical stiffness per metre of support line,
        N/m per m, lumped to the nodes by tributary width. Default rigid.
    mass : {"consistent", "lumped"}
        Mass matrix type.
    damping : float
        Rayleigh damping ratio at the modes ``damping_modes`` (1-based);
        0 gives ``C = 0``.
    name : str, optional

    Returns
    -------
    DeckBridge
        ``dofs_per_node = 3``; ``x`` from 0 to ``length``.
    """
    length = check_positive("length", length)
    width = check_positive("width", width)
    t = check_positive("thickness", thickness)
    E = check_positive("E", E)
    density = check_positive("density", density)
    nu = _check_nu(nu)
    spans_t = _check_spans([length] if spans is None else spans)
    if abs(sum(spans_t) - length) > 1e-9 * length:
        raise ValueError(f"spans must add up to length = {length} m; got sum {sum(spans_t)} m")
    nx, ny = _check_mesh(mesh)
    check_deck("slab", (nx, ny), 3)
    check_in("supports", supports, ("lines", "edges"))
    check_in("mass", mass, ("consistent", "lumped"))
    if supports == "edges" and len(spans_t) > 1:
        raise ValueError(f"supports='edges' needs a single span; got spans={list(spans_t)}")
    xg, _ = _grid_x(spans_t, nx)
    yg = np.linspace(-width / 2, width / 2, ny + 1)
    nxn, nyn = xg.size, yg.size
    X, Y = np.meshgrid(xg, yg)
    xy_nodes = np.stack([X.ravel(), Y.ravel()], axis=1)
    quads = _quads(nxn, nyn)
    xy = xy_nodes[quads]
    ke = MITC4.stiffness(xy, E, nu, t)
    me = MITC4.mass(xy, density, t, lumped=(mass == "lumped"))
    edofs = (3 * quads[:, :, None] + np.arange(3)).reshape(-1, 12)
    nfull = 3 * nxn * nyn
    K = _assemble(edofs, ke, nfull)
    M = _assemble(edofs, me, nfull)

    stations = np.concatenate([[0.0], np.cumsum(spans_t)])
    ist = np.array([int(np.argmin(np.abs(xg - s))) for s in stations])
    jj = np.arange(nyn)
    line_nodes = (jj[:, None] * nxn + ist[None, :]).ravel()
    fixed: list[np.ndarray] = []
    springs = None
    if bearing_stiffness is None:
        fixed += [3 * line_nodes, 3 * line_nodes + 1]
    else:
        kb = check_positive("bearing_stiffness", bearing_stiffness)
        springs = np.zeros(nfull)
        trib = np.repeat(_tributary(yg), ist.size)
        springs[3 * line_nodes] = kb * trib
    if supports == "edges":
        edge = np.concatenate([np.arange(nxn), (nyn - 1) * nxn + np.arange(nxn)])
        fixed += [3 * edge, 3 * edge + 2]
    fixed_all = np.unique(np.concatenate(fixed)) if fixed else np.zeros(0, int)
    Kf, Mf, free_index = _finish(K, M, fixed_all, nfull, springs)

    # moment rows at element-column centres: -int m_xx dy
    db0 = _plane_stress(E, nu)[0] * t**3 / 12
    ncol = nxn - 1
    centres = 0.5 * (xg[:-1] + xg[1:])
    parts = list(_plate_moment_entries(xy, db0, free_index, edofs, ncol))
    mom = sp.csr_matrix((np.concatenate([p[2] for p in parts]),
                         (np.concatenate([p[0] for p in parts]),
                          np.concatenate([p[1] for p in parts]))),
                        shape=(ncol, Kf.shape[0]))
    br = DeckBridge(M=Mf, K=Kf, C=sp.csr_matrix(Kf.shape), x_start=0.0, x_end=float(length),
                    y_min=-width / 2, y_max=width / 2,
                    name=name or f"MITC4 slab {list(spans_t)} m x {width} m, t = {t} m",
                    x_nodes=xg, y_nodes=yg, dofs_per_node=3, free_index=free_index,
                    spans=spans_t, moment_centres=centres, moment_rows=mom,
                    equivalent_EI=E * t**3 * width / 12, mass_per_length=density * t * width,
                    material=dict(E=E, nu=nu, thickness=t, density=density, mass=mass))
    _apply_damping(br, damping, damping_modes)
    return br


# ---------------------------------------------------------------------------------------------
def girder_deck(spans: Sequence[float], width: float, *, n_girders: int,
                girder: FrameSection, deck_thickness: float, girder_offset: float,
                E: float = 3.5e10, nu: float = 0.2, density: float = 2500.0,
                mesh: tuple[int, int] = (24, 8),
                diaphragm: FrameSection | None = None, bearing_stiffness: float | None = None,
                mass: str = "consistent", damping: float = 0.0,
                damping_modes: tuple[int, int] = (1, 2), name: str | None = None,
                drilling: str = "hughes-brezzi", rotary_inertia: bool = True,
                bearing_offset: float | None = None) -> DeckBridge:
    """Flat-shell deck on frame girders (composite through rigid offsets).

    Parameters
    ----------
    spans : sequence of float
        Span lengths, m (continuous over interior supports).
    width : float
        Deck width, m (``y`` in ``[-width/2, width/2]``).
    n_girders : int
        Number of longitudinal girders, equally spaced at ``s = width /
        n_girders`` with ``s/2`` edge cantilevers; each sits on a bearing at
        every support station.
    girder : FrameSection
        Girder section and material.
    deck_thickness : float
        Deck plate thickness, m.
    girder_offset : float
        Depth of the girder centroid below the deck mid-surface, m (rigid
        offsets; 0 for a non-composite model).
    E, nu, density : float
        Deck material: Young's modulus (Pa), Poisson's ratio, density (kg/m^3).
    mesh : (int, int)
        Shell elements along ``x`` and ``y``; the nearest lateral grid line is
        moved onto every girder (``ny >= 2 n_girders``).
    diaphragm : FrameSection, optional
        Transverse diaphragm beams over the supports (same offset as the
        girders), spanning between the outer girders.
    bearing_stiffness : float, optional
        Vertical stiffness of each bearing, N/m (default rigid). Horizontally,
        the bearings of the first support line are fixed longitudinally and
        the one nearest the centre line of every support laterally
        (statically determinate in plan).
    bearing_offset : float, optional
        Height of the bearings (their longitudinal restraint) below the girder
        centroid, m: the restraint acts at ``girder_offset + bearing_offset`` below the
        deck mid-surface, on the rigid vertical through the bearing node (``u -
        d theta_y = 0``), so a braking force at the deck surface has the lever arm
        ``thickness / 2 + girder_offset + bearing_offset`` to the restraint, as on a
        real bridge whose bearings sit under the girders. Default None: the restraint
        at the deck mid-surface (lever ``thickness / 2``, the smallest braking effect on
        the reactions and moments). The girder's centroid-to-soffit distance puts it at
        the girder soffit (:func:`~vbi_backends.bridges.presets.girder_bridge` does).
    mass, damping, damping_modes, name
        As in :func:`slab`.
    drilling : {"hughes-brezzi", "hughes-brezzi-2x2", "stabiliser"}
        Drilling formulation of the shells
        (:func:`~vbi_backends.bridges.plate.drilling_stiffness`). The default ties
        ``theta_z`` (hence the girders' rotation in plan) to the deck's in-plane
        rotation without locking; ``"hughes-brezzi-2x2"`` reproduces OpenSees'
        ``ShellMITC4``.
    rotary_inertia : bool
        Keep the rotary inertia of the shells and the torsional inertia of the
        frames (default). False keeps translational masses only (the offsets still
        give the girder mass its lever arm), as in codes whose shells and beams
        carry no rotational mass (OpenSees); for code-to-code comparisons.

    Returns
    -------
    DeckBridge
        ``dofs_per_node = 6``.
    """
    spans_t, nx, ny = _check_girder_inputs(
        spans, width, n_girders=n_girders, girder=girder, deck_thickness=deck_thickness,
        girder_offset=girder_offset, E=E, nu=nu, density=density, mesh=mesh, mass=mass,
        drilling=drilling)
    if bearing_offset is not None:
        check_positive("bearing_offset", bearing_offset, allow_zero=True)
    width, t = float(width), float(deck_thickness)
    e = float(girder_offset)
    lumped, rot = mass == "lumped", bool(rotary_inertia)
    xg, yg, y_gird, jg = _girder_grid(spans_t, width, n_girders, nx, ny)
    nxn, nyn = xg.size, yg.size
    X, Y = np.meshgrid(xg, yg)
    nodes = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    quads = _quads(nxn, nyn)
    xy = nodes[quads][..., :2]
    ke, me = flat_shell(xy, E, nu, t, density, lumped, drilling, rot)
    edofs = (6 * quads[:, :, None] + np.arange(6)).reshape(-1, 24)
    nfull = 6 * nxn * nyn
    K = _assemble(edofs, ke, nfull)
    M = _assemble(edofs, me, nfull)
    off = np.array([0.0, 0.0, -e])
    gi = (jg[:, None] * nxn + np.arange(nxn - 1)[None, :]).ravel()   # girder element starts
    K, M = _add_frames(K, M, nodes, gi, gi + 1, girder, off, lumped, rot)
    ist = np.array([int(np.argmin(np.abs(xg - s)))
                    for s in np.concatenate([[0.0], np.cumsum(spans_t)])])
    if diaphragm is not None and n_girders > 1:
        di = (np.arange(jg[0], jg[-1])[None, :] * nxn + ist[:, None]).ravel()
        K, M = _add_frames(K, M, nodes, di, di + nxn, diaphragm, off, lumped, rot)
    bearings = jg[None, :] * nxn + ist[:, None]            # (n_supports, n_girders)
    depth = 0.0 if bearing_offset is None else e + float(bearing_offset)
    Kf, Mf, free_index, tie, bearing_rows = _girder_bearings(K, M, bearings, y_gird,
                                                             bearing_stiffness, depth)
    centres = 0.5 * (xg[:-1] + xg[1:])
    db0 = _plane_stress(E, nu)[0] * t**3 / 12
    mom, gmom = _girder_moment_rows(xy, quads, db0, free_index, y_gird=y_gird, nodes=nodes,
                                    gi=gi, girder=girder, off=off, n_free=Kf.shape[0], tie=tie)
    ei, mpl = _composite_beam(E, t, width, density, girder, n_girders, e)
    br = DeckBridge(M=Mf, K=Kf, C=sp.csr_matrix(Kf.shape), x_start=0.0, x_end=float(sum(spans_t)),
                    y_min=-width / 2, y_max=width / 2,
                    name=name or (f"girder deck {list(spans_t)} m, {n_girders} girders, "
                                  f"width {width} m"),
                    x_nodes=xg, y_nodes=yg, dofs_per_node=6, free_index=free_index,
                    spans=spans_t, moment_centres=centres, moment_rows=mom,
                    equivalent_EI=ei, mass_per_length=mpl,
                    material=dict(E=E, nu=nu, thickness=t, density=density, mass=mass,
                                  girder=girder, girder_offset=e, diaphragm=diaphragm,
                                  drilling=drilling, rotary_inertia=rot))
    br.girder_y = y_gird
    br.girder_moment_rows = gmom
    br.bearing_xy = np.stack([xg[ist].repeat(n_girders), np.tile(y_gird, ist.size)], axis=1)
    br.bearing_nodes = bearings.ravel()
    br.bearing_stiffness_rows, br.bearing_mass_rows = bearing_rows
    br.bearing_rigid = bearing_stiffness is None
    br.tie, br.bearing_depth = tie, depth
    _apply_damping(br, damping, damping_modes)
    return br


# ---------------------------------------------------------------------------------------------
# girder_deck stages
def _check_girder_inputs(spans, width, *, n_girders, girder, deck_thickness, girder_offset, E,
                         nu, density, mesh, mass, drilling) -> tuple[tuple[float, ...], int, int]:
    """Validate :func:`girder_deck`'s inputs; returns the spans and the mesh ``(nx, ny)``."""
    spans_t = _check_spans(spans)
    check_positive("width", width)
    if not (isinstance(n_girders, (int, np.integer)) and n_girders >= 1):
        raise ValueError(f"n_girders must be an integer >= 1; got {n_girders!r}")
    if not isinstance(girder, FrameSection):
        raise ValueError(f"girder must be a FrameSection; got {type(girder).__name__}")
    check_positive("deck_thickness", deck_thickness)
    check_positive("girder_offset", girder_offset, allow_zero=True)
    check_positive("E", E)
    check_positive("density", density)
    _check_nu(nu)
    nx, ny = _check_mesh(mesh)
    check_deck("girder_deck", (nx, ny), 6)
    if ny < 2 * n_girders:
        raise ValueError(f"mesh ny must be >= 2 * n_girders = {2 * n_girders}; got {ny}")
    check_in("mass", mass, ("consistent", "lumped"))
    check_in("drilling", drilling, DRILLING_MODELS)
    return spans_t, nx, ny


def _girder_grid(spans_t: tuple[float, ...], width: float, n_girders: int, nx: int, ny: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mesh lines with a lateral line moved onto every girder.

    Returns ``x_nodes`` (nx_nodes,), ``y_nodes`` (ny + 1,), the girders' ``y``
    (n_girders,) and their lateral grid-line indices (n_girders,); m.
    """
    xg, _ = _grid_x(spans_t, nx)
    yg = np.linspace(-width / 2, width / 2, ny + 1)
    sg = width / n_girders
    y_gird = -width / 2 + sg / 2 + sg * np.arange(n_girders)
    jg = np.array([int(np.argmin(np.abs(yg - yv))) for yv in y_gird])
    if np.unique(jg).size != n_girders or (np.any(jg == 0) and n_girders > 1):
        raise ValueError(f"mesh ny = {ny} too coarse to place {n_girders} girders")
    yg[jg] = y_gird
    return xg, yg, y_gird, jg


def _frame_dofs(ni: np.ndarray, nj: np.ndarray) -> np.ndarray:
    """DOFs (ne, 12) of two-node frame elements from node ``ni`` to ``nj`` (6 DOFs each)."""
    return np.concatenate([6 * ni[:, None] + np.arange(6), 6 * nj[:, None] + np.arange(6)],
                          axis=1)


def _add_frames(K: sp.csr_matrix, M: sp.csr_matrix, nodes: np.ndarray, ni: np.ndarray,
                nj: np.ndarray, section: FrameSection, off: np.ndarray, lumped: bool,
                rot: bool) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``K, M`` plus frame elements ``ni -> nj`` hung on the rigid offset ``off`` (m)."""
    kf, mf = frame3d(nodes[ni], nodes[nj], section, off, off, lumped=lumped,
                     rotary_inertia=rot)
    fd = _frame_dofs(ni, nj)
    n = K.shape[0]
    return K + _assemble(fd, kf, n), M + _assemble(fd, mf, n)


def _girder_bearings(K: sp.csr_matrix, M: sp.csr_matrix, bearings: np.ndarray,
                     y_gird: np.ndarray, bearing_stiffness: float | None, depth: float):
    """Supports of a girder deck: the first support line fixed longitudinally at the
    depth ``depth`` (m) below the deck mid-surface, the bearing nearest the centre line
    of every support laterally, ``w`` rigid or on springs.

    The longitudinal restraint at depth ``d`` is ``u - d theta_y = 0`` at the bearing
    node (the point ``d`` below it on the rigid vertical through the node, the girder's
    offset line): ``u`` is tied to ``d theta_y`` (``d = 0``: ``u = 0``).

    Returns the free-DOF ``K``, ``M``, the free index map, the tie matrix (None for
    ``d = 0``) and the bearing reaction rows (:func:`_bearing_rows`).
    """
    nfull = K.shape[0]
    centre = int(np.argmin(np.abs(y_gird)))
    fixed = [6 * bearings[0] + 0, 6 * bearings[:, centre] + 1]
    w_dofs = 6 * bearings.ravel() + 2
    springs = kb = None
    if bearing_stiffness is None:
        fixed.append(w_dofs)
    else:
        kb = check_positive("bearing_stiffness", bearing_stiffness)
        springs = np.zeros(nfull)
        springs[w_dofs] = kb
    Kf, Mf, free_index = _finish(K, M, np.unique(np.concatenate(fixed)), nfull, springs)
    if depth == 0:
        return Kf, Mf, free_index, None, _bearing_rows(K, M, w_dofs, free_index, kb)
    tie = _tie_matrix(free_index, 6 * bearings[0] + 0, 6 * bearings[0] + 4, depth)
    if springs is not None:
        K = (K + sp.diags(springs)).tocsr()
    Kf, Mf = (_symmetric(tie.T @ A @ tie) for A in (K, M))
    if kb is None:      # rigid: the reaction rows of the constrained w over the free DOFs
        rows = (K.tocsr()[w_dofs] @ tie).tocsr(), (M.tocsr()[w_dofs] @ tie).tocsr()
    else:
        rows = _bearing_rows(K, M, w_dofs, free_index, kb)
    return Kf, Mf, free_index, tie, rows


def _tie_matrix(free_index: np.ndarray, slaves: np.ndarray, masters: np.ndarray,
                coef: float) -> sp.csr_matrix:
    """``T`` (n_mesh_dofs, n_free): ``u_mesh = T u``, the identity on the free DOFs and
    ``u_slave = coef * u_master`` for the tied DOFs (constrained in ``free_index``)."""
    free = np.flatnonzero(free_index >= 0)
    rows = np.concatenate([free, slaves])
    cols = np.concatenate([free_index[free], free_index[masters]])
    vals = np.concatenate([np.ones(free.size), np.full(slaves.size, float(coef))])
    return sp.csr_matrix((vals, (rows, cols)), shape=(free_index.size, free.size))


def _symmetric(a: sp.spmatrix) -> sp.csr_matrix:
    a = ((a + a.T) * 0.5).tocsr()
    a.eliminate_zeros()
    return a


def _plate_moment_entries(xy: np.ndarray, db0: float, free_index: np.ndarray,
                          pdofs: np.ndarray, ncol: int):
    """COO entries of ``-int m_xx dy`` per element column, one set per Gauss line.

    Yields, for each of the two Gauss points ``eta = -/+ 1/sqrt(3)`` across the
    elements: ``(rows, cols, vals, y_gauss, keep)``: column index, free DOF and
    weight of every kept entry, the Gauss points' ``y`` (ne,) and the mask of
    free DOFs (ne, 12). ``pdofs`` (ne, 12) are the plate DOFs ``w, theta_x, theta_y``.
    """
    ecol = np.tile(np.arange(ncol), xy.shape[0] // ncol)       # column of every element
    hy = xy[:, 3, 1] - xy[:, 0, 1]
    g = 1 / math.sqrt(3)
    for sg in (-g, g):
        bb, _ = MITC4.bending_B(xy, 0.0, sg)
        w = -np.einsum("a,eak->ek", db0, bb) * (hy / 2)[:, None]   # sagging contribution
        fc = free_index[pdofs]
        keep = fc >= 0
        y_gauss = 0.5 * (xy[:, 0, 1] + xy[:, 3, 1]) + sg * 0.5 * hy
        yield np.broadcast_to(ecol[:, None], fc.shape)[keep], fc[keep], w[keep], y_gauss, keep


def _girder_moment_rows(xy: np.ndarray, quads: np.ndarray, db0: float, free_index: np.ndarray,
                        *, y_gird: np.ndarray, nodes: np.ndarray, gi: np.ndarray,
                        girder: FrameSection, off: np.ndarray, n_free: int,
                        tie: sp.csr_matrix | None = None
                        ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Section moment rows at the element-column centres: the total ``M(x)`` (ncol, n_free)
    and each girder strip's ``M_g(x)`` (n_girders * ncol, n_free); module docstring."""
    n_girders = y_gird.size
    ncol = gi.size // n_girders
    pdofs = (6 * quads[:, :, None] + np.array([2, 3, 4])).reshape(-1, 12)
    r_l, c_l, v_l, g_l = [], [], [], []
    for rows, cols, vals, y_gauss, keep in _plate_moment_entries(xy, db0, free_index, pdofs,
                                                                 ncol):
        r_l.append(rows)
        c_l.append(cols)
        v_l.append(vals)
        strip = np.argmin(np.abs(y_gauss[:, None] - y_gird[None, :]), axis=1)
        g_l.append(np.broadcast_to(strip[:, None], keep.shape)[keep])
    e = -float(off[2])
    fr = frame_section_rows(nodes[gi], nodes[gi + 1], girder, 0.5, off, off)  # (ng*ncol,2,12)
    grow = -fr[:, 1] + e * fr[:, 0]
    fd = _frame_dofs(gi, gi + 1)
    if tie is not None:     # the frames' tied mesh DOFs -> free DOFs (rows of tie)
        grow, fd = _tied_entries(tie, grow, fd)
        fc = fd
    else:
        fc = free_index[fd]
    keep = fc >= 0
    r_l.append(np.broadcast_to(np.tile(np.arange(ncol), n_girders)[:, None], fc.shape)[keep])
    c_l.append(fc[keep])
    v_l.append(grow[keep])
    g_l.append(np.broadcast_to(np.repeat(np.arange(n_girders), ncol)[:, None], fc.shape)[keep])
    rows, cols, vals = np.concatenate(r_l), np.concatenate(c_l), np.concatenate(v_l)
    mom = sp.csr_matrix((vals, (rows, cols)), shape=(ncol, n_free))
    gmom = sp.csr_matrix((vals, (np.concatenate(g_l) * ncol + rows, cols)),
                         shape=(n_girders * ncol, n_free))
    return mom, gmom


def _tied_entries(tie: sp.csr_matrix, vals: np.ndarray, mesh_cols: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Entries ``vals`` (r, c) on mesh DOFs ``mesh_cols`` (r, c) as entries on free DOFs
    through ``tie`` (every mesh DOF has at most one free DOF in ``tie``, so the shape
    is kept: column -1 where a DOF is constrained and not tied)."""
    t = tie.tocsr()
    cnt = np.diff(t.indptr)
    if cnt.max(initial=0) > 1:
        raise ValueError("a tied mesh DOF follows more than one free DOF")
    col = np.full(t.shape[0], -1, dtype=np.int64)
    coef = np.zeros(t.shape[0])
    has = cnt == 1
    col[has] = t.indices[t.indptr[:-1][has]]
    coef[has] = t.data[t.indptr[:-1][has]]
    return vals * coef[mesh_cols], col[mesh_cols]


def _composite_beam(E: float, t: float, width: float, density: float, girder: FrameSection,
                    n_girders: int, e: float) -> tuple[float, float]:
    """Equivalent beam of a girder deck: ``EI`` (N m^2) of the transformed composite section
    about its neutral axis and the mass per length (kg/m; the diaphragms' mass is local to
    the supports and not part of the beam's m(x))."""
    ea_d, ea_g = E * t * width, girder.E * girder.area * n_girders
    zbar = (ea_g * (-e)) / (ea_d + ea_g)
    ei = (E * t**3 * width / 12 + ea_d * zbar**2 + n_girders * girder.E * girder.Iy
          + ea_g * (e + zbar) ** 2)
    mpl = density * t * width + n_girders * girder.density * girder.area
    return float(ei), float(mpl)
