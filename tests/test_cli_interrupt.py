"""Ctrl-C in the console scripts, also while they are still importing their package.

The console scripts run ``from <package>.cli import main; sys.exit(main())`` with
``sys.argv[0]`` the script's path; the child processes here do the same (``argv[0]``
set to the program name before the import). The child prints a line when
Python's own start-up is over and the package import begins; SIGINT is sent a short
sleep later: the child is then usually still importing numpy/scipy (seconds), or already
running its command (long enough that it has not finished); both must end the same way.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ("import sys; sys.argv[0] = {prog!r}; print('importing', flush=True); "
          "from {module} import main; sys.exit(main())")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _interrupt(prog: str, module: str, args: list[str], cwd: Path,
               delay: float) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p), "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-c", LAUNCH.format(prog=prog, module=module),
                             *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "importing"   # Python's own start-up is over
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("delay", [0.05, 1.5])
@pytest.mark.parametrize(("prog", "module", "args"), [
    ("vbi", "vbi_backends.cli", ["study", "-o", "out"]),
    # a 30 km harmonic profile: about a minute of work in small memory (a command that
    # a memory guard refuses at once would end before the signal once imports are fast)
    ("roadsurf", "roadsurf.cli", ["profile", "--method", "harmonic", "--length", "30000",
                                  "--dx", "0.05", "-o", "s.npz"]),
])
def test_ctrl_c_exits_130_with_one_line(tmp_path, prog, module, args, delay):
    res = _interrupt(prog, module, args, tmp_path, delay)
    assert res.returncode == 130, res.stderr
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    # still importing: the hook's line; already in the command: the command's own line
    # (``vbi study: interrupted; finished tasks are saved ...``)
    assert lines[-1] == f"{prog}: interrupted" or (
        lines[-1].startswith(f"{prog} ") and ": interrupted" in lines[-1]), res.stderr
    assert not (tmp_path / "s.npz").exists()


def test_the_hook_is_only_installed_in_the_console_scripts():
    code = ("import sys, roadsurf; "
            "print(getattr(sys.excepthook, 'interrupt_hook', False))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    assert res.stdout.strip() == "False"
