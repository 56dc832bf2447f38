"""``vbi study FILE`` of a drive-by benchmark (a study file with a ``[driveby]`` table).

The study command runs the file through the same front door as ``vbi driveby``
(:func:`vbi_backends.commands.study.run_benchmark`, the one ``[driveby]`` parser
:func:`vbi_backends.driveby.benchmark.parse_config`), so both commands must write the
same files: the check is byte equality of files written from the same inputs and seeds
(the dataset's NPZ members carry a fixed time stamp, so equal arrays give equal bytes).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_driveby import TINY_TOML  # the tiny benchmark of the drive-by tests

from vbi_backends.cli import main

try:  # Python >= 3.11
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10 (the tomli dependency)
    import tomli as tomllib


def _tiny() -> str:
    """test_driveby's tiny benchmark cut to 1 task, a smooth reference class, a uniform
    modulus loss (closed-form frequency ratio) and a sensor table."""
    text = TINY_TOML
    for old, new in (("samples = 2", "samples = 1"),
                     ('descriptions = ["identical", "isotropic"]', 'descriptions = ["isotropic"]'),
                     ('classes = ["A", "B"]', 'classes = ["smooth", "A"]'),
                     ('case = "girder"\nalpha = 0.3\nindex = 2',
                      'case = "modulus"\nalpha = 0.19')):
        assert old in text, old
        text = text.replace(old, new)
    return text + "[driveby.sensor]\nnoise_density = 0.001\nsampling_rate = 200.0\n"


TINY = _tiny()

OUTPUTS = ("dataset.csv", "dataset.npz", "data_dictionary.md", "report.md",
           "study/metrics.csv")


@pytest.mark.slow
def test_study_and_driveby_write_the_same_benchmark(tmp_path, capsys):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    s, d = tmp_path / "via-study", tmp_path / "via-driveby"
    assert main(["study", str(f), "-o", str(s), "--workers", "1", "--no-figures"]) == 0
    assert main(["driveby", str(f), "-o", str(d), "--workers", "1", "--no-figures"]) == 0
    for name in OUTPUTS:
        assert (s / name).read_bytes() == (d / name).read_bytes(), name
    ds = np.load(s / "dataset.npz")
    assert ds["damage"].size == 1 * 2 * 2               # tasks x classes x damage states
    # a uniform modulus loss alpha scales every frequency by sqrt(1 - alpha) = 0.9
    # exactly (K -> (1 - alpha) K, M unchanged); 1e-9: the eigen-solver's backward error
    healthy = ds["damage"] == "healthy"
    np.testing.assert_allclose(ds["f_true"][~healthy], 0.9 * ds["f_true"][healthy],
                               rtol=1e-9)
    capsys.readouterr()
    # one store layout: a folder of either command resumes with the other
    before = (d / "dataset.npz").read_bytes()
    assert main(["study", str(f), "-o", str(d), "--no-figures"]) == 0
    assert "1 tasks already done, 0 run now" in capsys.readouterr().out
    assert (d / "dataset.npz").read_bytes() == before
    assert main(["study", "-o", str(s), "--show-failures"]) == 0
    assert "no failed task" in capsys.readouterr().out


def test_study_driveby_dry_run_prints_the_grid(tmp_path, capsys):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    out = tmp_path / "out"
    assert main(["study", str(f), "-o", str(out), "--dry-run", "--samples", "3"]) == 0
    text = capsys.readouterr().out
    assert "3 samples" in text and "2 classes x 2 damage states" in text
    assert not out.exists()
    from vbi_backends.commands.driveby import template_path

    assert main(["study", str(template_path()), "-o", str(out), "--dry-run"]) == 0
    assert "12 tasks x 2 classes x 2 damage states" in capsys.readouterr().out
    assert not out.exists()


@pytest.mark.parametrize("edit, key", [
    (("band = [3.0, 7.0]", "band = [3.0, 7.0]\nspeed = 3"), "speed"),
    (("alpha = 0.19", "alpha = 0.19\nalpah = 0.2"), "alpah"),
    (("sampling_rate = 200.0", "sampling_rate = 200.0\nrate = 100.0"), "rate"),
])
def test_study_driveby_unknown_key_one_line_no_output(tmp_path, capsys, edit, key):
    f = tmp_path / "bad.toml"
    f.write_text(TINY.replace(*edit))
    lines = []
    for cmd in ("study", "driveby"):
        out = tmp_path / cmd
        assert main([cmd, str(f), "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "unknown key" in err[0] and repr(key) in err[0], err
        assert not out.exists()
        lines.append(err[0])
    assert lines[0] == lines[1]                      # one parser, one message


def test_damage_entries_checked_before_any_task():
    from vbi_backends.driveby.benchmark import parse_config

    ok = parse_config({"damage": [{"case": "healthy"},
                                  {"case": "girder", "alpha": 0.3, "index": 2, "label": "g"}]})
    assert ok.labels == ("healthy", "g")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['alpah'\] of case 'girder'"):
        parse_config({"damage": [{"case": "healthy"},
                                 {"case": "girder", "alpah": 0.3, "index": 2}]})
    with pytest.raises(ValueError, match=r"'girder' needs the key\(s\) \['index'\]"):
        parse_config({"damage": [{"case": "healthy"}, {"case": "girder", "alpha": 0.3}]})
    with pytest.raises(ValueError, match=r"case must be one of .* got 'crack'"):
        parse_config({"damage": [{"case": "healthy"}, {"case": "crack"}]})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['alpha'\] of case 'healthy'"):
        parse_config({"damage": [{"case": "healthy", "alpha": 0.1}]})
    with pytest.raises(ValueError, match=r"\[driveby\] must be a table; got 3"):
        parse_config(3)
    with pytest.raises(ValueError, match="array of tables"):
        parse_config({"damage": {"case": "healthy"}})


def test_load_study_points_a_driveby_file_to_its_loader(tmp_path):
    from vbi_backends.driveby.benchmark import TASK_FUNCTION, driveby_study
    from vbi_backends.study import StudyError, load_study

    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    with pytest.raises(StudyError, match=r"\[driveby\] table .*driveby_study"):
        load_study(f)
    study, cfg = driveby_study(tomllib.loads(TINY), source=str(f))
    assert study.task["function"] == TASK_FUNCTION and cfg.classes == ("smooth", "A")


def test_study_driveby_passes_the_runner_options(tmp_path, monkeypatch, capsys):
    # the options of vbi study that say how the tasks run reach run_study; the benchmark's
    # store is out/study; an interruption exits 130 naming it and writes no dataset
    import vbi_backends.study as study_pkg

    seen = {}

    def fake_run_study(study, out, **kw):
        seen.update(kw, out=out)
        raise KeyboardInterrupt

    monkeypatch.setattr(study_pkg, "run_study", fake_run_study)
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    out = tmp_path / "out"
    assert main(["study", str(f), "-o", str(out), "--batch", "3", "--no-progress",
                 "--keep-other-code", "--overwrite", "--workers", "1"]) == 130
    assert seen["out"] == out / "study" and seen["batch"] == 3 and seen["workers"] == 1
    assert seen["progress"] is False and seen["keep_other_code"] and seen["overwrite"]
    assert seen["figures"] is False                # the score card draws its own figure
    err = capsys.readouterr().err
    assert err.startswith("vbi study: interrupted") and str(out / "study") in err
    assert not (out / "dataset.npz").exists()
