"""Exit codes of ``python -m cosim`` (a real interpreter, as a user or CI calls it) and of
``cosim fmus build``. README: 0 completed, 1 completed-with-violations,
2 bad input (one line on stderr naming the input and the fix, never a traceback),
3 unstable, 4 failed, 5 incomplete, 130 interrupted; each status is produced by a real run.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fmpy import read_model_description
from terminal import in_a_terminal, send
from vendor_fmus import build_test_fmu

from cosim.hydraulics.build import models
from cosim.paths import model_file

README = Path(__file__).resolve().parent.parent / "README.md"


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
    # each value named by the option that set it (--set simulation.step was named --step)
    (("run", "--set", "simulation.step=0.003"), "--set simulation.step=0.003 s must divide"),
    (("run", "--step", "0.003"), "--step 0.003 s must divide"),
])
def test_python_m_cosim_bad_input_is_exit_2_with_one_line(args, names, tmp_path) -> None:
    p = cosim(*args, "--out", str(tmp_path / "out")) if args else cosim()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert names in _one_line_error(p)


def test_a_model_file_set_by_a_study_value_is_named_as_one() -> None:
    """A machine file a study's case sets and that is not found: the message names the
    study value, not a --set the user never gave."""
    from cosim.errors import ModelError
    from cosim.mission.scenario import load_scenario

    sc = load_scenario().with_overrides({"machine.hydraulics": "no_such_hyd.toml"},
                                        "study value")
    with pytest.raises(ModelError, match=r"^study value machine\.hydraulics: hydraulics file "
                                         r"'no_such_hyd\.toml' not found"):
        sc.model_path("hydraulics")


def test_python_m_cosim_help_exits_0_and_names_the_exit_codes() -> None:
    p = cosim("--help")
    assert p.returncode == 0 and "exit codes" in p.stdout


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


def _system_file(tmp_path: Path, model: str, edits: dict[str, str], extra: str = "") -> Path:
    """A copy of ``models/<model>`` with each text of ``edits`` replaced (each must occur)
    and ``extra`` TOML appended."""
    text = model_file(model).read_text()
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / model
    path.write_text(text + extra)
    return path


_FAILING_FMU = """
[simulation]
stop_time = 0.3
step = 0.01
[components.cyl]
fmu = "{fmu}"
parameters = {{ faultMode = 3, faultTime = 0.1 }}
start = {{ valveCommand = 0.3 }}
"""  # the vendor-style test FMU returns an error from doStep at 0.1 s: a real failure
_JACOBI = {'hydraulics = "cyl" }]': 'hydraulics = "cyl", mode = "none" }]',
           'algorithm = "gauss-seidel"': 'algorithm = "jacobi"', "step = 2e-3 ": "step = 1e-2 ",
           "stop_time = 10.0": "stop_time = 1.5"}


def _readme_exit_codes() -> dict[str, int]:
    """status -> exit code, from the README's table (the users' word, not cosim.status)."""
    rows = re.findall(r"^\| `([a-z-]+)` \| (\d+) \|", README.read_text(), re.M)
    return {status: int(code) for status, code in rows}


# status -> (a run that ends so: simulate a system file, or run the kinematic mission)
RUNS = {
    "completed": ("oscillator.toml", {"stop_time = 5.0": "stop_time = 0.2"}, ""),
    "failed": ("failing-fmu",),
    "unstable": ("lift_boom.toml", _JACOBI, ""),
    "completed-with-violations": ("--set", "control.settle_tol=0.001", "--set",
                                  "control.settle_timeout=1.0", "--set",
                                  "simulation.stop_time=7.5"),
    # stopped at 8 s: after the first capture (about 6 s), the mission ends at 51 s
    "incomplete": ("--set", "simulation.stop_time=8"),
}


def test_the_readme_lists_every_status_this_file_checks() -> None:
    assert set(_readme_exit_codes()) == {*RUNS, "interrupted"}


@pytest.mark.parametrize("status", list(RUNS))
def test_each_status_exits_with_its_readme_code(status: str, tmp_path: Path) -> None:
    """A real run per status, through ``python -m cosim``: the exit code is the README's,
    run.json has the status, and stderr has no traceback."""
    out = tmp_path / "out"
    spec = RUNS[status]
    if spec[0] == "failing-fmu":
        fmu = build_test_fmu("VendorCylinder", tmp_path, "vendor_cylinder")
        (tmp_path / "failing.toml").write_text(_FAILING_FMU.format(fmu=fmu))
        p = cosim("simulate", str(tmp_path / "failing.toml"), "--out", str(out))
    elif spec[0].endswith(".toml"):
        p = cosim("simulate", str(_system_file(tmp_path, *spec)), "--out", str(out))
    else:
        p = cosim("run", "--fidelity", "kinematic", "-q", "--no-plots", *spec, "--out", str(out))
    assert p.returncode == _readme_exit_codes()[status], (p.returncode, p.stderr)
    assert json.loads((out / "run.json").read_text())["status"] == status
    assert "Traceback" not in p.stderr


@pytest.mark.timeout(180)  # its start-up and its stop on a loaded runner
def test_ctrl_c_exits_130_interrupted(tmp_path: Path) -> None:
    """SIGINT to a long run (the oscillator for 1e5 s) once it is stepping: the README's
    code for ``interrupted``, run.json says so and holds the time reached."""
    path = _system_file(tmp_path, "oscillator.toml", {"stop_time = 5.0": "stop_time = 1e5"})
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "simulate", str(path), "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True,
                            preexec_fn=in_a_terminal)  # fmt: skip
    deadline = time.monotonic() + 60
    while not out.is_dir() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.5)
    err = send(proc, signal.SIGINT)
    assert proc.returncode == _readme_exit_codes()["interrupted"] == 130, err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and 0.0 < info["t_end_s"] < 1e5
