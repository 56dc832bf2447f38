"""Bring your own OpenSees bridge: :func:`from_opensees` reads a live ``openseespy`` model.

The model the user's script has built in the ``openseespy`` domain (3D, ``-ndm 3 -ndf 6``,
``z`` vertical and positive up, vehicles travelling in ``+x``) becomes an
:class:`OpenSeesBridge`: nodes, nodal masses, the elements of :data:`SUPPORTED_ELEMENTS`
(any other type is refused with its tag and type), ``fix`` supports (eliminated; they give
support reactions), ``rigidLink`` / ``equalDOF`` constraints and element Rayleigh damping
(``modalDamping`` and ``damping`` objects are not visible from Python: pass ``damping=``).

openseespy exports the assembled system only densely, so the element matrices are PROBED:
the nodes are coloured so that no element has two nodes of one colour, a unit displacement
(velocity, acceleration) is set on one DOF of all nodes of a colour, and
``eleDynamicalForce`` of every element around them returns one column of its ``K`` (``C``,
``M``); ``3 x 6 x n_colours`` probes in all, assembled sparse (no dense ``n x n`` array).
The same probes read the elements' responses (``localForce``, ``force``, shell
``stresses``), so element forces are exact linear maps of the DOF vector
(:meth:`OpenSeesBridge.element_force_rows`). The matrices are the LINEAR tangent at zero
displacement (a nonlinear material or a ``PDelta`` / ``Corotational`` transformation gives
its initial tangent, without warning; ``dispBeamColumn`` / ``forceBeamColumn`` are refused).
``check=True`` (default) compares the imported ``K`` with one static solution of OpenSees.
``deck`` selects the deck-surface nodes (a predicate ``(tag, x, y, z) -> bool``, node tags
or a ``range``); wheel loads are consistent nodal loads on their vertical DOFs.

What is read and refused, the deck surface, signs and the verification: docs/imports.md.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from .base import Bridge, matrix_digest, rayleigh_coefficients

__all__ = ["SUPPORTED_ELEMENTS", "OpenSeesBridge", "from_opensees", "from_opensees_script",
           "opensees_module"]

#: ``eleType`` names read by :func:`from_opensees`, with their kind and the response probed
#: for element forces (``None``: none by default).
SUPPORTED_ELEMENTS: dict[str, tuple[str, str | None]] = {
    "ShellMITC4": ("shell", None), "ShellDKGQ": ("shell", None),
    "ShellDKGT": ("shell", None), "ASDShellQ4": ("shell", None),
    "ShellMITC3": ("shell", None), "ASDShellT3": ("shell", None),
    "ElasticBeam3d": ("beam", "localForce"),
    "ElasticTimoshenkoBeam3d": ("beam", "localForce"),
    "ZeroLength": ("link", "force"), "TwoNodeLink": ("link", "localForce"),
    "Truss": ("truss", "axialForce"), "CorotTruss": ("truss", "axialForce"),
}
_NDF = 6


def opensees_module() -> Any:
    """The ``openseespy.opensees`` module, or ValueError saying how to install it."""
    try:
        import openseespy.opensees as ops
    except Exception as exc:    # the wheel raises RuntimeError when libblas/liblapack lack
        raise ValueError(f"from_opensees needs openseespy (pip install 'roadsurf-vbi"
                         f"[validation]'; Debian: apt-get install libblas3 liblapack3); "
                         f"import failed: {type(exc).__name__}: {exc}") from None
    return ops


@dataclass(eq=False)
class OpenSeesBridge(Bridge):
    """A bridge read from an OpenSees model (see the module docstring).

    Extra attributes
    ----------------
    node_tags : ndarray of int, shape (n_nodes,)
    node_xyz : ndarray, shape (n_nodes, 3)
        Node coordinates, m.
    dof_map : csr_matrix, shape (6 n_nodes, n_dof)
        ``T``: the nodal DOF vector (node after node, ``ux, uy, uz, rx, ry, rz``) is
        ``T @ u`` (fixed DOFs give zero rows, constrained DOFs their constraint).
    free_dofs : ndarray of int, shape (n_dof, 2)
        ``(node tag, dof 1..6)`` of every free DOF (the equation numbers are the rows).
    deck_nodes : ndarray of int, shape (n_deck,)
        Indices (into ``node_tags``) of the deck-surface nodes.
    cells : ndarray of int, shape (n_cells, 4)
        Deck cells (node indices, counter-clockwise; ``-1`` as the 4th node of a
        triangle); empty for a Delaunay or line surface.
    element_tags : ndarray of int
    element_types : tuple of str
    reaction_dofs : ndarray of int, shape (n_r, 2)
        ``(node tag, dof 1..6)`` of every fixed DOF that carries load.
    source : str
        What was read (script path or "live model").
    vertical_dof : int
        Position (0-based) of the vertical displacement among a node's DOFs (2: ``uz``).
    node_plan : ndarray, shape (n_nodes, 2)
        Plan coordinates ``(x, y)`` of the nodes in the bridge frame, m.
    """

    node_tags: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    node_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    dof_map: sp.csr_matrix | None = None
    free_dofs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), int))
    deck_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), int))
    element_tags: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    element_types: tuple = ()
    reaction_dofs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), int))
    source: str = "live model"
    dimension: int = 2
    vertical_dof: int = 2
    node_plan: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    _force_rows: dict = field(default_factory=dict, repr=False)
    _reaction: tuple | None = field(default=None, repr=False)
    _tri: Any = field(default=None, repr=False)
    _tree: Any = field(default=None, repr=False)

    # ---- deck surface -------------------------------------------------------------------
    def _w_rows(self, nodes: np.ndarray) -> sp.csr_matrix:
        """Rows (k, n_dof) of the vertical displacement of nodes (indices)."""
        return self.dof_map[_NDF * np.asarray(nodes, dtype=np.int64) + self.vertical_dof]

    def deck_weights(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Deck nodes (m, 4) (indices, -1 unused) and their interpolation weights (m, 4) at
        points ``(x, y)`` (m); zero weights off the deck."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.atleast_1d(np.asarray(y, dtype=float)), x.shape)
        if self.cells.shape[0]:
            return _cell_weights(self.node_plan, self.cells, self._tree, x, y)
        if self.dimension == 1:
            nodes = self.deck_nodes[np.argsort(self.node_plan[self.deck_nodes, 0])]
            xs = self.node_plan[nodes, 0]
            inside = (x >= xs[0] - 1e-9) & (x <= xs[-1] + 1e-9)
            k = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, xs.size - 2)
            w1 = np.clip((x - xs[k]) / (xs[k + 1] - xs[k]), 0, 1)
            idx = np.stack([nodes[k], nodes[k + 1], -np.ones_like(k), -np.ones_like(k)], 1)
            w = np.stack([1 - w1, w1, 0 * w1, 0 * w1], axis=1) * inside[:, None]
            return idx, w
        tri = self._tri
        pts = np.stack([x, y], axis=1)
        s = tri.find_simplex(pts)
        inside = s >= 0
        s = np.where(inside, s, 0)
        tr = tri.transform[s]
        b = np.einsum("mij,mj->mi", tr[:, :2], pts - tr[:, 2])
        bary = np.concatenate([b, 1 - b.sum(axis=1, keepdims=True)], axis=1)
        idx = self.deck_nodes[tri.simplices[s]]
        idx = np.concatenate([idx, -np.ones((idx.shape[0], 1), int)], axis=1)
        w = np.concatenate([bary, np.zeros((bary.shape[0], 1))], axis=1) * inside[:, None]
        return idx, w

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse rows (m, n_dof) of the vertical deck displacement at ``(x, y)`` (m): the
        deck cells' shape functions over the nodes' ``uz`` (module docstring)."""
        idx, w = self.deck_weights(x, y)
        m = idx.shape[0]
        keep = (idx >= 0) & (w != 0)
        pick = sp.csr_matrix((w[keep], (np.broadcast_to(np.arange(m)[:, None], w.shape)[keep],
                                        idx[keep])), shape=(m, self.node_tags.size))
        return (pick @ self._w_rows(np.arange(self.node_tags.size))).tocsr()

    def default_output_points(self) -> list[tuple[float, float]]:
        """The deck centre (mid-length, on the centre line ``y = 0`` when it is on the
        deck)."""
        y = 0.0 if self.y_min <= 0.0 <= self.y_max else 0.5 * (self.y_min + self.y_max)
        return [(0.5 * (self.x_start + self.x_end), y)]

    # ---- section forces -----------------------------------------------------------------
    def element_force_rows(self, tag: int) -> tuple[sp.csr_matrix, str]:
        """Sparse rows (k, n_dof) mapping the DOF vector to element ``tag``'s probed
        response (OpenSees' own components and signs, e.g. ``localForce`` of a beam:
        ``N, Vy, Vz, T, My, Mz`` at node i then node j, N and N m), and its name."""
        if int(tag) not in self._force_rows:
            raise ValueError(f"element {tag} has no recorded force response; recorded: "
                             f"{sorted(self._force_rows)[:10]}... (from_opensees(responses=))")
        return self._force_rows[int(tag)]

    @property
    def force_elements(self) -> list[int]:
        """Tags of the elements with force rows."""
        return sorted(self._force_rows)

    def reaction_rows(self) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        """Rows ``(K_r, C_r, M_r)`` (n_r, n_dof) of the support reactions at
        :attr:`reaction_dofs`: the reaction (N, N m; on the structure, OpenSees' sign) is
        ``K_r u + C_r v + M_r a`` minus the external load applied directly at the fixed DOF
        (:meth:`direct_load`)."""
        return self._reaction

    def direct_load(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse (m, n_r): the share of a unit UPWARD vertical load at deck points ``(x, y)``
        that acts directly on each fixed DOF of :attr:`reaction_dofs` (a restrained deck
        node's shape-function weight)."""
        idx, w = self.deck_weights(x, y)
        m = idx.shape[0]
        look = {(int(t), int(d)): k for k, (t, d) in enumerate(self.reaction_dofs)}
        rows, cols, vals = [], [], []
        for a in range(idx.shape[1]):
            for i in np.flatnonzero((idx[:, a] >= 0) & (w[:, a] != 0)):
                k = look.get((int(self.node_tags[idx[i, a]]), self.vertical_dof + 1))
                if k is not None:
                    rows.append(i)
                    cols.append(k)
                    vals.append(w[i, a])
        return sp.csr_matrix((vals, (rows, cols)), shape=(m, self.reaction_dofs.shape[0]))

    def fingerprint(self) -> str:
        """Digest of the model's content: matrices, deck rows, coordinates (32 hex)."""
        h = hashlib.blake2b(digest_size=16)
        for a in (self.K, self.M, self.C, self.dof_map):
            h.update(matrix_digest(a).encode())
        for arr in (self.node_xyz, self.node_plan, self.deck_nodes, self.cells):
            h.update(np.ascontiguousarray(arr).tobytes())
        return h.hexdigest()


# ---------------------------------------------------------------------------------------------
def from_opensees(deck: Callable | Iterable[int] | range, *, ops: Any = None,
                  damping: float | None = None, responses: dict[str, str] | None = None,
                  check: bool = True, name: str = "OpenSees model",
                  source: str = "live model", vertical: str = "z",
                  plan_offset: tuple[float, float] = (0.0, 0.0)) -> OpenSeesBridge:
    """The live openseespy model as a :class:`~vbi_backends.bridges.base.Bridge`.

    Parameters
    ----------
    deck : callable, collection of int or range
        Deck-surface nodes: ``deck(tag, x, y, z) -> bool``, node tags, or a tag range.
    ops : module, optional
        The ``openseespy.opensees`` module holding the model (default: imported).
    damping : float, optional
        Rayleigh damping ratio on the first two modes, replacing the model's own damping;
        default: the model's element Rayleigh damping (none: undamped).
    responses : dict, optional
        ``eleType -> response`` probed for element forces; default: beams ``localForce``,
        zero-length ``force``, trusses ``axialForce`` (:data:`SUPPORTED_ELEMENTS`); add e.g.
        ``{"ShellMITC4": "stresses"}`` for shell resultants.
    check : bool
        Solve one static case in OpenSees and compare with the imported ``K``
        (docs/imports.md). It replaces the domain's analysis objects (``wipeAnalysis``).
    name, source : str
    vertical : {"z", "y"}
        The model's vertical axis (positive up): ``"z"`` (plan ``x, y``) or ``"y"``, as
        in ospgrillage (plan ``x`` and ``-z``, so that the bridge's ``y`` points left).
    plan_offset : (float, float)
        Added to the plan coordinates, m (e.g. to centre the carriageway on ``y = 0``).

    Returns
    -------
    OpenSeesBridge

    Raises
    ------
    ValueError
        Not a 3D 6-DOF model, an unsupported element or transformation, no mass, a deck
        selection without nodes, a singular ``K``, an inconsistent static check.
    """
    if vertical not in ("z", "y"):
        raise ValueError(f"vertical must be 'z' or 'y'; got {vertical!r}")
    ops = opensees_module() if ops is None else ops
    model = _read_model(ops, responses)
    colours = _colour(model["conn"], model["tags"].size)
    blocks = _probe(ops, model, colours)
    T_ext, free, fixed = _dof_map(ops, model)
    T = _split(T_ext, free.shape[0])
    K, M, C, reac = _assemble(model, blocks, T_ext, free.shape[0], fixed)
    _check_matrices(K, M, name)
    deck_idx = _select_deck(deck, model)
    br = OpenSeesBridge(M=M, K=K, C=C, x_start=0.0, x_end=1.0, name=name,
                        node_tags=model["tags"], node_xyz=model["xyz"], dof_map=T,
                        free_dofs=free, deck_nodes=deck_idx,
                        element_tags=model["etags"], element_types=tuple(model["etypes"]),
                        reaction_dofs=reac[0], source=source,
                        vertical_dof=2 if vertical == "z" else 1,
                        node_plan=np.asarray(plan_offset, dtype=float) + (
                            model["xyz"][:, :2] if vertical == "z" else
                            np.stack([model["xyz"][:, 0], -model["xyz"][:, 2]], 1)))
    _deck_surface(br, model)
    br._reaction = reac[1:]
    br._force_rows = _force_rows(model, blocks, T)
    if check:
        _static_check(ops, br)
    if damping is not None:
        f, _ = br.eigen(2)
        a0, a1 = rayleigh_coefficients(f[0], f[1], damping)
        br.C = (a0 * br.M + a1 * br.K).tocsr()
        kr, _, mr = br._reaction
        br._reaction = (kr, (a0 * mr + a1 * kr).tocsr(), mr)
    return br


def from_opensees_script(script: str, *, deck: str | list[int] | None = None,
                         deck_tags: list[int] | None = None, deck_z: float | None = None,
                         damping: float | None = None, responses: dict[str, str] | None = None,
                         check: bool = True, name: str | None = None,
                         vertical: str = "z") -> OpenSeesBridge:
    """Run an openseespy script (in a wiped domain) and import its model (the
    ``[bridge] type = "opensees"`` of scenario and study files).

    Parameters
    ----------
    script : str
        Path of the Python script that builds the model with ``openseespy.opensees``.
    deck : str or list of int, optional
        Name of a predicate ``(tag, x, y, z) -> bool`` the script defines, or node tags.
    deck_tags : [int, int], optional
        First and last tag (inclusive) of the deck nodes.
    deck_z : float, optional
        Deck nodes: every node at this height (along ``vertical``), m (within 1e-6 m).
    damping, responses, check, name, vertical
        As in :func:`from_opensees` (``name`` defaults to the script's file name).

    Exactly one of ``deck``, ``deck_tags``, ``deck_z`` is required.
    """
    import os
    import runpy

    given = [k for k, v in (("deck", deck), ("deck_tags", deck_tags), ("deck_z", deck_z))
             if v is not None]
    if len(given) != 1:
        raise ValueError(f"give exactly one deck selection (deck, deck_tags or deck_z); got "
                         f"{given or 'none'}")
    ops = opensees_module()
    ops.wipe()
    try:
        env = runpy.run_path(os.fspath(script), run_name="__vbi_opensees__")
    except Exception as exc:     # the user's script: report any failure in one line
        raise ValueError(f"OpenSees script {script}: failed: {type(exc).__name__}: "
                         f"{exc}".replace("\n", " ")) from None
    rule: Any
    if deck_z is not None:
        z0, axis = float(deck_z), 3 if vertical == "z" else 2
        rule = lambda tag, *xyz: abs(xyz[axis - 1] - z0) <= 1e-6    # noqa: E731
    elif deck_tags is not None:
        if len(deck_tags) != 2:
            raise ValueError(f"deck_tags must be [first, last]; got {deck_tags!r}")
        rule = range(int(deck_tags[0]), int(deck_tags[1]) + 1)
    elif isinstance(deck, str):
        rule = env.get(deck)
        if not callable(rule):
            raise ValueError(f"deck = {deck!r}: the script {script} defines no function of "
                             "that name")
    else:
        rule = deck
    return from_opensees(rule, ops=ops, damping=damping, responses=responses, check=check,
                         name=name or os.path.basename(os.fspath(script)),
                         source=os.fspath(script), vertical=vertical)


# ---- reading -------------------------------------------------------------------------------
def _read_model(ops: Any, responses: dict[str, str] | None) -> dict[str, Any]:
    """Nodes, elements and their supported-type data of the domain."""
    if ops.getNDM() != [3] and ops.getNDM() != 3:
        raise ValueError(f"from_opensees reads 3D models (model('basic', '-ndm', 3, '-ndf', "
                         f"6)); this model has ndm {ops.getNDM()}")
    tags = np.array(sorted(ops.getNodeTags()), dtype=np.int64)
    if tags.size == 0:
        raise ValueError("from_opensees: the OpenSees domain has no nodes (did the script "
                         "build the model?)")
    nodal_mass = []
    for t in tags:
        m = ops.nodeMass(int(t))
        if len(m) != _NDF:
            raise ValueError(f"from_opensees: node {t} has {len(m)} DOFs; every node must "
                             "have 6 (-ndf 6)")
        nodal_mass.append(m)
    xyz = np.array([ops.nodeCoord(int(t)) for t in tags], dtype=float)
    index = {int(t): i for i, t in enumerate(tags)}
    resp = {k: v for k, (_, v) in SUPPORTED_ELEMENTS.items() if v is not None}
    resp.update(responses or {})
    etags = np.array(sorted(ops.getEleTags()), dtype=np.int64)
    etypes, conn, eresp = [], [], []
    for e in etags:
        ty = ops.eleType(int(e))
        if ty not in SUPPORTED_ELEMENTS:
            raise ValueError(f"from_opensees: element {e} is a {ty!r}, not supported "
                             f"(supported: {', '.join(sorted(SUPPORTED_ELEMENTS))})")
        etypes.append(ty)
        conn.append(np.array([index[int(n)] for n in ops.eleNodes(int(e))], dtype=np.int64))
        eresp.append(resp.get(ty))
    return dict(tags=tags, xyz=xyz, index=index, etags=etags, etypes=etypes, conn=conn,
                eresp=eresp, nodal_mass=np.array(nodal_mass, dtype=float).ravel())


def _colour(conn: list[np.ndarray], n_nodes: int) -> np.ndarray:
    """Greedy colouring: no element has two nodes of the same colour; (n_nodes,) int."""
    nb: list[set[int]] = [set() for _ in range(n_nodes)]
    for c in conn:
        for a in c:
            nb[a].update(int(b) for b in c if b != a)
    colour = np.full(n_nodes, -1, dtype=np.int64)
    for i in range(n_nodes):
        used = {int(colour[j]) for j in nb[i]}
        k = 0
        while k in used:
            k += 1
        colour[i] = k
    return colour


_SETTERS = ("setNodeDisp", "setNodeVel", "setNodeAccel")


def _probe(ops: Any, model: dict[str, Any], colours: np.ndarray) -> dict[str, Any]:
    """Element stiffness, damping and mass matrices (6 nn x 6 nn each) and response rows,
    column by column (module docstring)."""
    tags, conn, etags = model["tags"], model["conn"], model["etags"]
    # committed AND trial state to zero: a non-committing set replaces the trial vector by
    # the committed one with one DOF changed (a state left by the user's analysis included)
    for t in tags:
        for setter in _SETTERS:
            for d in range(1, _NDF + 1):
                getattr(ops, setter)(int(t), d, 0.0, "-commit")
    ne = etags.size
    resp = [None] * ne
    # elements around each node: (element, local node position)
    around: list[list[tuple[int, int]]] = [[] for _ in range(tags.size)]
    for e, c in enumerate(conn):
        for a, n in enumerate(c):
            around[n].append((e, a))
    damped = _has_element_damping(ops, model, around)
    quantities = (0, 1, 2) if damped else (0, 2)
    # forces at the zero state (element loads of the user's analysis, e.g. eleLoad self
    # weight, stay in the elements): subtracted from every probe
    base = [np.asarray(ops.eleDynamicalForce(int(e)), float) for e in etags]
    base_r = [None if model["eresp"][e] is None else
              np.asarray(ops.eleResponse(int(etags[e]), model["eresp"][e]), float)
              for e in range(ne)]
    mats = {q: [np.zeros((_NDF * c.size, _NDF * c.size)) for c in conn] for q in quantities}
    lumped = _diagonal_masses(ops, model, mats[2], base)
    for col in range(int(colours.max()) + 1):
        nodes = np.flatnonzero(colours == col)
        every = [(e, a) for n in nodes for e, a in around[n]]
        for d in range(_NDF):
            for q in quantities:
                hit = every if q != 2 else [(e, a) for e, a in every if not lumped[e]]
                if not hit:
                    continue
                setter = getattr(ops, _SETTERS[q])
                for n in nodes:
                    setter(int(tags[n]), d + 1, 1.0)
                for e, a in hit:
                    f = np.asarray(ops.eleDynamicalForce(int(etags[e])), float)
                    mats[q][e][:, a * _NDF + d] = f - base[e]
                    if q == 0 and model["eresp"][e] is not None:
                        r = np.asarray(ops.eleResponse(int(etags[e]), model["eresp"][e]),
                                       float) - base_r[e]
                        if resp[e] is None:
                            resp[e] = np.zeros((r.size, _NDF * conn[e].size))
                        resp[e][:, a * _NDF + d] = r
                for n in nodes:
                    setter(int(tags[n]), d + 1, 0.0)
    return dict(K=mats[0], C=mats.get(1), M=mats[2], resp=resp, damped=damped)


def _diagonal_masses(ops: Any, model: dict[str, Any], m_blocks: list[np.ndarray],
                     base: list[np.ndarray]) -> np.ndarray:
    """Detect the elements with a diagonal (lumped) mass matrix and fill their blocks.

    Two probes of every element: unit accelerations on all DOFs give ``M_e 1`` (the row
    sums), seeded random ones ``a`` give ``M_e a``; ``M_e`` is diagonal when ``M_e a =
    (M_e 1) * a`` to round-off (a consistent mass fails this for random ``a``). Returns
    the mask (n_elements,) of the elements whose mass needs no column probes. ``base``: the
    elements' forces at the zero state (subtracted).
    """
    tags, etags, conn = model["tags"], model["etags"], model["conn"]
    rng = np.random.default_rng(20251222)
    acc = 1.0 + rng.random((tags.size, _NDF))
    out = []
    for values in (np.ones_like(acc), acc):
        for i, t in enumerate(tags):
            for d in range(_NDF):        # committed: all six DOFs of a node at once
                ops.setNodeAccel(int(t), d + 1, float(values[i, d]), "-commit")
        out.append([np.asarray(ops.eleDynamicalForce(int(e)), float) - b
                    for e, b in zip(etags, base)])
    for t in tags:
        for d in range(1, _NDF + 1):
            ops.setNodeAccel(int(t), d, 0.0, "-commit")
    lumped = np.zeros(etags.size, dtype=bool)
    for e, (f1, f2) in enumerate(zip(*out)):
        a = acc[conn[e]].ravel()
        scale = max(float(np.abs(f2).max()), 1e-300)
        if np.abs(f2 - f1 * a).max() <= 1e-13 * scale * a.size:
            lumped[e] = True
            np.fill_diagonal(m_blocks[e], f1)
    return lumped


def _has_element_damping(ops: Any, model: dict[str, Any], around: list) -> bool:
    """Whether a unit velocity on any DOF of the first element's nodes gives a force."""
    tags, etags = model["tags"], model["etags"]
    if etags.size == 0:
        return False
    for n in model["conn"][0]:
        for d in range(1, _NDF + 1):
            ops.setNodeVel(int(tags[n]), d, 1.0)
            f = [np.abs(ops.eleDynamicalForce(int(etags[e]))).max() for e, _ in around[n]]
            ops.setNodeVel(int(tags[n]), d, 0.0)
            if max(f, default=0.0) > 0:
                return True
    return False


def _rigid_block(xc: np.ndarray, xr: np.ndarray) -> np.ndarray:
    """6 x 6 rigid-body map from the retained node's DOFs to the constrained node's:
    ``u_c = u_r + theta_r x (x_c - x_r)``, ``theta_c = theta_r``."""
    d = xc - xr
    b = np.eye(_NDF)
    b[:3, 3:] = np.array([[0.0, d[2], -d[1]], [-d[2], 0.0, d[0]], [d[1], -d[0], 0.0]])
    return b


def _dof_map(ops: Any, model: dict[str, Any]) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """The extended map ``T_ext`` (6 n_nodes, n_free + n_fixed): the nodal DOFs from the
    free DOFs then the fixed ones (whose values are zero; their columns give the support
    reactions, constraint forces of linked nodes included), the free DOFs ``(tag, dof)``
    and the fixed full-DOF indices (module docstring: MP and SP constraints)."""
    tags, xyz, index = model["tags"], model["xyz"], model["index"]
    n = _NDF * tags.size
    A = sp.lil_matrix((n, n))        # u_full = A u_full' on constrained DOFs (rows)
    cons = np.zeros(n, dtype=bool)
    for c in ops.getConstrainedNodes() or []:
        ci = index[int(c)]
        for r in ops.getRetainedNodes(int(c)):
            ri = index[int(r)]
            cd = [int(v) - 1 for v in ops.getConstrainedDOFs(int(c), int(r))]
            rd = [int(v) - 1 for v in ops.getRetainedDOFs(int(r), int(c))]
            dist = np.linalg.norm(xyz[ci] - xyz[ri])
            blk = (_rigid_block(xyz[ci], xyz[ri]) if len(cd) == _NDF and dist > 0
                   else np.eye(_NDF))
            for a, b in zip(cd, rd):
                if b != a and len(cd) == _NDF:
                    raise ValueError(f"from_opensees: constraint {c} <- {r} maps DOF {a + 1} "
                                     f"to {b + 1}; only like DOFs are supported")
                row = _NDF * ci + a
                cons[row] = True
                A[row, _NDF * ri + np.arange(_NDF)] = blk[a]
    fixed = np.zeros(n, dtype=bool)
    for t in ops.getFixedNodes() or []:
        for d in ops.getFixedDOFs(int(t)):
            fixed[_NDF * index[int(t)] + int(d) - 1] = True
    if np.any(fixed & cons):
        i = int(np.flatnonzero(fixed & cons)[0])
        raise ValueError(f"from_opensees: node {tags[i // _NDF]} DOF {i % _NDF + 1} is both "
                         "fixed and constrained by an MP constraint; fix its retained node")
    free_full = np.flatnonzero(~cons & ~fixed)
    cols = np.concatenate([free_full, np.flatnonzero(fixed)])     # free, then fixed
    P = sp.csr_matrix((np.ones(cols.size), (cols, np.arange(cols.size))),
                      shape=(n, cols.size))
    A = A.tocsr()
    T = P.copy()
    for _ in range(20):          # chains of constraints: substitute until closed
        T_next = (P + A @ T).tocsr()
        T_next.eliminate_zeros()
        if (T_next != T).nnz == 0:
            break
        T = T_next
    else:
        raise ValueError("from_opensees: the MP constraints form a chain longer than 20 "
                         "or a loop")
    free = np.stack([tags[free_full // _NDF], free_full % _NDF + 1], axis=1)
    return T, free, np.flatnonzero(fixed)


def _split(T_ext: sp.csr_matrix, n_free: int) -> sp.csr_matrix:
    """The free-DOF columns of the extended map (free DOFs first, then fixed)."""
    return T_ext[:, :n_free].tocsr()


def _assemble(model: dict[str, Any], blocks: dict[str, Any], T_ext: sp.csr_matrix,
              n_free: int, fixed: np.ndarray):
    """Free-DOF ``K, M, C`` and the reaction data ``(dofs, K_r, C_r, M_r)``."""
    tags, conn = model["tags"], model["conn"]
    n = _NDF * tags.size
    edofs = [(_NDF * c[:, None] + np.arange(_NDF)).ravel().astype(np.int32) for c in conn]
    r = np.concatenate([np.repeat(d, d.size) for d in edofs]) if edofs else None
    c = np.concatenate([np.tile(d, d.size) for d in edofs]) if edofs else None

    def full(q: str) -> sp.csr_matrix:
        if not edofs or blocks[q] is None:
            return sp.csr_matrix((n, n))
        v = np.concatenate([m.ravel() for m in blocks[q]])
        keep = v != 0
        return sp.csr_matrix((v[keep], (r[keep], c[keep])), shape=(n, n))

    kf, cf, mf = full("K"), full("C"), full("M")
    nodal = model["nodal_mass"]
    if np.any(nodal):
        mf = mf + sp.diags(nodal)
        a_m = _alpha_m(blocks) if blocks["damped"] else 0.0
        cf = cf + sp.diags(a_m * nodal)
    sym = [(0.5 * (a + a.T)).tocsr() for a in (kf, mf, cf)]
    ext = [(T_ext.T @ a @ T_ext).tocsr() for a in sym]
    K, M, C = (a[:n_free, :n_free].tocsr() for a in ext)
    kr = ext[0][n_free:, :n_free]
    loaded = np.asarray(abs(kr).sum(axis=1)).ravel() > 0
    rows = [a[n_free:, :n_free][loaded].tocsr() for a in ext]
    dofs = np.stack([tags[fixed[loaded] // _NDF], fixed[loaded] % _NDF + 1], axis=1)
    return K, M, C, (dofs, rows[0], rows[2], rows[1])


def _alpha_m(blocks: dict[str, Any]) -> float:
    """``alphaM`` of ``C_e = alphaM M_e + betaK K_e`` fitted on the first element with
    mass (the nodal masses carry the domain's ``alphaM``)."""
    for k, m, c in zip(blocks["K"], blocks["M"], blocks["C"]):
        if np.any(m):
            a = np.stack([m.ravel(), k.ravel()], axis=1)
            coef = np.linalg.lstsq(a, c.ravel(), rcond=None)[0]
            return float(coef[0])
    return 0.0


def _check_matrices(K: sp.csr_matrix, M: sp.csr_matrix, name: str) -> None:
    """No mass, a non-positive stiffness diagonal: one line saying what and where."""
    if K.shape[0] == 0:
        raise ValueError(f"{name}: no free DOFs (everything fixed?)")
    if not np.any(M.diagonal() > 0):
        raise ValueError(f"{name}: the model has no mass (give the sections a density, the "
                         "beams '-mass', or nodes ops.mass)")
    d = K.diagonal()
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"{name}: stiffness matrix singular: free DOF {i} has K[{i},{i}] = "
                         f"{d[i]:.3g} (an unconnected node or DOF? fix it)")


def _select_deck(deck: Any, model: dict[str, Any]) -> np.ndarray:
    """Indices of the deck nodes from the user's rule."""
    tags, xyz = model["tags"], model["xyz"]
    if callable(deck):
        sel = np.array([bool(deck(int(t), *map(float, p))) for t, p in zip(tags, xyz)])
        idx = np.flatnonzero(sel)
    else:
        try:
            wanted = np.array(sorted({int(t) for t in deck}), dtype=np.int64)
        except (TypeError, ValueError):
            raise ValueError(f"deck must be a callable (tag, x, y, z) -> bool, node tags or "
                             f"a range of tags; got {type(deck).__name__}") from None
        missing = np.setdiff1d(wanted, tags)
        if isinstance(deck, range):
            wanted = np.intersect1d(wanted, tags)
        elif missing.size:
            raise ValueError(f"deck: node tags {missing[:5].tolist()} are not in the model")
        idx = np.searchsorted(tags, wanted)
    if idx.size < 2:
        raise ValueError(f"deck selection gives {idx.size} node(s) of {tags.size}; the deck "
                         "surface needs at least 2 (check the rule / tag range)")
    return idx


def _deck_surface(br: OpenSeesBridge, model: dict[str, Any]) -> None:
    """Deck cells (shells on deck nodes), else a Delaunay triangulation or a line; extents."""
    deck = set(br.deck_nodes.tolist())
    cells = [c for c, ty in zip(model["conn"], model["etypes"])
             if SUPPORTED_ELEMENTS[ty][0] == "shell" and set(c.tolist()) <= deck]
    xy = br.node_plan[br.deck_nodes]
    br.x_start, br.x_end = float(xy[:, 0].min()), float(xy[:, 0].max())
    flat = np.ptp(xy[:, 1]) <= 1e-9 * max(np.ptp(xy[:, 0]), 1.0)
    br.y_min = -math.inf if flat else float(xy[:, 1].min())
    br.y_max = math.inf if flat else float(xy[:, 1].max())
    br.dimension = 1 if flat else 2
    if cells:
        arr = np.full((len(cells), 4), -1, dtype=np.int64)
        for k, c in enumerate(cells):
            arr[k, :c.size] = c
        br.cells = arr
        from scipy.spatial import cKDTree
        br._tree = cKDTree(_centroids(br.node_plan, arr))
    elif not flat:
        from scipy.spatial import Delaunay
        br._tri = Delaunay(xy)


def _centroids(xy: np.ndarray, cells: np.ndarray) -> np.ndarray:
    tri = cells[:, 3] < 0
    c4 = np.where(tri[:, None], cells[:, [0, 1, 2, 0]], cells)
    pts = xy[c4]
    return np.where(tri[:, None], pts[:, :3].mean(axis=1), pts.mean(axis=1))


def _cell_weights(xy: np.ndarray, cells: np.ndarray, tree: Any, x: np.ndarray, y: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (m, 4) and shape-function weights (m, 4) of the deck cell containing each
    point (bilinear quadrilateral by Newton inversion, linear triangle); zeros outside."""
    m = x.size
    pts = np.stack([x, y], axis=1)
    idx = -np.ones((m, 4), dtype=np.int64)
    w = np.zeros((m, 4))
    found = ~np.isfinite(x) | ~np.isfinite(y)
    k = min(8, cells.shape[0])
    _, cand = tree.query(np.where(found[:, None], 0.0, pts), k=k)
    cand = cand.reshape(m, k)
    for j in range(k):
        todo = np.flatnonzero(~found)
        if todo.size == 0:
            break
        c = cells[cand[todo, j]]
        nw, ok = _natural_weights(xy, c, pts[todo])
        sel = todo[ok]
        idx[sel] = c[ok]
        w[sel] = nw[ok]
        found[sel] = True
    return idx, w


def _natural_weights(xy: np.ndarray, c: np.ndarray, p: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Shape-function weights (m, 4) of points ``p`` in cells ``c`` and whether inside."""
    tol = 1e-9
    tri = c[:, 3] < 0
    X = xy[np.where(c < 0, c[:, :1], c)]                       # (m, 4, 2)
    # triangles: barycentric
    a, b, d = X[:, 0], X[:, 1], X[:, 2]
    det = (b[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (d[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    det = np.where(det == 0, 1.0, det)
    l1 = ((p[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (d[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]))
    l2 = ((b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]) - (p[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    l1, l2 = l1 / det, l2 / det
    wt = np.stack([1 - l1 - l2, l1, l2, 0 * l1], axis=1)
    # quadrilaterals: Newton on the bilinear map
    r = np.zeros(p.shape[0])
    s = np.zeros(p.shape[0])
    sr = np.array([-1.0, 1.0, 1.0, -1.0])
    ss = np.array([-1.0, -1.0, 1.0, 1.0])
    for _ in range(12):
        n = 0.25 * (1 + sr * r[:, None]) * (1 + ss * s[:, None])
        dr = 0.25 * sr * (1 + ss * s[:, None])
        ds = 0.25 * ss * (1 + sr * r[:, None])
        res = np.einsum("ma,mai->mi", n, X) - p
        j = np.stack([np.einsum("ma,mai->mi", dr, X), np.einsum("ma,mai->mi", ds, X)], axis=2)
        dj = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
        dj = np.where(dj == 0, 1.0, dj)
        r = r - (j[:, 1, 1] * res[:, 0] - j[:, 0, 1] * res[:, 1]) / dj
        s = s - (-j[:, 1, 0] * res[:, 0] + j[:, 0, 0] * res[:, 1]) / dj
        r, s = np.clip(r, -3, 3), np.clip(s, -3, 3)
    wq = 0.25 * (1 + sr * np.clip(r, -1, 1)[:, None]) * (1 + ss * np.clip(s, -1, 1)[:, None])
    in_q = (np.abs(r) <= 1 + tol) & (np.abs(s) <= 1 + tol)
    in_t = (wt[:, :3] >= -tol).all(axis=1)
    wt = np.clip(wt, 0, None)
    return np.where(tri[:, None], wt, wq), np.where(tri, in_t, in_q)


def _force_rows(model: dict[str, Any], blocks: dict[str, Any], T: sp.csr_matrix
                ) -> dict[int, tuple[sp.csr_matrix, str]]:
    """Per element with a probed response: rows (k, n_dof) = response block x T[edofs]."""
    out = {}
    for e, r in enumerate(blocks["resp"]):
        if r is None:
            continue
        ed = (_NDF * model["conn"][e][:, None] + np.arange(_NDF)).ravel()
        out[int(model["etags"][e])] = ((sp.csr_matrix(r) @ T[ed]).tocsr(), model["eresp"][e])
    return out


def _static_check(ops: Any, br: OpenSeesBridge) -> None:
    """One static case solved by OpenSees (random downward loads on the deck nodes'
    vertical DOFs): the imported ``K`` times OpenSees' displacements must give the loads
    (relative residual 1e-6; a matrix-vector product, no factorisation here).

    The user's own load patterns stay in the domain: OpenSees solves with them alone, then
    with the probe loads added; the difference is the probe's response (linear model). The
    nodal state and the domain time are reset to zero afterwards.
    """
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("SparseSYM")          # sparse symmetric (Cholesky-type) factorisation
    ops.test("NormDispIncr", 1e-12, 10)
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    u = []
    f = np.zeros(br.n_dof)
    for with_probe in (False, True):
        if with_probe:
            f = _probe_loads(ops, br)
        ops.setTime(0.0)
        if ops.analyze(1) != 0:
            raise ValueError(f"{br.name}: OpenSees' own static solve failed (singular "
                             "model?)")
        u.append(np.array([ops.nodeDisp(int(t)) for t in br.node_tags]).ravel())
    ops.remove("loadPattern", 987_654)
    ops.remove("timeSeries", 987_654)
    ops.setTime(0.0)
    for t in br.node_tags:
        for d in range(1, _NDF + 1):
            ops.setNodeDisp(int(t), d, 0.0, "-commit")
    ops.wipeAnalysis()
    rows = _NDF * np.searchsorted(br.node_tags, br.free_dofs[:, 0]) + br.free_dofs[:, 1] - 1
    res = br.K @ (u[1] - u[0])[rows] - f
    err = float(np.abs(res).max()) / max(float(np.abs(f).max()), 1e-300)
    if not np.isfinite(err) or err > 1e-6:
        raise ValueError(f"{br.name}: imported K disagrees with OpenSees' static solve "
                         f"(residual {err:.2e} of the largest load): an unsupported "
                         "constraint, element or nonlinear material?")


def _probe_loads(ops: Any, br: OpenSeesBridge) -> np.ndarray:
    """Add the check's load pattern (seeded random downward loads on the deck nodes);
    returns the same loads on the free DOFs, N."""
    ops.timeSeries("Constant", 987_654)
    ops.pattern("Plain", 987_654, 987_654)
    f = np.zeros(br.n_dof)
    rng = np.random.default_rng(20250101)
    for i in br.deck_nodes:
        pz = -1.0e4 * (0.5 + rng.random())
        p = [0.0] * _NDF
        p[br.vertical_dof] = pz
        ops.load(int(br.node_tags[i]), *p)
        f += pz * np.asarray(br.dof_map[_NDF * i + br.vertical_dof].todense()).ravel()
    return f
