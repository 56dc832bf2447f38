"""Damage cases: stiffness losses of a bridge, each returning a NEW bridge.

A damage case is data (a case name and its parameters, e.g. ``{"case": "girder",
"alpha": 0.1, "index": 1}``) turned into a damaged copy of a bridge by
:func:`apply`, or by the case functions directly::

    import vbi_backends as vbi
    br = vbi.bridges.girder_bridge()
    d1 = vbi.damage.girder_segment(br, 0.2, index=1, x=(10.0, 15.0))   # 20 % over 5 m
    d2 = vbi.damage.slab_patch(br, 0.3, x=(5.0, 8.0), y=(-1.0, 1.0))
    d3 = vbi.damage.girder(br, 0.1, index=0)                          # the whole girder
    d4 = vbi.damage.modulus(br, 0.05)                                 # uniform 5 % loss of E

Model
-----
The stiffness matrix of a linear FE model is the sum of its element stiffnesses
plus the support springs. A stiffness loss ``alpha`` (fraction in ``[0, 1)``) of the
elements ``e`` of a region is ``K_d = K - alpha * K_e``, with ``K_e`` the assembled
stiffness of those elements alone, rebuilt here with the same element routines as the
bridge (Hermite beams; MITC4 plates; flat shells and 3D frames on rigid offsets for
girder decks). The mass is unchanged. Elements are selected by their centre: a beam
element or a girder element whose mid-point ``x`` is inside ``x = (x0, x1)``, a deck
shell whose centre ``(x, y)`` is inside the box ``x`` x ``y``.

* :func:`element_region`, :func:`girder_segment`, :func:`slab_patch`, :func:`girder`:
  local losses (``part`` = deck shells, girders or both);
* :func:`bearing`: the loss ``alpha`` of an ELASTIC bearing's vertical spring (a beam
  support given as a spring ``kv``, a ``girder_deck(bearing_stiffness=...)`` bearing);
  a rigid support has no stiffness to lose and is refused;
* :func:`modulus`: the same loss in every element (a uniform drop of Young's modulus);
  support springs are unchanged, so on rigidly supported bridges every natural
  frequency scales by exactly ``sqrt(1 - alpha)``;
* a bearing SETTLEMENT is not a stiffness change: in a linear model it only adds the
  static deck shape of an imposed support displacement, which the vehicle sees as an
  extra road profile. :func:`settlement_shape` gives that shape (girder decks, rigid or
  elastic bearings); add it to the road's elevation under the wheel paths.

Imported matrix bridges (:func:`~vbi_backends.bridges.from_matrices`) carry no element
blocks: local cases are refused; :func:`modulus` scales their whole ``K`` (their springs
included: say so when you use it).

Damping: a Rayleigh damping ``C = a0 M + a1 K`` keeps its coefficients (the damping
follows the stiffness: ``C_d = a0 M + a1 K_d``); any other ``C`` is kept unchanged.
Beams get their element ``EI`` reduced too (their bending moment is ``EI w''``). A girder
deck's moment recovery rows (:meth:`DeckBridge.moment_interpolation`,
:meth:`DeckBridge.girder_moment_interpolation`) are the sum of each element's own term
per element column (a shell's ``-int m_xx dy``, a girder frame's sagging moment plus its
axial-force couple ``e N``): a girder loss replaces the damaged frames' terms by ``1 -
alpha`` times theirs (:func:`girder_moment_terms`), a uniform modulus loss scales the
rows by ``1 - alpha``, so the recovered moments obey statics on the damaged deck as on the
healthy one (to round-off). A loss of deck SHELLS (:func:`slab_patch`, ``part="deck"``
or ``"all"``) keeps the shells' healthy terms: at a section through damaged shells their
terms are ``1 / (1 - alpha)`` too large, so ``M(x)`` and ``M_g(x)`` there are too large by
``alpha / (1 - alpha)`` times the damaged shells' share of the section's moment; other
sections, deflections and every vehicle output are exact.

A damaged bridge is a new object: its matrices differ, so its :func:`fingerprint`,
its eigen-solution (:meth:`~vbi_backends.bridges.Bridge.eigen`, cached by matrix
content), its factorisations (:mod:`vbi_backends.backends.factors`, by content) and the
modal backend's reduced bridge (kept on the bridge object) are its own. Its
``damage_cases`` attribute lists the cases applied (a tuple of dicts).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp

from .bridges.base import Bridge, matrix_digest
from .bridges.beam import BeamBridge
from .bridges.deck import DeckBridge
from .bridges.frame import frame3d, frame_section_rows
from .bridges.plate import MITC4, flat_shell

__all__ = ["CASES", "apply", "bearing", "check_alpha", "element_region", "element_stiffness",
           "fingerprint", "girder", "girder_moment_terms", "girder_segment", "modulus",
           "settlement_shape", "slab_patch"]

PARTS = ("all", "deck", "girders")


def check_alpha(alpha: Any) -> float:
    """``alpha`` as a stiffness-loss fraction in ``[0, 1)``.

    Raises
    ------
    ValueError
        Not a real number, NaN, negative or >= 1 (1 = the stiffness gone: a mechanism).
    """
    if isinstance(alpha, (bool, str)) or not isinstance(alpha, (int, float, np.number)):
        raise ValueError(f"alpha must be a stiffness-loss fraction in [0, 1); got {alpha!r}")
    a = float(alpha)
    if not 0.0 <= a < 1.0:
        raise ValueError(f"alpha must be in [0, 1) (0.1 = 10 % stiffness loss); got {alpha!r}")
    return a


def fingerprint(bridge: Bridge) -> str:
    """Content digest of a bridge's ``K``, ``M`` and ``C`` (32 hex characters): equal for
    equal matrices, different for a damaged copy."""
    h = hashlib.blake2b(digest_size=16)
    for a in (bridge.K, bridge.M, bridge.C):
        h.update(matrix_digest(a).encode())
    return h.hexdigest()


# ---- element stiffness of a selection -------------------------------------------------
def _box(v: Any, name: str) -> tuple[float, float]:
    if v is None:
        return -math.inf, math.inf
    try:
        lo, hi = (float(u) for u in v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high) in m; got {v!r}") from None
    if not lo < hi:
        raise ValueError(f"{name} must be a pair (low, high) with low < high (m); got {v!r}")
    return lo, hi


def _inside(c: np.ndarray, box: tuple[float, float]) -> np.ndarray:
    return (c >= box[0]) & (c <= box[1])


def _assemble_free(edofs: np.ndarray, mats: np.ndarray, free_index: np.ndarray,
                   n_free: int, tie: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """Element matrices ``mats`` (ne, d, d) on full DOFs ``edofs`` (ne, d), restricted to
    the free DOFs (constrained rows and columns dropped), symmetrised. With a ``tie``
    (mesh DOFs from free DOFs, :attr:`~vbi_backends.bridges.deck.DeckBridge.tie`), the
    element terms on tied DOFs go to the free DOFs they follow: ``tie^T K_e tie``, as the
    deck's own ``K`` was built."""
    if edofs.shape[0] == 0:
        return sp.csr_matrix((n_free, n_free))
    d = edofs.shape[1]
    if tie is not None:
        k = sp.coo_matrix((mats.ravel(), (np.repeat(edofs, d, axis=1).ravel(),
                                          np.tile(edofs, (1, d)).ravel())),
                          shape=(tie.shape[0], tie.shape[0])).tocsr()
        k = (tie.T @ k @ tie).tocsr()
        return ((k + k.T) * 0.5).tocsr()
    f = free_index[edofs]
    rows = np.repeat(f, d, axis=1).ravel()
    cols = np.tile(f, (1, d)).ravel()
    keep = (rows >= 0) & (cols >= 0)
    k = sp.coo_matrix((mats.ravel()[keep], (rows[keep], cols[keep])),
                      shape=(n_free, n_free)).tocsr()
    return ((k + k.T) * 0.5).tocsr()


def _beam_elements(br: BeamBridge, x: tuple[float, float]) -> tuple[np.ndarray, sp.csr_matrix]:
    xn = br.x_nodes
    sel = np.flatnonzero(_inside(0.5 * (xn[:-1] + xn[1:]), x))
    h = np.diff(xn)[sel]
    ei = br.EI_elements[sel]
    # Hermite cubic element, DOFs (w_i, theta_i, w_j, theta_j)
    a, b, c = 12 * ei / h**3, 6 * ei / h**2, 2 * ei / h
    ke = np.stack([np.stack([a, b, -a, b], 1), np.stack([b, 2 * c, -b, c], 1),
                   np.stack([-a, -b, a, -b], 1), np.stack([b, c, -b, 2 * c], 1)], 1)
    edofs = 2 * sel[:, None] + np.arange(4)[None, :]
    return sel, _assemble_free(edofs, ke, br.dof_map.ravel(), br.n_dof)


def _deck_shells(br: DeckBridge, x, y) -> sp.csr_matrix:
    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    ic, jc = np.meshgrid(np.arange(nxn - 1), np.arange(yg.size - 1))
    ic, jc = ic.ravel(), jc.ravel()
    sel = _inside(0.5 * (xg[ic] + xg[ic + 1]), x) & _inside(0.5 * (yg[jc] + yg[jc + 1]), y)
    i, j = ic[sel], jc[sel]
    quads = np.stack([j * nxn + i, j * nxn + i + 1, (j + 1) * nxn + i + 1,
                      (j + 1) * nxn + i], axis=1)
    xy = np.stack([xg[quads % nxn], yg[quads // nxn]], axis=-1)
    m = br.material
    if br.dofs_per_node == 3:
        ke = MITC4.stiffness(xy, m["E"], m["nu"], m["thickness"])
    else:
        ke, _ = flat_shell(xy, m["E"], m["nu"], m["thickness"], m["density"],
                           m["mass"] == "lumped", m["drilling"], m["rotary_inertia"])
    d = br.dofs_per_node
    edofs = (d * quads[:, :, None] + np.arange(d)).reshape(-1, 4 * d)
    return _assemble_free(edofs, ke, br.free_index, br.n_dof, br.tie)


def _girder_elements(br: DeckBridge, x, y, index: int | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Girder elements of a region: their start nodes, girders and element columns."""
    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    gs = range(br.girder_y.size) if index is None else [index]
    ni, gi, ci = [], [], []
    for g in gs:
        if not _inside(np.array([br.girder_y[g]]), y)[0]:
            continue
        jg = int(np.argmin(np.abs(yg - br.girder_y[g])))
        cols = np.flatnonzero(_inside(0.5 * (xg[:-1] + xg[1:]), x))
        ni.append(jg * nxn + cols)
        gi.append(np.full(cols.size, g))
        ci.append(cols)
    if not ni:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, int)
    return np.concatenate(ni), np.concatenate(gi), np.concatenate(ci)


def _girder_nodes(br: DeckBridge, k: np.ndarray) -> np.ndarray:
    nxn = br.x_nodes.size
    return np.stack([br.x_nodes[k % nxn], br.y_nodes[k // nxn], np.zeros(k.size)], axis=1)


def _deck_girders(br: DeckBridge, x, y, index: int | None) -> sp.csr_matrix:
    m = br.material
    ni = _girder_elements(br, x, y, index)[0]
    if ni.size == 0:
        return sp.csr_matrix((br.n_dof, br.n_dof))
    nodes = lambda k: _girder_nodes(br, k)  # noqa: E731
    off = np.array([0.0, 0.0, -float(m["girder_offset"])])
    ke, _ = frame3d(nodes(ni), nodes(ni + 1), m["girder"], off, off,
                    lumped=m["mass"] == "lumped", rotary_inertia=m["rotary_inertia"])
    edofs = np.concatenate([6 * ni[:, None] + np.arange(6), 6 * (ni + 1)[:, None] + np.arange(6)],
                           axis=1)
    return _assemble_free(edofs, ke, br.free_index, br.n_dof, br.tie)


def element_stiffness(bridge: Bridge, x: Any = None, y: Any = None, part: str = "all",
                      girder_index: int | None = None) -> sp.csr_matrix:
    """Assembled stiffness ``K_e`` (n_dof, n_dof) of the elements of a region.

    Parameters
    ----------
    bridge : BeamBridge or DeckBridge
    x, y : (float, float), optional
        Longitudinal and lateral extent of the region, m (default: everything); ``y``
        is ignored by beams.
    part : {"all", "deck", "girders"}
        Deck shells, girder frames, or both (decks; a beam is all "girder").
    girder_index : int, optional
        Only this girder (0-based, from ``y_min``) for ``part = "girders"``.

    Raises
    ------
    ValueError
        A bridge without element data (imported matrices), a bad ``part`` or index.
    """
    if part not in PARTS:
        raise ValueError(f"part must be one of {list(PARTS)}; got {part!r}")
    xb, yb = _box(x, "x"), _box(y, "y")
    if isinstance(bridge, BeamBridge):
        return _beam_elements(bridge, xb)[1]
    if not isinstance(bridge, DeckBridge) or not bridge.material:
        raise ValueError(f"bridge {bridge.name!r} ({type(bridge).__name__}) has no element "
                         "data: local damage needs a built-in beam, slab or girder deck "
                         "(imported matrices support only damage.modulus)")
    ng = bridge.girder_y.size
    if girder_index is not None and not (isinstance(girder_index, (int, np.integer))
                                         and 0 <= girder_index < ng):
        raise ValueError(f"girder index must be an integer in [0, {ng - 1}] "
                         f"({ng} girders); got {girder_index!r}")
    k = sp.csr_matrix((bridge.n_dof, bridge.n_dof))
    if part in ("all", "deck") and girder_index is None:
        k = k + _deck_shells(bridge, xb, yb)
    if part in ("all", "girders") and ng:
        k = k + _deck_girders(bridge, xb, yb, girder_index)
    return k.tocsr()


def girder_moment_terms(br: DeckBridge, x: Any = None, y: Any = None,
                        girder_index: int | None = None) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The girder elements' own terms of a girder deck's moment rows, for a region.

    The moment rows of :class:`~vbi_backends.bridges.deck.DeckBridge` add, per element
    column, the shells' ``-int m_xx dy`` and each girder frame's sagging moment plus its
    axial-force couple ``-My + e N`` at the element centre (``e``: the girder offset).
    These are the frame terms of the girder elements selected as by
    :func:`element_stiffness` (``part="girders"``), in the same rows.

    Returns
    -------
    mom : csr_matrix, shape (n_columns, n_dof)
        Their part of ``bridge.moment_rows``.
    gmom : csr_matrix, shape (n_girders * n_columns, n_dof)
        Their part of ``bridge.girder_moment_rows``.
    """
    ncol, ng = br.x_nodes.size - 1, br.girder_y.size
    ni, gi, ci = _girder_elements(br, _box(x, "x"), _box(y, "y"), girder_index)
    e = float(br.material["girder_offset"])
    off = np.array([0.0, 0.0, -e])
    fr = frame_section_rows(_girder_nodes(br, ni), _girder_nodes(br, ni + 1),
                            br.material["girder"], 0.5, off, off)
    vals = -fr[:, 1] + e * fr[:, 0]
    cols = np.concatenate([6 * ni[:, None] + np.arange(6), 6 * (ni + 1)[:, None]
                           + np.arange(6)], axis=1)
    return (br.free_rows(ci[:, None], cols, vals, ncol),
            br.free_rows((gi * ncol + ci)[:, None], cols, vals, ng * ncol))


def _damaged_moment_rows(bridge: DeckBridge, a: float, x: Any, y: Any, part: str,
                         girder_index: int | None) -> dict[str, Any]:
    """Moment rows of a girder loss ``a``: the damaged frames' terms times ``1 - a``."""
    if part == "deck" or bridge.girder_moment_rows is None or bridge.moment_rows is None:
        return {}
    mom, gmom = girder_moment_terms(bridge, x, y, girder_index)
    return {"moment_rows": (bridge.moment_rows - a * mom).tocsr(),
            "girder_moment_rows": (bridge.girder_moment_rows - a * gmom).tocsr()}


# ---- the damaged copy -----------------------------------------------------------------
def _rayleigh_of(bridge: Bridge) -> tuple[float, float] | None:
    """``(a0, a1)`` with ``C = a0 M + a1 K`` (to round-off), or None."""
    if isinstance(bridge, DeckBridge):
        return tuple(bridge.rayleigh)
    c = bridge.C.tocsr()
    if c.nnz == 0:
        return (0.0, 0.0)
    pat = (abs(bridge.M) + abs(bridge.K) + abs(c)).tocoo()
    r, cc = pat.row, pat.col
    A = np.stack([np.asarray(bridge.M[r, cc]).ravel(), np.asarray(bridge.K[r, cc]).ravel()], 1)
    b = np.asarray(c[r, cc]).ravel()
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    if np.linalg.norm(A @ coef - b) <= 1e-9 * np.linalg.norm(b):
        return float(coef[0]), float(coef[1])
    return None


def _damaged(bridge: Bridge, K: sp.csr_matrix, case: dict[str, Any], **changes: Any) -> Bridge:
    """A new bridge with stiffness ``K`` (and Rayleigh damping re-formed), tagged ``case``."""
    K = K.tocsr()
    K.eliminate_zeros()
    ray = _rayleigh_of(bridge)
    C = bridge.C if ray is None else (ray[0] * bridge.M + ray[1] * K).tocsr()
    label = ", ".join(f"{k}={v}" for k, v in case.items() if k != "case")
    new = dataclasses.replace(bridge, K=K, C=C,
                              name=f"{bridge.name} [damage {case['case']}: {label}]", **changes)
    new.damage_cases = (*getattr(bridge, "damage_cases", ()), dict(case))
    return new


def element_region(bridge: Bridge, alpha: float, x: Any = None, y: Any = None,
                   part: str = "all", girder_index: int | None = None) -> Bridge:
    """Stiffness loss ``alpha`` of the elements of a region (see :func:`element_stiffness`).

    Returns
    -------
    Bridge
        A new bridge ``K_d = K - alpha K_e`` (module docstring).
    """
    a = check_alpha(alpha)
    ke = element_stiffness(bridge, x, y, part, girder_index)
    if ke.nnz == 0:
        raise ValueError(f"the region x={x!r}, y={y!r}, part={part!r} selects no element "
                         f"of {bridge.name!r} (elements are selected by their centre)")
    case = {"case": "element_region", "alpha": a, "x": x, "y": y, "part": part,
            "girder_index": girder_index}
    changes: dict[str, Any] = {}
    if isinstance(bridge, BeamBridge):
        sel, _ = _beam_elements(bridge, _box(x, "x"))
        ei = bridge.EI_elements.copy()
        ei[sel] *= 1.0 - a
        changes["EI_elements"] = ei
    elif isinstance(bridge, DeckBridge):
        changes = _damaged_moment_rows(bridge, a, x, y, part, girder_index)
    return _damaged(bridge, bridge.K - a * ke, case, **changes)


def girder_segment(bridge: Bridge, alpha: float, index: int, x: Any) -> Bridge:
    """Stiffness loss ``alpha`` of girder ``index`` (0-based from ``y_min``) over
    ``x = (x0, x1)`` (m). On a beam: the beam elements over ``x``."""
    if isinstance(bridge, BeamBridge):
        return element_region(bridge, alpha, x=x)
    return element_region(bridge, alpha, x=x, part="girders", girder_index=index)


def girder(bridge: Bridge, alpha: float, index: int) -> Bridge:
    """Stiffness loss ``alpha`` of the whole girder ``index`` (girder decks)."""
    if not isinstance(bridge, DeckBridge) or bridge.girder_y.size == 0:
        raise ValueError(f"damage.girder needs a girder deck; {bridge.name!r} has no girders")
    return element_region(bridge, alpha, part="girders", girder_index=index)


def slab_patch(bridge: Bridge, alpha: float, x: Any, y: Any = None) -> Bridge:
    """Stiffness loss ``alpha`` of the deck shells in the box ``x`` x ``y`` (m)."""
    if not isinstance(bridge, DeckBridge):
        raise ValueError(f"damage.slab_patch needs a slab or girder deck; got "
                         f"{type(bridge).__name__} {bridge.name!r}")
    return element_region(bridge, alpha, x=x, y=y, part="deck")


def _support_dofs(bridge: Bridge) -> tuple[np.ndarray, np.ndarray]:
    """Free DOFs of the elastic vertical supports and their spring stiffness (N/m);
    -1 / 0 for rigid ones."""
    if isinstance(bridge, BeamBridge):
        nodes = np.searchsorted(bridge.x_nodes, bridge.supports_x - 1e-9)
        dofs = bridge.dof_map[nodes, 0]
        kel = _beam_elements(bridge, (-math.inf, math.inf))[1].diagonal()
        kdiag = bridge.K.diagonal()
        k = np.where(dofs >= 0, kdiag[np.maximum(dofs, 0)] - kel[np.maximum(dofs, 0)], 0.0)
        k = np.where(np.abs(k) > 1e-9 * np.abs(kdiag[np.maximum(dofs, 0)]), k, 0.0)
        return np.where(k > 0, dofs, -1), k
    if isinstance(bridge, DeckBridge) and bridge.bearing_stiffness_rows is not None:
        if bridge.bearing_rigid:
            n = bridge.bearing_nodes.size
            return np.full(n, -1), np.zeros(n)
        rows = bridge.bearing_stiffness_rows.tocsr()
        dofs = np.array([rows.indices[rows.indptr[b]] for b in range(rows.shape[0])])
        return dofs, -np.array([rows.data[rows.indptr[b]] for b in range(rows.shape[0])])
    raise ValueError(f"bridge {bridge.name!r} ({type(bridge).__name__}) has no bearing "
                     "data: bearing damage needs a beam or a girder deck")


def bearing(bridge: Bridge, alpha: float, index: int) -> Bridge:
    """Loss ``alpha`` of the vertical stiffness of elastic bearing ``index``.

    Beams: support ``index`` (0-based along x) given as a spring ``kv``. Girder decks:
    bearing ``index`` in :attr:`~vbi_backends.bridges.DeckBridge.bearing_xy` order (support
    by support, girder by girder), built with ``bearing_stiffness``.

    Raises
    ------
    ValueError
        A bad index, or a rigid support (no stiffness to lose).
    """
    a = check_alpha(alpha)
    dofs, k = _support_dofs(bridge)
    if not (isinstance(index, (int, np.integer)) and 0 <= index < dofs.size):
        raise ValueError(f"bearing index must be an integer in [0, {dofs.size - 1}]; "
                         f"got {index!r}")
    if dofs[index] < 0:
        raise ValueError(f"bearing {index} of {bridge.name!r} is rigid: a stiffness loss needs "
                         "an elastic bearing (beam support kv, girder_deck(bearing_stiffness="
                         "...))")
    d = int(dofs[index])
    dk = sp.csr_matrix(([a * k[index]], ([d], [d])), shape=bridge.K.shape)
    changes: dict[str, Any] = {}
    if isinstance(bridge, DeckBridge):
        scale = np.ones(dofs.size)
        scale[index] = 1.0 - a
        changes["bearing_stiffness_rows"] = (sp.diags(scale)
                                             @ bridge.bearing_stiffness_rows).tocsr()
    return _damaged(bridge, bridge.K - dk, {"case": "bearing", "alpha": a, "index": int(index)},
                    **changes)


def modulus(bridge: Bridge, alpha: float) -> Bridge:
    """Uniform loss ``alpha`` of Young's modulus: every element's stiffness times
    ``1 - alpha``, support springs unchanged (imported matrices: the whole ``K``)."""
    a = check_alpha(alpha)
    springs = sp.csr_matrix(bridge.K.shape)
    changes: dict[str, Any] = {}
    if isinstance(bridge, (BeamBridge, DeckBridge)):
        dofs, k = _support_dofs(bridge) if (isinstance(bridge, BeamBridge)
                                            or bridge.bearing_stiffness_rows is not None) \
            else (np.zeros(0, int), np.zeros(0))
        if isinstance(bridge, DeckBridge) and bridge.dofs_per_node == 3:
            # slab line supports: the springs are what the shells do not explain
            resid = (bridge.K - element_stiffness(bridge)).diagonal()
            dofs = np.flatnonzero(np.abs(resid) > 1e-9 * np.abs(bridge.K.diagonal()))
            k = resid[dofs]
        on = dofs >= 0
        springs = sp.csr_matrix((k[on], (dofs[on], dofs[on])), shape=bridge.K.shape)
    if isinstance(bridge, BeamBridge):
        changes["EI_elements"] = bridge.EI_elements * (1.0 - a)
    elif isinstance(bridge, DeckBridge):
        changes = {k: (1.0 - a) * getattr(bridge, k) for k in ("moment_rows",
                                                              "girder_moment_rows")
                   if getattr(bridge, k) is not None}
    K = springs + (1.0 - a) * (bridge.K - springs)
    return _damaged(bridge, K, {"case": "modulus", "alpha": a}, **changes)


def settlement_shape(bridge: Bridge, bearings: Any, delta: float, x: np.ndarray,
                     y: np.ndarray) -> np.ndarray:
    """Static deck shape (m, up +) at deck points from bearing settlements.

    The bearings ``bearings`` (indices into ``bridge.bearing_xy``) move DOWN by ``delta``
    (m); the free DOFs follow statically, ``u = -K^-1 K_b^T d`` with ``K_b`` the bearing
    reaction rows (:meth:`~vbi_backends.bridges.DeckBridge.bearing_reaction_rows`: the
    full stiffness rows of a rigid bearing, ``-k_b`` on an elastic one) and ``d = -delta``
    on the settled bearings. A rigid bearing node itself moves by ``-delta``.

    Parameters
    ----------
    bridge : DeckBridge
        A girder deck (bearing data).
    bearings : int or sequence of int
    delta : float
        Settlement, m (positive down).
    x, y : ndarray, shape (m,)
        Deck points, m.

    Returns
    -------
    ndarray, shape (m,)
    """
    if not isinstance(bridge, DeckBridge) or bridge.bearing_stiffness_rows is None:
        raise ValueError(f"settlement_shape needs a girder deck with bearing data; got "
                         f"{type(bridge).__name__} {bridge.name!r}")
    nb = bridge.bearing_nodes.size
    idx = np.atleast_1d(np.asarray(bearings))
    if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 \
            or idx.max() >= nb:
        raise ValueError(f"bearings must be indices in [0, {nb - 1}]; got {bearings!r}")
    if not math.isfinite(float(delta)):
        raise ValueError(f"delta must be a finite settlement (m, positive down); got {delta!r}")
    d = np.zeros(nb)
    d[idx] = -float(delta)
    import scipy.sparse.linalg as spla

    u = -spla.spsolve(bridge.K.tocsc(), bridge.bearing_stiffness_rows.T @ d)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.broadcast_to(np.atleast_1d(np.asarray(y, dtype=float)), x.shape)
    w = bridge.deck_interpolation(x, y) @ u
    return w + bridge.bearing_direct_load(x, y) @ d


#: case name -> function (the ``case`` key of :func:`apply`)
CASES = {"element_region": element_region, "girder_segment": girder_segment,
         "girder": girder, "slab_patch": slab_patch, "bearing": bearing, "modulus": modulus}


def apply(bridge: Bridge, case: Mapping[str, Any] | None) -> Bridge:
    """Apply a damage case given as data: ``{"case": <name>, "alpha": ..., <keywords>}``
    (``None`` or ``{"case": "healthy"}``: the bridge itself).

    Raises
    ------
    ValueError
        Unknown case name or keyword (the message lists the allowed ones).
    """
    if case is None:
        return bridge
    if not isinstance(case, Mapping) or "case" not in case:
        raise ValueError(f"a damage case must be a table with a 'case' key (one of "
                         f"{['healthy', *CASES]}); got {case!r}")
    name = case["case"]
    if name == "healthy":
        return bridge
    if name not in CASES:
        raise ValueError(f"damage case must be one of {['healthy', *CASES]}; got {name!r}")
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in case.items() if k != "case"}
    try:
        return CASES[name](bridge, **kw)
    except TypeError as e:
        raise ValueError(f"damage case {name!r}: {e}") from None
