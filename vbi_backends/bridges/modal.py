"""A bridge reduced to its lowest natural modes, with the static correction of the rest.

:class:`ModalBridge` replaces a linear bridge by ``k`` of its mass-normalised modes
``Phi``: ``M = I``, ``K = diag(omega^2)``, ``C = Phi^T C Phi`` (or modal damping ratios),
deck rows ``N(x, y) Phi``, so it runs on the coupled solver as any bridge (the ``modal``
backend, :mod:`vbi_backends.backends.modal`). The static correction adds the dropped
modes back as a static response through the residual flexibility

    u = Phi q + R f,     R = K^-1 - Phi Omega^-2 Phi^T

(the static form of the mode-acceleration method), in the wheel compliance and in the
outputs, so the corrected model has the statics of the full model for any number of
modes; :meth:`ModalBridge.recover_outputs` recovers any linear output of the parent from
the modal coordinates with the same rule. Rows of ``K^-1`` are computed lazily, once per
DOF the wheels touch. Linear decks only; the DYNAMIC response of the dropped modes is
neglected. Derivation, costs and convergence: docs/fem.md ("The static correction").
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..backends.factors import band_cholesky
from .base import Bridge, default_output_points

__all__ = ["ModalBridge"]


@dataclass(eq=False)
class ModalBridge(Bridge):
    """A bridge reduced to ``k`` of its modes (module docstring, docs/fem.md).

    Attributes
    ----------
    parent : Bridge
        The full model.
    shapes : ndarray, shape (parent.n_dof, k)
        Mass-normalised mode shapes ``Phi``.
    frequencies : ndarray, shape (k,)
        Natural frequencies, Hz.
    static_correction : bool
        Whether the solver adds the residual flexibility of the dropped modes
        (module docstring; :meth:`static_correction_terms`).
    """

    parent: Bridge | None = None
    shapes: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    static_correction: bool = True

    @classmethod
    def from_bridge(cls, bridge: Bridge, n_modes: int | None = 20, f_max: float | None = None,
                    modal_damping: float | np.ndarray | None = None,
                    static_correction: bool = True) -> ModalBridge:
        """Reduce ``bridge`` to its lowest modes.

        Parameters
        ----------
        bridge : Bridge
        n_modes : int, optional
            Number of modes (capped at ``bridge.n_dof``, with a warning); ignored when ``f_max``
            is given.
        f_max : float, optional
            Frequency cut-off, Hz: every mode with ``f <= f_max``.
        modal_damping : float or array_like, optional
            Modal damping ratio(s); default: project ``bridge.C``.
        static_correction : bool
            Add the residual flexibility of the dropped modes (module docstring).

        Raises
        ------
        ValueError
            Bad ``n_modes`` / ``f_max`` / ``modal_damping`` (named), or no mode
            below ``f_max``.
        """
        if not isinstance(bridge, Bridge):
            raise ValueError(f"bridge must be a Bridge; got {type(bridge).__name__}")
        if not isinstance(static_correction, (bool, np.bool_)):
            raise ValueError(f"static_correction must be True or False; got "
                             f"{static_correction!r}")
        n = bridge.n_dof
        if f_max is not None:
            fm = float(f_max)
            if not (math.isfinite(fm) and fm > 0):
                raise ValueError(f"f_max must be a positive frequency (Hz); got {f_max!r}")
            k = min(20, n)
            while True:
                f, phi = bridge.eigen(k)
                if f[-1] > fm or k == n:
                    break
                k = min(2 * k, n)
            keep = f <= fm
            if not np.any(keep):
                raise ValueError(f"f_max = {fm:g} Hz is below the first natural frequency "
                                 f"{f[0]:.4g} Hz of {bridge.name!r}")
            f, phi = f[keep], phi[:, keep]
        else:
            if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
                raise ValueError(f"n_modes must be an integer >= 1; got {n_modes!r}")
            if n_modes > n:
                warnings.warn(f"n_modes = {n_modes} is more than the {n} DOFs of "
                              f"{bridge.name!r}: using all {n} modes", UserWarning,
                              stacklevel=2)
            f, phi = bridge.eigen(int(min(n_modes, n)))
        omega = 2 * math.pi * f
        k = f.size
        if modal_damping is None:
            cq = phi.T @ (bridge.C @ phi)
            cq = 0.5 * (cq + cq.T)
            # Rayleigh / proportional damping projects to a diagonal matrix: drop the
            # round-off off-diagonal terms so the reduced system stays diagonal (banded)
            tiny = 1e-9 * max(float(np.max(np.abs(np.diag(cq)))), 1e-300)
            cq[np.abs(cq) < tiny] = 0.0
        else:
            z = np.broadcast_to(np.asarray(modal_damping, dtype=float), (k,))
            if np.any(~np.isfinite(z)) or np.any(z < 0):
                raise ValueError(f"modal_damping must be ratios >= 0; got {modal_damping!r}")
            cq = np.diag(2 * z * omega)
        c = sp.csr_matrix(cq)
        c.eliminate_zeros()
        return cls(M=sp.identity(k, format="csr"), K=sp.diags(omega**2).tocsr(), C=c,
                   x_start=bridge.x_start, x_end=bridge.x_end, y_min=bridge.y_min,
                   y_max=bridge.y_max, name=f"{bridge.name} ({k} modes, <= {f[-1]:.4g} Hz)",
                   dimension=bridge.dimension, parent=bridge, shapes=phi, frequencies=f,
                   static_correction=bool(static_correction))

    @property
    def n_modes(self) -> int:
        """Number of retained modes."""
        return self.frequencies.size

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Rows ``N(x, y) Phi``, shape (m, n_modes) (dense rows in sparse storage)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
        return sp.csr_matrix(self._parent_rows(x, y) @ self.shapes)

    def moment_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Rows ``Mrow(x) Phi`` of the parent's bending moment, shape (m, n_modes)."""
        return sp.csr_matrix(self.parent.moment_interpolation(x) @ self.shapes)

    @property
    def has_moments(self) -> bool:
        """Whether the parent provides bending moments."""
        return self.parent is not None and self.parent.has_moments

    def eigen(self, k: int = 6) -> tuple[np.ndarray, np.ndarray]:
        """The retained frequencies (Hz) and unit modal vectors (exact, no solve)."""
        if not (isinstance(k, (int, np.integer)) and 1 <= k <= self.n_modes):
            raise ValueError(f"k must be an integer in [1, {self.n_modes}]; got {k!r}")
        return self.frequencies[:k].copy(), np.eye(self.n_modes)[:, :k]

    def default_output_points(self) -> list[tuple[float, float]]:
        """The parent's default output points (e.g. every midspan of a multi-span deck), so
        that ``modal`` records the same points as ``coupled-fem`` on the same bridge."""
        return default_output_points(self.parent)

    # ---- residual flexibility (static correction) ------------------------------------
    def _flex_state(self) -> dict[str, Any]:
        """The lazily built state of the static correction: the parent's banded Cholesky
        factor, the residual block over the DOFs seen so far, the residual columns of
        output rows."""
        st = self.__dict__.setdefault("_flex", {})
        if "factor" not in st:
            try:
                st["factor"] = band_cholesky(self.parent.K)
            except np.linalg.LinAlgError:
                raise ValueError(f"the stiffness matrix of {self.parent.name!r} is not "
                                 "positive definite (a free or unsupported model?): the "
                                 "static correction needs a supported bridge; use "
                                 "static_correction=False") from None
            st["pos"] = np.full(self.parent.n_dof, -1, dtype=np.int64)
            st["dofs"] = np.zeros(0, dtype=np.int64)
            st["block"] = np.zeros((0, 0))
            st["columns"] = {}
        return st

    def _kinv_columns(self, load: np.ndarray) -> np.ndarray:
        """``K^-1 load`` for load columns (n_dof, m) (LAPACK banded substitutions, which
        solve column by column: a column's bits do not depend on the others in the call,
        so studies stay bit-reproducible whatever the order of their tasks)."""
        perm, lb = self._flex_state()["factor"]
        out = np.empty_like(load)
        for c0 in range(0, load.shape[1], 256):
            sl = slice(c0, c0 + 256)
            out[perm, sl] = sla.cho_solve_banded((lb, True), load[perm, sl])
        return out

    def _residual_columns(self, load: np.ndarray) -> np.ndarray:
        """``R load`` for load columns (n_dof, m): ``K^-1 load - Phi Omega^-2 Phi^T load``."""
        w2 = (2 * math.pi * self.frequencies) ** 2
        return self._kinv_columns(load) - self.shapes @ ((self.shapes.T @ load) / w2[:, None])

    def residual_block(self, dofs: np.ndarray) -> np.ndarray:
        """``R[dofs][:, dofs]`` with ``R = K^-1 - Phi Omega^-2 Phi^T``, shape (m, m), m/N.

        Computed lazily: the parent's ``K`` is factorised once (banded Cholesky after
        RCM, as the solver's effective matrix); the block of ``K^-1`` over every DOF seen
        so far is kept (memory ``n_seen^2`` doubles) and rebuilt (one back-substitution
        per DOF of the union) only when a request brings new DOFs; the modal part is
        subtracted for the requested DOFs.

        Parameters
        ----------
        dofs : ndarray of int, shape (m,)
            Parent DOF indices.
        """
        dofs = np.asarray(dofs, dtype=np.int64)
        st = self._flex_state()
        last = st.get("last")        # the same touched set crossing after crossing (a study)
        if last is not None and np.array_equal(last[0], dofs):
            return last[1]
        pos = st["pos"]
        if np.any(pos[dofs] < 0):
            # new DOFs: the block is rebuilt over the sorted union, every entry as
            # (col_b[a] + col_a[b]) / 2, so its bits do not depend on the order in which
            # the DOFs were met (study tasks may arrive in any order); rare (once per set
            # of wheel paths), so the repeated solves for the known DOFs are affordable
            union = np.union1d(st["dofs"], dofs)
            e = np.zeros((self.parent.n_dof, union.size))
            e[union, np.arange(union.size)] = 1.0
            x = self._kinv_columns(e)[union]
            st["block"] = 0.5 * (x + x.T)
            st["dofs"] = union
            pos[union] = np.arange(union.size)
        p = pos[dofs]
        pt = self.shapes[dofs] / (2 * math.pi * self.frequencies)[None, :]
        sub = st["block"][np.ix_(p, p)] - pt @ pt.T
        sub.flags.writeable = False
        st["last"] = (dofs.copy(), sub)
        return sub

    def residual_flexibility(self, rows_a: sp.spmatrix, rows_b: sp.spmatrix) -> np.ndarray:
        """``A R B^T`` with the residual flexibility ``R = K^-1 - Phi Omega^-2 Phi^T``.

        Parameters
        ----------
        rows_a, rows_b : scipy.sparse matrix, shape (m_a, parent.n_dof), (m_b, parent.n_dof)
            Rows on the parent's DOFs (e.g. ``parent.deck_interpolation``); only the
            DOFs they touch are solved for (:meth:`residual_block`).

        Returns
        -------
        ndarray, shape (m_a, m_b)
            m/N for deflection rows (N m/N for moment rows).
        """
        a, b = sp.csr_matrix(rows_a), sp.csr_matrix(rows_b)
        t = np.unique(np.concatenate([a.indices, b.indices])).astype(np.int64)
        if t.size == 0:
            return np.zeros((a.shape[0], b.shape[0]))
        return np.asarray(a[:, t] @ (b[:, t] @ self.residual_block(t)).T)

    def _output_residual(self, kind: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``R rows^T`` (n_dof, n) of the output rows at points ``a, b`` (deflection) or
        sections ``a`` (moment), cached per point set: studies record the same outputs."""
        st = self._flex_state()
        key = (kind, np.asarray(a, dtype=float).tobytes(), np.asarray(b, dtype=float).tobytes())
        if key not in st["columns"]:
            rows = (self.parent.deck_interpolation(a, b) if kind == "disp"
                    else self.parent.moment_interpolation(a))
            st["columns"][key] = self._residual_columns(np.asarray(sp.csr_matrix(rows).T
                                                                   .toarray(), dtype=float))
        return st["columns"][key]

    def static_correction_terms(self, x: np.ndarray, y: np.ndarray, on_deck: np.ndarray,
                                out_x: np.ndarray, out_y: np.ndarray, moment_x: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The residual-flexibility terms of a crossing (used by the coupled solver).

        Parameters
        ----------
        x, y : ndarray, shape (nt, nw)
            Wheel positions on the deck at every step, m (bridge coordinates).
        on_deck : ndarray of bool, shape (nt, nw)
            Wheels on the deck (the others give zero rows).
        out_x, out_y : ndarray, shape (n_out,)
            Recorded deck points, m.
        moment_x : ndarray, shape (n_mom,)
            Recorded moment sections, m (empty without moments).

        Returns
        -------
        wheels : ndarray, shape (nt, nw, nw)
            ``N_w R N_j^T`` at every step, m/N.
        disp : ndarray, shape (nt, n_out, nw)
            ``N_out R N_w^T``, m/N.
        moment : ndarray, shape (nt, n_mom, nw)
            ``M_row R N_w^T``, N m/N.
        """
        nt, nw = x.shape
        pr = self._parent_rows(np.ravel(x), np.ravel(y))
        pr = (sp.diags(np.ravel(on_deck).astype(float)) @ pr).tocsr()
        pr.eliminate_zeros()
        t = np.unique(pr.indices).astype(np.int64)
        wheels = np.zeros((nt, nw, nw))
        disp = np.zeros((nt, len(out_x), nw))
        mom = np.zeros((nt, len(moment_x), nw))
        if t.size == 0:
            return wheels, disp, mom
        prt = pr[:, t].tocsr()
        wheels = _row_pair_products(prt, self.residual_block(t), nt, nw)
        disp = _wheel_output(prt, self._output_residual("disp", out_x, out_y)[t], nt, nw)
        if len(moment_x):
            mom = _wheel_output(prt, self._output_residual("moment", moment_x, moment_x)[t],
                                nt, nw)
        return wheels, disp, mom

    def recover_outputs(self, rows: sp.spmatrix, q: np.ndarray, x: np.ndarray,
                        y: np.ndarray, on_deck: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Histories of parent output rows recovered from the modal coordinates, with the
        static correction (module docstring) when :attr:`static_correction` is true:

            out(t) = rows Phi q(t) - sum_w rows R N_w(t)^T P_w(t)

        the same rule as the recorded outputs of the run, so any linear output of the
        parent (girder moments, bearing reactions, deflections) is available after a
        ``modal`` run.

        Parameters
        ----------
        rows : scipy.sparse matrix, shape (k, parent.n_dof)
            Output rows on the parent's DOFs (e.g. ``parent.girder_moment_interpolation``).
        q : ndarray, shape (nt, n_modes)
            Modal coordinates (``Result.dof_history`` of a ``modal`` run).
        x, y : ndarray, shape (nt * nw,)
            Wheel positions in bridge coordinates, m, step after step.
        on_deck : ndarray of bool, shape (nt, nw)
        forces : ndarray, shape (nt, nw)
            Contact forces, N (``Result.contact_force``).

        Returns
        -------
        ndarray, shape (nt, k)
            In the unit of the rows (m, N m, N).
        """
        rows = sp.csr_matrix(rows)
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n_modes:
            raise ValueError(f"q must have shape (nt, {self.n_modes}) (the modal coordinates "
                             f"of a run on this reduced bridge); got {q.shape}")
        out = np.asarray(q @ (rows @ self.shapes).T)
        if not self.static_correction:
            return out
        nt, nw = np.shape(forces)
        wheel = self.parent.deck_interpolation(np.ravel(x), np.ravel(y))
        wheel = sp.csr_matrix(wheel.multiply(np.reshape(on_deck, (-1, 1))))
        g = self._residual_columns(np.asarray(rows.T.toarray(), dtype=float))   # (n, k)
        infl = np.asarray(wheel @ g).reshape(nt, nw, -1)
        return out - np.einsum("twk,tw->tk", infl, np.asarray(forces, dtype=float))

    def _parent_rows(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """``parent.deck_interpolation(x, y)``, memoised for the last two point sets (the
        solver asks for the modal rows of the wheels, then of the outputs, then for the
        correction at the same wheel points)."""
        memo = self.__dict__.setdefault("_rows_memo", [])
        for mx_, my_, rows in memo:
            if mx_.shape == x.shape and np.array_equal(mx_, x) and np.array_equal(my_, y):
                return rows
        rows = self.parent.deck_interpolation(x, y).tocsr()
        memo.insert(0, (np.array(x, dtype=float), np.array(y, dtype=float), rows))
        del memo[2:]
        return rows


def _wheel_output(rows: sp.csr_matrix, g: np.ndarray, nt: int, nw: int) -> np.ndarray:
    """``(rows @ g)`` reshaped to (nt, n_out, nw): output-wheel residual terms per step."""
    return np.ascontiguousarray(np.asarray(rows @ g).reshape(nt, nw, -1).transpose(0, 2, 1))


def _row_pair_products(rows: sp.csr_matrix, r: np.ndarray, nt: int, nw: int) -> np.ndarray:
    """``rows_(n,w) r rows_(n,j)^T`` for every step ``n`` and wheel pair, shape (nt, nw, nw).

    ``rows`` (nt * nw, m) has a few nonzeros per row (the element's shape functions):
    padded to ``p`` entries, each step gathers the ``(nw p)^2`` entries of ``r`` its rows
    touch and contracts them with the row values, ``V^T g V`` (``V`` the (nw p, nw)
    block-diagonal matrix of the values), in chunks of steps (workspace <= ~16 MB).
    """
    cnt = np.diff(rows.indptr)
    p = max(int(cnt.max(initial=0)), 1)
    idx = np.zeros((rows.shape[0], p), dtype=np.int64)
    val = np.zeros((rows.shape[0], p))
    slot = np.arange(rows.nnz) - np.repeat(rows.indptr[:-1], cnt)
    rid = np.repeat(np.arange(rows.shape[0]), cnt)
    idx[rid, slot] = rows.indices
    val[rid, slot] = rows.data
    k = nw * p
    idx = idx.reshape(nt, k)
    val = val.reshape(nt, k)
    m = r.shape[0]
    rf = np.ascontiguousarray(r).ravel()
    out = np.empty((nt, nw, nw))
    step = max(1, 2_000_000 // (k * k))
    for n0 in range(0, nt, step):
        n1 = min(nt, n0 + step)
        i = idx[n0:n1]
        g = rf[i[:, :, None] * m + i[:, None, :]]                  # (c, k, k)
        vv = np.zeros((n1 - n0, k, nw))
        for w in range(nw):
            vv[:, w * p:(w + 1) * p, w] = val[n0:n1, w * p:(w + 1) * p]
        out[n0:n1] = np.matmul(np.matmul(vv.transpose(0, 2, 1), g), vv)
    return out
