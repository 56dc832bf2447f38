"""The coupled solver refuses a deck whose factor cannot fit the memory limit, before
factorising, with the estimate (nnz(L), bytes)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from vbi_backends.backends import _solver, factors, simulate
from vbi_backends.bridges.deck import slab
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import moving_force


def test_factor_estimate_is_the_band_size():
    # nnz of the LAPACK band factor is n (bw + 1) exactly: compare with a real factor
    a = sp.diags([np.full(49, -1.0), np.full(50, 4.0), np.full(49, -1.0)], [-1, 0, 1])
    a = (a + sp.diags([np.full(45, -0.5), np.full(45, -0.5)], [-5, 5])).tocsr()
    _, L = factors.band_cholesky(a)
    nnz, need = factors.factor_estimate(50, L.shape[0] - 1)
    assert nnz == L.size == 50 * 6
    assert need == 3 * 8 * nnz


def test_deck_too_large_refused_before_factorising(monkeypatch):
    br = slab(20.0, 8.0, 0.8, E=3.5e10, nu=0.2, density=2500.0, mesh=(30, 12), damping=0.02)
    sc = Scenario(bridge=br, vehicle=moving_force(1e5), speed=20.0, dt=1e-3, approach=1.0)
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "512K")  # > the crossing, < the factor

    def no_factor(*args, **kwargs):
        raise AssertionError("factorised despite the memory limit")

    monkeypatch.setattr(factors.sla, "cholesky_banded", no_factor)
    with pytest.raises(ValueError, match=r"nnz\(L\) = [\d,]+ .*GiB; the limit is .*"
                                         r"VBI_MEMORY_LIMIT") as err:
        simulate(sc, backend="coupled-fem")
    assert "\n" not in str(err.value)
    monkeypatch.undo()
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "4G")
    assert simulate(sc, backend="coupled-fem").metadata["bandwidth"] > 0


def test_backend_run_applies_the_memory_guard(monkeypatch):
    # the guard lives in Backend.run: a backend object's run() (not only simulate())
    # refuses a crossing over the limit before the solver starts
    from vbi_backends.backends import get_backend
    from vbi_backends.bridges import beam

    br = beam(spans=[20.0], EI=4.865e10, mass_per_length=18358.0, n_elements=20)
    sc = Scenario(bridge=br, vehicle=moving_force(1e5), speed=20.0, dt=1e-4)
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "10K")       # the crossing needs ~1 MB

    def no_solve(*args, **kwargs):
        raise AssertionError("solver started despite the memory limit")

    # the backends import the solver by name: load them BEFORE patching (a backend module
    # first imported under the patch would keep the stand-in for the rest of the session)
    from vbi_backends.backends import coupled_fem as cfem
    from vbi_backends.backends import planar

    classes = {name: get_backend(name) for name in ("planar", "coupled-fem", "modal")}
    for module in (_solver, planar, cfem):
        monkeypatch.setattr(module, "solve_coupled_batch", no_solve)
    for cls in classes.values():
        backend = cls()
        with pytest.raises(ValueError, match=r"time steps .* the limit is .*VBI_MEMORY_LIMIT"):
            backend.run(sc)
        with pytest.raises(ValueError, match=r"the limit is"):
            backend.simulate_batch([sc])
