"""``vbi backends --all``: a registered plug-in that cannot be imported is listed with why."""

from __future__ import annotations

import importlib

from vbi_backends.cli import main


def _broken_plugin(tmp_path, monkeypatch):
    dist = tmp_path / "vbi_broken_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: vbi-broken-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[vbi_backends]\nbroken-test = vbi_no_such_plugin_module:Nothing\n")
    monkeypatch.syspath_prepend(str(tmp_path))


def test_unavailable_names_the_broken_plugin_and_its_import_error(tmp_path, monkeypatch):
    reg = importlib.import_module("vbi_backends.backends")
    before = reg.unavailable()
    assert "broken-test" not in before
    _broken_plugin(tmp_path, monkeypatch)
    why = reg.unavailable()
    assert set(why) - set(before) == {"broken-test"}, why
    assert not {"coupled-fem", "modal", "planar", "vertical"} & set(why)  # built-ins load
    assert why["broken-test"].startswith("ModuleNotFoundError")
    assert "vbi_no_such_plugin_module" in why["broken-test"]
    assert "broken-test" not in reg.backends()


def test_backends_all_prints_the_unavailable_ones(tmp_path, monkeypatch, capsys):
    _broken_plugin(tmp_path, monkeypatch)
    assert main(["backends"]) == 0
    assert "broken-test" not in capsys.readouterr().out
    assert main(["backends", "--all"]) == 0
    out = capsys.readouterr().out.splitlines()
    hit = [ln for ln in out if ln.startswith("broken-test")]
    assert len(hit) == 1 and "NOT AVAILABLE: ModuleNotFoundError" in hit[0], out
    assert any(ln.startswith("planar ") for ln in out)
