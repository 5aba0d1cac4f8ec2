"""Runs that cannot be lost, through the command line: SIGTERM and SIGHUP end ``cosim run``,
``cosim simulate`` and ``cosim sweep`` as Ctrl-C does (results written, status
``interrupted``, exit 128 + signal, no temporary folder and no process left; a sweep stops
at once and resumes); an FMU that segfaults in-process leaves signals.csv up to its last
block; a full disk ends ``failed`` with one line and exit 4; a second run into a folder
another run is writing into goes to ``<out>-2`` (or is refused with --overwrite)."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from terminal import in_a_terminal, send
from vendor_fmus import build_test_fmu

from cosim.master.recorder import Recorder

SRC = str(Path(__file__).parents[1] / "src")
STEP = 0.01  # s, the macro step of the test systems


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def _system_file(folder: Path, fmu: Path, isolate: bool, stop: float = 1000.0,
                 fault: str = "") -> Path:
    """The vendor cylinder alone, every signal recorded every macro step."""
    path = folder / "sys.toml"
    path.write_text(f"""
[simulation]
stop_time = {stop}
step = {STEP}
[components.cyl]
fmu = "{fmu}"
isolate = {str(isolate).lower()}
parameters = {{ {fault} }}
start = {{ valveCommand = 0.3 }}
""")
    return path


def _env(tmp: Path) -> dict[str, str]:
    """The environment of a run whose temporary folders go to ``tmp`` (and whose processes
    can be found by it, :func:`_processes`)."""
    tmp.mkdir(exist_ok=True)
    return {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": SRC}


def _processes(tmp: Path) -> list[int]:
    """Processes still running with ``TMPDIR`` under ``tmp`` (a run and all it started,
    isolated FMU workers included: each gets a TMPDIR inside its parent's)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            env = (proc / "environ").read_bytes().split(b"\0")
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and any(e.startswith(f"TMPDIR={tmp}".encode()) for e in env):
            found.append(int(proc.name))
    return found


def _start(args: list[str], tmp: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cosim", *args], env=_env(tmp),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=in_a_terminal)


def _wait_for(done, proc: subprocess.Popen, what: str, timeout: float = 180.0) -> None:
    end = time.monotonic() + timeout
    while not done():
        assert proc.poll() is None, f"the run ended before {what}: {proc.communicate()}"
        assert time.monotonic() < end, f"no {what} within {timeout:g} s"
        time.sleep(0.05)


def _rows(csv: Path) -> int:
    return max(0, len(csv.read_text().splitlines()) - 1) if csv.is_file() else 0


def _stop(proc: subprocess.Popen, signum: int) -> tuple[int, str]:
    """``signum`` to the run's process alone, as a batch scheduler's ``kill`` sends it."""
    err = send(proc, signum, group=False)
    return proc.returncode, err


def _assert_interrupted(out: Path, tmp: Path, code: int, err: str, expected: int,
                        name: str) -> dict:
    assert code == expected, err
    assert "Traceback" not in err and f"interrupted ({name})" in err, err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and name in info["failure"]
    rows = np.loadtxt(out / "signals.csv", delimiter=",", skiprows=1, ndmin=2)
    assert len(rows) >= 2 and np.all(np.diff(rows[:, 0]) > 0)
    assert rows[-1, 0] == pytest.approx(info["t_end_s"], abs=1e-9)  # every step it made
    assert not list(tmp.iterdir()), "temporary folders left"
    assert not _processes(tmp), "processes left"
    return info


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_signal_during_simulate_with_isolated_fmu(vendor: Path, tmp_path: Path, signum: int,
                                                  code: int) -> None:
    """The FMU runs in a worker process of its own: it is stopped and its folder removed."""
    system, out, tmp = _system_file(tmp_path, vendor, True), tmp_path / "run", tmp_path / "tmp"
    proc = _start(["simulate", str(system), "--out", str(out), "-q"], tmp)
    _wait_for(lambda: _rows(out / "signals.csv") > 64, proc, "rows")
    assert _processes(tmp)  # the run and its FMU worker
    rc, err = _stop(proc, signum)
    info = _assert_interrupted(out, tmp, rc, err, code, signal.Signals(signum).name)
    assert info["components"]["cyl"]["isolated"] is True
    assert (out / "signals.parquet").is_file()


def test_sigterm_during_cosim_run(tmp_path: Path) -> None:
    """The mission at full fidelity (five unpacked FMUs, the figures' process)."""
    out, tmp = tmp_path / "mission", tmp_path / "tmp"
    proc = _start(["run", "--out", str(out), "-q"], tmp)
    _wait_for(lambda: _rows(out / "signals.csv") > 0, proc, "rows")
    rc, err = _stop(proc, signal.SIGTERM)
    _assert_interrupted(out, tmp, rc, err, 143, "SIGTERM")
    assert json.loads((out / "events.json").read_text())[0]["kind"]


def test_sigterm_stops_a_sweep_at_once_and_it_resumes(tmp_path: Path) -> None:
    """Six kinematic missions (8 s) on two workers; SIGTERM once one has finished: the study
    ends within seconds with the finished cases in results.csv and study.md, no case
    process left; the rerun runs only the others."""
    study, out, tmp = tmp_path / "study.toml", tmp_path / "study", tmp_path / "tmp"
    study.write_text('[sweep]\nmode = "grid"\n[parameters]\n"control.vel" = [0.4, 0.5, 0.6, '
                     '0.7, 0.8, 0.9]\n[fixed]\nfidelity = "kinematic"\n'
                     '"simulation.stop_time" = 8.0\n')
    proc = _start(["sweep", str(study), "--out", str(out), "--workers", "2", "-q"], tmp)
    _wait_for(lambda: any(out.glob("case*/case.json")), proc, "a finished case")
    t0 = time.monotonic()
    rc, err = _stop(proc, signal.SIGTERM)
    assert time.monotonic() - t0 < 15.0
    assert rc == 143 and "Traceback" not in err and "interrupted (SIGTERM)" in err, err
    finished = sorted(p.parent.name for p in out.glob("case*/case.json"))
    assert 1 <= len(finished) < 6
    table = (out / "results.csv").read_text().splitlines()
    assert len(table) == 1 + len(finished)
    assert f"after {len(finished)} of 6 cases" in (out / "study.md").read_text()
    stopped = [p for p in out.glob("case*/run.json")
               if json.loads(p.read_text())["status"] == "interrupted"]
    assert all(not (p.parent / "case.json").exists() for p in stopped)
    assert not _processes(tmp) and not list(tmp.iterdir())
    again = _start(["sweep", str(study), "--out", str(out), "--workers", "2", "-q"], tmp)
    res, err = again.communicate(timeout=600)
    assert again.returncode == 5, err  # incomplete: the missions end at 8 s
    assert f"{len(finished)} finished before" in res
    assert len((out / "results.csv").read_text().splitlines()) == 7


def test_in_process_segfault_keeps_rows_up_to_the_last_block(vendor: Path,
                                                             tmp_path: Path) -> None:
    """An FMU without ``isolate = true`` segfaults at t = 1 s and takes the process down:
    signals.csv holds every row up to within one block (Recorder.BLOCK macro steps) of the
    crash, all whole, and run.json says the run never ended ("running")."""
    crash = 1.0
    system = _system_file(tmp_path, vendor, False, stop=5.0,
                          fault=f"faultMode = 1, faultTime = {crash}")
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "cosim", "simulate", str(system), "--out",
                        str(out), "-q"], env=_env(tmp_path / "tmp"), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == -signal.SIGSEGV, r.stderr
    lines = (out / "signals.csv").read_text().splitlines()
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines)
    t = np.array([float(line.split(",")[0]) for line in lines[1:]])
    assert crash - Recorder.BLOCK * STEP - 1e-9 <= t[-1] <= crash + 1e-9
    assert np.allclose(np.diff(t), STEP)
    assert json.loads((out / "run.json").read_text())["status"] == "running"


def _mount_tmpfs(folder: Path, size: str) -> list[str]:
    """A command prefix running the rest in a private mount namespace with a tmpfs of
    ``size`` on ``folder``; skips where no namespace can be made."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) for a small tmpfs")
    probe = subprocess.run(["unshare", "-rm", "sh", "-c",
                            f"mount -t tmpfs -o size={size} tmpfs {folder}"],
                           capture_output=True)
    if probe.returncode != 0:
        pytest.skip("no private mount namespace here for a small tmpfs")
    return ["unshare", "-rm", "sh", "-c",
            f'mount -t tmpfs -o size={size} tmpfs {folder} && "$0" "$@"; rc=$?; '
            f'cp -r {folder}/run {folder}.copy; exit $rc']


def _check_full_disk(r: subprocess.CompletedProcess, out: Path, reason: str) -> None:
    assert r.returncode == 4, r.stderr
    lines = [s for s in r.stderr.splitlines() if not s.startswith("cosim: warning: ")]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("cosim: failed: cannot write signals.csv") and reason in lines[0]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "signals.csv" in info["failure"]
    text = (out / "signals.csv").read_text()
    assert text.endswith("\n")  # cut back to its last whole row
    rows = np.loadtxt(out / "signals.csv", delimiter=",", skiprows=1, ndmin=2)
    assert len(rows) > 100 and np.allclose(np.diff(rows[:, 0]), STEP)
    assert not (out / "signals.parquet").exists()
    assert not list(out.glob("*.part")) and not list(out.glob(".cosim-reserve"))


def test_full_disk_one_line_exit_4(vendor: Path, tmp_path: Path) -> None:
    """A 1 MB tmpfs fills up (ENOSPC): one line, exit 4, signals.csv up to its last whole
    row, run.json ``failed`` naming it (written into the reserve the run kept)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    prefix = _mount_tmpfs(disk, "1m")
    system = _system_file(tmp_path, vendor, False, stop=10000.0)
    r = subprocess.run([*prefix, sys.executable, "-m", "cosim", "simulate", str(system),
                        "--out", str(disk / "run"), "-q"], env=_env(tmp_path / "tmp"),
                       capture_output=True, text=True, timeout=300)
    _check_full_disk(r, Path(f"{disk}.copy"), "No space left on device")
    assert "the results need about" in r.stderr and "B free;" in r.stderr  # the preflight


def test_file_size_limit_one_line_exit_4(vendor: Path, tmp_path: Path) -> None:
    """The same through a file-size limit (EFBIG, ``ulimit -f``), wherever no tmpfs can be
    mounted."""
    system, out = _system_file(tmp_path, vendor, False, stop=10000.0), tmp_path / "run"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 19, resource.RLIM_INFINITY))

    r = subprocess.run([sys.executable, "-m", "cosim", "simulate", str(system), "--out",
                        str(out), "-q"], env=_env(tmp_path / "tmp"), capture_output=True,
                       text=True, timeout=300, preexec_fn=limit)
    _check_full_disk(r, out, "File too large")


def test_two_runs_into_one_folder(vendor: Path, tmp_path: Path) -> None:
    """While a run writes into --out, a second one goes to <out>-2 and says so; with
    --overwrite it is refused (exit 2, one line naming the folder and the fix)."""
    # the first run lasts far longer than the test, however slow the second runs start
    system, out = _system_file(tmp_path, vendor, False, stop=10000.0), tmp_path / "run"
    tmp = tmp_path / "tmp"
    first = _start(["simulate", str(system), "--out", str(out), "-q"], tmp)
    _wait_for(lambda: _rows(out / "signals.csv") > 0, first, "rows")
    refused = subprocess.run([sys.executable, "-m", "cosim", "simulate", str(system), "--out",
                              str(out), "--overwrite", "--stop", "0.1"], env=_env(tmp),
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr.count("\n") == 1 and f"--out {out}: another cosim run is writing " \
        f"there (process {first.pid}); wait for it to end, or give another --out" in \
        refused.stderr
    beside = subprocess.run([sys.executable, "-m", "cosim", "simulate", str(system), "--out",
                             str(out), "--stop", "0.1"], env=_env(tmp), capture_output=True,
                            text=True, timeout=120)
    assert beside.returncode == 0, beside.stderr
    assert f"writing to {out}-2" in beside.stderr
    assert json.loads((tmp_path / "run-2" / "run.json").read_text())["status"] == "completed"
    rc, err = _stop(first, signal.SIGTERM)
    assert rc == 143 and json.loads((out / "run.json").read_text())["status"] == "interrupted"


def test_a_run_of_too_many_steps_is_warned_with_the_options_that_set_them() -> None:
    """The preflight's step warning names the keys and each command's options (it named
    --stop, which `cosim run` does not have)."""
    from cosim.master.preflight import STEPS_WARN, Preflight

    few = Preflight(steps=STEPS_WARN, rows=1, columns=1, disk_bytes=1, memory_bytes=1,
                    free_bytes=None)
    assert few.warnings() == []
    many = Preflight(steps=STEPS_WARN + 1, rows=1, columns=1, disk_bytes=1, memory_bytes=1,
                     free_bytes=None)
    (line,) = many.warnings()
    assert "1e+07 macro steps" in line and "--set simulation.stop_time=" in line
    assert "cosim simulate: --stop, --step" in line
