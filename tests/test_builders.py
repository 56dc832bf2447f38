"""The builder layer's layout: one home per name, no import of the layers above it.

The physics of the builders (bridges, vehicles, spectra, measured pairs) is tested
where it is used (test_front_doors, test_measured, test_road_features, ...); here:
the compatibility face ``vbi_backends.registry`` serves the very objects of
``vbi_backends.builders`` and ``roadsurf.measured``, the builders never import the
front doors, roadsurf never imports vbi_backends, and ``detrend_lines`` removes
exactly the least-squares line.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import roadsurf as rs
from roadsurf import measured
from vbi_backends import builders, registry

ROOT = Path(__file__).resolve().parents[1]
SEED = 2024


def _absolute_imports(path: Path, package: str) -> set[str]:
    """Modules imported anywhere in ``path`` (relative imports made absolute)."""
    base = package.split(".")
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = ".".join(base[: len(base) - (node.level - 1)])
                mod = f"{stem}.{node.module}" if node.module else stem
                out.update(f"{mod}.{a.name}" for a in node.names)
                out.add(mod)
            else:
                out.add(node.module or "")
    return out


@pytest.mark.parametrize("path", sorted((ROOT / "vbi_backends" / "builders").glob("*.py")),
                         ids=lambda p: p.name)
def test_builders_never_import_the_front_doors(path):
    above = ("vbi_backends.study", "vbi_backends.commands", "vbi_backends.plan",
             "vbi_backends.scenario_io", "vbi_backends.registry", "vbi_backends.cli",
             "vbi_backends.traffic")
    bad = sorted(m for m in _absolute_imports(path, "vbi_backends.builders")
                 if m.startswith(above))
    assert not bad, f"{path.name} imports {bad}"


def test_roadsurf_measured_imports_no_vbi_backends():
    got = _absolute_imports(ROOT / "roadsurf" / "measured.py", "roadsurf")
    assert not [m for m in got if m.startswith("vbi_backends")], got
    assert "roadsurf" not in got  # the package __init__ imports it, not the reverse


def test_registry_serves_the_builders_objects():
    # every name of the compatibility face is the object of its one home
    homes = {name: getattr(builders, name) for name in builders.__all__}
    homes.update(MeasuredRoad=measured.MeasuredRoad, analyse_measured=measured.analyse_measured,
                 measured_psd=measured.measured_psd)
    for name in registry.__all__:
        if name in ("road_length", "ROAD_MARGIN"):
            continue
        assert getattr(registry, name) is homes[name], name
    assert set(builders.__all__) <= set(registry.__all__)
    assert rs.analyse_measured is measured.analyse_measured


def test_detrend_lines_removes_the_least_squares_line():
    # reference: numpy's least-squares solve of [1, x] per line (an independent route to
    # the same projection); agreement to round-off, ~nx * eps * max|z|
    rng = np.random.default_rng(SEED)
    x = np.sort(rng.uniform(0.0, 80.0, 401))
    z = rng.normal(size=(3, x.size)) * 0.01 + np.array([[0.5], [-2.0], [7.0]]) \
        + np.array([[0.03], [-0.01], [0.002]]) * x
    got = measured.detrend_lines(x, z)
    a = np.column_stack([np.ones_like(x), x])
    coef = np.linalg.lstsq(a, z.T, rcond=None)[0]
    ref = z - (a @ coef).T
    tol = x.size * np.finfo(float).eps * np.abs(z).max()
    np.testing.assert_allclose(got, ref, rtol=0, atol=tol)
    # what is left has no mean and no slope
    np.testing.assert_allclose(got @ np.ones_like(x), 0.0, atol=tol * x.size)
    np.testing.assert_allclose(got @ (x - x.mean()), 0.0, atol=tol * x.size * x.max())


def test_registry_face_is_an_attribute_of_the_package():
    # `vbi.registry.X` (DESIGN.md's builder layer) works after a bare `import vbi_backends`,
    # in a fresh interpreter where nothing else has imported the submodule
    import subprocess
    import sys

    code = ("import vbi_backends as vbi; "
            "assert vbi.registry.build_bridge is vbi.builders.build_bridge; "
            "assert vbi.study.run_study")
    subprocess.run([sys.executable, "-c", code], check=True)
