"""A real out-of-memory error in ``vbi`` gives one line with a hint that fits a crossing."""

from __future__ import annotations

import roadsurf.clitools as clitools
from vbi_backends.cli import MEMORY_HINT, main


def _out_of_memory(*args, **kwargs):
    raise MemoryError


def test_vbi_out_of_memory_hint_names_the_crossing_knobs(capsys, monkeypatch):
    import vbi_backends.commands.backends as cmd

    monkeypatch.setattr(cmd, "run", _out_of_memory)
    assert main(["backends"]) == 2
    err = capsys.readouterr().err
    assert err == f"vbi: error: out of memory ({MEMORY_HINT})\n"
    for knob in ("mesh", "n_modes", "duration", "dt"):
        assert knob in MEMORY_HINT


def test_roadsurf_keeps_its_road_hint(capsys, monkeypatch):
    import roadsurf.commands.profile as cmd
    from roadsurf.cli import main as rs_main

    monkeypatch.setattr(cmd, "profile", _out_of_memory)
    assert rs_main(["profile", "--length", "100", "--dx", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err == f"roadsurf: error: out of memory ({clitools.ROAD_MEMORY_HINT})\n"
