"""FMUs in worker processes (cosim.fmi.worker): the same results as in this process, and
a segfault, a hang, an abort, an error or a NaN of the FMU ends the run ``failed`` with one
message naming the FMU and what it did, the results so far written, no folders left over."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError
from cosim.fmi import make_fmu
from cosim.fmi.worker import IsolatedFMU
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import simulate
from cosim.system import System

SIGNALS = ["cyl.rodForce", "cyl.pressureCap"]


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def _system(fmu: Path, isolate: bool, mode: int = 0, **kw: float) -> System:
    s = System("iso")
    s.add(make_fmu("cyl", fmu, {"faultMode": mode, "faultTime": 0.1},
                   start={"valveCommand": 0.3, "rodVelocity": 0.0}, isolate=isolate, **kw))
    return s


def _leftovers() -> list[str]:
    return [p.name for p in Path(tempfile.gettempdir()).glob(f"cosim_{os.getpid()}_*")]


def test_isolated_equals_in_process(vendor: Path) -> None:
    opts = MasterOptions(step=0.005)
    a = simulate(_system(vendor, False), opts, stop=0.2, signals=SIGNALS)
    b = simulate(_system(vendor, True), opts, stop=0.2, signals=SIGNALS)
    assert a.status == b.status == "completed"
    for sig in SIGNALS:
        assert np.ptp(a.recorder[sig]) > 0 and np.array_equal(a.recorder[sig], b.recorder[sig])
    assert b.info["components"]["cyl"]["isolated"] is True
    assert not _leftovers()


@pytest.mark.parametrize(("mode", "what"), [
    (1, r"crashed in step at t = 0\.1 s \(SIGSEGV\)"),
    (5, r"crashed in step at t = 0\.1 s \(SIGABRT\)"),
    (2, r"hung: step at t = 0\.1 s did not return within 0\.5 s"),
    (3, r"returned error from doStep at t = 0\.1 s"),
    (4, r"cyl\.rodForce is not finite at t = 0\.11 s"),
])
def test_faults_fail_the_run_with_results(vendor: Path, tmp_path: Path, mode: int,
                                          what: str) -> None:
    res = simulate(_system(vendor, True, mode, timeout=0.5), MasterOptions(step=0.01),
                   stop=0.3, signals=SIGNALS, out_dir=tmp_path, raise_on_failure=False)
    assert res.status == "failed"
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed"
    assert mode == 4 or "cyl: FMU VendorCylinder.fmu" in info["failure"]  # NaN: the master's
    assert len(re.findall(what, info["failure"])) == 1, info["failure"]
    rows = (tmp_path / "signals.csv").read_text().splitlines()
    assert len(rows) >= 10  # the steps up to t = 0.1 s
    assert not _leftovers()


def test_cli_segfault_one_line_no_traceback(vendor: Path, tmp_path: Path) -> None:
    toml = tmp_path / "sys.toml"
    toml.write_text(f"""
[simulation]
stop_time = 0.3
step = 0.01
[components.cyl]
fmu = "{vendor}"
isolate = true
parameters = {{ faultMode = 1, faultTime = 0.1 }}
start = {{ valveCommand = 0.3 }}
[recorder]
signals = {json.dumps(SIGNALS)}
""")
    r = subprocess.run([sys.executable, "-m", "cosim", "simulate", str(toml), "--out",
                        str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 4, r.stderr
    assert "Traceback" not in r.stderr and "SIGSEGV" in r.stderr
    assert (tmp_path / "run" / "signals.csv").is_file()


def test_bad_worker_options(vendor: Path) -> None:
    with pytest.raises(ModelError, match="timeout needs isolate = true"):
        make_fmu("cyl", vendor, timeout=5.0, isolate=False)
    with pytest.raises(ModelError, match="timeout must be > 0"):
        IsolatedFMU("cyl", vendor, timeout=0.0)


def test_folders_of_killed_runs_removed(vendor: Path) -> None:
    """A run killed with SIGKILL leaves its unpacked FMU; the next run removes it."""
    import cosim.fmi.files as files

    code = ("import sys, os, signal; sys.path.insert(0, 'src')\n"
            "from cosim.fmi.fmu import FMUComponent\n"
            f"c = FMUComponent('cyl', {str(vendor)!r}); c.setup(0.0)\n"
            "print(os.getpid(), flush=True); os.kill(os.getpid(), signal.SIGKILL)\n")
    dead = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert dead.returncode == -9
    left = list(Path(tempfile.gettempdir()).glob(f"cosim_{int(dead.stdout)}_cyl_*"))
    assert left
    files._STALE_CHECKED = False
    removed = files.remove_stale_folders()
    assert set(left) <= set(removed) and not any(p.exists() for p in left)


def test_interrupt_while_waiting_ends_the_worker(vendor: Path) -> None:
    """Ctrl-C (KeyboardInterrupt) in a call that hangs: the worker is killed, its folder
    removed, and the component can be set up again. Python's own Ctrl-C handler is set for
    the test: a process started in the background by a non-interactive shell (a CI job)
    inherits SIGINT ignored, and Python then leaves it so."""
    import signal
    import threading

    main = threading.main_thread().ident
    assert main is not None

    def ctrl_c() -> None:  # to the main thread, as a terminal's Ctrl-C reaches it: sent to
        # the process, any thread left by earlier tests (Dask, progress bars) may take it
        # and the main thread's wait is not interrupted
        signal.pthread_kill(main, signal.SIGINT)

    c = make_fmu("cyl", vendor, {"faultMode": 2, "faultTime": 0.0}, isolate=True, timeout=10.0)
    c.setup(0.0)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, ctrl_c)
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            c.do_step(0.0, 0.01)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, before)
    assert c._proc is None and not _leftovers()
    c.parameters["faultMode"] = 0
    c.setup(0.0)
    assert c.do_step(0.0, 0.01)
    c.terminate()
