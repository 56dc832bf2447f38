"""The factorisations of the coupled solver (issue 16): band, SuperLU, PARDISO.

Each factor is checked against a dense solve (numpy's LAPACK, outside the code under
test); a crossing with lift-off gives the same histories with every factorisation (the
band path is itself verified against independent references: the dense monolithic
Newmark test and the validation cases); the choice, the missing extra and the memory
guard are checked on inputs built here.
"""

from __future__ import annotations

import importlib.util
import textwrap

import numpy as np
import pytest
import scipy.sparse as sp

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends.backends import _solver, factors, simulate_batch
from vbi_backends.bridges.deck import slab
from vbi_backends.cli import main

SPARSE = ["superlu"] + (["pardiso"] if importlib.util.find_spec("pypardiso") else [])
KINDS = ["band", *SPARSE]


def _spd(n_side: int = 18, seed: int = 3) -> sp.csr_matrix:
    """A 2D five-point Laplacian (n_side^2 unknowns) + a random positive diagonal, in a
    random numbering (so that RCM and the fill-reducing orderings have work to do)."""
    lap1 = sp.diags([-np.ones(n_side - 1), 2 * np.ones(n_side), -np.ones(n_side - 1)],
                    [-1, 0, 1])
    eye = sp.identity(n_side)
    a = sp.kron(lap1, eye) + sp.kron(eye, lap1)
    rng = np.random.default_rng(seed)
    a = a + sp.diags(rng.uniform(0.1, 1.0, a.shape[0]))
    p = rng.permutation(a.shape[0])
    return sp.csr_matrix(a)[p][:, p].tocsr()


@pytest.mark.parametrize("kind", KINDS)
def test_factor_solves_like_a_dense_solve(kind):
    a = _spd()
    b = np.random.default_rng(0).standard_normal((a.shape[0], 3))
    fac = factors.factorise(a, kind)
    assert fac.kind == kind and fac.nnz > 0
    x_ref = np.linalg.solve(a.toarray(), b)
    # cond(a) ~ 1e3: a backward-stable solve is accurate to ~cond * eps ~ 1e-13
    assert np.allclose(fac.solve_original(b), x_ref, rtol=0, atol=1e-11 * np.abs(x_ref).max())
    cols = fac.columns(np.array([0, 5, 17]))   # Khat^-1 e_k in the factor's order
    inv = np.linalg.inv(a.toarray())[np.ix_(fac.perm, fac.perm)]
    assert np.allclose(cols, inv[[0, 5, 17]], rtol=0, atol=1e-12 * np.abs(inv).max())


@pytest.mark.skipif("pardiso" not in SPARSE, reason="needs the pardiso extra")
def test_pardiso_back_substitution_equals_pypardiso_solve():
    # the direct phase-33 call of factors._pardiso (indices converted once) computes what
    # pypardiso's public solve computes, bit for bit; without the solver attributes it
    # falls back to that solve
    import pypardiso

    a = _spd(14, seed=5)
    upper = sp.triu(a, format="csr")
    upper.sort_indices()
    ps = pypardiso.PyPardisoSolver(mtype=2)
    ps.factorize(upper)
    b = np.random.default_rng(1).standard_normal((a.shape[0], 5))
    lean = factors._pardiso_solve_phase(ps, upper)
    ref = ps.solve(upper, b.copy())
    for rhs in (b, np.ascontiguousarray(b[:, :1]), b[:, 2]):   # block, one column, 1D
        assert np.array_equal(lean(rhs.copy()), ps.solve(upper, rhs.copy()))

    class Bare:   # no libmkl / pt / iparm: the public solve
        def solve(self, A, B):
            return ps.solve(A, B)

    assert np.array_equal(factors._pardiso_solve_phase(Bare(), upper)(b.copy()), ref)
    ps.free_memory(everything=True)


def test_sparse_factor_of_an_indefinite_matrix_is_refused():
    a = _spd() - 5.0 * sp.identity(18 * 18)   # eigenvalues down to about -4.9
    with pytest.raises(ValueError, match="not positive definite"):
        factors.factorise(a, "band")
    if "pardiso" in SPARSE:
        with pytest.raises(ValueError, match="not positive definite"):
            factors.factorise(a, "pardiso")


def _crossings(n: int = 2) -> list[vbi.Scenario]:
    """The H20-44 over a slab on rough two-track roads, with a bump that makes the
    wheels lift off (exercises the active set), ``n`` roads (one cell)."""
    br = slab(12.0, 6.0, 0.5, E=3.5e10, nu=0.2, density=2500.0, mesh=(16, 8), damping=0.02)
    veh = vbi.vehicles.h20_44()
    out = []
    for seed in range(n):
        tr = rs.tracks(rs.ISO8608("C"), offsets=[-0.915, 0.915], length=80.0, dx=0.05,
                       seed=seed)
        out.append(vbi.Scenario(bridge=br, vehicle=veh, speed=15.0, dt=1e-3,
                                approach=veh.length, road=tr,
                                bumps=[vbi.Bump(x=veh.length + 4.0, height=0.08,
                                                length=0.5)]))
    return out


def test_crossing_is_the_same_with_every_factorisation():
    scs = _crossings(2)
    ref = simulate_batch(scs, backend="coupled-fem", solver="band")
    assert not ref[0].in_contact.all()   # the bump lifts a wheel off: contact is nonlinear
    for kind in SPARSE:
        got = simulate_batch(scs, backend="coupled-fem", solver=kind)
        for r, g in zip(ref, got):
            assert g.metadata["solver"] == kind and r.metadata["solver"] == "band"
            # different orderings round differently; the time stepping carries the
            # round-off (measured 5e-12 on a 2k-DOF slab): 1e-8 of the peak
            for name in ("displacement", "contact_force", "vehicle_acceleration"):
                a, b = getattr(g, name), getattr(r, name)
                assert np.abs(a - b).max() <= 1e-8 * np.abs(b).max(), (kind, name)
            assert np.array_equal(g.in_contact, r.in_contact)
            np.testing.assert_allclose(g.static_displacement, r.static_displacement,
                                       rtol=1e-10, atol=1e-14)


def test_auto_takes_the_band_for_small_decks_and_a_sparse_factor_above(monkeypatch):
    assert factors.resolve_solver("auto", 1000, 99) == "band"   # 1e5 entries
    big = factors.resolve_solver("auto", 100_000, 999)          # 1e8 entries
    assert big == ("pardiso" if "pardiso" in SPARSE else "superlu")
    girder = factors.resolve_solver("auto", 4168, 204)          # 8.5e5: the girder deck
    assert girder == ("pardiso" if "pardiso" in SPARSE else "band")
    monkeypatch.setattr(factors, "available_solvers", lambda: ["band", "superlu"])
    assert factors.resolve_solver("auto", 100_000, 999) == "superlu"
    assert factors.resolve_solver("auto", 4168, 204) == "band"


def test_missing_extra_is_one_line_and_fallback_only_when_allowed(monkeypatch):
    monkeypatch.setattr(factors, "available_solvers", lambda: ["band", "superlu"])
    with pytest.raises(ValueError, match=r"solver 'pardiso' needs the optional extra "
                                         r"'pardiso'.*pip install") as err:
        factors.resolve_solver("pardiso", 10, 1)
    assert "\n" not in str(err.value)
    assert factors.resolve_solver(["pardiso", "superlu"], 10, 1) == "superlu"
    scs = _crossings(1)
    with pytest.raises(ValueError, match="optional extra 'pardiso'"):
        vbi.simulate(scs[0], backend="coupled-fem", solver="pardiso")
    res = vbi.simulate(scs[0], backend="coupled-fem", solver=["pardiso", "superlu"])
    assert res.metadata["solver"] == "superlu"


@pytest.mark.parametrize("bad", ["cholmod", [], ["band", "mumps"], 3])
def test_unknown_solver_names_the_option(bad):
    sc = _crossings(1)[0]
    with pytest.raises(ValueError, match="option solver must be one of"):
        vbi.simulate(sc, backend="coupled-fem", solver=bad)
    with pytest.raises(ValueError, match="solver must be one of"):
        _solver.solve_coupled(sc, [sc.passes[0].vehicle], solver=bad)


@pytest.mark.parametrize("kind", SPARSE)
def test_sparse_factor_refused_before_factorising(monkeypatch, kind):
    br = slab(20.0, 8.0, 0.8, E=3.5e10, nu=0.2, density=2500.0, mesh=(40, 16), damping=0.02)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.moving_force(1e5), speed=20.0,
                      dt=1e-3, approach=1.0)
    # 2,023 DOF, RCM half-bandwidth 99: estimate 24 * 2023 * 100 bytes = 4.6 MiB
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "3M")   # > the crossing, < the estimate

    def no_factor(*args, **kwargs):
        raise AssertionError("factorised despite the memory limit")

    monkeypatch.setattr(factors, "_CACHE", {})   # not a factor cached by another test
    monkeypatch.setattr(factors, "_superlu", no_factor)
    monkeypatch.setattr(factors, "_pardiso", no_factor)
    with pytest.raises(ValueError, match=rf"its {kind} factor has nnz\(L\) <= \(RCM band "
                                         r"estimate\) [\d,]+ .*GiB; the limit") as err:
        vbi.simulate(sc, backend="coupled-fem", solver=kind)
    assert "\n" not in str(err.value)


SCENARIO = """
name = "slab, user solver choice"
backend = "coupled-fem"

[bridge]
type = "slab"
length = 10.0
width = 5.0
thickness = 0.4
E = 3.5e10
nu = 0.2
density = 2500.0
mesh = [12, 6]

[vehicle]
type = "h20_44"
speed = 15.0

[settings]
dt = 0.001
output_points = [[5.0, 0.0]]

[options]
solver = SOLVER
"""


def test_cli_takes_the_solver_option(tmp_path, capsys):
    p = tmp_path / "sc.toml"
    p.write_text(textwrap.dedent(SCENARIO.replace("SOLVER", '["pardiso", "superlu"]')))
    out = tmp_path / "r.npz"
    assert main(["run", str(p), "-o", str(out)]) == 0
    assert out.exists()
    p.write_text(textwrap.dedent(SCENARIO.replace("SOLVER", '"cholmod"')))
    bad = tmp_path / "bad.npz"
    assert main(["run", str(p), "-o", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "option solver must be one of" in err and "\n" not in err
    assert not bad.exists()
