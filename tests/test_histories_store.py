"""The labelled histories store of a study: written by the parent after the study, from the
SQLite store, so a study killed mid-way and resumed gives the store of an uninterrupted run."""

from __future__ import annotations

import copy
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from vbi_backends.study import Study, run_study

xr = pytest.importorskip("xarray")
pytest.importorskip("zarr")

from vbi_backends.study.histories import histories_dataset, write_histories  # noqa: E402

SPEC = {
    "study": {"name": "hstore", "seed": 7, "samples": 3},
    "grid": {"speeds": [10.0, 25.0], "descriptions": ["identical", "isotropic"],
             "backends": ["vertical"]},
    "road": {"class": "C"},
    "bridge": {"type": "beam", "spans": [25.0]},
    "vehicle": {"type": "h20_44"},
    "outputs": {"time_histories": True},
    "task": {"function": "vbi_backends.study.tasks:synthetic_task", "histories": True,
             "delay": 0.15},
}
RUN = ("import json, sys; from vbi_backends.study import Study, run_study; "
       "run_study(Study.from_dict(json.loads(sys.argv[1])), sys.argv[2], workers=2, "
       "progress=False, figures=False)")


def _n_done(db) -> int:
    if not db.exists():
        return 0
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
    try:
        return conn.execute("SELECT COUNT(*) FROM tasks WHERE history IS NOT NULL").fetchone()[0]
    except sqlite3.OperationalError:                # tables not created yet
        return 0
    finally:
        conn.close()


def _killed_midway(folder) -> int:
    """Run the study in a child process, SIGKILL it once 3 tasks are committed; the number
    of tasks committed at the kill."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-c", RUN, json.dumps(SPEC), str(folder)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while _n_done(folder / "study.sqlite") < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)        # its own session: the runner and workers
        proc.wait(10)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return _n_done(folder / "study.sqlite")


def _files(store):
    return {p.relative_to(store): p.read_bytes() for p in sorted(store.rglob("*"))
            if p.is_file()}


@pytest.mark.slow
def test_killed_and_resumed_study_store_opens_and_equals_an_uninterrupted_one(tmp_path,
                                                                             monkeypatch):
    from vbi_backends.study import histories

    monkeypatch.setattr(histories, "SLAB_TASKS", 4)          # one sample (4 tasks) a slab
    study = Study.from_dict(copy.deepcopy(SPEC))
    part = tmp_path / "killed"
    done = _killed_midway(part)
    assert 3 <= done < study.n_tasks
    partial = histories_dataset(study, part)            # the store of the finished tasks
    assert int((partial["n_steps"] > 0).sum()) == done
    run_study(study, part, workers=1, progress=False, figures=False)          # resume
    resumed = write_histories(study, part, tmp_path / "resumed.zarr")
    whole = tmp_path / "whole"
    run_study(Study.from_dict(copy.deepcopy(SPEC)), whole, workers=2, progress=False,
              figures=False)
    fresh = write_histories(study, whole, tmp_path / "fresh.zarr")
    cell = xr.open_zarr(resumed).sel(description="isotropic", speed=25.0)
    assert cell["z"].dims == ("sample", "backend", "vehicle", "tyre", "step")
    assert cell["z"].shape == (3, 1, 1, 1, 50) and np.all(cell["n_steps"].values == 50)
    assert np.all(np.isfinite(cell["z"].values))
    # written one sample at a time: the same values as the dataset gathered at once
    xr.testing.assert_equal(xr.open_zarr(resumed).load(), histories_dataset(study, part))
    # same inputs, same seeds: the same store bytes, whichever run was killed
    assert _files(resumed) == _files(fresh)


def test_every_column_of_the_2d_histories_of_a_real_study(tmp_path):
    d = copy.deepcopy(SPEC)
    d["study"]["samples"] = 1
    d["grid"].update(speeds=[25.0], descriptions=["isotropic"])
    del d["task"]
    study = Study.from_dict(d)
    run_study(study, tmp_path, workers=1, progress=False, figures=False)
    ds = histories_dataset(study, tmp_path)
    assert ds["contact_force"].dims[-2:] == ("step", "wheel")
    assert ds["vehicle_acceleration"].dims[-2:] == ("step", "vehicle_dof")
    assert ds["contact_force"].attrs["units"] == "N" and ds["t"].attrs["units"] == "s"
    (t,) = study.tasks()
    row = ds.isel({dim: 0 for dim in ("sample", "speed", "description", "backend",
                                      "vehicle", "tyre")})
    with np.load(tmp_path / _history_of(tmp_path, t.key)) as z:
        for name in ("t", "contact_force", "displacement", "vehicle_acceleration"):
            np.testing.assert_array_equal(row[name].values, z[name], name)   # as stored
        np.testing.assert_array_equal(row["in_contact"].values, z["in_contact"])


def _history_of(folder, key: str) -> str:
    conn = sqlite3.connect(folder / "study.sqlite")
    try:
        return conn.execute("SELECT history FROM tasks WHERE key = ?", (key,)).fetchone()[0]
    finally:
        conn.close()


def test_bad_store_path_is_refused_before_reading(tmp_path):
    with pytest.raises(ValueError, match=r"path must end in \.zarr or \.nc; got '.*h\.csv'"):
        write_histories(Study.from_dict(copy.deepcopy(SPEC)), tmp_path, tmp_path / "h.csv")


TASKS = '''
import numpy as np
from vbi_backends.study.tasks import synthetic_task


def columns_task(study, task):
    m = 2 if task.speed == 10.0 else 3
    t = np.arange(50) * 0.01
    return synthetic_task(study, task), {
        "t": t, "w": np.outer(t, np.arange(1.0, m + 1)),
        "displacement": np.ones((50, 3)), "static_displacement": np.ones((50, 2))}
'''


def test_columns_are_padded_and_conflicting_column_dims_kept_apart(tmp_path, monkeypatch):
    (tmp_path / "hstore_tasks.py").write_text(TASKS)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), *sys.path]))
    d = copy.deepcopy(SPEC)
    d["task"] = {"function": "hstore_tasks:columns_task"}
    study = Study.from_dict(d)
    run_study(study, tmp_path / "out", workers=1, progress=False, figures=False)
    ds = histories_dataset(study, tmp_path / "out")
    assert ds["w"].dims[-2:] == ("step", "w_column") and ds.sizes["w_column"] == 3
    w10 = ds["w"].sel(speed=10.0).values
    assert np.all(np.isnan(w10[..., 2])) and np.all(np.isfinite(w10[..., :2]))
    t = ds["t"].sel(speed=25.0).values[..., None]
    np.testing.assert_array_equal(ds["w"].sel(speed=25.0).values, t * [1.0, 2.0, 3.0])
    assert ds["displacement"].dims[-1] == "point" and ds.sizes["point"] == 3
    assert ds["static_displacement"].dims[-1] == "static_displacement_column"
