"""The README's Python tour runs as written (documentation examples are tested)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_a_python_tour():
    assert _python_blocks(), "README.md lost its Python tour"


@pytest.mark.parametrize("block", _python_blocks())
def test_readme_python_tour_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(block, str(README), "exec"), ns)  # our own documentation
    # the tour's stated results
    assert ns["p"].classify().road_class == "C"
    assert ns["fit"].max_error < 0.01
    assert ns["t"].z.shape == (2, ns["t"].x.size)
    assert ns["res"].contact_force.shape[1] == 2  # planar: the H20-44 axles lumped
