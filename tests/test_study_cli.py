"""``vbi study``: resume after SIGKILL, unreachable scheduler, bad input, the demo study."""

from __future__ import annotations

import importlib
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from vbi_backends.cli import main as MAIN
from vbi_backends.study import StudyError, identity, load_study, run_study, runner
from vbi_backends.study.tasks import synthetic_task

MAIN_CODE = "import sys; from vbi_backends.cli import main; sys.exit(main())"


def synthetic_toml(path: Path, samples: int = 6, **task) -> Path:
    opts = "".join(f"{k} = {v!r}\n" for k, v in task.items())
    path.write_text(textwrap.dedent("""\
        [study]
        name = "synthetic"
        seed = 5
        samples = {samples}

        [grid]
        speeds = [10.0, 20.0, 30.0]
        descriptions = ["identical", "isotropic"]
        backends = ["planar", "vertical"]

        [road]
        class = "C"

        [bridge]
        type = "beam"
        spans = [25.0]

        [vehicle]
        type = "h20_44"

        [task]
        function = "vbi_backends.study.tasks:synthetic_task"
        """).format(samples=samples) + opts)
    return path


def _ok_keys(db: Path) -> set[str]:
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
    try:
        return {k for (k,) in conn.execute("SELECT key FROM tasks WHERE status = 'ok'")}
    except sqlite3.OperationalError:     # tables not created yet
        return set()
    finally:
        conn.close()


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as fh:
            state = next(line for line in fh if line.startswith("State:"))
        return "Z" in state.split()[1]
    except (FileNotFoundError, ProcessLookupError, StopIteration):
        return True


def test_sigkill_then_resume_loses_nothing_and_reruns_nothing(tmp_path):
    log = tmp_path / "runs.log"
    toml = synthetic_toml(tmp_path / "s.toml", samples=5, delay=0.1, log=str(log))
    out = tmp_path / "out"
    db = out / "study.sqlite"
    cmd = [sys.executable, "-c", MAIN_CODE, "study", str(toml), "-o", str(out),
           "--workers", "2", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if db.exists() and len(_ok_keys(db)) >= 10:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)               # the runner only, not its workers
        proc.wait(10)
        committed = _ok_keys(db)
        assert 10 <= len(committed) < 60
        assert not (out / "metrics.csv").exists()       # outputs come at the end only
        conn = sqlite3.connect(db)
        workers = {int(w.split(":")[1]) for (w,) in conn.execute("SELECT worker FROM tasks")}
        conn.close()
        # Orphaned workers notice that their parent died and exit (watchdog, 0.5 s poll).
        t_end = time.monotonic() + 10
        while time.monotonic() < t_end and not all(_gone(p) for p in workers):
            time.sleep(0.1)
        assert all(_gone(p) for p in workers)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    # Rerun the same command: resumes.
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{len(committed)} already done" in res.stdout
    runs = log.read_text().split()
    for key in committed:                 # no task finished before the kill ran again
        assert runs.count(key) == 1, key
    assert len(runs) - 60 <= 4            # only tasks in flight at the kill ran twice
    conn = sqlite3.connect(db)
    oks = [k for (k,) in conn.execute("SELECT key FROM attempts WHERE status = 'ok'")]
    assert len(oks) == len(set(oks)) == 60                # one committed run per task
    conn.close()
    # Same table as an uninterrupted run.
    ref_toml = synthetic_toml(tmp_path / "ref.toml", samples=5)
    assert MAIN(["study", str(ref_toml), "-o", str(tmp_path / "ref"), "--workers", "2",
                 "--no-figures"]) == 0
    assert (out / "metrics.csv").read_bytes() == (tmp_path / "ref" / "metrics.csv").read_bytes()
    assert (out / "summary.csv").read_bytes() == (tmp_path / "ref" / "summary.csv").read_bytes()


def test_unreachable_scheduler_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    import distributed  # noqa: F401 (the dask extra is installed in CI: no skip)
    with socket.socket() as s:                 # a free loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    out = tmp_path / "out"
    t0 = time.monotonic()
    status = MAIN(["study", str(toml), "-o", str(out), "--scheduler",
                   f"tcp://127.0.0.1:{port}", "--timeout", "1"])
    assert status == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the Dask scheduler" in err[0]
    assert not out.exists()


def test_bad_study_file_exit_2_one_line_nothing_written(tmp_path, capsys):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    toml.write_text(toml.read_text().replace("[road]\n", "[road]\nroughness = 3\n"))
    out = tmp_path / "out"
    assert MAIN(["study", str(toml), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key 'roughness'" in err[0]
    assert not out.exists()
    zero = synthetic_toml(tmp_path / "z.toml", samples=1)
    zero.write_text(zero.read_text().replace("samples = 1", "samples = 0"))
    assert MAIN(["study", str(zero), "-o", str(out)]) == 2
    assert "samples must be an integer >= 1" in capsys.readouterr().err
    assert not out.exists()


def test_folder_with_another_study_needs_force(tmp_path, capsys):
    a = synthetic_toml(tmp_path / "a.toml", samples=1)
    b = synthetic_toml(tmp_path / "b.toml", samples=1)
    b.write_text(b.read_text().replace("seed = 5", "seed = 6"))
    out = tmp_path / "out"
    assert MAIN(["study", str(a), "-o", str(out), "--workers", "1", "--no-figures"]) == 0
    first = (out / "metrics.csv").read_bytes()
    capsys.readouterr()
    assert MAIN(["study", str(b), "-o", str(out), "--workers", "1", "--no-figures"]) == 2
    assert "holds a different study" in capsys.readouterr().err
    assert (out / "metrics.csv").read_bytes() == first          # untouched
    assert MAIN(["study", str(b), "-o", str(out), "--workers", "1", "--force",
                 "--no-figures"]) == 0
    assert (out / "metrics.csv").read_bytes() != first


def test_failed_task_gives_exit_1_and_failures_csv(tmp_path, capsys):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1, fail=["0|20.0|isotropic|planar"])
    out = tmp_path / "out"
    assert MAIN(["study", str(toml), "-o", str(out), "--workers", "1", "--no-figures"]) == 1
    cap = capsys.readouterr()
    assert "11 ok, 1 failed" in cap.out and "rerun the same command" in cap.err
    assert (out / "failures.csv").exists() and (out / "report.md").exists()


def test_demo_dry_run(capsys):
    assert MAIN(["study", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "study 'demo'" in out and "tasks" in out


@pytest.mark.slow
def test_demo_study_runs_and_matches_on_dask(tmp_path):
    """The built-in demo (the README's main job), locally and on a LocalCluster: same table."""
    import distributed  # the dask extra is installed in CI: no skip
    assert MAIN(["study", "-o", str(tmp_path / "local"), "--workers", "2"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert MAIN(["study", "-o", str(tmp_path / "dask"), "--scheduler",
                     cluster.scheduler_address]) == 0
    for name in ("metrics.csv", "summary.csv"):
        assert ((tmp_path / "local" / name).read_bytes()
                == (tmp_path / "dask" / name).read_bytes())
    report = (tmp_path / "local" / "report.md").read_text()
    assert "## daf_deflection" in report and "figures/daf_vs_speed_descriptions.png" in report


def test_sigterm_stops_cleanly_and_the_rerun_completes(tmp_path):
    toml = synthetic_toml(tmp_path / "s.toml", samples=3, delay=0.1)
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", MAIN_CODE, "study", str(toml), "-o", str(out),
           "--workers", "2", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (
                (out / "study.sqlite").exists() and len(_ok_keys(out / "study.sqlite")) >= 4):
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 130
    assert "interrupted; finished tasks are saved" in err
    done = len(_ok_keys(out / "study.sqlite"))
    assert 4 <= done < 36
    assert MAIN(["study", str(toml), "-o", str(out), "--workers", "2", "--no-figures"]) == 0
    assert len(_ok_keys(out / "study.sqlite")) == 36


def test_dry_run_checks_the_models(tmp_path, capsys):
    from vbi_backends.study import demo_study_path

    bad = tmp_path / "bad.toml"
    text = demo_study_path().read_text()
    assert "mesh = [20, 8]" in text
    bad.write_text(text.replace("mesh = [20, 8]", "mesh = [20, 8]\nwidth_typo = 3.0"))
    assert MAIN(["study", str(bad), "--dry-run"]) == 2
    assert "[bridge] (girder_bridge)" in capsys.readouterr().err


def test_scheduler_option_runs_on_a_dask_cluster(tmp_path):
    import distributed  # the dask extra is installed in CI: no skip

    toml = synthetic_toml(tmp_path / "s.toml", samples=2)
    assert MAIN(["study", str(toml), "-o", str(tmp_path / "local"), "--workers", "2",
                 "--no-figures"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert MAIN(["study", str(toml), "-o", str(tmp_path / "dask"), "--no-figures",
                     "--scheduler", cluster.scheduler_address]) == 0
    assert ((tmp_path / "dask" / "metrics.csv").read_bytes()
            == (tmp_path / "local" / "metrics.csv").read_bytes())


def _stderr_of_run(cmd, tmp_path, signal_after_ok=None, sig=signal.SIGINT):
    """Run ``cmd`` in its own process group; optionally send ``sig`` to the whole group
    (as a terminal does on Ctrl-C) once ``signal_after_ok`` tasks are committed."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        if signal_after_ok is not None:
            db = Path(cmd[cmd.index("-o") + 1]) / "study.sqlite"
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not (
                    db.exists() and len(_ok_keys(db)) >= signal_after_ok):
                time.sleep(0.05)
            os.killpg(proc.pid, sig)
        out, err = proc.communicate(timeout=60)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return proc.returncode, out, err


def test_ctrl_c_on_the_process_group_prints_one_line_and_the_study_resumes(tmp_path):
    """Ctrl-C reaches the runner and every worker: the workers stay silent (they used
    to print ~150 lines of tracebacks), the runner prints one line, the rerun completes."""
    log = tmp_path / "runs.log"
    toml = synthetic_toml(tmp_path / "s.toml", samples=3, delay=0.1, log=str(log))
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", MAIN_CODE, "study", str(toml), "-o", str(out),
           "--workers", "2", "--no-figures"]
    status, _, err = _stderr_of_run(cmd, tmp_path, signal_after_ok=4)
    assert status == 130
    assert err.splitlines() == [
        f"vbi study: interrupted; finished tasks are saved in {out / 'study.sqlite'}; "
        "rerun the same command to resume"]
    done = _ok_keys(out / "study.sqlite")
    assert 4 <= len(done) < 36
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stderr == ""
    assert f"{len(done)} already done" in res.stdout
    conn = sqlite3.connect(out / "study.sqlite")
    oks = [k for (k,) in conn.execute("SELECT key FROM attempts WHERE status = 'ok'")]
    conn.close()
    assert len(oks) == len(set(oks)) == 36


def test_failing_and_crashing_tasks_print_one_line_each_no_traceback(tmp_path):
    """A crashing task restarts the pool; the killed workers used to print 25-73 lines of
    traceback (inherited SIGTERM handler) in most runs: repeat to catch the race."""
    crash, fail = "0|20.0|isotropic|planar", "0|10.0|identical|vertical"
    toml = synthetic_toml(tmp_path / "s.toml", samples=2, crash=[crash], fail=[fail])
    for i in range(3):
        out = tmp_path / f"out{i}"
        cmd = [sys.executable, "-c", MAIN_CODE, "study", str(toml), "-o", str(out),
               "--workers", "2", "--no-figures"]
        status, _, err = _stderr_of_run(cmd, tmp_path)
        assert status == 1
        assert "Traceback" not in err
        lines = err.splitlines()
        assert sorted(lines[:2]) == sorted([
            f"task {fail} failed: RuntimeError: synthetic failure of task {fail}",
            f"task {crash} failed: WorkerCrash: the worker process died while running this "
            "task (BrokenProcessPool)"])
        assert len(lines) == 3 and "--show-failures" in lines[2]
    res = subprocess.run([sys.executable, "-c", MAIN_CODE, "study", "-o", str(out),
                          "--show-failures"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0
    assert f"=== task {fail}" in res.stdout and f"=== task {crash}" in res.stdout
    assert "Traceback (most recent call last)" in res.stdout
    assert 'raise RuntimeError(f"synthetic failure of task {task.key}")' in res.stdout


def test_show_failures_of_a_folder_without_a_store(tmp_path, capsys):
    assert MAIN(["study", "-o", str(tmp_path), "--show-failures"]) == 2
    assert "no study store" in capsys.readouterr().err


def test_edited_report_kept_on_rerun_and_overwrite_replaces_it(tmp_path, capsys):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    out = tmp_path / "out"
    args = ["study", str(toml), "-o", str(out), "--workers", "1", "--no-figures"]
    assert MAIN(args) == 0
    (out / "report.md").write_text("my edits")
    capsys.readouterr()
    assert MAIN(args) == 0
    err = capsys.readouterr().err
    assert (out / "report.md").read_text() == "my edits"
    assert f"{out / 'report.md'} was edited since this study wrote it: kept" in err
    assert (out / "report.new.md").exists()
    assert MAIN([*args, "--overwrite"]) == 0
    assert (out / "report.md").read_text() == (out / "report.new.md").read_text()


def test_template_prints_a_study_that_loads_and_runs(tmp_path, capsys):
    from vbi_backends.study import load_study, run_study

    assert MAIN(["study", "--template"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# Template of a study file")
    path = tmp_path / "my_study.toml"
    path.write_text(text)
    assert MAIN(["study", str(path), "--dry-run"]) == 0
    assert "= 64 tasks" in capsys.readouterr().out
    # Two real crossings of the template (one sample, one speed, one description).
    tiny = load_study(path).with_overrides(samples=1, speeds=[25.0], descriptions=["identical"])
    r = run_study(tiny, tmp_path / "out", workers=1, progress=False, figures=False)
    assert (r.n_ok, r.n_failed) == (2, 0)
    daf = [float(row.split(",")[5])
           for row in (tmp_path / "out" / "metrics.csv").read_text().splitlines()[1:]]
    assert all(1.0 <= d < 2.0 for d in daf)      # a dynamic amplification, not a placeholder


UNGUARDED = """\
import roadsurf as rs
from vbi_backends.study import load_study, run_study
{task}
# A 2D road surface first: starts numba's parallel (OpenMP) threads in this process.
rs.surface(rs.ISO8608("C"), length=10.0, width=2.0, dx=0.05, seed=1, method="randomization")
study = load_study("s.toml")
run = run_study(study, "results/", workers=2, progress=False, figures=False{kw})
print("RESULT", run.n_ok, run.n_failed)
"""


def test_docs_recipe_without_main_guard_runs_after_a_2d_surface(tmp_path):
    """docs/studies.md's Python recipe, as a script with no __main__ guard, run after a
    2D surface (forkserver workers): it used to stop with '3 tasks in a row killed their
    worker process'. The workers must not re-run the script."""
    synthetic_toml(tmp_path / "s.toml", samples=1)
    script = tmp_path / "recipe.py"
    script.write_text(UNGUARDED.format(task="", kw=""))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["RESULT 12 0"]      # printed once: not by workers


def test_task_function_in_an_unguarded_script_is_a_clear_error(tmp_path):
    synthetic_toml(tmp_path / "s.toml", samples=1)
    script = tmp_path / "mine.py"
    script.write_text(UNGUARDED.format(
        task="def my_task(study, task):\n    return {'daf_deflection': 1.0}\n",
        kw=", task_fn=my_task"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env=env)
    assert res.returncode == 1
    last = res.stderr.strip().splitlines()[-1]
    assert "StudyError: the task function is defined in the main script" in last
    assert "'if __name__ == \"__main__\":'" in last and "'forkserver'" in last
    assert not (tmp_path / "results").exists()            # refused before anything is written
    # With the guard, the same script works.
    guarded = script.read_text()
    for line in ("study = load_study", "run = run_study", 'print("RESULT'):
        guarded = guarded.replace(f"\n{line}", f"\n    {line}")
    guarded = guarded.replace("\n    study = load_study",
                              "\nif __name__ == '__main__':\n    study = load_study")
    script.write_text(guarded)
    res = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["RESULT 12 0"]


@pytest.mark.slow
def test_study_on_a_cluster_started_with_the_dask_commands(tmp_path):
    """`dask scheduler` + 2 x `dask worker` on 127.0.0.1, as docs/studies.md shows; the
    table equals the local one to the byte."""
    from distributed import Client

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen(
                [*dask, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--host",
                 "127.0.0.1", "--no-dashboard", "--local-directory", str(tmp_path / f"w{i}")],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        toml = synthetic_toml(tmp_path / "s.toml", samples=3)
        assert MAIN(["study", str(toml), "-o", str(tmp_path / "dask"), "--no-figures",
                     "--scheduler", addr]) == 0
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
    assert MAIN(["study", str(toml), "-o", str(tmp_path / "local"), "--workers", "2",
                 "--no-figures"]) == 0
    conn = sqlite3.connect(tmp_path / "dask" / "study.sqlite")
    workers = {w for (w,) in conn.execute("SELECT worker FROM tasks")}
    conn.close()
    assert len(workers) == 2                      # both dask workers ran tasks
    assert ((tmp_path / "dask" / "metrics.csv").read_bytes()
            == (tmp_path / "local" / "metrics.csv").read_bytes())


@pytest.mark.parametrize("argv, expected", [([], None), (["--batch", "3"], 3),
                                            (["--scheduler", "tcp://x:1"], 4)])
def test_cli_batch_default_lets_the_runner_batch_cells(tmp_path, monkeypatch, argv, expected):
    # locally the CLI leaves the batch to run_study (None: CELL_BATCH for a task function
    # with run_cell, such as the default simulation), 4 per Dask call, or the user's N
    import vbi_backends.commands.study as cmd
    import vbi_backends.study as study_pkg

    seen = {}

    def fake_run_study(study, out, **kw):
        seen.update(kw)
        raise KeyboardInterrupt

    monkeypatch.setattr(study_pkg, "run_study", fake_run_study)
    class Client:                       # a stand-in Dask client (no cluster needed)
        def get_executor(self, pure):
            return None

        def nthreads(self):
            return {"w": 2}

        def close(self):
            pass

    monkeypatch.setattr(cmd, "connect_scheduler", lambda addr, timeout: Client())
    toml = synthetic_toml(tmp_path / "s.toml")
    MAIN(["study", str(toml), "-o", str(tmp_path / "o"), *argv])   # interrupted: exit 130
    assert seen.get("batch", "missing") == expected


# ---- the store records the code that computed it ---------------------------------------
# Resuming results of other code (an upgrade, an edited task module) is refused unless asked
# for: it would mix two codes.
OTHER_CODE = "roadsurf-vbi 0.0.9, sources 0123456789abcdef"



def _meta(out) -> dict[str, str]:
    conn = sqlite3.connect(out / "study.sqlite")
    try:
        return dict(conn.execute("SELECT key, value FROM meta").fetchall())
    finally:
        conn.close()


def _run(toml, out, **kw):
    return run_study(load_study(toml), out, workers=1, progress=False, write_outputs=False,
                     **kw)


def test_resuming_results_of_other_code_is_refused(tmp_path, monkeypatch):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    out = tmp_path / "out"
    first = _run(toml, out)
    assert first.n_ran == first.n_tasks > 0
    assert _meta(out)["code"] == identity.code_identity(synthetic_task)
    assert _run(toml, out).n_skipped == first.n_tasks      # the same code resumes
    monkeypatch.setattr(runner, "code_identity", lambda task_fn=None: OTHER_CODE)
    with pytest.raises(StudyError, match=r"computed by other code \(roadsurf-vbi 0\.1"):
        _run(toml, out)
    with pytest.warns(UserWarning, match="resuming results computed by other code"):
        kept = _run(toml, out, keep_other_code=True)
    assert kept.n_skipped == first.n_tasks and kept.n_ran == 0
    meta = _meta(out)
    assert meta["code"] == OTHER_CODE
    assert json.loads(meta["code_history"])[-1] == OTHER_CODE
    assert len(json.loads(meta["code_history"])) == 2
    assert _run(toml, out).n_skipped == first.n_tasks      # now recorded: resumes
    monkeypatch.undo()
    again = _run(toml, out, force=True)                     # recomputed afresh
    assert again.n_ran == again.n_tasks and again.n_skipped == 0
    assert "code_history" not in _meta(out)


def test_store_that_did_not_record_its_code_is_refused(tmp_path):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    out = tmp_path / "out"
    _run(toml, out)
    conn = sqlite3.connect(out / "study.sqlite")
    with conn:
        conn.execute("DELETE FROM meta WHERE key = 'code'")   # a store of an earlier version
    conn.close()
    with pytest.raises(StudyError, match="did not record its code"):
        _run(toml, out)


def test_code_identity_covers_the_task_module(tmp_path, monkeypatch):
    mod = tmp_path / "my_study_task.py"
    mod.write_text("def task(study, task):\n    return {'x': 1.0}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    fn = importlib.import_module("my_study_task").task
    a = identity.code_identity(fn)
    assert a.startswith("roadsurf-vbi ") and a != identity.code_identity()
    mod.write_text(mod.read_text() + "# edited\n")
    assert identity.code_identity(fn) != a                   # an edited task module
    # a task function inside the packages adds nothing: the packages' digest covers it
    assert identity.code_identity(synthetic_task) == identity.code_identity()
    sys.modules.pop("my_study_task", None)


def test_cli_refuses_other_code_in_one_line_and_resumes_when_asked(tmp_path, capsys,
                                                                     monkeypatch):
    toml = synthetic_toml(tmp_path / "s.toml", samples=1)
    out = tmp_path / "out"
    assert MAIN(["study", str(toml), "-o", str(out), "--workers", "1", "--no-figures"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(runner, "code_identity", lambda task_fn=None: OTHER_CODE)
    assert MAIN(["study", str(toml), "-o", str(out), "--workers", "1", "--no-figures"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other code" in err[0] and "--keep-other-code" in err[0]
    assert MAIN(["study", str(toml), "-o", str(out), "--workers", "1", "--no-figures",
                 "--keep-other-code"]) == 0
    cap = capsys.readouterr()
    assert "0 run now" in cap.out
    assert "warning: resuming results computed by other code" in cap.err
