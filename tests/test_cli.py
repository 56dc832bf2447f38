"""End-to-end tests of the ``roadsurf`` command (in process and as the installed script)
and of the reusable CLI builder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import roadsurf as rs
from roadsurf.cli import main
from roadsurf.clitools import build_main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_profile_end_to_end(cwd, capsys):
    code, out, err = run(capsys, "profile", "--class", "C", "--length", "200", "--dx", "0.05",
                         "--seed", "1", "-o", "profile.csv", "--plot", "profile.png")
    assert code == 0, err
    assert err == ""
    assert sorted(os.listdir(cwd)) == ["profile.csv", "profile.png"]
    assert (cwd / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = rs.Profile.load(cwd / "profile.csv")
    ref = rs.profile(rs.ISO8608("C"), 200.0, 0.05, seed=1)
    assert np.array_equal(p.z, ref.z) and np.array_equal(p.x, ref.x)  # exact round trip
    assert "ISO 8608 class C" in out and "4001 points" in out and "seed 1" in out
    assert "wrote profile.csv" in out and "wrote profile.png" in out

    code, out, err = run(capsys, "psd", "profile.csv", "--plot", "psd.png", "-o", "psd.csv")
    assert code == 0, err
    c = ref.classify()
    assert out.splitlines()[0] == f"class {c.road_class}" == "class C"
    assert f"gd0 {c.gd0:.6g} m^3" in out and f"w {c.w:.4f}" in out
    assert (cwd / "psd.png").stat().st_size > 1000
    n = rs.files.read_columns(cwd / "psd.csv", x_column="n_cpm")
    np.testing.assert_allclose(n["gd_m3"], ref.estimate_psd()[1], rtol=1e-15)

    for kind in ("summary", "profile", "psd"):
        code, out, err = run(capsys, "plot", "profile.csv", "-o", f"re_{kind}.svg",
                             "--kind", kind)
        assert code == 0, err
        assert (cwd / f"re_{kind}.svg").read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("suffix", [".npz", ".crg"])
def test_plot_draws_the_surface_file_roadsurf_surface_wrote(cwd, capsys, monkeypatch, suffix):
    # the previous step's file: 'roadsurf psd' points a surface to 'roadsurf plot', which
    # refused .crg and read a surface NPZ as columns
    if suffix == ".crg":
        pytest.importorskip("pyopencrg")
    code, _, err = run(capsys, "surface", "--class", "C", "--length", "30", "--width", "3",
                       "--dx", "0.1", "--seed", "4", "-o", f"road{suffix}")
    assert code == 0, err
    s = rs.read_road(cwd / f"road{suffix}")
    import roadsurf.plot as rplot

    drawn = []
    monkeypatch.setattr(rplot, "save_figure", lambda fig, path: drawn.append(fig))
    for kind, n_axes in (("summary", 3), ("profile", 2), ("psd", 1)):
        drawn.clear()
        code, out, err = run(capsys, "plot", f"road{suffix}", "-o", f"{kind}.png",
                             "--kind", kind)
        assert code == 0, err
        (fig,) = drawn
        assert len(fig.axes) == n_axes and f"wrote {kind}.png" in out   # colour bar: 1 axes
        if kind != "psd":   # the plan view shows the file's heights, mm
            np.testing.assert_array_equal(fig.axes[0].images[0].get_array(), s.z * 1e3)
    code, _, err = run(capsys, "psd", f"road{suffix}")
    assert code == 2 and "'roadsurf plot' shows a surface" in err


def test_profile_without_output_writes_nothing(cwd, capsys):
    code, out, err = run(capsys, "profile", "--length", "50", "--dx", "0.1", "--seed", "2")
    assert code == 0, err
    assert os.listdir(cwd) == []
    assert "rms" in out and "fitted: class" in out


def test_readme_main_job(cwd, capsys):
    code, out, err = run(capsys, "profile", "--plot", "profile.png")
    assert code == 0, err
    assert os.listdir(cwd) == ["profile.png"]
    assert "ISO 8608 class C" in out and "200 m" in out


@pytest.mark.parametrize("extra", [
    ["--method", "harmonic", "--amplitudes", "rayleigh", "-o", "p.npz"],
    ["--gd0", "1e-3", "--w", "2.5", "--n-min", "0.02", "--n-max", "2", "-o", "p.json"],
    ["--method", "harmonic", "--harmonics", "64", "-o", "p.csv"],
])
def test_profile_options(cwd, capsys, extra):
    code, _out, err = run(capsys, "profile", "--length", "40", "--dx", "0.1", "--seed", "5",
                         *extra)
    assert code == 0, err
    p = rs.Profile.load(cwd / extra[-1])
    assert p.nx == 401
    if "--gd0" in extra:
        assert p.psd == rs.ISO8608(gd0=1e-3, w=2.5, n_min=0.02, n_max=2.0)
    else:
        assert p.method == "harmonic"


@pytest.mark.parametrize("argv,match", [
    (["profile", "--length", "-1"], "length must be > 0"),
    (["profile", "--length", "inf"], "length must be finite"),
    (["profile", "--dx", "0"], "dx must be > 0"),
    (["profile", "--dx", "nan"], "dx must be a finite number"),
    (["profile", "--dx", "0.5"], r"dx must be <= 1/\(2\*n_max\)"),
    (["profile", "--class", "Z"], "road_class must be one of A, B"),
    (["profile", "--w", "1"], "w must be > 1"),
    (["profile", "--n-min", "3"], "n_min must be < n_max"),
    (["profile", "--class", "C", "--gd0", "1e-4"], "give only one of --class or --gd0"),
    (["profile", "--length", "abc"], "argument --length: invalid float value: 'abc'"),
    (["profile", "--method", "spline"], "argument --method: invalid choice"),
    (["profile", "--seed", "-3"], "seed must be a non-negative integer"),
    (["profile", "-o", "nope/p.csv"], "-o/--output 'nope/p.csv': folder 'nope' does not exist"),
    (["profile", "-o", "p.txt"], r"-o/--output .p\.txt.: the file format \(from the suffix\) must "
                                 r"be one of \.csv, \.npz, \.json, \.erd; got .\.txt."),
    (["profile", "--plot", "fig"], "--plot needs a file suffix"),
    (["profile", "-o", "a.csv", "--plot", "a.csv"], "must be different files"),
    (["profile", "--method", "fft", "--harmonics", "8"], "n_harmonics applies to method"),
    (["psd", "missing.csv"], "path 'missing.csv' does not exist or is not a file"),
    (["psd", "bad.csv"], "bad.csv: line 4: column 'x_m' must be uniformly spaced"),
    (["psd", "bad.csv", "--plot", "nope/x.png"], "folder 'nope' does not exist"),
    (["plot", "bad.csv", "-o", "x.png"], "line 4: column 'x_m' must be uniformly spaced"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["profile", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_one_line_exit_2_no_file(cwd, capsys, argv, match):
    import re

    (cwd / "bad.csv").write_text("x_m,z_m\n0,0\n0.1,0\n0.25,0\n0.3,0\n")
    before = sorted(os.listdir(cwd))
    code, _out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("roadsurf: error: ")
    assert re.search(match, lines[0]), lines[0]
    assert "Traceback" not in err
    assert sorted(os.listdir(cwd)) == before  # no output, no temp file


def test_failure_during_writing_leaves_no_file(cwd, capsys, monkeypatch):
    import roadsurf.plot

    def broken(*a, **k):
        raise ValueError("renderer exploded")

    monkeypatch.setattr(roadsurf.plot, "save_figure", broken)
    code, _out, err = run(capsys, "profile", "--length", "20", "--dx", "0.1", "-o", "p.csv",
                         "--plot", "p.png")
    assert code == 2 and err.strip() == "roadsurf: error: renderer exploded"
    assert os.listdir(cwd) == []  # the CSV, written first, was not kept either


def test_help_and_version(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "example:" in out and "roadsurf profile --class C" in out
    for cmd in ("profile", "psd", "plot"):
        code, out, _ = run(capsys, cmd, "--help")
        assert code == 0 and "example:" in out and f"roadsurf {cmd}" in out
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("roadsurf ")
    code, _, err = run(capsys)
    assert code == 2 and "usage: roadsurf" in err


def test_build_main_reusable(tmp_path, monkeypatch, capsys):
    """The builder the ``vbi`` command uses: discovery, ValueError/OSError -> one line, exit 2."""
    pkg = tmp_path / "fake_cmds"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "_private.py").write_text("raise RuntimeError('must not be imported')\n")
    (pkg / "hello.py").write_text(textwrap.dedent('''
        NAME = "hello"
        HELP = "Say hello.\\n\\nexample:\\n  fake hello --name Ada"
        def register(p):
            p.add_argument("--name", default="world")
            p.add_argument("--fail", choices=["value", "os", "other"])
        def run(args):
            if args.fail == "value":
                raise ValueError("name must be\\n  short")
            if args.fail == "os":
                open("/nonexistent/dir/file")
            if args.fail == "other":
                raise KeyError("bug")
            print("hello", args.name)
            return 0
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    fake = build_main("fake", "fake_cmds", "Fake tool.\n\nexample:\n  fake hello")
    assert fake(["hello", "--name", "Ada"]) == 0
    assert capsys.readouterr().out == "hello Ada\n"
    assert fake(["hello", "--fail", "value"]) == 2
    assert capsys.readouterr().err == "fake: error: name must be short\n"
    assert fake(["hello", "--fail", "os"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fake: error: ") and "/nonexistent/dir/file" in err
    with pytest.raises(KeyError):  # a programming error is NOT hidden
        fake(["hello", "--fail", "other"])
    (pkg / "broken.py").write_text("NAME = 'broken'\n")
    assert fake(["hello"]) == 2
    assert "must define NAME, HELP, register and run; missing HELP, register, run" in \
        capsys.readouterr().err


def test_installed_script_subprocess(tmp_path):
    exe = shutil.which("roadsurf")
    cmd = [exe] if exe else [sys.executable, "-m", "roadsurf.cli"]
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([*cmd, "profile", "--class", "B", "--length", "60", "--dx", "0.1",
                        "--seed", "3", "-o", "p.npz"], cwd=tmp_path, capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    p = rs.Profile.load(tmp_path / "p.npz")
    assert np.array_equal(p.z, rs.profile(rs.ISO8608("B"), 60.0, 0.1, seed=3).z)
    r = subprocess.run([*cmd, "profile", "--dx", "1", "-o", "q.csv"], cwd=tmp_path,
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("roadsurf: error: dx must be")
    assert not (tmp_path / "q.csv").exists()


def test_memory_error_is_one_line(cwd, capsys, monkeypatch):
    import roadsurf.commands.profile as cmd

    def huge(*a, **k):
        raise MemoryError

    monkeypatch.setattr(cmd, "profile", huge)
    code, _, err = run(capsys, "profile", "--length", "1e9", "--dx", "0.001")
    assert code == 2 and err.startswith("roadsurf: error: out of memory") and err.count("\n") == 1


def test_plot_functions():
    from roadsurf.plot import class_boundaries, plot_profile, plot_psd

    b = class_boundaries()
    np.testing.assert_allclose(b, [8e-6 * 4**k for k in range(9)])
    # each class value is the geometric mean of its band
    np.testing.assert_allclose(np.sqrt(b[:-1] * b[1:]), list(rs.ISO_CLASSES.values()))
    p = rs.profile(rs.ISO8608("E"), 100.0, 0.1, seed=1)
    n, gd = p.estimate_psd()
    ax = plot_psd(n, gd, target=p.psd)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.texts] == list("ABCDEFGH")
    assert [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")] \
        == ["estimate", "target"]
    lo, hi = ax.get_xlim()
    assert lo < p.psd.n_min and hi > p.psd.n_max
    ax2 = plot_profile(p)
    line = ax2.get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), p.z * 1e3)  # plotted in mm
    assert "class E" in ax2.get_title()


def test_plot_tracks_file(cwd, capsys):
    p = rs.profile(rs.ISO8608("C"), 60.0, 0.1, seed=1)
    rs.files.write_columns(cwd / "t.csv", {"x_m": p.x, "z0_m": p.z, "z1_m": -p.z},
                        {"offsets_m": [-0.9, 0.9], "psd": p.psd.to_dict()})
    code, _, err = run(capsys, "plot", "t.csv", "-o", "t.svg")
    assert code == 0, err
    svg = (cwd / "t.svg").read_text()
    assert "2 tracks, ISO 8608 class C" in svg and "y = +0.9 m" in svg
    rs.files.write_columns(cwd / "h.csv", {"x_m": p.x, "h_m": p.z})
    code, _, err = run(capsys, "plot", "h.csv", "-o", "h.png")
    assert code == 2 and "no height column" in err and not (cwd / "h.png").exists()


# ----------------------------------------------------------------------------
# Issue 12, item 11: one rule for lists, options that do not apply, fit files, warnings
# ----------------------------------------------------------------------------

def test_offsets_commas_or_spaces_same_result(cwd, capsys):
    base = ["--class", "C", "--length", "20", "--dx", "0.1", "--seed", "2"]
    assert run(capsys, "tracks", *base, "--offsets", "-0.9,0.9", "-o", "a.csv")[0] == 0
    assert run(capsys, "tracks", *base, "--offsets", "-0.9", "0.9", "-o", "b.csv")[0] == 0
    assert run(capsys, "tracks", *base, "--offsets", "-0.9, 0.9", "-o", "c.csv")[0] == 0
    a, b, c = (rs.read_road(cwd / f) for f in ("a.csv", "b.csv", "c.csv"))
    assert np.array_equal(a.z, b.z) and np.array_equal(a.z, c.z) and a.y.tolist() == [-0.9, 0.9]
    sbase = ["surface", "--length", "10", "--width", "2", "--dx", "0.1", "--seed", "1"]
    assert run(capsys, *sbase, "--offsets", "-0.5,0.5", "--plot", "s1.png")[0] == 0
    assert run(capsys, *sbase, "--offsets", "-0.5", "0.5", "--plot", "s2.png")[0] == 0


@pytest.mark.parametrize("argv, match", [
    (["fit-coherence", "--b", "1.83", "--b", "2.5"], "argument --b: given more than once"),
    (["fit-coherence", "--b", "1.83,1.83"], "argument --b: values must be distinct; got 1.83"),
    (["tracks", "--offsets", "0", "--offsets", "1"], "argument --offsets: given more than once"),
    (["fit-coherence", "--measured", "pair.csv", "--class", "B"],
     "--class describe the spectrum of a semi-analytical fit and cannot be combined with "
     "--measured"),
    (["surface", "--length", "5", "--width", "1", "-o", "s.npz", "--crg-format", "KDBI"],
     "--crg-format KDBI applies to OpenCRG output only (-o FILE.crg); got -o s.npz"),
    (["surface", "--length", "5", "--width", "1", "--crg-format", "KDBI"],
     "--crg-format KDBI applies to OpenCRG output only"),
    (["profile", "--plot", "p.xyz"], r"--plot 'p.xyz': the file format (from the suffix) must "
                                     r"be one of"),
])
def test_options_that_do_not_apply_are_errors(cwd, capsys, argv, match):
    rs.tracks(rs.ISO8608("C"), [0.0, 1.0], 20.0, 0.1, seed=1).save(cwd / "pair.csv")
    before = sorted(os.listdir(cwd))
    code, _, err = run(capsys, *argv)
    assert code == 2 and err.count("\n") == 1 and match in err, err
    assert sorted(os.listdir(cwd)) == before


@pytest.mark.parametrize("doc, match", [
    ("{nope", r"fit.json: line 1: invalid JSON"),
    ('{"type": "Other"}', r"--coherence fit.json: key 'type' must be 'CoherenceFit'"),
    ('{"type": "CoherenceFit", "model": "nope", "params": {}}',
     r"--coherence fit.json: key 'model' must be one of"),
    ('{"type": "CoherenceFit", "model": "exp-power", "params": {"a": "x", "p": 1.0}}',
     r"--coherence fit.json: key 'params.a' must be a finite number .*; got 'x'"),
    ('{"type": "CoherenceFit", "model": "exp-power", "params": {"zz": 1.0}}',
     r"--coherence fit.json: key 'params.zz' is not a parameter of model 'exp-power'"),
])
def test_bad_fit_file_names_file_and_key(cwd, capsys, doc, match):
    import re

    (cwd / "fit.json").write_text(doc)
    code, _, err = run(capsys, "tracks", "--coherence", "fit.json", "-o", "t.csv")
    assert code == 2 and err.count("\n") == 1 and re.search(match, err), err
    assert not (cwd / "t.csv").exists()


def test_fit_file_round_trip_through_cli(cwd, capsys):
    assert run(capsys, "fit-coherence", "--class", "C", "--b", "1.83", "--model", "exp-power",
               "-o", "fit.json")[0] == 0
    code, _, err = run(capsys, "tracks", "--coherence", "fit.json", "--length", "20", "--dx",
                       "0.1", "--offsets", "-0.915,0.915", "-o", "t.npz")
    # (exp-power stays in [-1, 1]; the edge-matern overshoot of issue 12 item 1 is fixed in
    # roadsurf.coherence by its owner)
    assert code == 0, err
    t = rs.read_road(cwd / "t.npz")
    assert t.coherence == "fit:exp-power" and t.meta["coherence_fit"]["model"] == "exp-power"
    n = np.array([0.05, 0.5])
    fit = rs.CoherenceFit.from_json(cwd / "fit.json")
    np.testing.assert_allclose(t.target_coherence(n, 1.83), fit(n, 1.83), rtol=1e-12)


def test_warnings_are_one_line(tmp_path, monkeypatch, capsys):
    pkg = tmp_path / "warn_cmds"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "noisy.py").write_text(textwrap.dedent('''
        import warnings
        NAME = "noisy"
        HELP = "Warn.\\n\\nexample:\\n  fake noisy"
        def register(p):
            pass
        def run(args):
            warnings.warn("coherence matrix indefinite:\\n  repaired", RuntimeWarning)
            warnings.warn("plain")
            return 0
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    fake = build_main("fake", "warn_cmds", "Fake.\n\nexample:\n  fake noisy")
    assert fake(["noisy"]) == 0
    err = capsys.readouterr().err
    assert err == ("fake: warning: coherence matrix indefinite: repaired (RuntimeWarning)\n"
                   "fake: warning: plain\n")


def test_every_subcommand_help_has_an_example(capsys):
    from roadsurf.clitools import discover_commands

    names = [m.NAME for m in discover_commands("roadsurf.commands")]
    assert {"profile", "surface", "tracks", "fit-coherence", "psd", "plot"} <= set(names)
    for name in names:
        code, out, _ = run(capsys, name, "--help")
        assert code == 0 and "example:" in out and f"roadsurf {name} " in out, name


# ----------------------------------------------------------------------------
# Property tests (hypothesis): random invalid input -> ValueError naming the parameter,
# exit 2 with one line, never a partial file
# ----------------------------------------------------------------------------

try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a dev extra
    given = None

_BAD_NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "0", "-1", "abc", "", "1e400", "-0.0"]),
    st.floats(max_value=0.0, allow_nan=False).map(repr),
)

if given is not None:
    @settings(max_examples=25, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(option=st.sampled_from(["--length", "--dx", "--w", "--gd0", "--n-min"]),
           value=_BAD_NUMBERS,
           command=st.sampled_from(["profile", "tracks", "surface"]),
           suffix=st.sampled_from([".csv", ".npz", ".json", ".crg"]))
    def test_property_bad_cli_numbers(tmp_path_factory, capsys, option, value, command, suffix):
        d = tmp_path_factory.mktemp("cli")
        out = d / f"out{'.npz' if command == 'surface' and suffix != '.crg' else suffix}"
        argv = [command, "--length", "5", "--dx", "0.1", option, value, "-o", str(out),
                "--plot", str(d / "fig.png")]
        if command == "surface":
            argv[1:1] = ["--width", "1"]
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, err)
        assert err.count("\n") == 1 and err.startswith("roadsurf: error: ")
        # names the parameter (the option, or the library's name for it) or the file
        names = {"--length": ("length",), "--dx": ("dx",), "--w": ("w", "waviness"),
                 "--gd0": ("gd0",), "--n-min": ("n_min", "n-min")}[option]
        assert any(n in err for n in names) or "-o/--output" in err, err
        assert os.listdir(d) == []

    _names = st.text(alphabet="xz_,#\"\n:abc0", min_size=0, max_size=6)
    _cols = st.lists(st.one_of(st.floats(), st.text(max_size=3)), min_size=0, max_size=5)

    @settings(max_examples=60, deadline=None)
    @given(columns=st.dictionaries(_names, _cols, min_size=0, max_size=3),
           meta=st.dictionaries(_names, st.one_of(st.floats(), st.integers(), st.text()),
                                max_size=2),
           suffix=st.sampled_from([".csv", ".npz", ".json", ".txt", ""]))
    def test_property_writer_refuses_or_writes_whole(tmp_path_factory, columns, meta, suffix):
        d = tmp_path_factory.mktemp("w")
        target = d / f"c{suffix}"
        try:
            rs.files.write_columns(target, columns, meta)
        except ValueError as exc:
            msg = str(exc)
            assert any(k in msg for k in ("column", "metadata", "meta", "file format")), msg
            assert os.listdir(d) == []
            return
        # written: the whole file reads back equal (NaN-aware), nothing else in the folder
        assert os.listdir(d) == [target.name]
        back = rs.files.read_columns(target, x_column=None)
        assert back.meta == meta
        for k, v in columns.items():
            np.testing.assert_array_equal(back[k], np.asarray(v, dtype=float))

    @settings(max_examples=40, deadline=None)
    @given(x=st.lists(st.one_of(st.floats(), st.just(1.0)), max_size=5),
           extra=st.integers(-1, 1))
    def test_property_profile_construction(x, extra):
        z = [0.0] * max(len(x) + extra, 0)
        a = np.asarray(x, dtype=float)
        ok = (a.size >= 2 and len(z) == a.size and np.all(np.isfinite(a))
              and np.all(np.diff(a) > 0))
        if ok:
            assert rs.Profile(x=x, z=z).nx == a.size
        else:
            with pytest.raises(ValueError, match=r"^(x|z|x and z) "):
                rs.Profile(x=x, z=z)


def test_surface_summary_states_the_line_variance_target(tmp_path, capsys):
    # lines along x of a surface carry the band variance plus the leakage below n_min, NOT
    # the outer band's continuation (the surface is band-limited along x): the printed
    # target is sqrt(line_variance), computed here from the band and the leakage
    assert main(["surface", "--class", "C", "--length", "20", "--width", "1", "--dx", "0.1",
                 "--seed", "1", "-o", str(tmp_path / "s.npz")]) == 0
    out = capsys.readouterr().out
    iso = rs.isotropic_spectrum(rs.ISO8608("C"))
    target = np.sqrt(rs.ISO8608("C").variance() + iso.leakage_variance) * 1e3
    assert f"ensemble target {target:.4g} mm of a line along x" in out
