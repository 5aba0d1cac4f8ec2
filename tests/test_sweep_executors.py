"""Sweeps on their real executors (before, only an in-process Dask cluster was tested, so
nothing was ever pickled): the default ``process`` executor, a Dask cluster that
``run_sweep`` starts itself (worker processes: the case function and the rows cross process
boundaries), and ``cosim sweep`` with ``--dask`` on a scheduler of its own and with local
processes, with the exit code of the worst case.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.status import exit_code
from cosim.studies.sweep import Sweep, run_sweep


def square_case(case: dict, out_dir: Path) -> dict:
    """y = x^2 + c; x < 0 raises (a failing case). Records which process ran it."""
    x = case["x"]
    if x < 0:
        raise ValueError(f"x = {x} must be >= 0")
    (out_dir / "done.txt").write_text(repr(x))
    return {"y": x * x + case["c"], "pid": os.getpid()}


SWEEP = Sweep({"x": [1.0, 2.0, 3.0, -1.0]}, fixed={"c": 0.5})


def _check_rows(res, out: Path) -> set[int]:
    """The rows' values against y = x^2 + c, the failing case recorded, results.csv and the
    case folders written; returns the worker pids."""
    rows = sorted(res.rows, key=lambda r: r["case"])
    assert [r["case"] for r in rows] == [0, 1, 2, 3]
    for r in rows[:3]:
        assert r["status"] == "completed" and r["y"] == r["x"] ** 2 + 0.5, r
        assert (out / f"case{r['case']:04d}" / "done.txt").read_text() == repr(r["x"])
    bad = rows[3]
    assert bad["status"] == "failed" and bad["error"] == "ValueError: x = -1.0 must be >= 0"
    assert res.status == "failed" and exit_code(res.status) == 4
    with (out / "results.csv").open() as f:
        table = sorted(csv.DictReader(f), key=lambda r: int(r["case"]))
    assert [float(r["y"]) for r in table[:3]] == [r["y"] for r in rows[:3]]
    assert json.loads((out / "case0003" / "case.json").read_text())["status"] == "failed"
    return {int(r["pid"]) for r in rows[:3]}


def test_process_executor_is_the_default_and_runs_in_other_processes(tmp_path) -> None:
    res = run_sweep(square_case, SWEEP, tmp_path, workers=2)
    pids = _check_rows(res, tmp_path)
    assert os.getpid() not in pids


def test_self_started_dask_cluster_pickles_the_case_function(tmp_path) -> None:
    """No address: run_sweep starts a LocalCluster of worker processes. This module is not
    importable there (tests/ is not on the workers' path), so the function travels by value
    (cloudpickle), as a study script's would."""
    pytest.importorskip("dask.distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        res = run_sweep(square_case, SWEEP, tmp_path, workers=2, executor="dask")
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    pids = _check_rows(res, tmp_path)
    assert os.getpid() not in pids


def _sweep_file(path: Path, stop_time: float, vel: list) -> Path:
    path.write_text('[sweep]\nmode = "grid"\n[parameters]\n"control.vel" = '
                    f'{vel!r}\n[fixed]\nfidelity = "kinematic"\n'
                    f'"simulation.stop_time" = {stop_time!r}\n')  # fmt: skip
    return path


def test_cli_sweep_on_a_dask_scheduler_exits_with_the_worst_status(tmp_path) -> None:
    """``cosim sweep --dask tcp://...`` against a scheduler with one worker process: two
    kinematic missions stopped at 12 s, both ``incomplete`` (the first capture ends at about
    9 s at 0.4 m/s, the mission at 50-60 s): exit 5, two rows, the sooner capture at the
    higher speed."""
    distributed = pytest.importorskip("dask.distributed")
    sweep = _sweep_file(tmp_path / "short.toml", 12.0, [0.4, 0.8])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        code = main(["sweep", str(sweep), "--dask", cluster.scheduler_address,
                     "--out", str(tmp_path / "out")])  # fmt: skip
    assert code == 5
    with (tmp_path / "out" / "results.csv").open() as f:
        rows = sorted(csv.DictReader(f), key=lambda r: float(r["control.vel"]))
    assert [r["status"] for r in rows] == ["incomplete", "incomplete"]
    slow, fast = (float(r["first_capture_s"]) for r in rows)
    assert fast < slow < 12.0


def test_dask_workers_elsewhere_write_a_relative_out_where_it_was_given(tmp_path,
                                                                         monkeypatch) -> None:
    """Workers started in another folder (as on a cluster, whose workers have their own
    working folder) and ``--out out`` given relative: the cases land in the folder the user
    meant, and the same command again resumes every case."""
    distributed = pytest.importorskip("dask.distributed")
    (tmp_path / "workers").mkdir()
    (tmp_path / "user").mkdir()
    sweep = _sweep_file(tmp_path / "short.toml", 2.0, [0.5, 0.7])
    monkeypatch.chdir(tmp_path / "workers")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        monkeypatch.chdir(tmp_path / "user")
        args = ["sweep", str(sweep), "--dask", cluster.scheduler_address, "--out", "out"]
        assert main(args) == 5  # incomplete: 2 s of the mission
        assert sorted(p.name for p in (tmp_path / "user" / "out").glob("case*")) == [
            "case0000", "case0001"]
        assert not (tmp_path / "workers" / "out").exists()
        rows = sorted((tmp_path / "user" / "out").glob("case*/case.json"))
        stamps = [p.stat().st_mtime_ns for p in rows]
        assert main(args) == 5  # resumed: no case ran again
        assert [p.stat().st_mtime_ns for p in rows] == stamps


def test_cli_sweep_local_processes_exit_codes(tmp_path, capsys) -> None:
    """The default executor from the command line: a full kinematic mission ``completed``
    (exit 0); a study with a case whose override is wrong is bad input (2), named by its
    case and key before any case runs; so is an unreachable scheduler."""
    good = _sweep_file(tmp_path / "good.toml", 60.0, [0.6])
    assert main(["sweep", str(good), "--workers", "1", "--out", str(tmp_path / "a")]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nmode = "zip"\n[parameters]\n"control.vel" = [0.6, 0.6]\n'
                   '"simulation.stop_time" = [1.0, "soon"]\n[fixed]\nfidelity = "kinematic"\n')
    capsys.readouterr()
    assert main(["sweep", str(bad), "--workers", "2", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cosim: error: sweep file bad.toml, case 1: study value "
                          "simulation.stop_time=soon: needs a finite number in s")
    assert "Traceback" not in err and not (tmp_path / "b" / "results.csv").exists()
    assert main(["sweep", str(good), "--dask", "tcp://127.0.0.1:9", "--out",
                 str(tmp_path / "c")]) == 2  # fmt: skip
    assert not (tmp_path / "c" / "results.csv").exists()


def hanging_case(case: dict, out_dir: Path) -> dict:
    """x = 2 hangs (its pid in pid.txt); the others give y = x^2."""
    (out_dir / "pid.txt").write_text(str(os.getpid()))
    if case["x"] == 2.0:
        time.sleep(600.0)
    return {"y": case["x"] ** 2}


@pytest.mark.timeout(120)
def test_case_timeout_on_dask_kills_the_hanging_case_and_the_study_goes_on(tmp_path) -> None:
    """One Dask worker process on 127.0.0.1, case_timeout 4 s: the case that hangs is
    killed (its process is gone) and recorded failed after about 4 s, the cases after it
    run on the same worker; the study again keeps the finished cases and tries the failed
    one once more."""
    distributed = pytest.importorskip("dask.distributed")
    import cloudpickle

    sweep = Sweep({"x": [1.0, 2.0, 3.0]})
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None) as cluster:
            def study():
                return run_sweep(hanging_case, sweep, tmp_path, executor="dask",
                                 dask_address=cluster.scheduler_address, case_timeout=4.0)
            rows = sorted(study().rows, key=lambda r: r["case"])
            stamps = {i: (tmp_path / f"case{i:04d}" / "case.json").stat().st_mtime_ns
                      for i in (0, 2)}
            again = study()
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert [r["status"] for r in rows] == ["completed", "failed", "completed"]
    assert [rows[0]["y"], rows[2]["y"]] == [1.0, 9.0]
    assert rows[1]["error"] == "case_timeout: the case ran longer than 4 s and was stopped"
    assert 4.0 <= rows[1]["wall_s"] < 30.0
    pid = int((tmp_path / "case0001" / "pid.txt").read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert again.resumed == 2 and again.status == "failed"
    assert {i: (tmp_path / f"case{i:04d}" / "case.json").stat().st_mtime_ns
            for i in (0, 2)} == stamps


def no_room_case(case: dict, out_dir: Path) -> dict:
    """A case whose process can write no more (RLIMIT_FSIZE 0, SIGXFSZ ignored: every write
    fails with EFBIG, as on a full disk): its row cannot be written."""
    import resource
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    return {"y": case["x"]}


def test_a_full_disk_in_a_case_process_ends_the_study_without_a_traceback(tmp_path,
                                                                          capfd) -> None:
    """The case's process said so to the study (which ends with the disk's error, exit 4
    on the command line) instead of dying with a traceback and being run again."""
    import errno

    with pytest.raises(OSError) as exc:
        run_sweep(no_room_case, Sweep({"x": [1.0]}), tmp_path, workers=1)
    assert exc.value.errno == errno.EFBIG
    assert "Traceback" not in capfd.readouterr().err
