"""The solver kernel's first-run compilation: the contact solve and the stage types.

``gesv`` is LAPACK ``dgesv`` called as ``np.linalg.solve`` calls it; it is checked here
against the residual of the solution (backward stable LU with partial pivoting: the
residual is ``O(n eps ||S|| ||x||)``), and for its two errors. The stage signatures of
:func:`vbi_backends.backends._compile.signatures` must be the ones ``run`` compiles its
callees with, or the compile helper works for nothing: checked in a process with an
empty numba cache (slow: it compiles the kernel).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from vbi_backends.backends import _solver_kernel as kern  # noqa: E402

SEED = 20261222
ROOT = Path(__file__).resolve().parents[1]


@numba.njit
def _solve(S, f):
    St = np.ascontiguousarray(S.T)
    x = f.copy()
    kern.gesv(St, x)
    return x


@pytest.mark.parametrize("n", [1, 2, 6, 12])
def test_gesv_solves_the_contact_system(n):
    rng = np.random.default_rng(SEED + n)
    S = rng.standard_normal((n, n)) + n * np.eye(n)
    f = rng.standard_normal(n)
    x = _solve(S, f)
    eps = np.finfo(float).eps
    bound = 10 * n * eps * np.linalg.norm(S, 2) * np.linalg.norm(x)
    assert np.linalg.norm(S @ x - f) <= bound


def test_gesv_errors():
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        _solve(np.zeros((2, 2)), np.ones(2))
    with pytest.raises(ValueError, match="infs or NaNs"):
        _solve(np.eye(2), np.array([1.0, np.nan]))


_CHILD = """
import os, sys
os.sched_setaffinity(0, {0})      # one core: no compile helper, run compiles its callees
import numpy as np
from vbi_backends.backends import _compile, _solver, _solver_kernel as kern, simulate
from vbi_backends.bridges.beam import beam
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import h20_44
seen = []
def record(*args):
    seen.append(_compile.signatures(*args))
    _compile.prepare_run(*args)
_solver.prepare_run = record
br = beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0, n_elements=8)
simulate(Scenario(bridge=br, vehicle=h20_44(), speed=20.0), backend="planar")
bad = [name for name, sig in seen[0].items() if sig not in getattr(kern, name).overloads]
print("missing:", bad)
"""


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux only")
def test_stage_signatures_are_the_ones_run_compiles(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "missing: []"


def test_prepare_run_is_free_once_compiled_and_survives_no_temp_folder(monkeypatch):
    """Once the kernel is compiled (or loaded) in this process no helper is started; the
    lock falls back to none when the temporary folder cannot be written."""
    import vbi_backends as vbi
    from vbi_backends.backends import _compile

    br = vbi.bridges.beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0, n_elements=8)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.sprung_mass(), speed=20.0)
    vbi.simulate(sc, "planar")
    started = []
    monkeypatch.setattr(_compile, "_helper", lambda sig: started.append(sig))
    monkeypatch.setattr(_compile.tempfile, "gettempdir", lambda: "/nonexistent/folder")
    with _compile._lock(kern):
        pass
    vbi.simulate(sc, "planar")
    assert started == []


def _real_signatures(monkeypatch, scenarios, backend):
    """The kernel signatures of the first ``run`` call of ``simulate_batch(scenarios)``."""
    import vbi_backends as vbi
    from vbi_backends.backends import _compile, _solver

    seen = []

    def record(*args):
        seen.append(_compile.signatures(*args))

    monkeypatch.setattr(_solver, "prepare_run", record)
    monkeypatch.setattr(_compile, "_cached", lambda *a: False)   # record even when loaded
    vbi.simulate_batch(scenarios, backend)
    return seen[0]


@pytest.mark.parametrize("case", ["beam-planar", "deck-coupled-batch", "patch-vertical"])
def test_example_inputs_have_the_types_of_real_inputs(monkeypatch, case):
    """The compile helper compiles for INPUT_TYPES without being sent the real types: they
    must be the types of every simulation's inputs (here: a beam with a sprung mass, a
    girder deck with the 3D truck and two samples advanced together, a tyre patch)."""
    import roadsurf as rs
    import vbi_backends as vbi
    from vbi_backends.backends import _compile

    if case == "beam-planar":
        br = vbi.bridges.beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0,
                              n_elements=8)
        scs, backend = [vbi.Scenario(bridge=br, vehicle=vbi.vehicles.sprung_mass(),
                                     speed=20.0)], "planar"
    elif case == "deck-coupled-batch":
        br = vbi.bridges.girder_bridge(mesh=(10, 8))
        scs = [vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0, road=r)
               for r in (rs.tracks(rs.ISO8608("B"), [-0.915, 0.915], 200.0, 0.05, seed=s,
                                   start=-100.0) for s in (1, 2))]
        backend = "coupled-fem"
    else:
        br = vbi.bridges.beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0,
                              n_elements=8)
        scs, backend = [vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=15.0,
                                     tyre_patch="vehicle")], "vertical"
    real = _real_signatures(monkeypatch, scs, backend)
    example = _compile.signatures(kern, *_compile.example_inputs(kern))
    assert example == real


@pytest.mark.slow
def test_the_helper_compiles_the_stage_without_the_package(tmp_path):
    """The helper process (loading two files by path, no ``vbi_backends`` import) fills
    numba's cache with the stage ``prepare_run`` then loads."""
    code = ("from vbi_backends.backends import _compile, _solver_kernel as k\n"
            "p = _compile._helper(k)\n"
            "assert p.wait() == 0\n"
            "sig = _compile.signatures(k, *_compile.example_inputs(k))['correct_stage']\n"
            "print(_compile._cached(k.correct_stage, sig), len(k.correct_stage.overloads))\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    # loaded from the helper's cache, not compiled here (the parent compiled nothing)
    assert res.stdout.split()[-2:] == ["True", "1"]
