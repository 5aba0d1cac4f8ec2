"""An FMU that discards a step or returns an error part-way through a run, through the FMU
adapter. The HydraulicCylinder FMU (FMI 2.0 and 3.0)
is driven by a source whose velocity jumps at 0.05 s:

- to 1e200 m/s: the chambers' pressures overflow inside the step, the FMU's integrator
  gives up and ``fmi2DoStep`` / ``fmi3DoStep`` returns *discard* (state kept at the step's
  start);
- to 1e308 m/s through a connection of scale 10: the value set is infinite and
  ``fmi2SetReal`` / ``fmi3SetFloat64`` return *error*.

README: a component failing part-way ends the run ``failed`` (exit 4), and what was
computed is written.
"""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest
from clock_source import ClockSource

from cosim.cli import main
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.system import System

T_JUMP = 0.05


class Jump(ClockSource):
    """Output ``v`` (m/s): 0 before ``t_jump``, ``value`` from then on (end-of-step value)."""

    def __init__(self, name: str = "src", t_jump: float = T_JUMP, value: float = 1e200) -> None:
        super().__init__(name, "v", "m/s")
        self.parameters = {"t_jump": float(t_jump), "value": float(value)}

    def value(self, t: float) -> float:
        p = self.parameters
        return p["value"] if t >= p["t_jump"] - 1e-12 else 0.0


def _system(version: str, value: float, scale: float = 1.0) -> System:
    s = System("jump")
    s.add(Jump(value=value))
    s.add(FMUComponent("cyl", fmu_path("HydraulicCylinder", version)))
    c = s.connect("src.v -> cyl.s_dot")
    s.connections[s.connections.index(c)] = dataclasses.replace(c, scale=scale)
    return s


def _run(system: System, options: MasterOptions, out=None):
    with warnings.catch_warnings():  # the overflow the test provokes
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(system, options, 0.2, out_dir=out, raise_on_failure=False)


@pytest.mark.parametrize("version", ("2.0", "3.0"))
def test_discard_mid_run_fails_the_run_and_keeps_what_was_computed(version, tmp_path) -> None:
    res = _run(_system(version, 1e200), MasterOptions(step=0.01), tmp_path)
    assert res.status == "failed"
    assert "cyl" in res.failure and "discard" in res.failure, res.failure
    # the step from 0.04 s (the source's value at its end is the jump) is the one refused
    t = res.recorder.time
    assert t[-1] == pytest.approx(T_JUMP - 0.01)
    assert np.all(np.isfinite(res.recorder["cyl.p_A"]))  # the state was kept, not garbage
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["status"] == "failed" and "discard" in run["failure"]
    rows = (tmp_path / "signals.csv").read_text().splitlines()[1:]
    assert len(rows) == t.size and float(rows[-1].split(",")[0]) == pytest.approx(t[-1])


def test_discard_is_retried_with_smaller_steps_then_fails_at_the_minimum() -> None:
    """Adaptive: each discard rolls back and halves (or shrinks) the step; this one is
    refused at every size, so the run ends at the minimum step, just before the jump."""
    opts = MasterOptions(step=0.01, adaptive=True, step_min=1e-6, step_max=0.01)
    res = _run(_system("2.0", 1e200), opts)
    assert res.status == "failed" and "discard" in res.failure, res.failure
    assert "minimum step" in res.failure
    stats = res.stats.as_dict(0.0)
    assert stats["rejected_steps"] >= 10  # 0.01 s down to 1e-6 s: at least log2(1e4) = 13
    assert res.recorder.time[-1] == pytest.approx(T_JUMP, abs=1e-5)
    assert res.recorder.time[-1] < T_JUMP


@pytest.mark.parametrize("version", ("2.0", "3.0"))
def test_error_mid_run_names_the_fmu_the_call_and_the_signal(version, tmp_path) -> None:
    res = _run(_system(version, 1e308, scale=10.0), MasterOptions(step=0.01), tmp_path)
    assert res.status == "failed"
    assert "error from set inputs (non-finite s_dot) at t = 0.04 s" in res.failure, res.failure
    assert res.recorder.time[-1] == pytest.approx(T_JUMP - 0.01)
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "failed"


def test_cli_simulate_exits_4_on_a_discard(tmp_path) -> None:
    system = tmp_path / "jump.toml"
    system.write_text(
        'connections = ["src.v -> cyl.s_dot"]\n'
        '[simulation]\nstop_time = 0.2\nstep = 0.01\n'
        '[components.src]\ntype = "test_fmu_failures_midrun:Jump"\n'
        '[components.cyl]\nfmu = "HydraulicCylinder"\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        code = main(["simulate", str(system), "--out", str(tmp_path / "run")])
    assert code == 4
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["status"] == "failed" and "discard" in run["failure"]
    rows = (tmp_path / "run" / "signals.csv").read_text().splitlines()[1:]
    assert float(rows[-1].split(",")[0]) == pytest.approx(T_JUMP - 0.01)  # up to the failure
