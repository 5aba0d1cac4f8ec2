"""Exit codes of ``python -m cosim`` (a real interpreter, as a user or CI calls it) and of
``cosim fmus build`` (issue 15: untested). README: 0 completed, 1 completed-with-violations,
2 bad input (one line on stderr naming the input and the fix, never a traceback),
3 unstable, 4 failed, 5 incomplete.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

from cosim.hydraulics.build import models


def cosim(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None,
          timeout: float = 300) -> subprocess.CompletedProcess:  # fmt: skip
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, cwd=cwd,
                          timeout=timeout)  # fmt: skip


def _one_line_error(p: subprocess.CompletedProcess) -> str:
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: "), p.stderr
    assert "Traceback" not in p.stderr
    return lines[0]


@pytest.mark.parametrize(("args", "names"), [
    ((), "COMMAND"),
    (("run", "--set", "control.vel"), "key=value"),
    (("run", "--fidelity", "kinematic", "--set", "control.nope=1"), "nope"),
    (("simulate", "no_such_system.toml"), "no_such_system.toml"),
    (("run", "--step", "-0.01"), "step"),
])
def test_python_m_cosim_bad_input_is_exit_2_with_one_line(args, names, tmp_path) -> None:
    p = cosim(*args, "--out", str(tmp_path / "out")) if args else cosim()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert names in _one_line_error(p)


def test_python_m_cosim_help_and_an_incomplete_mission(tmp_path) -> None:
    """--help exits 0; a kinematic mission stopped at 8 s (its first capture ends at about
    6 s, the mission at 51 s) is ``incomplete``: exit 5, the status in run.json."""
    p = cosim("--help")
    assert p.returncode == 0 and "exit codes" in p.stdout
    out = tmp_path / "short"
    p = cosim("run", "--fidelity", "kinematic", "--set", "simulation.stop_time=8",
              "--out", str(out))  # fmt: skip
    assert p.returncode == 5, (p.returncode, p.stderr)
    assert json.loads((out / "run.json").read_text())["status"] == "incomplete"


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.glob("*.fmu"))}  # fmt: skip


def test_fmus_build_builds_then_is_up_to_date_and_a_failed_build_keeps_the_fmus(
        tmp_path) -> None:  # fmt: skip
    """Into an empty COSIM_FMU_DIR: exit 0, every model built for FMI 2.0 and 3.0, each a
    readable FMU; again: exit 0, all up to date, the files untouched. With a compiler that
    fails (CC=false) and --force: exit 2, one line naming the model, and the FMUs built
    before are still there, byte for byte (a build replaces a file only when it succeeded)."""
    env = {"COSIM_FMU_DIR": str(tmp_path)}
    p = cosim("fmus", "build", env=env)
    assert p.returncode == 0, p.stderr
    expected = {f"{m}{sfx}.fmu" for m in models() for sfx in ("", "_fmi3")}
    assert set(_digests(tmp_path)) == expected
    assert sum(line.startswith("built: ") for line in p.stdout.splitlines()) == len(expected)
    for name in expected:
        md = read_model_description(str(tmp_path / name))
        assert md.fmiVersion.startswith("3" if "_fmi3" in name else "2")
    first = _digests(tmp_path)
    p = cosim("fmus", "build", env=env)
    assert p.returncode == 0
    assert sum(line.startswith("up to date: ") for line in p.stdout.splitlines()) == len(expected)
    assert _digests(tmp_path) == first
    p = cosim("fmus", "build", "--force", env={**env, "CC": "false"})
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "compiling" in _one_line_error(p)
    assert _digests(tmp_path) == first
    p = cosim("fmus", "build", "--force", env={**env, "CC": str(tmp_path / "no-such-cc")})
    assert p.returncode == 2 and "no-such-cc" in _one_line_error(p)
