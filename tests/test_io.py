"""Tests of roadsurf.io (CSV / NPZ / JSON) and of the atomic output helper."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

import roadsurf as rs
from roadsurf import files, io
from roadsurf.paths import atomic_path, atomic_paths
from roadsurf.profiles import Profile


@pytest.fixture
def prof():
    return rs.profile(rs.ISO8608("D"), length=30.0, dx=0.1, seed=3, amplitudes="rayleigh")


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_profile_round_trip(tmp_path, prof, suffix):
    path = prof.save(tmp_path / f"p{suffix}")
    q = Profile.load(path)
    # shortest round-trip repr in CSV / float64 in NPZ / JSON floats: bit-exact
    assert np.array_equal(q.x, prof.x) and np.array_equal(q.z, prof.z)
    assert q.psd == prof.psd and q.method == "fft" and q.amplitudes == "rayleigh"
    assert q.seed == prof.seed == {"entropy": 3, "spawn_key": []}
    assert q.to_dict() == prof.to_dict()
    # reproducible from the metadata alone
    again = rs.profile(q.psd, q.length, q.dx, seed=q.seed["entropy"], method=q.method,
                       amplitudes=q.amplitudes)
    assert np.array_equal(again.z, prof.z)


def test_csv_layout(tmp_path, prof):
    text = prof.save(tmp_path / "p.csv").read_text().splitlines()
    header = text.index("x_m,z_m")
    assert all(line.startswith("# ") for line in text[:header])
    assert '# method: "fft"' in text and '# road_class: "D"' in text
    assert len(text) - header - 1 == prof.nx
    assert text[header + 1].split(",")[0] == "0.0"


def test_multicolumn_tracks_with_offsets(tmp_path):
    x = np.arange(50) * 0.2
    cols = {"x_m": x, "z0_m": np.sin(x), "z1_m": np.cos(x), "z2_m": x**2}
    meta = {"offsets_m": np.array([-0.915, 0.0, 0.915]), "coherence": "isotropic",
            "n": np.int64(3)}
    for suffix in (".csv", ".npz", ".json"):
        p = files.write_columns(tmp_path / f"t{suffix}", cols, meta)
        c = files.read_columns(p, required=["z0_m", "z1_m"])
        assert c.names == list(cols)
        for k, v in cols.items():
            assert np.array_equal(c[k], v)
        assert c.meta == {"offsets_m": [-0.915, 0.0, 0.915], "coherence": "isotropic", "n": 3}


def test_foreign_csv_without_metadata(tmp_path):
    f = tmp_path / "measured.csv"
    f.write_text("# Measured by a profilometer\n# operator: A. Engineer\nx_m,z_m\n"
                 "0.00,0.001\n0.25,0.002\n\n0.50,-0.001\n0.75,0.000\n")
    p = io.read_profile(f)
    assert p.psd is None and p.method is None and p.nx == 4
    assert p.meta == {"operator": "A. Engineer"}  # non-JSON value kept as text
    np.testing.assert_array_equal(p.x, [0.0, 0.25, 0.5, 0.75])


def test_json_metadata_sidecar(tmp_path):
    p = files.write_json(tmp_path / "m.json", {"a": np.float64(1.5), "b": [np.int32(2)]})
    assert files.read_json(p) == {"a": 1.5, "b": [2]}
    (tmp_path / "bad.json").write_text("{nope")
    with pytest.raises(ValueError, match=r"bad\.json: line 1: invalid JSON"):
        files.read_json(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="must contain a JSON object"):
        files.read_json(tmp_path / "list.json")


# ----------------------------------------------------------------------------
# Validation on reading: each error names the file, the line and the problem
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("body,match", [
    ("x_m,h\n0,1\n1,2\n", r"missing column\(s\) z_m; found x_m, h"),
    ("z_m\n0\n1\n", r"missing column\(s\) x_m"),
    ("x_m,z_m\n0,1\n0.1,abc\n0.2,3\n", r"line 3, column 'z_m': 'abc' is not a number"),
    ("# k: 1\nx_m,z_m\n0,1\n0.1,\n", r"line 4, column 'z_m': '' is not a number"),
    ("x_m,z_m\n0,1\n0.1,2,5\n", r"line 3: expected 2 cells \(x_m,z_m\), got 3"),
    ("x_m,z_m\n0,1\n0.1,nan\n", r"line 3, column 'z_m': nan is not a finite number"),
    ("x_m,z_m\n0,1\n0.2,2\n0.1,3\n", r"line 4: column 'x_m' must be strictly increasing"),
    ("x_m,z_m\n0,1\n0.1,2\n0.1,3\n", r"line 4: column 'x_m' must be strictly increasing"),
    ("x_m,z_m\n0,1\n0.1,2\n0.25,3\n0.3,4\n", r"line 4: column 'x_m' must be uniformly spaced"),
    ("x_m,z_m\n", r"no data rows after the header on line 1"),
    ("# only comments\n", r"no header line"),
    ("x_m,x_m\n0,1\n", r"line 1: header must be distinct"),
    ("x_m,z_m\n0,1\n", r"column 'x_m' needs at least 2 rows"),
])
def test_bad_csv(tmp_path, body, match):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    with pytest.raises(ValueError, match=match) as info:
        io.read_profile(f)
    assert str(f) in str(info.value)


def test_bad_files_other_formats(tmp_path):
    with pytest.raises(ValueError, match=r"must be one of \.csv, \.npz, \.json"):
        io.read_profile(tmp_path / "p.txt")
    with pytest.raises(ValueError, match=r"must be one of \.csv, \.npz, \.json"):
        files.write_columns(tmp_path / "p.xlsx", {"x_m": [0, 1]})
    f = tmp_path / "p.npz"
    np.savez(f, x_m=np.arange(3.0), z_m=np.ones((3, 2)))
    with pytest.raises(ValueError, match="array 'z_m' must be a 1-D numeric column"):
        io.read_profile(f)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a valid NPZ file"):
        io.read_profile(tmp_path / "junk.npz")
    j = tmp_path / "p.json"
    j.write_text('{"columns": {"x_m": [0, 1, 2], "z_m": [0, "a", 1]}}')
    with pytest.raises(ValueError, match="column 'z_m' must be a list of numbers"):
        io.read_profile(j)
    with pytest.raises(FileNotFoundError):
        io.read_profile(tmp_path / "missing.csv")
    with pytest.raises(ValueError, match="same length"):
        files.write_columns(tmp_path / "a.csv", {"x_m": [0, 1], "z_m": [0]})
    with pytest.raises(ValueError, match="column names must be"):
        files.write_columns(tmp_path / "a.csv", {"x,m": [0, 1]})
    with pytest.raises(ValueError, match="metadata keys"):
        files.write_columns(tmp_path / "a.csv", {"x_m": [0, 1]}, {"a:b": 1})


# ----------------------------------------------------------------------------
# Atomic output
# ----------------------------------------------------------------------------

def test_atomic_path_success_replaces(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("new")
        assert target.read_text() == "old"  # not replaced before success
    assert target.read_text() == "new"
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_atomic_path_failure_leaves_nothing(tmp_path):
    target = tmp_path / "out.npz"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"partial")
        raise RuntimeError("writer failed")
    assert os.listdir(tmp_path) == []
    # several outputs: all or nothing
    with pytest.raises(ValueError), atomic_paths(tmp_path / "a.csv", None,
                                                 tmp_path / "b.png") as (a, none, _b):
        assert none is None
        a.write_text("x")
        raise ValueError("plot failed")
    assert os.listdir(tmp_path) == []


def test_atomic_path_checks_folder_first(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        with atomic_path(tmp_path / "nope" / "out.csv"):
            pass
    with pytest.raises(ValueError, match="is a folder"):
        with atomic_path(tmp_path):
            pass
    with pytest.raises(ValueError, match="does not exist"):  # checked before any write
        with atomic_paths(tmp_path / "ok.csv", tmp_path / "nope" / "b.png"):
            pass
    assert os.listdir(tmp_path) == []


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a dev extra
    given = None

if given is not None:
    @settings(max_examples=40, deadline=None)
    @given(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=2,
                    max_size=30),
           st.floats(min_value=1e-6, max_value=1e3), st.floats(min_value=-1e6, max_value=1e6))
    def test_csv_round_trip_any_floats(tmp_path_factory, z, dx, x0):
        # any finite float (subnormals, -0.0, 1e308) survives the CSV text exactly
        x = x0 + np.arange(len(z)) * dx
        f = tmp_path_factory.mktemp("h") / "p.csv"
        files.write_columns(f, {"x_m": x, "z_m": z}, {"note": "h"})
        c = files.read_columns(f, required=["z_m"])
        assert np.array_equal(c["z_m"], np.asarray(z)) and np.array_equal(c["x_m"], x)
        assert np.array_equal(np.signbit(c["z_m"]), np.signbit(z))


def test_typed_writers_refuse_another_type(tmp_path):
    p = rs.profile(rs.ISO8608("C"), 10.0, 0.05, seed=1)
    with pytest.raises(ValueError, match="t must be roadsurf Tracks; got Profile"):
        io.write_tracks(tmp_path / "t.csv", p)
    with pytest.raises(ValueError, match="profile must be a roadsurf Profile; got Tracks"):
        io.write_profile(tmp_path / "p.csv", rs.tracks(rs.ISO8608("C"), [0.0], 10.0, 0.05,
                                                      seed=1))
    assert not list(tmp_path.iterdir())  # nothing written
