"""Regression tests of the roadsurf defects a new user found (bad input refused in one
line naming the parameter, the value and what is allowed; CLI exit codes; OpenCRG NaN
cells; progress). Every test failed before its fix; every random input is seeded."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_cli import run  # the in-process CLI runner: (status, stdout, stderr)

import roadsurf as rs
from roadsurf.checks import check_finite_array, check_int, check_positive, check_range
from roadsurf.cli import main

SEED = 20231


@pytest.fixture
def cwd_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path



# --- strings, bytes and bools are not numbers -------------------------------------------

@pytest.mark.parametrize("bad", ["200", b"200", True, np.bool_(True)])
def test_checks_refuse_strings_bytes_and_bools(bad):
    for check in (lambda v: check_positive("length", v),
                  lambda v: check_range("alpha", v, 0.0, 300.0)):
        with pytest.raises(ValueError, match=r"length|alpha") as exc:
            check(bad)
        assert repr(bad)[:10] in str(exc.value) and "number" in str(exc.value)
    with pytest.raises(ValueError, match="count must be an integer"):
        check_int("count", bad)


@pytest.mark.parametrize("bad", [["1", "2"], [1.0, True], np.array([True, False]),
                                 np.array(["1.0"]), [[1.0], ["2"]]])
def test_check_finite_array_refuses_strings_and_bools(bad):
    with pytest.raises(ValueError, match="z must be an array of numbers"):
        check_finite_array("z", bad)


def test_checks_still_take_numpy_numbers():
    assert check_positive("dx", np.float32(0.5)) == 0.5
    assert check_positive("dx", np.array(2.0)) == 2.0
    assert check_int("n", np.int64(3)) == 3
    assert check_finite_array("x", [1, 2.5]).tolist() == [1.0, 2.5]


@pytest.mark.parametrize("length", ["200", True])
def test_profile_refuses_a_string_or_bool_length(length):
    with pytest.raises(ValueError, match=r"length must be a number > 0, got .*not a number"):
        rs.profile(rs.ISO8608("C"), length, 0.05)


# --- coherence fit files ------------------------------------------------------------------

@pytest.fixture(scope="module")
def fit_doc():
    return json.loads(rs.fit_coherence(rs.ISO8608("C"), b=[1.0, 1.83]).to_json())


@pytest.mark.parametrize(("key", "value", "match"), [
    ("params.w", -3.0, r"params\.w' must be a finite number in \[0\.2, 8\]"),
    ("params.w", float("nan"), r"params\.w' must be a finite number .*got nan"),
    ("params.w", "2", r"params\.w' must be a finite number"),
    ("params.q", 1.0, r"params\.q' is not a parameter of model 'bessel'"),
    ("stderr.w", -1.0, r"stderr\.w' must be null or a finite number >= 0"),
    ("n_max", float("nan"), r"'n_max' must be null or a finite number > 0"),
    ("b", [1.0, float("nan")], r"'b' must be a 1-D array of finite numbers"),
    ("target", [[0.5]], r"'target' must have shape"),
    ("source", "x", r"'source' must be an object"),
])
def test_bad_fit_file_is_refused_at_load_naming_file_and_key(tmp_path, fit_doc, key, value,
                                                             match):
    d = json.loads(json.dumps(fit_doc))
    *outer, last = key.split(".")
    (d[outer[0]] if outer else d)[last] = value
    p = tmp_path / "fit.json"
    p.write_text(json.dumps(d), encoding="utf-8")  # json writes nan as the token NaN
    with pytest.raises(ValueError, match=match) as exc:
        rs.CoherenceFit.read(p)
    assert str(p) in str(exc.value)


def test_missing_fit_parameter_is_refused(tmp_path, fit_doc):
    d = dict(fit_doc, params={})
    with pytest.raises(ValueError, match=r"params\.w' is missing"):
        rs.CoherenceFit.from_dict(d, where="f")


def test_cli_tracks_refuses_out_of_bounds_fit(cwd_tmp, capsys, fit_doc):
    (cwd_tmp / "fit.json").write_text(json.dumps(dict(fit_doc, params={"w": -3.0})))
    code, _, err = run(capsys, "tracks", "--coherence", "fit.json", "--length", "20",
                         "-o", "t.csv")
    assert code == 2 and "fit.json" in err and "params.w" in err
    assert len(err.strip().splitlines()) == 1 and not (cwd_tmp / "t.csv").exists()


def test_study_fit_description_uses_the_same_loader(tmp_path, fit_doc):
    from vbi_backends import builders

    (tmp_path / "fit.json").write_text(json.dumps(dict(fit_doc, params={"w": float("nan")})))
    with pytest.raises(ValueError,
                       match=r"fit\.json' is not a coherence fit file \(key 'params\.w'"):
        builders.road_coherence("fit.json", tmp_path)
    (tmp_path / "ok.json").write_text(json.dumps(fit_doc))
    assert builders.road_coherence("ok.json", tmp_path).values == fit_doc["params"]


# --- command line: one line, exit 2 -------------------------------------------------------

@pytest.mark.parametrize(("argv", "match"), [
    (["fit-coherence", "--b", "x"], "argument --b: expected numbers"),
    (["tracks", "--offsets", "a,b"], "argument --offsets: expected numbers"),
    (["profile", "--gd0", "-1e-4"], r"gd0 must be > 0, got -0\.0001"),   # a number, refused
    (["profile", "--gd0", "-2.5E+3"], r"gd0 must be > 0"),
    (["profile", "--class", ""], r"road_class must be one of A, B, .*got ''"),
])
def test_cli_bad_values_are_one_line_exit_2(cwd_tmp, capsys, argv, match):
    import re

    code, _out, err = run(capsys, *argv, "-o", "out.csv")
    assert code == 2 and err.count("\n") == 1 and re.search(match, err), err
    assert "Traceback" not in err and not (cwd_tmp / "out.csv").exists()


def test_cli_negative_number_matcher_forms():
    from roadsurf.clitools import NEGATIVE_NUMBER

    for tok in ("-1", "-0.5", "-.5", "-1e-4", "-2.5E+3", "-1.", "-0.915,0.915"):
        assert NEGATIVE_NUMBER.match(tok), tok
    for tok in ("-o", "--gd0", "-e", "-1e"):
        assert not NEGATIVE_NUMBER.match(tok), tok


def test_cli_ctrl_c_one_line_130_no_partial_file(cwd_tmp, capsys, monkeypatch):
    import roadsurf.commands.profile as cmd

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cmd, "profile", interrupted)
    code, _out, err = run(capsys, "profile", "--length", "20", "-o", "p.csv")
    assert code == 130 and err == "roadsurf: interrupted\n"
    assert list(cwd_tmp.iterdir()) == []


def test_cli_interrupt_while_writing_leaves_no_file(cwd_tmp, capsys, monkeypatch):
    def interrupted(self, *a, **k):
        (cwd_tmp / "junk").write_text("")  # the write started
        raise KeyboardInterrupt

    monkeypatch.setattr(rs.Profile, "save", interrupted)
    code, _, _err = run(capsys, "profile", "--length", "20", "-o", "p.csv")
    assert code == 130 and sorted(p.name for p in cwd_tmp.iterdir()) == ["junk"]


def test_cli_broken_pipe_is_quiet(tmp_path):
    import subprocess
    import sys

    script = ("import sys; from roadsurf.cli import main; "
              "sys.exit(main(['fit-coherence', '--list-models']))")
    # a reader that closes the pipe at once: the command's prints hit EPIPE
    p = subprocess.run(f"{sys.executable} -c \"{script}\" | head -c 0", shell=True,
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert "Broken pipe" not in p.stderr and "Errno 32" not in p.stderr, p.stderr


@pytest.mark.parametrize("content", [bytes(range(256)) * 4, b"x_m,z_m\n0,0\n1,\xff\xfe\n"])
@pytest.mark.parametrize("how", ["psd", "plot", "api"])
def test_non_utf8_file_names_the_file(cwd_tmp, capsys, content, how):
    f = cwd_tmp / "road.csv"
    f.write_bytes(content)
    if how == "api":
        with pytest.raises(ValueError, match=r"road\.csv: line \d+: not a UTF-8 text file"):
            rs.read_road(f)
        return
    argv = ["psd", "road.csv"] if how == "psd" else ["plot", "road.csv", "-o", "f.png"]
    code, _, err = run(capsys, *argv)
    assert code == 2 and "road.csv: line" in err and "not a UTF-8" in err
    assert err.count("\n") == 1


# --- fit-coherence ------------------------------------------------------------------------

def test_fit_coherence_cli_default_model_is_the_api_default(cwd_tmp, capsys):
    import inspect

    api_default = inspect.signature(rs.fit_coherence).parameters["model"].default
    code, _out, err = run(capsys, "fit-coherence", "--class", "C", "--b", "0.1", "-o", "f.json")
    assert code == 0, err
    assert json.loads((cwd_tmp / "f.json").read_text())["model"] == api_default == "bessel"


def test_fit_coherence_measured_marks_unfitted_parameters(cwd_tmp, capsys):
    rs.tracks(rs.ISO8608("C"), [0.0, 1.0], 400.0, 0.05, seed=SEED).save(cwd_tmp / "pair.csv")
    code, out, err = run(capsys, "fit-coherence", "--measured", "pair.csv", "--model",
                         "edge-matern", "-o", "f.json")
    assert code == 0, err
    for k in ("c0", "c1", "c2"):
        line = next(ln for ln in out.splitlines() if ln.strip().startswith(f"{k} ="))
        assert "not fitted" in line, out
    w_line = next(ln for ln in out.splitlines() if ln.strip().startswith("w ="))
    assert "not fitted" not in w_line
    fit = rs.CoherenceFit.read(cwd_tmp / "f.json")  # the mark survives the file
    assert [k for k, p in fit.params.items() if not p.vary] == ["c0", "c1", "c2"]


def test_fit_coherence_nperseg_needs_measured(cwd_tmp, capsys):
    code, _, err = run(capsys, "fit-coherence", "--class", "C", "--b", "1", "--nperseg", "256")
    assert code == 2 and "--nperseg 256 applies only with --measured" in err


# --- spectra --------------------------------------------------------------------------------

def test_psd_refuses_negative_frequency():
    psd = rs.ISO8608("C")
    with pytest.raises(ValueError, match=r"n must be >= 0 .*one-sided.*got -1\.0"):
        psd(-1.0)
    with pytest.raises(ValueError, match="n must be >= 0"):
        psd(np.array([0.1, -0.2]))
    assert psd(0.0) == 0.0 and psd(10.0) == 0.0  # zero outside the band [n_min, n_max]


def test_variance_refuses_an_inverted_sub_band():
    psd = rs.ISO8608("C")
    with pytest.raises(ValueError, match=r"n_min must be <= n_max .*n_min = 2\.0 > n_max = 1\.0"):
        psd.variance(2.0, 1.0)
    with pytest.raises(ValueError, match="n_min must be a number"):
        psd.variance("1", 2.0)
    assert psd.variance(5.0, 10.0) == 0.0  # a sub-band outside the band holds no variance


def test_gd0_beyond_the_h_band_is_said(cwd_tmp, capsys):
    assert rs.iso_class_label(1e10) == "beyond H" and rs.iso_class_label(0.3) == "H"
    assert rs.iso_class_label(256e-6) == "C"
    code, out, _err = run(capsys, "profile", "--gd0", "1e10", "--length", "20")
    assert code == 0 and "class beyond H" in out and "class H" not in out


# --- API ------------------------------------------------------------------------------------

def test_surface_strip_refuses_a_dy_that_gives_no_side_line():
    psd = rs.ISO8608("C")
    for dy in (1.0, 0.3):
        with pytest.raises(ValueError, match=r"dy must be <= half_width .*half_width = 0\.15"):
            rs.surface_strip(psd, [-0.9, 0.9], 20.0, 0.1, dy=dy, seed=SEED)
    s = rs.surface_strip(psd, [-0.9, 0.9], 20.0, 0.1, dy=0.15, seed=SEED)
    assert s.n_tracks == 6  # one line each side of each wheel path
    s0 = rs.surface_strip(psd, [-0.9, 0.9], 20.0, 0.1, half_width=0.0, dy=1.0, seed=SEED)
    assert s0.n_tracks == 2  # half_width = 0: the wheel lines only, as documented


def test_tracks_refuses_decreasing_offsets():
    x = np.arange(5) * 0.1
    with pytest.raises(ValueError, match=r"y must be strictly increasing .*\[1\.0, -1\.0\]"):
        rs.Tracks(x=x, y=[1.0, -1.0], z=np.zeros((2, 5)))
    with pytest.raises(ValueError, match="y must be strictly increasing"):
        rs.Tracks(x=x, y=[0.5, 0.5], z=np.zeros((2, 5)))
    assert rs.Tracks(x=x, y=[-1.0, 1.0], z=np.zeros((2, 5))).n_tracks == 2


def test_reprs_of_roads_with_a_tabulated_spectrum_are_short():
    n = np.geomspace(0.011, 2.83, 2000)
    psd = rs.TabulatedPSD(n, 2.56e-4 * (n / 0.1) ** -2.0)
    assert len(repr(psd)) < 300 and "(2000 values)" in repr(psd)
    t = rs.tracks(psd, [-0.9, 0.9], 20.0, 0.1, seed=SEED)
    p = rs.profile(psd, 20.0, 0.1, seed=SEED)
    s = rs.surface(psd, 4.0, 0.4, 0.1, seed=SEED)
    for obj in (t, p, s):
        assert len(repr(obj)) < 500 and len(str(obj)) < 500


@pytest.mark.parametrize("method", ["fft", "harmonic"])
def test_profile_start(method):
    psd = rs.ISO8608("C")
    ref = rs.profile(psd, 20.0, 0.05, seed=SEED, method=method)
    p = rs.profile(psd, 20.0, 0.05, seed=SEED, method=method, start=-10.0)
    assert p.x[0] == -10.0 and p.nx == ref.nx
    np.testing.assert_allclose(p.x, ref.x - 10.0, rtol=0, atol=1e-12)  # one rounding of 10
    np.testing.assert_array_equal(p.z, ref.z)  # same seed, same heights (a contract)
    for bad in ("0", True, np.nan, np.inf):
        with pytest.raises(ValueError, match="start must be a finite number"):
            rs.profile(psd, 20.0, 0.05, seed=SEED, method=method, start=bad)


def test_tracks_start_gives_road_for_a_tyre_patch():
    psd = rs.ISO8608("C")
    ref = rs.tracks(psd, [-0.9, 0.9], 20.0, 0.05, seed=SEED)
    t = rs.tracks(psd, [-0.9, 0.9], 20.0, 0.05, seed=SEED, start=-0.15)
    assert t.x[0] == -0.15
    np.testing.assert_array_equal(t.z, ref.z)
    with pytest.raises(TypeError):
        rs.tracks(psd, [-0.9, 0.9], 20.0, 0.05, "isotropic", SEED, "deterministic")


# --- OpenCRG grids with NaN cells (ASAM OpenCRG 1.2: grid_nan_mode / grid_nan_offset) -----

#: A 4 m x 1 m text (LRFI) grid in the layout of ASAM's crg-txt samples: 5 cross sections
#: of 3 long sections (v = -0.5, 0, 0.5), NaN ("*missing*") at the borders of two of them.
_CRG_ROWS = [(0.01, 0.02, 0.03), (None, 0.02, 0.03), (0.01, 0.02, None), (None, 0.02, 0.03),
             (0.01, 0.02, 0.03)]


def _crg_text(mods: str | None, rows=_CRG_ROWS) -> str:
    def cell(v):
        return " *missing*" if v is None else f"{v:10.7f}"

    head = ["$CT", "test grid with NaN cells", "$", "$ROAD_CRG",
            "REFERENCE_LINE_START_U   = 0.0", "REFERENCE_LINE_END_U     = 4.0",
            "REFERENCE_LINE_INCREMENT = 1.0", "LONG_SECTION_V_RIGHT     =-0.50",
            "LONG_SECTION_V_LEFT      = 0.50", "LONG_SECTION_V_INCREMENT = 0.50", "$"]
    if mods is not None:
        head += ["$ROAD_CRG_MODS", *([mods] if mods else []), "$"]
    head += ["$KD_Definition", "#:LRFI", "D:long section 1,m", "D:long section 2,m",
             "D:long section 3,m", "$", "$$$$"]
    return "\n".join(head + ["".join(cell(v) for v in r) for r in rows]) + "\n"


@pytest.mark.parametrize(("mods", "fill_left", "fill_right", "rule"), [
    (None, 0.03, 0.01, "default modifiers"),            # no block: OpenCRG's defaults
    ("GRID_NAN_MODE = 2", 0.03, 0.01, "grid_nan_mode 2"),
    ("GRID_NAN_MODE = 2\nGRID_NAN_OFFSET = 0.5", 0.53, 0.51, "offset 0.5"),
    ("GRID_NAN_OFFSET = 0.5", 0.53, 0.51, "grid_nan_mode 2"),   # offset alone: mode 2
    ("GRID_NAN_MODE = 1\nGRID_NAN_OFFSET = -0.25", -0.25, -0.25, "grid_nan_mode 1"),
    ("GRID_NAN_MODE = 1", 0.0, 0.0, "grid_nan_mode 1"),
    ("", 0.03, 0.01, "sets no grid_nan_mode"),          # empty block keeps NaN: default fill
    ("GRID_NAN_MODE = 0", 0.03, 0.01, "NaN cannot be kept"),
])
def test_crg_nan_cells_are_filled_as_opencrg_says(tmp_path, mods, fill_left, fill_right,
                                                  rule):
    pytest.importorskip("pyopencrg")
    from roadsurf.io import read_crg

    f = tmp_path / "nan.crg"
    f.write_text(_crg_text(mods), encoding="latin-1")
    with pytest.warns(UserWarning, match=rf"filled 3 NaN cell\(s\) .*{rule}"):
        s = read_crg(f)
    assert np.all(np.isfinite(s.z)) and s.z.shape == (3, 5)
    # z is (v, u): row 0 is v = -0.5 (right border), row 2 v = +0.5 (left border)
    assert s.z[0, 1] == pytest.approx(fill_left if "MODE = 1" in (mods or "") else
                                      0.02 + (fill_left - 0.03), abs=1e-6)
    assert s.z[0, 3] == s.z[0, 1]
    assert s.z[2, 2] == pytest.approx(fill_right if "MODE = 1" in (mods or "") else
                                      0.02 + (fill_right - 0.01), abs=1e-6)
    np.testing.assert_allclose(s.z[:, 0], [0.01, 0.02, 0.03], atol=1e-7)  # valid cells kept
    assert s.meta["crg_nan_filled"]["cells"] == 3


def test_crg_nan_inside_a_cross_section_is_refused(tmp_path):
    pytest.importorskip("pyopencrg")
    from roadsurf.io import read_crg

    f = tmp_path / "hole.crg"
    rows = [*_CRG_ROWS[:2], (0.01, None, 0.03), *_CRG_ROWS[3:]]
    f.write_text(_crg_text(None, rows), encoding="latin-1")
    with pytest.raises(ValueError, match=r"hole\.crg: 1 NaN cell\(s\) .*between valid values "
                                         r".*row 2, column 1"):
        read_crg(f)
    f.write_text(_crg_text("GRID_NAN_MODE = 3"), encoding="latin-1")
    with pytest.raises(ValueError, match="grid_nan_mode must be 0, 1"):
        read_crg(f)


def test_tracks_help_describes_surface_as_the_code_does(capsys):
    assert main(["tracks", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "randomization" not in out
    assert "surface (the wheel-path lines of the isotropic surface" in out
    psd = rs.ISO8608("C")  # what the help says: the same tracks as 'isotropic'
    a = rs.tracks(psd, [-0.9, 0.9], 20.0, 0.1, coherence="surface", seed=SEED)
    b = rs.tracks(psd, [-0.9, 0.9], 20.0, 0.1, coherence="isotropic", seed=SEED)
    np.testing.assert_array_equal(a.z, b.z)


# --- memory guard of the harmonic method -------------------------------------------------

def test_harmonic_profile_has_its_own_memory_estimate(monkeypatch):
    import math
    import time

    from roadsurf.harmonic import harmonic_bins, harmonic_bytes

    psd = rs.ISO8608("C")
    need, points = harmonic_bytes(psd, 30000.0, 0.05)
    nx = 600001
    m = harmonic_bins(psd, 30000.0).size - 1
    assert points == nx and need >= 16.0 * m * math.isqrt(nx)  # the kernel's (cos, sin) table
    assert need > 30 * rs.checks.profile_bytes(psd, 30000.0, 0.05)[0]  # not the FFT estimate
    monkeypatch.setenv("ROADSURF_MEMORY_LIMIT", "500MB")
    t0 = time.perf_counter()
    with pytest.raises(MemoryError, match=r"method='harmonic'.* about 1\.0\d GiB"):
        rs.profile(psd, 30000.0, 0.05, method="harmonic", seed=SEED)
    assert time.perf_counter() - t0 < 5.0  # refused before the work, not after
    rs.profile(psd, 30000.0, 0.05, seed=SEED)  # the FFT method fits (~30 MB)


# --- long kernels in chunks: progress and Ctrl-C -----------------------------------------

def test_harmonic_kernel_result_does_not_depend_on_the_chunks(monkeypatch):
    import roadsurf.harmonic as harm

    psd = rs.ISO8608("C")
    ref = rs.profile(psd, 400.0, 0.05, seed=SEED, method="harmonic")
    monkeypatch.setattr(harm, "chunk_size", lambda cost: 1)  # one block per kernel call
    one = rs.profile(psd, 400.0, 0.05, seed=SEED, method="harmonic")
    # each sample is computed by the same operations in any chunking: a bit contract
    np.testing.assert_array_equal(one.z, ref.z)
    # and the sum is the harmonic sum: direct summation in numpy, relative to the rms
    # (round-off of the block rotations, ~sqrt(nx) ulp, far below 1e-9)
    edges = rs.profiles.harmonic_bins(psd, 400.0)
    rng = np.random.default_rng(SEED)
    xi = rs.profiles.spectral_noise(rng, edges.size - 1, "deterministic")
    f = edges[:-1] + rng.random(edges.size - 1) * np.diff(edges)
    c = np.sqrt(2.0 * rs.profiles.bin_variances(psd, edges)) * xi
    x = ref.x[::397]
    direct = (np.exp(2j * np.pi * np.outer(x, f)) @ c).real
    np.testing.assert_allclose(ref.z[::397], direct, rtol=0, atol=1e-9 * ref.z.std())


def test_randomization_grid_does_not_depend_on_the_chunks(monkeypatch):
    import roadsurf.randomization as rnd

    psd = rs.ISO8608("C")
    x, y = np.linspace(0.0, 20.0, 401), np.linspace(-1.0, 1.0, 7)
    ref = rs.surface_at(psd, x, y, seed=SEED)
    xr = np.sort(np.random.default_rng(SEED).uniform(0.0, 20.0, 300))
    ref_nu = rs.surface_at(psd, xr, y, seed=SEED)
    ref_pts = rs.surface_at(psd, xr, xr / 20.0, seed=SEED, grid=False)
    monkeypatch.setattr(rnd, "chunk_size", lambda cost: 1)  # one row / 512 points per call
    np.testing.assert_array_equal(rs.surface_at(psd, x, y, seed=SEED), ref)
    np.testing.assert_array_equal(rs.surface_at(psd, xr, y, seed=SEED), ref_nu)
    np.testing.assert_array_equal(rs.surface_at(psd, xr, xr / 20.0, seed=SEED, grid=False),
                                  ref_pts)


def test_progress_lines_on_long_work_only_when_asked(cwd_tmp, capsys, monkeypatch):
    import roadsurf.progress as pg

    argv = ["profile", "--method", "harmonic", "--length", "400", "--seed", "1"]
    assert run(capsys, *argv)[2] == ""               # not a terminal: quiet (tests, pipes)
    monkeypatch.setenv("ROADSURF_PROGRESS", "1")
    monkeypatch.setattr(pg, "AFTER", 0.0)
    monkeypatch.setattr(pg, "EVERY", 0.0)
    code, _, err = run(capsys, *argv)
    assert code == 0 and "roadsurf: harmonic profile: 100 %" in err
    monkeypatch.setenv("ROADSURF_PROGRESS", "0")
    assert run(capsys, *argv)[2] == ""


@pytest.mark.slow  # ~15 s: a subprocess that imports numba and runs 2 s before the signal
def test_ctrl_c_inside_a_long_kernel_is_seen_within_a_second(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    env = dict(__import__("os").environ, ROADSURF_PROGRESS="1")
    cmd = [sys.executable, "-m", "roadsurf.cli", "profile", "--method", "harmonic",
           "--harmonics", "20000", "--length", "30000", "--dx", "0.1", "-o", "p.csv"]
    p = subprocess.Popen(cmd, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()  # the first progress line: the kernel runs (after 2 s)
    assert "harmonic profile" in line, line
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    err = ""
    while "interrupted" not in err and p.poll() is None:
        err += p.stderr.readline()
    waited = time.perf_counter() - t0  # until the command says so (not its exit)
    err += p.stderr.read()
    code = p.wait(timeout=60)
    assert code == 130 and "roadsurf: interrupted" in err
    # one chunk (CHUNK_SECONDS = 0.2 s at 1e9 flop/s), not the rest of the kernel (~10 s)
    assert waited < 1.0, waited
    assert not (tmp_path / "p.csv").exists()


def test_a_file_listing_its_lines_left_to_right_is_read_in_lateral_order(tmp_path):
    from roadsurf.files import write_columns

    x = np.arange(5) * 0.1
    f = tmp_path / "mirrored.csv"
    write_columns(f, {"x_m": x, "z0_m": x * 0 + 1.0, "z1_m": x * 0 + 2.0},
                  {"offsets_m": [0.9, -0.9]})
    t = rs.read_road(f)
    assert t.y.tolist() == [-0.9, 0.9] and t.z[:, 0].tolist() == [2.0, 1.0]  # pairs kept
    assert t.meta["file_columns"] == ["z1_m", "z0_m"]
