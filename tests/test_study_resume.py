"""A study killed mid-way and rerun loses and repeats no case; a case whose process dies is
retried once, then recorded failed (and run again on resume); a hung case is stopped; the
mission metrics hold their physical relations."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.paths import model_file
from cosim.studies.mission import mission_case, mission_fingerprint
from cosim.studies.plans import Sweep
from cosim.studies.sweep import case_key, run_sweep

HERE = Path(__file__).parent
STUDY = Sweep({"control.vel": {"min": 0.4, "max": 0.9}, "control.acc": {"min": 0.2, "max": 0.4}},
              mode="lhs", samples=12, seed=7,
              fixed={"fidelity": "kinematic", "simulation.stop_time": 1.0})
_SCRIPT = """
import sys
sys.path.insert(0, {here!r})
from study_cases import logged_mission
from cosim.studies.mission import mission_fingerprint
from cosim.paths import model_file
from cosim.studies.mission import mission_case, mission_fingerprint
from cosim.studies.plans import Sweep
from cosim.studies.sweep import case_key, run_sweep
sweep = Sweep({params!r}, mode="lhs", samples=12, seed=7, fixed={fixed!r})
res = run_sweep(logged_mission, sweep, {out!r}, workers=2, fingerprint=mission_fingerprint)
print(res.resumed, len(res.rows))
"""


def _start(out: Path, log: Path) -> subprocess.Popen:
    src = _SCRIPT.format(here=str(HERE), params=STUDY.parameters, fixed=STUDY.fixed,
                         out=str(out))
    env = {**os.environ, "COSIM_TEST_LOG": str(log)}
    return subprocess.Popen([sys.executable, "-c", src], env=env, stdout=subprocess.PIPE,
                            start_new_session=True, text=True)


@pytest.mark.timeout(300)
def test_killed_latin_hypercube_study_resumes_without_losing_or_repeating(tmp_path) -> None:
    """12 kinematic missions (1 s each) on 2 workers; the study process group is killed
    (SIGKILL) once 4 cases are finished, then rerun: every case ends exactly once over both
    runs, the rerun starts none of the cases finished before, and all 12 rows are there."""
    out, log = tmp_path / "study", tmp_path / "log.txt"
    proc = _start(out, log)
    deadline = time.monotonic() + 120
    while len(list(out.glob("case*/case.json"))) < 4:
        assert proc.poll() is None and time.monotonic() < deadline, "study ended too soon"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.2)
    first = log.read_text().split("\n")
    finished = {p.parent.name for p in out.glob("case*/case.json")}
    assert 4 <= len(finished) < 12
    again = _start(out, log)
    stdout, _ = again.communicate(timeout=180)
    assert again.returncode == 0
    resumed, n_rows = map(int, stdout.split())
    assert resumed == len(finished) and n_rows == 12
    lines = [x for x in log.read_text().split("\n") if x]
    second = lines[len([x for x in first if x]):]
    ends = [x.split()[1] for x in lines if x.startswith("end")]
    assert sorted(ends) == [f"case{i:04d}" for i in range(12)]  # each finished exactly once
    assert not {x.split()[1] for x in second if x.startswith("start")} & finished
    rows = [json.loads((out / f"case{i:04d}" / "case.json").read_text()) for i in range(12)]
    assert [r["case"] for r in rows] == list(range(12))
    assert all(r["status"] == "incomplete" and r["first_capture_s"] != r["first_capture_s"]
               for r in rows)  # 1 s: before the first capture (nan)
    assert len({r["key"] for r in rows}) == 12


def test_a_model_file_edit_reruns_every_case_and_no_edit_reruns_none(tmp_path) -> None:
    """A copy of the mission's four model files; 2 kinematic cases of 0.2 s. The case key
    is the SHA-256 of the case and of each file's bytes (digests computed here with
    hashlib); a rerun with no file changed resumes both cases, and after an edit of any one
    file (a comment line: new bytes) it resumes none and runs both again, with new keys."""
    models = tmp_path / "models"
    models.mkdir()
    names = {"scenario": "mission.toml", "kinematics": "harvester.toml",
             "stand": "stand.toml", "hydraulics": "hydraulics.toml"}
    for name in names.values():
        shutil.copy(model_file(name), models / name)
    sweep = Sweep({"control.vel": [0.5, 0.8]}, fixed={
        "scenario": str(models / "mission.toml"), "fidelity": "kinematic",
        "simulation.stop_time": 0.2})
    ran: list[float] = []

    def case(c: dict, out_dir: Path) -> dict:
        ran.append(c["control.vel"])
        return mission_case(c, out_dir)

    def study() -> tuple[int, list[str]]:
        ran.clear()
        res = run_sweep(case, sweep, tmp_path / "study", executor="serial",
                        fingerprint=mission_fingerprint)
        return res.resumed, [r["key"] for r in res.rows]

    def expected_keys() -> list[str]:
        digests = {k: hashlib.sha256((models / n).read_bytes()).hexdigest()
                   for k, n in names.items()}
        return [case_key(c, digests) for c in sweep.cases()]

    assert study() == (0, expected_keys()) and ran == [0.5, 0.8]
    assert study() == (2, expected_keys()) and ran == []
    keys = {tuple(expected_keys())}
    for name in names.values():
        with (models / name).open("a") as f:
            f.write("# edited\n")
        assert study() == (0, expected_keys()), name
        assert ran == [0.5, 0.8], name
        keys.add(tuple(expected_keys()))
    assert len(keys) == 1 + len(names)  # each file's content is part of the key


def test_dead_worker_is_retried_once_then_failed_and_a_hung_case_is_stopped(
        tmp_path, monkeypatch) -> None:
    sys.path.insert(0, str(HERE))
    from study_cases import crashing

    log = tmp_path / "log.txt"
    monkeypatch.setenv("COSIM_TEST_LOG", str(log))
    res = run_sweep(crashing, Sweep({"x": [1.0, -1.0, 3.0]}), tmp_path / "s", workers=2)
    rows = {r["x"]: r for r in res.rows}
    assert rows[1.0]["y"] == 2.0 and rows[3.0]["y"] == 6.0
    assert rows[-1.0]["status"] == "failed"
    assert rows[-1.0]["error"] == "worker process died (SIGKILL, SIGKILL), 2 attempts"
    starts = log.read_text().split()
    assert starts.count("-1.0") == 2 and starts.count("1.0") == 1 and starts.count("3.0") == 1
    again = run_sweep(crashing, Sweep({"x": [1.0, -1.0, 3.0]}), tmp_path / "s", workers=2)
    assert again.resumed == 2 and again.rows[1]["status"] == "failed"
    starts = log.read_text().split()  # the failed case runs again (twice), no other
    assert starts.count("-1.0") == 4 and starts.count("1.0") == 1 and starts.count("3.0") == 1
    t0 = time.perf_counter()
    hung = run_sweep(lambda c, _: time.sleep(c["t"]) or {"t": c["t"]}, Sweep({"t": [0.0, 30.0]}),
                     tmp_path / "h", workers=2, case_timeout=1.0)
    assert time.perf_counter() - t0 < 10
    assert [r["status"] for r in hung.rows] == ["completed", "failed"]
    assert "case_timeout" in hung.rows[1]["error"]


def test_mission_metrics_energy_and_flows_hold_their_relations(tmp_path) -> None:
    """The first 3 s of the full-fidelity mission: the supply gives more energy than the
    cylinder ports take, and they more than the cylinders' net work on the boom (under
    their ``_partial`` names: the run stopped before the mission's end); the step
    log's supply energy against the same integral over signals.csv's 20 ms rows (within
    2 %); pressures below the relief setting, so no relief time."""
    from cosim.studies.metrics import supply_flow
    from cosim.studies.mission import mission_case

    m = mission_case({"simulation.stop_time": 3.0, "hydraulics.common.p_S": 22e6}, tmp_path)
    assert m["status"] == "incomplete" and m["error"] == "" and m["t_end_s"] == 3.0
    # stopped before the mission's end: its integrals are kept apart from finished runs'
    assert m["finished"] == 0 and "E_supply_J" not in m and "W_cyl_J" not in m
    assert m["E_supply_partial_J"] > m["E_cyl_partial_J"] > m["W_cyl_partial_J"] > 0
    assert m["W_cyl_partial_J"] == pytest.approx(sum(m[f"W_{a}_partial_J"] for a in
                                             ("pitch", "slew", "main", "jib", "ext")))
    assert 0 < m["Q_supply_mean_partial_m3s"] < m["Q_supply_max_m3s"]
    assert m["relief_partial_s"] == 0.0 and max(m[f"p_max_{a}_Pa"] for a in ("main", "jib")) < 26e6
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["components"]["cyl_main"]["parameters"]["p_S"] == 22e6  # the case's supply
    names = (tmp_path / "signals.csv").read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(tmp_path / "signals.csv", delimiter=",", skiprows=1)
    col = {n.split(" [")[0]: j for j, n in enumerate(names)}
    P = sum(22e6 * supply_flow(data[:, col[f"cyl_{a}.Q_A"]], data[:, col[f"cyl_{a}.Q_B"]],
                               data[:, col[f"cyl_{a}.x_v"]])
            for a in ("pitch", "slew", "main", "jib", "ext"))
    assert np.trapezoid(P, data[:, 0]) == pytest.approx(m["E_supply_partial_J"], rel=0.02)
    assert 0.0 < m["swing_max_rad"] < 0.3 and 0.0 < m["rate_ratio_max"] < 1.0


def test_a_case_the_watchdog_stops_is_unstable_with_its_metrics_so_far(tmp_path) -> None:
    """Plain Jacobi at 10 ms rings up at once (README: the pressure check trips at 0.28 s);
    without the step ladder (which would run it again finer: tests/test_refinement.py) the
    case's row is ``unstable``, never ``completed``, with the watchdog's message in
    ``error`` and the metrics of what ran (up to the trip)."""
    from cosim.studies.mission import mission_case

    m = mission_case({"simulation.step": 0.01, "simulation.algorithm": "jacobi",
                      "simulation.stop_time": 2.0, "simulation.refine": []}, tmp_path)
    assert m["status"] == "unstable" and m["watchdog_trips"] >= 1
    assert "watchdog" in m["error"] and m["t_end_s"] < 2.0
    assert m["E_supply_partial_J"] > 0 and m["mission_time_s"] != m["mission_time_s"]  # nan


def test_a_stop_while_the_table_is_written_still_reports_the_row(tmp_path, monkeypatch) -> None:
    """SIGTERM (as KeyboardInterrupt) inside the first row's table write: the row still reaches
    ``on_row`` (the interrupted study's study.md counts it) and results.csv holds it."""
    import cosim.studies.sweep as sweep_mod

    real = sweep_mod._write_table
    calls = []

    def stopped_once(path, rows, first) -> None:
        calls.append(len(rows))
        if len(calls) == 1:
            raise KeyboardInterrupt
        real(path, rows, first)

    monkeypatch.setattr(sweep_mod, "_write_table", stopped_once)
    seen: list[int] = []
    sweep = Sweep({"x": [1.0, 2.0, 3.0]}, mode="grid")
    with pytest.raises(KeyboardInterrupt):
        run_sweep(lambda case, out_dir: {"y": 2 * case["x"]}, sweep, tmp_path / "s",
                  executor="serial", on_row=lambda row, n: seen.append(row["case"]))
    assert seen == [0] and calls == [1, 1]
    lines = (tmp_path / "s" / "results.csv").read_text().splitlines()
    assert len(lines) == 2 and lines[1].startswith("0,")


def test_a_study_stopped_before_its_first_case_says_nothing_is_held(tmp_path, monkeypatch,
                                                                     capsys) -> None:
    """Stopped (as KeyboardInterrupt) before any case finished: the line says so and writes
    no study.md; it said that results.csv and study.md held the cases."""
    import cosim.studies.sweep as sweep_mod
    from cosim.cli import main

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_mod, "run_sweep", stopped)
    study = tmp_path / "study.toml"
    study.write_text('[study]\nplan = "grid"\nstop_check = false\n[parameters]\n'
                     '"control.vel" = [0.5, 0.6]\n[fixed]\nfidelity = "kinematic"\n')
    assert main(["sweep", str(study), "--out", str(tmp_path / "out")]) == 130
    err = capsys.readouterr().err
    assert "sweep stopped after 0 of 2 cases; run it again to finish" in err, err
    assert not (tmp_path / "out" / "study.md").exists()
