"""roadsurf.files and roadsurf.checks: the suffix rule, atomic writes everywhere, read_road,
construction checks, the uniform-spacing rule and the memory guard (issue 12)."""

from __future__ import annotations

import json
import os
import tracemalloc

import numpy as np
import pytest

import roadsurf as rs
from roadsurf import checks, files, paths
from roadsurf.isotropic import outer_band

PSD = rs.ISO8608("C")


@pytest.fixture(scope="module")
def prof():
    return rs.profile(PSD, 20.0, 0.1, seed=4)


@pytest.fixture(scope="module")
def trk():
    return rs.tracks(PSD, [-0.9, 0.9], 20.0, 0.1, seed=4)


@pytest.fixture(scope="module")
def surf():
    return rs.surface(PSD, 8.0, 2.0, 0.1, seed=4)


# ----------------------------------------------------------------------------
# read_road: any file roadsurf writes, back as its type
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_read_road_profile_and_tracks(tmp_path, prof, trk, suffix):
    p = rs.read_road(prof.save(tmp_path / f"p{suffix}"))
    assert isinstance(p, rs.Profile) and np.array_equal(p.z, prof.z) and p.psd == PSD
    t = rs.read_road(trk.save(tmp_path / f"t{suffix}"))
    assert isinstance(t, rs.Tracks) and np.array_equal(t.z, trk.z)
    assert t.y.tolist() == [-0.9, 0.9] and t.coherence == "isotropic" and t.seed == trk.seed


def test_read_road_surface(tmp_path, surf):
    s = rs.read_road(surf.save(tmp_path / "s.npz"))
    assert isinstance(s, rs.Surface) and np.array_equal(s.z, surf.z)
    pytest.importorskip("pyopencrg")
    c = rs.read_road(surf.save(tmp_path / "s.crg", crg_format="KDBI"))
    assert isinstance(c, rs.Surface) and np.array_equal(c.z, surf.z)


def test_read_road_errors_name_file_and_cause(tmp_path, prof):
    # a roadsurf CSV named .npz: an NPZ error naming the file, never a pickle error
    fake = tmp_path / "road.npz"
    prof.save(tmp_path / "p.csv")
    fake.write_bytes((tmp_path / "p.csv").read_bytes())
    with pytest.raises(ValueError, match=r"road\.npz: not a valid NPZ file \(an NPZ file is a "
                                         r"zip archive of numpy arrays; it is text") as info:
        rs.read_road(fake)
    assert "pickle" not in str(info.value).lower()
    # object arrays would need pickle: refused with the reason
    obj = tmp_path / "obj.npz"
    np.savez(obj, x_m=np.arange(3.0), z_m=np.array([{"a": 1}, 2, 3], dtype=object))
    with pytest.raises(ValueError, match=r"obj\.npz: not a valid NPZ file \(object arrays are "
                                         r"never loaded"):
        rs.read_road(obj)
    with pytest.raises(ValueError, match=r"p\.txt': the file format .* must be one of "
                                         r"\.csv, \.npz, \.json, \.erd, \.crg; got '\.txt'"):
        rs.read_road(tmp_path / "p.txt")
    with pytest.raises(paths.MissingFileError, match=r"none\.csv' does not exist") as info:
        rs.read_road(tmp_path / "none.csv")
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, ValueError)
    other = files.write_columns(tmp_path / "psd.csv", {"x_m": [0.0, 1.0], "gd_m3": [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"psd\.csv: not a road file: expected columns x_m,z_m"):
        rs.read_road(other)
    no_off = files.write_columns(tmp_path / "t.csv", {"x_m": [0.0, 1.0], "z0_m": [0.0, 1.0]})
    with pytest.raises(ValueError, match=r"t\.csv: no '# offsets_m"):
        rs.read_road(no_off)
    assert rs.read_road(no_off, offsets=[0.5]).y.tolist() == [0.5]


# ----------------------------------------------------------------------------
# Construction: empty, too short, NaN
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("x, z, match", [
    ([], [], r"x must hold at least 2 positions"),
    ([0.0], [0.0], r"x must hold at least 2 positions"),
    ([0.0, np.nan], [0.0, 1.0], r"^x must contain only finite numbers"),
    ([0.0, 1.0], [0.0, np.inf], r"^z must contain only finite numbers"),
    ([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], r"x must be strictly increasing \(m\); x\[2\] = 1.0"),
    ([[0.0, 1.0]], [[0.0, 1.0]], r"x must be 1-dimensional"),
    ("abc", [1.0], r"x must be an array of numbers"),
])
def test_profile_refuses_bad_arrays(x, z, match):
    with pytest.raises(ValueError, match=match):
        rs.Profile(x=x, z=z)


def test_tracks_refuse_bad_arrays():
    with pytest.raises(ValueError, match="at least 2 positions"):
        rs.Tracks(x=[0.0], y=[0.0], z=[[0.0]])
    with pytest.raises(ValueError, match="z must contain only finite"):
        rs.Tracks(x=[0.0, 1.0], y=[0.0], z=[[0.0, np.nan]])


# ----------------------------------------------------------------------------
# One suffix rule, atomic writes
# ----------------------------------------------------------------------------

def test_every_writer_refuses_unknown_suffix_and_writes_nothing(tmp_path, prof, trk, surf):
    writers = [
        lambda: prof.save(tmp_path / "p.txt"),
        lambda: trk.save(tmp_path / "t.xlsx"),
        lambda: surf.save(tmp_path / "s.csv"),
        lambda: rs.io.write_crg(surf, tmp_path / "s.npz"),
        lambda: files.write_json(tmp_path / "m.txt", {"a": 1}),
        lambda: files.write_arrays(tmp_path / "a.csv", {"x": [1.0]}),
        lambda: files.write_columns(tmp_path / "c", {"x_m": [0.0, 1.0]}),
    ]
    for w in writers:
        with pytest.raises(ValueError, match=r"the file format .* must be one of"):
            w()
    assert os.listdir(tmp_path) == []


def test_crg_format_only_for_crg(tmp_path, surf):
    with pytest.raises(ValueError, match=r"crg_format applies to \.crg files only"):
        surf.save(tmp_path / "s.npz", crg_format="KDBI")
    assert os.listdir(tmp_path) == []


class _FailingFile:
    """A real file whose second write raises: the writer has already written part of it."""

    def __init__(self, path, mode="r", *args, **kwargs):
        self._f = open(path, mode, *args, **kwargs)
        self._writes = 0

    def write(self, data):
        self._writes += 1
        if self._writes > 1:
            raise OSError("disk full")
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, prof, trk,
                                                                   monkeypatch, suffix):
    target = prof.save(tmp_path / f"p{suffix}")
    before = target.read_bytes()
    monkeypatch.setattr(files, "open", _FailingFile, raising=False)
    with pytest.raises(OSError, match="disk full"):
        rs.Profile(x=prof.x, z=2.0 * prof.z, psd=prof.psd).save(target)
    with pytest.raises(OSError, match="disk full"):
        trk.save(tmp_path / f"new{suffix}")
    assert target.read_bytes() == before
    assert os.listdir(tmp_path) == [target.name]


def test_json_sidecar_is_atomic(tmp_path, monkeypatch):
    f = files.write_json(tmp_path / "m.json", {"a": 1})

    def broken(*a, **k):
        raise OSError("no space")

    monkeypatch.setattr(files.Path, "write_text", broken)
    with pytest.raises(OSError):
        files.write_json(f, {"a": 2})
    assert json.loads(f.read_text()) == {"a": 1} and os.listdir(tmp_path) == ["m.json"]


# ----------------------------------------------------------------------------
# checks: integers, ranges, the one uniform-spacing rule
# ----------------------------------------------------------------------------

def test_check_int_range_alpha():
    assert checks.check_int("max_iter", np.int64(5), minimum=1) == 5
    for bad in (0, 2.0, True, "3"):
        with pytest.raises(ValueError, match="max_iter must be an integer"):
            checks.check_int("max_iter", bad, minimum=1)
    assert checks.check_hht_alpha("alpha", -0.3333333333333333) == pytest.approx(-1 / 3)
    assert checks.check_hht_alpha("alpha", 0) == 0.0
    for bad in (0.1, -0.34, "x", None, True):
        with pytest.raises(ValueError, match=r"alpha must be a number in \[-0.333333, 0\]"):
            checks.check_hht_alpha("alpha", bad)


def test_uniform_rule():
    x = np.arange(1001) * 0.05
    assert checks.uniform_step(x) == pytest.approx(0.05, rel=1e-15)
    # far from the origin, i*dx rounding (ulps of |x|) is not a deviation
    assert checks.uniform_step(1e6 + np.arange(100) * 0.01) is not None
    off = x.copy()
    off[500] += 0.5 * checks.UNIFORM_RTOL * 0.05
    assert checks.uniform_step(off) is not None
    off[500] += 2.0 * checks.UNIFORM_RTOL * 0.05
    assert checks.uniform_step(off) is None
    with pytest.raises(ValueError, match=r"x must be uniformly spaced .* x\[500\]"):
        checks.check_uniform("x", off)
    with pytest.raises(ValueError, match=r"x must be strictly increasing; x\[2\] = 0.5"):
        checks.check_uniform("x", [0.0, 1.0, 0.5])
    assert checks.uniform_step([0.0]) is None and checks.uniform_step([1.0, 0.0]) is None


# ----------------------------------------------------------------------------
# The memory guard
# ----------------------------------------------------------------------------

def test_memory_limit_sources(monkeypatch):
    monkeypatch.setattr(checks, "available_memory", lambda: 24e9)
    monkeypatch.delenv(checks.MEMORY_LIMIT_ENV, raising=False)
    assert checks.memory_limit() == (12e9, "50% of the available memory")
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "2GiB")
    assert checks.memory_limit() == (2 * 2**30, "ROADSURF_MEMORY_LIMIT")
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "80%")
    assert checks.memory_limit()[0] == pytest.approx(0.8 * 24e9)
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "5e8")
    assert checks.memory_limit()[0] == 5e8
    monkeypatch.setattr(checks, "MEMORY_LIMIT", "1MB")
    assert checks.memory_limit() == (1e6, "roadsurf.checks.MEMORY_LIMIT")
    monkeypatch.setattr(checks, "MEMORY_LIMIT", None)
    for bad in ("lots", "-1", "0", "150%", "3 parsecs"):
        monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, bad)
        with pytest.raises(ValueError, match="ROADSURF_MEMORY_LIMIT"):
            checks.memory_limit()
    assert checks.available_memory() > 0


def test_one_memory_limit_parser_for_both_variables(monkeypatch):
    # one parser (roadsurf.checks.parse_memory_limit) behind ROADSURF_MEMORY_LIMIT and
    # VBI_MEMORY_LIMIT: the union of their former formats, each error naming its variable
    from vbi_backends import resources

    monkeypatch.setattr(checks, "available_memory", lambda: 24e9)
    cases = {"8G": 8 * 2**30, "8g": 8 * 2**30, "512M": 512 * 2**20, "3K": 3072, "1T": 2**40,
             "8GiB": 8 * 2**30, "2 MiB": 2 * 2**20, "8GB": 8e9, "500kB": 5e5, "5e8": 5e8,
             "100B": 100, "50%": 12e9}
    for text, want in cases.items():
        assert checks.parse_memory_limit(text, "X") == pytest.approx(want), text
        monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, text)
        monkeypatch.setenv(resources.ENV_VAR, text)
        assert checks.memory_limit()[0] == pytest.approx(want), text
        assert resources.memory_limit() == int(want), text      # "50%" failed before
    assert checks.parse_memory_limit(3e9, "X") == 3e9
    for bad in ("lots", "-1G", "0", "150%", "8 parsecs", "G", "nanG", "infG"):
        for env, read in ((checks.MEMORY_LIMIT_ENV, checks.memory_limit),
                          (resources.ENV_VAR, resources.memory_limit)):
            monkeypatch.setenv(env, bad)
            with pytest.raises(ValueError, match=env):
                read()
    # the messages of both guards format sizes alike ("the limit is 2 GiB")
    assert checks.format_bytes(2 * 2**30) == "2 GiB" and checks.format_bytes(2**20) == "1 MiB"


def test_huge_profile_refused_before_allocating(monkeypatch):
    # 5e9 points (a raw MemoryError of 37 GiB before the guard)
    monkeypatch.setattr(checks, "available_memory", lambda: 24e9)
    monkeypatch.delenv(checks.MEMORY_LIMIT_ENV, raising=False)
    tracemalloc.start()
    with pytest.raises(checks.MemoryLimitError) as info:
        rs.profile(PSD, 5e7, 0.01)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 10e6  # refused before anything large was allocated
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("profile(length=50000000.0, dx=0.01) would need "
                                              "5e+09 points, about ")
    assert "the limit is 11.2 GiB (50% of the available memory" in msg
    assert "about 224 GiB" in msg  # 48 B per FFT sample of 5e9 + padding
    assert "ROADSURF_MEMORY_LIMIT" in msg and "shorter length or a coarser dx" in msg
    assert isinstance(info.value, ValueError) and isinstance(info.value, MemoryError)


def test_every_generator_is_guarded(monkeypatch):
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "500kB")
    x = np.arange(0.0, 100.0, 0.05)
    calls = [lambda: rs.profile(PSD, 100.0, 0.05), lambda: rs.tracks(PSD, [0, 1], 100.0, 0.05),
             lambda: rs.surface(PSD, 20.0, 2.0, 0.05),
             lambda: rs.surface(PSD, 20.0, 2.0, 0.05, method="randomization"),
             lambda: rs.surface_at(PSD, x, np.linspace(-1, 1, 40))]
    for call in calls:
        with pytest.raises(checks.MemoryLimitError, match=r"the limit is 0\.477 MiB"):
            call()
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "1GB")
    assert rs.profile(PSD, 100.0, 0.05, seed=1).nx == 2001


def test_estimates_cover_the_measured_peak():
    # tracemalloc sees numpy's buffers; an estimate must not be below the real peak
    # (else the guard lets through what cannot fit) nor far above it (else it refuses
    # what fits): within [1, 2] x measured for the FFT generators
    cases = [
        (lambda: rs.profile(PSD, 2e4, 0.01, seed=1), checks.profile_bytes(PSD, 2e4, 0.01)),
        (lambda: rs.tracks(PSD, [0.0, 1.0], 2e4, 0.01, seed=1),
         checks.tracks_bytes(PSD, 2, 2e4, 0.01)),
        (lambda: rs.surface(PSD, 200.0, 4.0, 0.05, seed=1),
         checks.surface_bytes(PSD, 200.0, 4.0, 0.05, n_outer=outer_band(PSD))),
    ]
    rs.surface(PSD, 10.0, 2.0, 0.05, seed=1)  # spectrum tables first (not this size's plan)
    for run, (est, _) in cases:
        tracemalloc.start()
        run()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak <= est <= 2.0 * peak, (peak, est)


def test_cli_refuses_huge_profile(tmp_path, monkeypatch, capsys):
    from roadsurf.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "8GiB")
    assert main(["profile", "--length", "5e6", "--dx", "0.01", "-o", "p.csv"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("roadsurf: error: profile(length=5000000.0, dx=0.01) would need "
                          "5e+08 points, about 22.4 GiB of memory; the limit is 8 GiB")
    assert os.listdir(tmp_path) == []


# ----------------------------------------------------------------------------
# Physics stays in the model: Tracks.target_coherence (was plot._tracks_target)
# ----------------------------------------------------------------------------

def test_target_coherence_of_each_option():
    from scipy.special import k1

    n = np.array([0.02, 0.1, 1.0])
    kw = {"length": 20.0, "dx": 0.1, "seed": 1}
    iso = rs.tracks(PSD, [0.0, 1.83], coherence="isotropic", **kw)
    # DESIGN.md reference: a pure w = 2 power law has gamma = x K1(x), x = 2 pi n b
    # (0.541 at n = 0.1, b = 1.83); the band-limited ISO road follows it inside the band
    # to the precision of roadsurf.coherence (checked against quadrature in test_coherence)
    x = 2 * np.pi * 0.1 * 1.83
    assert iso.target_coherence([0.1], 1.83)[0] == pytest.approx(x * k1(x), abs=0.02)
    # contract: target_coherence IS rs.coherence (same call, one machine)
    np.testing.assert_array_equal(iso.target_coherence(n, 1.83), rs.coherence(PSD, n, 1.83))
    assert rs.tracks(PSD, [0, 1], coherence="identical", **kw).target_coherence(n, 1.0).tolist() \
        == [1.0, 1.0, 1.0]
    assert rs.tracks(PSD, [0, 1], coherence="independent", **kw).target_coherence(n, 1.0) \
        .tolist() == [0.0, 0.0, 0.0]
    assert rs.tracks(PSD, [0, 1], coherence=lambda n, b: 0 * n, **kw) \
        .target_coherence(n, 1.0) is None
    fit = rs.fit_coherence(PSD, b=[1.0], model="exp-power")
    t = rs.tracks(PSD, [0, 1], coherence=fit, **kw)
    np.testing.assert_allclose(t.target_coherence(n, 1.0), fit(n, 1.0), rtol=1e-12)


def test_guard_leaves_bad_input_to_the_generators_own_checks(monkeypatch):
    # the estimators never raise on invalid input: the generator's message wins
    monkeypatch.setenv(checks.MEMORY_LIMIT_ENV, "500kB")
    with pytest.raises(ValueError, match=r"^offsets must be lateral positions"):
        rs.tracks(PSD, [[0, 1], [2]], 10.0, 0.1)
    with pytest.raises(ValueError, match=r"^length must be"):
        rs.profile(PSD, "long", 0.1)
    with pytest.raises(ValueError, match=r"^dx must be"):
        rs.surface(PSD, 10.0, 2.0, -0.1)
    with pytest.raises(checks.MemoryLimitError, match=r"^tracks\(length=100.0, dx=0.05\) would "
                                                      r"need 6e\+03 points"):
        rs.tracks(PSD, [0.0, 1.0, 2.0], 100.0, 0.05)
