"""The ``cosim`` command as a user meets it: run in subprocesses from a temporary folder far
from the checkout, with scenarios copied there; bad input, statuses, run folders, help."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from terminal import in_a_terminal, send

from cosim.paths import model_file

COSIM = [sys.executable, "-m", "cosim"]


def cosim(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``cosim args`` in ``cwd`` (outside the checkout) and return what it did."""
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("COSIM_MODELS_DIR", None)
    return subprocess.run([*COSIM, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture()
def user(tmp_path: Path) -> Path:
    """A user's working folder, with a plain file in it (for ``--out`` mistakes)."""
    (tmp_path / "notes.txt").write_text("not a folder\n")
    return tmp_path


def _copy_models(dest: Path, names: tuple[str, ...] = ("mission.toml", "harvester.toml",
                                                        "stand.toml", "hydraulics.toml"),
                 ) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copy(model_file(n), dest / n)
    return dest


# every bad input: (arguments, what the one line must name)
BAD_INPUTS = [
    (["run", "--step", "0"], "--step"),
    (["run", "--step", "-1"], "--step"),
    (["run", "--step", "abc"], "--step"),
    (["run", "--step", "0.003"], "control.dt"),
    (["run", "--set", "control.vel=fast"], "control.vel"),
    (["run", "--set", "control.vel=-1"], "0 < control.vel <= 2"),
    (["run", "--set", "control.nope=1"], "'nope'"),
    (["run", "--set", "control.vel"], "key=value"),
    (["run", "--set", "simulation.stop_time=0"], "simulation.stop_time"),
    (["run", "--out", "notes.txt"], "--out notes.txt"),
    (["run", "--out", "/proc/x"], "--out /proc/x"),
    (["run", "--scenario", "nothere.toml"], "nothere.toml"),
    (["run", "--fidelity", "exact"], "--fidelity"),
    (["simulate", "lift_boom.toml", "--out", "notes.txt"], "--out notes.txt"),
    (["simulate", "lift_boom.toml", "--stop", "0"], "--stop"),
    (["sweep", "sweep_vel.toml", "--out", "notes.txt"], "--out notes.txt"),
    (["sweep", "sweep_vel.toml", "--workers", "0"], "--workers"),
    (["sweep", "sweep_vel.toml", "--dask", "tcp://127.0.0.1:9"], "--dask tcp://127.0.0.1:9"),
    (["frobnicate"], "frobnicate"),
]


@pytest.mark.parametrize(("args", "needle"), BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_is_one_line_exit_2_before_any_run(user: Path, args: list[str],
                                                    needle: str) -> None:
    t0 = time.perf_counter()
    res = cosim(*args, cwd=user)
    wall = time.perf_counter() - t0
    err = res.stderr.strip()
    assert res.returncode == 2, (res.returncode, err)
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and err.startswith("cosim: error:"), err
    assert needle in err, err
    # checked before anything ran: no results anywhere, and well under a run's time
    assert not list(user.rglob("signals.csv")) and not list(user.rglob("run.json"))
    assert wall < 12.0, wall
    assert (user / "notes.txt").read_text() == "not a folder\n"


def test_version_and_help(user: Path) -> None:
    from cosim import __version__

    res = cosim("--version", cwd=user)
    assert res.returncode == 0 and res.stdout.strip() == f"cosim {__version__}"
    top = cosim("--help", cwd=user).stdout
    assert "``" not in top and ":mod:" not in top  # no raw docstring markup
    for sub in ("run", "simulate", "sweep"):
        res = cosim(sub, "--help", cwd=user)
        assert res.returncode == 0
        assert "example" in res.stdout and "default" in res.stdout, sub
        assert "exit codes" in res.stdout
    assert "--executor" in cosim("sweep", "--help", cwd=user).stdout
    assert "user cache" in cosim("fmus", "build", "--help", cwd=user).stdout


def test_output_into_a_closed_pipe_is_no_traceback(user: Path) -> None:
    """``cosim check FILE | head -0``: the reader is gone before the line is written; the
    command ends quietly with 141 (128 + SIGPIPE), as a shell's tools do."""
    src = str(Path(__file__).resolve().parents[1] / "src")
    r, w = os.pipe()
    os.close(r)
    try:
        res = subprocess.run([sys.executable, "-m", "cosim", "check", "mission.toml"],
                             stdout=w, stderr=subprocess.PIPE, text=True, cwd=user,
                             env={**os.environ, "PYTHONPATH": src}, timeout=120)
    finally:
        os.close(w)
    assert res.returncode == 141 and res.stderr == "", res.stderr


def test_fmus_build_says_up_to_date(user: Path) -> None:
    cosim("fmus", "build", cwd=user)  # builds what is stale
    res = cosim("fmus", "build", cwd=user)
    lines = res.stdout.strip().splitlines()
    assert res.returncode == 0 and len(lines) >= 2
    assert all(line.startswith("up to date: ") and line.endswith(".fmu") for line in lines)


def test_scenario_far_from_the_checkout_uses_its_own_files(tmp_path: Path) -> None:
    """A scenario copied with its machine, stand and hydraulics files (one FMU by file name)
    uses those files, not the package's: its trees are renamed, so the package's stand
    would not even know them; run.json lists each resolved file with its hash."""
    from cosim.hydraulics.build import fmu_path

    far = _copy_models(tmp_path / "projects" / "site7")
    stand = (far / "stand.toml").read_text()
    assert 'name = "aspen1"' in stand
    (far / "stand.toml").write_text(stand.replace('"aspen1"', '"local1"'))
    sc = (far / "mission.toml").read_text()
    (far / "mission.toml").write_text(sc.replace('tree = "aspen1"', 'tree = "local1"'))
    shutil.copy(fmu_path("HydraulicCylinder"), far / "my_main.fmu")
    hyd = (far / "hydraulics.toml").read_text()
    ours = '[actuator.main]\nfmu = "HydraulicCylinder"\n'
    assert ours in hyd
    (far / "hydraulics.toml").write_text(
        hyd.replace(ours, '[actuator.main]\nfmu = "my_main.fmu"\n'))
    work = tmp_path / "elsewhere"
    work.mkdir()
    res = cosim("run", "--scenario", str(far / "mission.toml"), "--set",
                "simulation.stop_time=0.3", "--out", "out", cwd=work)
    assert res.returncode == 5, res.stderr  # incomplete: stopped after 0.3 s, no traceback
    assert "Traceback" not in res.stderr
    info = json.loads((work / "out" / "run.json").read_text())
    files = info["model_files"]
    for key in ("scenario", "kinematics", "stand", "hydraulics"):
        assert Path(files[key]["path"]).parent == far.resolve(), (key, files[key])
        assert len(files[key]["sha256"]) == 64
    assert files["fmu.main"]["path"] == str((far / "my_main.fmu").resolve())
    assert info["status"] == "incomplete"
    events = json.loads((work / "out" / "events.json").read_text())
    assert events[0]["phase"] == 1 and "local1" in events[0]["message"]


def _short_kinematic(tmp_path: Path, *extra: str, out: str = "out") -> subprocess.CompletedProcess:
    return cosim("run", "--fidelity", "kinematic", "--set", "simulation.stop_time=12.0",
                 "--out", out, *extra, cwd=tmp_path)


def test_missed_capture_stops_the_mission(tmp_path: Path) -> None:
    """A tolerance the boom cannot meet: the capture is missed after settle_timeout, the
    tree is not felled, the mission stops, exit 1 with the violation named."""
    res = _short_kinematic(tmp_path, "--set", "control.settle_tol=0.001", "--set",
                           "control.settle_timeout=1.0", "--set", "simulation.stop_time=7.5")
    assert res.returncode == 1, res.stderr
    assert "missed capture of aspen1" in res.stderr and "Traceback" not in res.stderr
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "completed-with-violations"
    (missed,) = info["mission"]["missed"]
    assert missed["tree"] == "aspen1" and missed["encoder_error_m"] > 0.001
    assert 0.0 < missed["axis_error_m"] < 1.0  # the truth at the miss, beside the encoders
    assert info["mission"]["captures"] == [] and not info["mission"]["complete"]
    messages = [e["message"] for e in json.loads((tmp_path / "out" / "events.json").read_text())]
    assert not any(m.startswith("felled") for m in messages), messages
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| captures settled within settle_tol (encoders) | **fail** |" in report
    assert "**missed**" in report
    assert "| grips within grip_tol (real head vs real trunk axis) | n/a |" in report


def test_head_below_ground_is_a_violation(tmp_path: Path) -> None:
    """Ground raised above the claws (a stand 1 m up, the claws start 0.81 m up): the
    supervisor stops at once and the run says why; it is never 'completed'."""
    far = _copy_models(tmp_path / "site", ("mission.toml", "stand.toml"))
    stand = far / "stand.toml"
    assert "\nground_z = 0.0\n" in stand.read_text()
    stand.write_text(stand.read_text().replace("\nground_z = 0.0\n", "\nground_z = 1.0\n"))
    res = _short_kinematic(tmp_path, "--scenario", str(far / "mission.toml"), "--set",
                           "simulation.stop_time=2.0")
    assert res.returncode == 1, res.stderr
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "completed-with-violations"
    assert any("head below ground" in v for v in info["violations"]), info["violations"]
    assert info["mission"]["stopped"].startswith("head below ground")


def test_earlier_run_folder_is_kept(tmp_path: Path) -> None:
    """A second run into the same --out goes to out-2 (printed); --overwrite reuses out."""
    args = ("--set", "simulation.stop_time=0.5")
    assert _short_kinematic(tmp_path, *args).returncode == 5
    first = (tmp_path / "out" / "run.json").read_text()
    res = _short_kinematic(tmp_path, *args)
    assert res.returncode == 5 and "writing to out-2" in res.stderr
    assert "%|" not in res.stderr  # piped: no progress bar
    assert (tmp_path / "out" / "run.json").read_text() == first
    assert (tmp_path / "out-2" / "run.json").is_file() and "out-2" in res.stdout
    res = _short_kinematic(tmp_path, *args, "--overwrite")
    assert res.returncode == 5 and not (tmp_path / "out-3").exists()
    assert (tmp_path / "out" / "run.json").stat().st_mtime_ns > 0


def _on_terminal(args: list[str], cwd: Path) -> tuple[int, str]:
    """Run ``cosim args`` with stdout and stderr on a pseudo-terminal (120 columns)."""
    import fcntl
    import pty
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen([*COSIM, *args], cwd=cwd, stdin=slave, stdout=slave, stderr=slave,
                            close_fds=True)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    return proc.wait(timeout=120), out.decode(errors="replace")


def test_progress_on_a_terminal_only(tmp_path: Path) -> None:
    """On a terminal `cosim run` shows simulated time, real-time factor and phase; with
    --quiet nothing but the result line (piped: see test_earlier_run_folder_is_kept)."""
    args = ["run", "--fidelity", "kinematic", "--set", "simulation.stop_time=6.5"]
    code, text = _on_terminal([*args, "--out", "a"], tmp_path)
    bars = [s for s in text.split("\r") if "mission:" in s and "%|" in s]
    assert code == 5 and bars, text
    assert any("phase 1/7 capture" in b and "x real time" in b for b in bars), bars
    assert "/6.5 s" in bars[-1]
    code, text = _on_terminal([*args, "--out", "b", "--quiet"], tmp_path)
    assert code == 5 and "%|" not in text and "mission incomplete" in text


def test_rate_violation_is_marked(tmp_path: Path) -> None:
    """A machine file allowing the held pitch joint 0.001 rad/s and a capture-and-fell
    mission at full fidelity: the planner never moves the pitch, but its cylinder gives
    under the boom's changing load (hydraulic compliance), and the run says so: exit 1, the
    violation named, the report's table marks the pitch; the peak rate is recomputed here
    from signals.csv."""
    import numpy as np

    far = _copy_models(tmp_path / "site", ("mission.toml", "harvester.toml"))
    machine = (far / "harvester.toml").read_text()
    pitch = "    0.10,   # theta1 (rad/s)"
    assert pitch in machine
    (far / "harvester.toml").write_text(machine.replace(pitch, "    0.001,  # theta1 (rad/s)"))
    sc = (far / "mission.toml").read_text()
    starts = [i for i in range(len(sc)) if sc.startswith("[[phase]]", i)]
    (far / "mission.toml").write_text(sc[:starts[2]] + sc[sc.index("# Inner-loop"):])
    res = cosim("run", "--scenario", str(far / "mission.toml"), "--set",
                "simulation.stop_time=14.0", "--out", "out", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "completed-with-violations" and info["mission"]["complete"]
    assert [v for v in info["violations"] if "pitch" in v and "above its limit" in v]
    # a suspect result: checked against the next rung, which repeats it, so it stays at 10 ms
    est = info["error_estimate"]
    assert est["companion"]["step_s"] == 0.005 and est["same_events"] and est["missed"] == []
    assert info["refinement"]["step_s"] == 0.01 and (tmp_path / "out" / "error_bar").is_dir()
    rows = (tmp_path / "out" / "signals.csv").read_text().splitlines()
    head = rows[0].split(",")
    data = np.array([r.split(",") for r in rows[1:]], float)
    t, q1 = data[:, head.index("time [s]")], data[:, head.index("boom.q1 [rad]")]
    assert np.abs(np.gradient(q1, t)).max() > 0.001
    report = (tmp_path / "out" / "report.md").read_text()
    assert [ln for ln in report.splitlines() if ln.startswith("| pitch |")
            and "**above the limit**" in ln]
    assert "| joint rates within their limits | **fail** |" in report


def test_readme_commands_work_outside_the_checkout(tmp_path: Path) -> None:
    """`cosim simulate lift_boom.toml` (a name: the package's models) from a folder far
    from the checkout; `--set machine.stand=<file>` relative to the working folder."""
    res = cosim("simulate", "lift_boom.toml", "--stop", "0.05", "--out", "lift", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "lift" / "run.json").read_text())["status"] == "completed"
    shutil.copy(model_file("stand.toml"), tmp_path / "mine.toml")
    res = cosim("run", "--fidelity", "kinematic", "--set", 'machine.stand="mine.toml"', "--set",
                "simulation.stop_time=0.2", "--out", "m", cwd=tmp_path)
    assert res.returncode == 5, res.stderr
    info = json.loads((tmp_path / "m" / "run.json").read_text())
    assert info["model_files"]["stand"]["path"] == str((tmp_path / "mine.toml").resolve())


def test_kinematic_run_has_its_own_default_folder(tmp_path: Path) -> None:
    """`cosim run --fidelity kinematic` never lands in the full-fidelity runs/mission."""
    res = cosim("run", "--fidelity", "kinematic", "--set", "simulation.stop_time=0.2",
                cwd=tmp_path)
    assert res.returncode == 5, res.stderr
    assert (tmp_path / "runs" / "mission-kinematic" / "run.json").is_file()
    assert not (tmp_path / "runs" / "mission").exists()
    assert "runs/mission-kinematic" in res.stdout


def test_sweep_rows_have_statuses_and_the_worst_is_the_exit_code(tmp_path: Path) -> None:
    """A speed out of range in one case is bad input (2) before any case runs, the message
    naming the case, the key and its range; two short kinematic cases cut by their stop
    time are incomplete (exit 5); the same command again resumes the study in its folder
    (both cases finished before, none run again)."""
    (tmp_path / "s.toml").write_text(
        '[sweep]\nmode = "grid"\n[parameters]\n"control.vel" = [0.6, 3.0]\n'
        '[fixed]\nfidelity = "kinematic"\n"simulation.stop_time" = 0.5\n')
    res = cosim("sweep", "s.toml", "--executor", "serial", "--out", "sw", cwd=tmp_path)
    assert "Traceback" not in res.stderr and res.returncode == 2, (res.stdout, res.stderr)
    assert "case 1:" in res.stderr and "0 < control.vel <= 2" in res.stderr
    assert not (tmp_path / "sw" / "results.csv").exists()
    (tmp_path / "s.toml").write_text(
        '[sweep]\nmode = "grid"\n[parameters]\n"control.vel" = [0.6, 0.8]\n'
        '[fixed]\nfidelity = "kinematic"\n"simulation.stop_time" = 0.5\n')
    res = cosim("sweep", "s.toml", "--executor", "serial", "--out", "sw", cwd=tmp_path)
    assert res.returncode == 5, (res.stdout, res.stderr)
    import csv

    with (tmp_path / "sw" / "results.csv").open() as f:
        rows = {float(r["control.vel"]): r for r in csv.DictReader(f)}
    assert [rows[v]["status"] for v in (0.6, 0.8)] == ["incomplete", "incomplete"]
    res = cosim("sweep", "s.toml", "--executor", "serial", "--out", "sw", cwd=tmp_path)
    assert res.returncode == 5 and "2 finished before" in res.stdout
    assert not (tmp_path / "sw-2").exists()


def test_simulate_progress_on_a_terminal(tmp_path: Path) -> None:
    """`cosim simulate` on a terminal: simulated time of the stop time and the real-time
    factor; --quiet: none."""
    code, text = _on_terminal(["simulate", "lift_boom.toml", "--stop", "2", "--out", "a"],
                              tmp_path)
    bars = [s for s in text.split("\r") if "lift_boom:" in s and "%|" in s]
    assert code == 0 and bars, text
    assert any("/2 s" in b and "x real time" in b for b in bars), bars
    code, text = _on_terminal(["simulate", "lift_boom.toml", "--stop", "2", "--out", "b",
                               "--quiet"], tmp_path)
    assert code == 0 and "%|" not in text, text


def test_progress_bar_leaves_the_process_single_threaded() -> None:
    """A thread (tqdm's monitor) would keep the run's figures from forked drawing."""
    code = ("import threading; from cosim.commands.output import progress_bar; "
            "bar = progress_bar(False, total=1.0, desc='t', unit='s'); bar.update(0.5); "
            "from cosim.mission import drawing; "
            "print(threading.active_count(), drawing.workers(2)); bar.close()")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "1"
    assert int(out[1]) == min(2, len(os.sched_getaffinity(0)))


@pytest.mark.timeout(180)  # a full-fidelity start-up on a loaded runner
def test_ctrl_c_keeps_what_the_run_computed(user: Path) -> None:
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) mid-run: exit 130, one
    line, signals.csv, run.json (status interrupted) and events.json kept, no process left."""
    import signal

    out = user / "run"
    proc = subprocess.Popen([*COSIM, "run", "--out", str(out), "-q",
                             "--set", "simulation.stop_time=600"], cwd=user,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=in_a_terminal)
    deadline = time.monotonic() + 120
    while not (out / "run.json").is_file() and time.monotonic() < deadline and \
            proc.poll() is None:
        time.sleep(0.05)  # run.json ("running") is written as the master's loop starts
    time.sleep(1.0)
    err = send(proc, signal.SIGINT)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["cosim: interrupted (Ctrl-C); the results so far are "
                                        "in the run folder"]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and 0.0 < info["t_end_s"] < 600.0
    assert len((out / "signals.csv").read_text().splitlines()) > 2
    assert json.loads((out / "events.json").read_text())[0]["kind"] == "capture"


def test_an_fmu_refusing_its_parameters_is_one_line_naming_them(user: Path) -> None:
    """A hydraulics file with a value the FMU refuses at initialisation (given as the FMU's
    own parameter, past the hydraulics schema): exit 2 (nothing ran), one line quoting the
    FMU's own message, run.json and an empty signals.csv kept."""
    far = _copy_models(user / "site")
    hyd = (far / "hydraulics.toml").read_text()
    (far / "hydraulics.toml").write_text(hyd.replace(
        "[actuator.main]\n", "[actuator.main]\nfmu_parameters = { beta_hose = -5.0 }\n", 1))
    r = cosim("run", "--scenario", str(far / "mission.toml"), "--out", "run", cwd=user)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cyl_main" in lines[0], r.stderr
    assert "beta_hose = -5 Pa is outside its valid range [1e+06, 1e+14] Pa" in lines[0]
    assert "[ERROR]" not in r.stdout  # the FMU's log is in the message, not printed apart
    assert json.loads((user / "run" / "run.json").read_text())["status"] == "failed"
    assert (user / "run" / "signals.csv").read_text().startswith("time [s],")
