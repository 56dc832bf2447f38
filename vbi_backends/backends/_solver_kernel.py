"""The numba time-stepping kernels of :mod:`vbi_backends.backends._solver`.

Module-level ``@njit(cache=True)`` functions (not closures) so that numba's
on-disk cache is valid across processes (a closure's free variables, jitted helpers,
would make every new process miss the cache and recompile the kernel). Imported
lazily by ``_solver._kernel()`` (numba is only imported when a simulation runs).
Constant arguments between kernels are passed typed
(``np.bool_(True)``, ``np.int64(0)``): a bare literal makes numba compile one more
specialization of the callee per constant value, for the same machine code. The helpers
only called from other kernels are compiled without a CPython wrapper
(``no_cpython_wrapper=True``: less to compile on the first run; they cannot be called
from Python).

The inputs of :func:`run` are grouped in namedtuples (numba passes them as
typed tuples of arrays): :class:`Deck` (the band factor and the bridge matrices,
all in the factor's DOF order), :class:`Rows` (the interpolation rows of the
wheels, outputs and moments, the known deck loads), :class:`Vehicles` (the
vehicle matrices, tyres and road), :class:`Params` (scalars), :class:`State`
(the state at the first step of a call, updated in place), :class:`Influence`
(the influence columns ``Khat^-1 e_k`` of the DOFs the wheel rows touch in the steps of
the call, the static-correction compliance) and :class:`Outputs` (the histories, written in
place).
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np
from numba.np.linalg import _LAPACK, ensure_lapack

ensure_lapack()
#: LAPACK ``?gesv`` through numba's helper (the routine ``np.linalg.solve`` calls):
#: ``(kind, n, nrhs, a, lda, ipiv, b, ldb) -> info``, ``kind`` ``ord("d")``.
_xgesv = _LAPACK().numba_xgesv(nb.float64)

__all__ = ["Deck", "Influence", "Outputs", "Params", "Rows", "State", "Vehicles",
           "band_solve", "begin", "begin_stage", "correct", "correct_stage", "predict",
           "predict_stage", "run", "workspace"]

#: Band factor transposed (``LT[k, d] = L[k + d, k]``) and the csr arrays of M, C, K.
Deck = namedtuple("Deck", "LT Mp Mi Mv Cp Ci Cv Kp Ki Kv")
#: csr arrays of the wheel rows (``nt * nw`` rows, step-major), of the outputs, of the
#: moments and of the known deck loads (``nt`` rows, N).
Rows = namedtuple("Rows", "Np Ni Nv Op Oi Ov Qp Qi Qv Dp Di Dv")
#: Vehicle matrices (block diagonal), wheel map, tyres, road under the wheels, loads.
Vehicles = namedtuple("Vehicles", "M C K Kinv W H kt ct P0 is_force road road_rate fv")
#: Scalars: Newmark/HHT constants, step, iteration cap and switches.
Params = namedtuple("Params", "beta gamma alpha dt max_iter skip_rest use_rc store_hist")
#: Bridge, vehicle and contact state (arrays, updated in place); ``at_rest`` shape (1,).
State = namedtuple("State", "u v a q qd qdd P contact Pn at_rest")
#: Influence columns ``Z[i] = Khat^-1 e_k`` (n) of the touched DOFs ``k`` with
#: ``Zmap[k] = i`` (-1 elsewhere); ``Rc`` the static-correction contact compliance
#: (nt, nw, nw).
Influence = namedtuple("Influence", "Z Zmap Rc")
#: Time histories (nt rows) and the active-set iterations per step.
Outputs = namedtuple("Outputs", "disp mom P contact q qdd hist n_iter")


@nb.njit(cache=True)
def band_solve(LT, b, out):
    """Solve ``L L^T out = b`` with the lower band factor stored TRANSPOSED,
    ``LT[k, d] = L[k + d, k]`` (shape (n, p + 1), C order), so that both
    substitutions run over contiguous memory."""
    n = b.shape[0]
    p = LT.shape[1] - 1
    for i in range(n):
        out[i] = b[i]
    for k in range(n):
        xk = out[k] / LT[k, 0]
        out[k] = xk
        dmax = p if k + p < n else n - 1 - k
        for d in range(1, dmax + 1):
            out[k + d] -= LT[k, d] * xk
    for i in range(n - 1, -1, -1):
        s = out[i]
        dmax = p if i + p < n else n - 1 - i
        for d in range(1, dmax + 1):
            s -= LT[i, d] * out[i + d]
        out[i] = s / LT[i, 0]


@nb.njit(cache=True)
def band_solve_multi(LT, B, k0):
    """Solve ``L L^T X = B`` in place for a block of right-hand sides ``B`` (n, m), C
    order, whose rows before ``k0`` are zero (the forward substitution starts there).
    The factor is read once per block, not once per right-hand side."""
    n = B.shape[0]
    m = B.shape[1]
    p = LT.shape[1] - 1
    for k in range(k0, n):
        piv = LT[k, 0]
        for j in range(m):
            B[k, j] /= piv
        dmax = p if k + p < n else n - 1 - k
        for d in range(1, dmax + 1):
            c = LT[k, d]
            for j in range(m):
                B[k + d, j] -= c * B[k, j]
    for i in range(n - 1, -1, -1):
        dmax = p if i + p < n else n - 1 - i
        for d in range(1, dmax + 1):
            c = LT[i, d]
            for j in range(m):
                B[i, j] -= c * B[i + d, j]
        piv = LT[i, 0]
        for j in range(m):
            B[i, j] /= piv


@nb.njit(cache=True, no_cpython_wrapper=True)
def csr_mv(ptr, idx, val, x, out, scale, accumulate):
    n = ptr.shape[0] - 1
    for i in range(n):
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            s += val[k] * x[idx[k]]
        if accumulate:
            out[i] += scale * s
        else:
            out[i] = scale * s


@nb.njit(cache=True, no_cpython_wrapper=True)
def copy(src, dst):
    """``dst[:] = src`` for 1-D arrays of one size (an element loop: a slice assignment
    compiles numba's shape-mismatch message, seconds on the first run)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@nb.njit(cache=True, no_cpython_wrapper=True)
def row_dot(ptr, idx, val, r, x):
    s = 0.0
    for k in range(ptr[r], ptr[r + 1]):
        s += val[k] * x[idx[k]]
    return s


@nb.njit(cache=True, no_cpython_wrapper=True)
def csr_mm2(ptr, idx, val, X, ptr2, idx2, val2, Y, scale2, acc, acc2, out):
    """``out = A X + scale2 A2 Y`` for csr ``A``, ``A2`` (n, n) and blocks ``X``, ``Y``
    (n, k), C order: each matrix is read once for the ``k`` columns. Per entry the sums
    run in the order of :func:`csr_mv` (the same floating-point result as ``k`` calls)."""
    n = ptr.shape[0] - 1
    k = X.shape[1]
    if k == 1:   # one sample (a single crossing): the two products as csr_mv does them
        o = out.reshape(n)
        csr_mv(ptr, idx, val, X.reshape(n), o, 1.0, np.bool_(False))
        csr_mv(ptr2, idx2, val2, Y.reshape(n), o, scale2, np.bool_(True))
        return
    for i in range(n):
        for j in range(k):
            acc[j] = 0.0
            acc2[j] = 0.0
        for m in range(ptr[i], ptr[i + 1]):
            c = idx[m]
            a = val[m]
            for j in range(k):
                acc[j] += a * X[c, j]
        for m in range(ptr2[i], ptr2[i + 1]):
            c = idx2[m]
            a = val2[m]
            for j in range(k):
                acc2[j] += a * Y[c, j]
        for j in range(k):
            out[i, j] = 1.0 * acc[j]
            out[i, j] += scale2 * acc2[j]


@nb.njit(cache=True, no_cpython_wrapper=True)
def col_add(ptr, idx, val, r, scale, out, j):
    """``out[:, j] += scale * row r`` of a csr matrix (scattered into column ``j``)."""
    for k in range(ptr[r], ptr[r + 1]):
        out[idx[k], j] += scale * val[k]


@nb.njit(cache=True, no_cpython_wrapper=True)
def bridge_rhs(dk, rows, veh, st, prm, n, TM, TC, acc, bu, B):
    """The bridge right-hand sides of step n -> n+1 of every sample without the unknown
    contact forces (column ``s`` of ``B`` (n_dof, ns)), and the Newmark rate predictors
    ``bu`` (ns, n_dof) (``u'[n+1] = c1 u[n+1] + bu``). ``M`` and ``C`` are read once for
    the block (``TM``, ``TC`` (n_dof, ns) and ``acc`` (2, ns) scratch)."""
    beta, gamma, alpha, dt = prm.beta, prm.gamma, prm.alpha, prm.dt
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
    ap = 1.0 + alpha
    ns, nb_ = st.u.shape[0], st.u.shape[1]
    for s in range(ns):
        u, v, a = st.u[s], st.v[s], st.a[s]
        for i in range(nb_):
            TM[i, s] = c0 * u[i] + v[i] / (beta * dt) + (0.5 / beta - 1.0) * a[i]
            TC[i, s] = c1 * u[i] + (gamma / beta - 1.0) * v[i] \
                + dt * (0.5 * gamma / beta - 1.0) * a[i]
            bu[s, i] = -c1 * u[i] + (1.0 - gamma / beta) * v[i] \
                + dt * (1.0 - 0.5 * gamma / beta) * a[i]
    csr_mm2(dk.Mp, dk.Mi, dk.Mv, TM, dk.Cp, dk.Ci, dk.Cv, TC, ap, acc[0], acc[1], B)
    nw = st.P.shape[1]
    r0 = n * nw
    r1 = (n + 1) * nw
    for s in range(ns):
        if alpha != 0.0:
            csr_mv(dk.Cp, dk.Ci, dk.Cv, st.v[s], B[:, s], alpha, np.bool_(True))
            csr_mv(dk.Kp, dk.Ki, dk.Kv, st.u[s], B[:, s], alpha, np.bool_(True))
            for w in range(nw):
                col_add(rows.Np, rows.Ni, rows.Nv, r0 + w, alpha * st.Pn[s, w], B, s)
            col_add(rows.Dp, rows.Di, rows.Dv, n, -alpha, B, s)
        col_add(rows.Dp, rows.Di, rows.Dv, n + 1, ap, B, s)   # known deck loads
        for w in range(nw):   # moving forces: known wheel loads
            if veh.is_force[w]:
                col_add(rows.Np, rows.Ni, rows.Nv, r1 + w, -ap * veh.P0[w], B, s)


@nb.njit(cache=True, no_cpython_wrapper=True)
def vehicle_predictor(veh, st, prm, n, tmv, tcv, rv, qh, bq):
    """The vehicles' displacement at n+1 without the unknown contact forces (``qh``) and
    their Newmark rate predictor ``bq``."""
    beta, gamma, alpha, dt = prm.beta, prm.gamma, prm.alpha, prm.dt
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
    ap = 1.0 + alpha
    q, qd, qdd = st.q, st.qd, st.qdd
    nv = q.shape[0]
    nw = st.P.shape[0]
    for i in range(nv):
        tmv[i] = c0 * q[i] + qd[i] / (beta * dt) + (0.5 / beta - 1.0) * qdd[i]
        tcv[i] = c1 * q[i] + (gamma / beta - 1.0) * qd[i] \
            + dt * (0.5 * gamma / beta - 1.0) * qdd[i]
        bq[i] = -c1 * q[i] + (1.0 - gamma / beta) * qd[i] \
            + dt * (1.0 - 0.5 * gamma / beta) * qdd[i]
    for i in range(nv):
        s = 0.0
        for j in range(nv):
            s += veh.M[i, j] * tmv[j] + ap * veh.C[i, j] * tcv[j] \
                + alpha * (veh.C[i, j] * qd[j] + veh.K[i, j] * q[j])
        for w in range(nw):
            s += veh.W[w, i] * (-ap * veh.P0[w] - alpha * (st.Pn[w] - veh.P0[w]))
        rv[i] = s + ap * veh.fv[n + 1, i] - alpha * veh.fv[n, i]  # external vehicle loads
    for i in range(nv):
        s = 0.0
        for j in range(nv):
            s += veh.Kinv[i, j] * rv[j]
        qh[i] = s


@nb.njit(cache=True, no_cpython_wrapper=True)
def pair_compliance(rows, r_w, r_j, Z, Zmap):
    """``N_w Khat^-1 N_j^T`` from the influence columns of the touched DOFs."""
    s = 0.0
    for k in range(rows.Np[r_w], rows.Np[r_w + 1]):
        zk = Zmap[rows.Ni[k]]
        for m in range(rows.Np[r_j], rows.Np[r_j + 1]):
            s += rows.Nv[k] * rows.Nv[m] * Z[zk, rows.Ni[m]]
    return s


@nb.njit(cache=True, no_cpython_wrapper=True)
def contact_terms(rows, veh, st, prm, infl, n, ondeck, uh, bu, qh, bq, sh, e, ke, A):
    """The contact Schur complement of step n+1: gap predictors ``sh``, free forces
    ``e``, effective tyre stiffness ``ke`` and compliance ``A`` (nw, nw)."""
    c1 = prm.gamma / (prm.beta * prm.dt)
    ap = 1.0 + prm.alpha
    nw = st.P.shape[0]
    nv = st.q.shape[0]
    r1 = (n + 1) * nw
    for w in range(nw):
        if veh.is_force[w]:
            continue
        sw = row_dot(rows.Np, rows.Ni, rows.Nv, r1 + w, uh)
        bw = row_dot(rows.Np, rows.Ni, rows.Nv, r1 + w, bu)
        for i in range(nv):
            sw -= veh.W[w, i] * qh[i]
            bw -= veh.W[w, i] * bq[i]
        sh[w] = sw
        ke[w] = veh.kt[w] + veh.ct[w] * c1
        e[w] = veh.P0[w] + veh.kt[w] * veh.road[n + 1, w] \
            + veh.ct[w] * veh.road_rate[n + 1, w] + veh.ct[w] * bw
        for j in range(nw):
            if veh.is_force[j]:
                A[w, j] = 0.0
                if prm.use_rc:   # static correction: the known moving force's residual
                    sh[w] -= infl.Rc[n + 1, w, j] * veh.P0[j]
                continue
            s = 0.0
            if ondeck[w] and ondeck[j]:
                s = pair_compliance(rows, r1 + w, r1 + j, infl.Z, infl.Zmap)
            if prm.use_rc:       # static correction: residual compliance through kt
                s += infl.Rc[n + 1, w, j] / ap
            for i in range(nv):
                s += veh.W[w, i] * veh.H[i, j]
            A[w, j] = s


@nb.njit(cache=True, no_cpython_wrapper=True)
def gesv(St, f):
    """Solve ``S x = f`` in place (``f`` becomes ``x``) for ``St`` the matrix ``S`` in
    Fortran order (C-order ``S.T``, overwritten), by LAPACK ``dgesv`` (LU with partial
    pivoting) as ``np.linalg.solve`` calls it, without its argument checks and copies."""
    n = f.shape[0]
    for i in range(n):
        if not np.isfinite(f[i]):
            raise ValueError("Array must not contain infs or NaNs.")
        for j in range(n):
            if not np.isfinite(St[i, j]):
                raise ValueError("Array must not contain infs or NaNs.")
    ipiv = np.empty(n, dtype=np.int32)
    info = _xgesv(np.int8(100), n, np.int64(1), St.ctypes, n, ipiv.ctypes, f.ctypes, n)
    if info != 0 or ipiv.shape[0] != St.shape[0]:   # (keeps ipiv and St alive)
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")


@nb.njit(cache=True, no_cpython_wrapper=True)
def active_set(veh, prm, contact, sh, e, ke, A, P):
    """Unilateral contact forces ``P`` of the step: the active set iterated to
    consistency (tensile wheels lift off, penetrating lifted wheels land). Updates
    ``contact``; returns the iteration count."""
    ap = 1.0 + prm.alpha
    nw = P.shape[0]
    is_force = veh.is_force
    act = contact.copy()
    it = 0
    while True:
        it += 1
        na = 0
        for w in range(nw):
            if act[w] and not is_force[w]:
                na += 1
        ids = np.empty(na, dtype=np.int64)
        m = 0
        for w in range(nw):
            if act[w] and not is_force[w]:
                ids[m] = w
                m += 1
        for w in range(nw):
            if not is_force[w]:
                P[w] = 0.0
        if na > 0:
            St = np.empty((na, na))   # the matrix S transposed: S in Fortran order
            f = np.empty(na)
            for i1 in range(na):
                wi = ids[i1]
                for j1 in range(na):
                    St[j1, i1] = ap * ke[wi] * A[wi, ids[j1]]
                St[i1, i1] += 1.0
                f[i1] = e[wi] + ke[wi] * sh[wi]
            gesv(St, f)
            for i1 in range(na):
                P[ids[i1]] = f[i1]
        changed = False
        for w in range(nw):
            if is_force[w]:
                continue
            if act[w]:
                if P[w] < 0.0:
                    act[w] = False
                    changed = True
            else:
                s = sh[w]
                for j in range(nw):
                    if act[j] and not is_force[j]:
                        s -= ap * A[w, j] * P[j]
                if e[w] + ke[w] * s > 0.0:
                    act[w] = True
                    changed = True
        if not changed or it >= prm.max_iter:
            break
    for w in range(nw):
        if not is_force[w] and not act[w]:
            P[w] = 0.0
        contact[w] = act[w] or is_force[w]
    return it


@nb.njit(cache=True, no_cpython_wrapper=True)
def newmark_update(x, xd, xdd, xnew, prm):
    """Newmark update of displacement ``x``, rate ``xd``, acceleration ``xdd`` to
    the new displacement ``xnew`` (in place)."""
    beta, gamma, dt = prm.beta, prm.gamma, prm.dt
    c0 = 1.0 / (beta * dt * dt)
    for i in range(x.shape[0]):
        an = c0 * (xnew[i] - x[i]) - xd[i] / (beta * dt) - (0.5 / beta - 1.0) * xdd[i]
        xd[i] = xd[i] + dt * ((1.0 - gamma) * xdd[i] + gamma * an)
        xdd[i] = an
        x[i] = xnew[i]


@nb.njit(cache=True, no_cpython_wrapper=True)
def record(rows, st, out, n, quiet, store_hist):
    """Write the outputs of step ``n``."""
    if quiet:
        out.disp[n, :] = 0.0
        out.mom[n, :] = 0.0
    else:
        csr_mv(rows.Op, rows.Oi, rows.Ov, st.u, out.disp[n], 1.0, np.bool_(False))
        csr_mv(rows.Qp, rows.Qi, rows.Qv, st.u, out.mom[n], 1.0, np.bool_(False))
    copy(st.P, out.P[n])
    copy(st.contact, out.contact[n])
    copy(st.q, out.q[n])
    copy(st.qdd, out.qdd[n])
    if store_hist:
        copy(st.u, out.hist[n])


@nb.njit(cache=True, no_cpython_wrapper=True)
def sample(veh, st, out, s):
    """The views of sample ``s`` of the stacked vehicle road, state and outputs."""
    v = Vehicles(veh.M, veh.C, veh.K, veh.Kinv, veh.W, veh.H, veh.kt, veh.ct, veh.P0,
                 veh.is_force, veh.road[s], veh.road_rate[s], veh.fv)
    x = State(st.u[s], st.v[s], st.a[s], st.q[s], st.qd[s], st.qdd[s], st.P[s],
              st.contact[s], st.Pn[s], st.at_rest)
    o = Outputs(out.disp[s], out.mom[s], out.P[s], out.contact[s], out.q[s], out.qdd[s],
                out.hist[s], out.n_iter[s])
    return v, x, o


@nb.njit(cache=True, no_cpython_wrapper=True)
def contact_step(rows, veh, prm, st, infl, out, n, quiet, uh, bu, work):
    """Step n -> n+1 of one sample after the bridge predictor ``uh``, ``bu``: contact
    forces, deck update from the influence columns, vehicle update, record."""
    tmv, tcv, rv, qh, qnew, bq, sh, e, ke, A, ondeck = work
    nb_ = st.u.shape[0]
    nw = st.P.shape[0]
    nv = st.q.shape[0]
    ap = 1.0 + prm.alpha
    r1 = (n + 1) * nw
    for w in range(nw):
        ondeck[w] = rows.Np[r1 + w + 1] > rows.Np[r1 + w]
    vehicle_predictor(veh, st, prm, n, tmv, tcv, rv, qh, bq)
    contact_terms(rows, veh, st, prm, infl, n, ondeck, uh, bu, qh, bq, sh, e, ke, A)
    out.n_iter[n] = active_set(veh, prm, st.contact, sh, e, ke, A, st.P)
    if not quiet:
        # u = uh - (1 + alpha) sum_w P_w Khat^-1 N_w^T, from the influence columns
        for w in range(nw):
            if ondeck[w] and not veh.is_force[w] and st.P[w] != 0.0:
                for k in range(rows.Np[r1 + w], rows.Np[r1 + w + 1]):
                    zr = infl.Zmap[rows.Ni[k]]
                    cf = ap * st.P[w] * rows.Nv[k]
                    for i in range(nb_):
                        uh[i] -= cf * infl.Z[zr, i]
        newmark_update(st.u, st.v, st.a, uh, prm)
    for i in range(nv):
        s = qh[i]
        for w in range(nw):
            s += ap * veh.H[i, w] * st.P[w]
        qnew[i] = s
    newmark_update(st.q, st.qd, st.qdd, qnew, prm)
    for w in range(nw):
        st.Pn[w] = st.P[w]
    record(rows, st, out, n + 1, quiet, prm.store_hist)


@nb.njit(cache=True)
def workspace(ns, nb_, nv, nw):
    """The scratch arrays of :func:`predict` and :func:`correct`: ``(TM, TC, rhs, B, uh,
    bu, work, acc)`` for ``ns`` samples, ``nb_`` bridge and ``nv`` vehicle DOFs, ``nw``
    wheels (``B`` (nb_, ns) holds the right-hand sides, then the solutions, one column per
    sample; ``TM``, ``TC`` (nb_, ns), ``rhs`` (nb_,) and ``acc`` (2, ns) are scratch)."""
    work = (np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv),
            np.empty(nv), np.zeros(nw), np.zeros(nw), np.zeros(nw), np.zeros((nw, nw)),
            np.zeros(nw, dtype=np.bool_))
    return (np.empty((nb_, ns)), np.empty((nb_, ns)), np.empty(nb_), np.empty((nb_, ns)),
            np.zeros((ns, nb_)), np.zeros((ns, nb_)), work, np.empty((2, ns)))


@nb.njit(cache=True, no_cpython_wrapper=True)
def begin_stage(rows, veh, prm, st, out):
    """Record step 0 of every sample and set ``st.at_rest`` (the skip is on and every
    sample's bridge starts exactly at rest)."""
    at_rest = prm.skip_rest
    for s in range(st.u.shape[0]):
        _, st_s, out_s = sample(veh, st, out, s)
        record(rows, st_s, out_s, np.int64(0), np.bool_(False), prm.store_hist)
        for i in range(st.u.shape[1]):
            if st_s.u[i] != 0.0 or st_s.v[i] != 0.0 or st_s.a[i] != 0.0:
                at_rest = False
                break
    st.at_rest[0] = at_rest


@nb.njit(cache=True, no_cpython_wrapper=True)
def predict_stage(dk, rows, veh, prm, st, out, n, ws):
    """First half of step n -> n+1: True if the step is quiet (the bridge exactly at rest
    and no wheel row nor deck load on the deck at n and n+1: its bridge work is skipped);
    otherwise the bridge right-hand side of sample ``s`` in column ``s`` of ``ws[3]``
    (``B``), to be overwritten by its solution ``Khat^-1 B`` before :func:`correct`."""
    B = ws[3]
    nw = st.P.shape[1]
    r0 = n * nw          # rows of N at step n
    r1 = (n + 1) * nw    # rows of N at step n+1
    quiet = st.at_rest[0] and rows.Np[r1 + nw] == rows.Np[r0] and rows.Dp[n + 2] == rows.Dp[n]
    if not quiet:
        st.at_rest[0] = False
        bridge_rhs(dk, rows, veh, st, prm, n, ws[0], ws[1], ws[7], ws[5], B)
    return quiet


@nb.njit(cache=True, no_cpython_wrapper=True)
def correct_stage(rows, veh, prm, st, infl, out, n, quiet, ws):
    """Second half of step n -> n+1, after :func:`predict` and the solve of ``B``: per
    sample, the contact forces (its own active set) and the deck, vehicle and output
    updates (:func:`contact_step`)."""
    B, uh, bu, work = ws[3], ws[4], ws[5], ws[6]
    for s in range(st.u.shape[0]):
        if not quiet:
            copy(B[:, s], uh[s])
        v_s, st_s, out_s = sample(veh, st, out, s)
        contact_step(rows, v_s, prm, st_s, infl, out_s, n, quiet, uh[s], bu[s], work)


@nb.njit(cache=True)
def run(dk, rows, veh, prm, st, infl, out, n0, n1):
    """Advance steps ``n0 -> n1`` (``n`` to ``n + 1`` for ``n`` in ``[n0, n1)``) of
    ``k`` samples that share the deck, the wheel rows and the vehicles and differ in
    their road (state, road and outputs stacked along a leading sample axis), with the
    band factor ``dk.LT``.

    Per step (:func:`predict`, solve, :func:`correct`): the bridge right-hand sides and
    one back-substitution for the block of ``k`` samples (``uh``; the factor is read once
    per step); per sample, the contact Schur complement from the influence columns of the
    touched DOFs, the contact forces (its own active set), the deck update ``u = uh - (1
    + alpha) sum_w P_w Khat^-1 N_w^T`` from the same columns (``nnz(N_w) * n`` per pushing
    wheel). While the bridge is exactly at rest and no wheel (nor deck load) is on the
    deck at ``n`` and ``n + 1``, the bridge work is skipped (bit-identical: it would
    reproduce zeros). Returns the skipped steps. A factor held outside numba (a sparse
    solver) runs the same three stages from Python (``_solver._run_steps``).
    """
    ns = st.u.shape[0]
    ws = workspace(ns, st.u.shape[1], st.q.shape[1], st.P.shape[1])
    if n0 == 0:
        begin_stage(rows, veh, prm, st, out)
    n_quiet = 0
    for n in range(n0, n1):
        quiet = predict_stage(dk, rows, veh, prm, st, out, n, ws)
        if quiet:
            n_quiet += 1
        elif ns == 1:   # the one-sample solve: B -> rhs -> uh[0] -> B
            copy(ws[3][:, 0], ws[2])
            band_solve(dk.LT, ws[2], ws[4][0])
            copy(ws[4][0], ws[3][:, 0])
        else:
            band_solve_multi(dk.LT, ws[3], np.int64(0))
        correct_stage(rows, veh, prm, st, infl, out, n, quiet, ws)
    return n_quiet


# The stages callable from Python (a factor held outside numba: ``_solver._run_steps``),
# compiled only when used; ``run`` calls the stages above, which have no CPython wrapper
# (less to compile on the first run).
@nb.njit(cache=True)
def begin(rows, veh, prm, st, out):
    """:func:`begin_stage` from Python."""
    begin_stage(rows, veh, prm, st, out)


@nb.njit(cache=True)
def predict(dk, rows, veh, prm, st, out, n, ws):
    """:func:`predict_stage` from Python."""
    return predict_stage(dk, rows, veh, prm, st, out, n, ws)


@nb.njit(cache=True)
def correct(rows, veh, prm, st, infl, out, n, quiet, ws):
    """:func:`correct_stage` from Python."""
    correct_stage(rows, veh, prm, st, infl, out, n, quiet, ws)
