"""FMI 1.0 through the adapter: a hand-written FMI 1.0 Model Exchange FMU
(tests/data/decay_fmi1: x' = -k x, a state event where x falls through x_th, a time event
every 0.25 s) stepped by CVODE against its exact solution, in process, in a worker and
through the master."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.fmi import make_fmu
from cosim.fmi.fmu import FMUComponent
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import simulate
from cosim.system import System

K = 2.0  # 1/s


@pytest.fixture(scope="module")
def decay(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("Decay", tmp_path_factory.mktemp("fmi1"), "decay_fmi1")


def _run(c: FMUComponent, h: float = 0.1, n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    c.setup(0.0)
    t, rows = np.arange(1, n + 1) * h, []
    try:
        for k in range(n):
            assert c.do_step(k * h, h)
            rows.append(c.get_outputs().copy())
    finally:
        c.terminate()
    return t, np.array(rows)


def test_fmi1_model_exchange_events_and_exact_solution(decay: Path) -> None:
    c = FMUComponent("d", decay, {"k": K})
    assert (c.major, c.interface) == (1, "model-exchange")
    assert [p.name for p in c.outputs] == ["x", "crossings", "ticks"]
    t, y = _run(c)
    assert np.max(np.abs(y[:, 0] - np.exp(-K * t))) < 1e-5
    assert np.array_equal(y[:, 1], (t > np.log(2.0) / K).astype(float))  # the state event
    assert np.array_equal(y[:, 2], np.floor(t / 0.25 + 1e-9))  # time events, 0.5 s on a step
    counts = c.metadata()["integrator"]
    assert counts["state_events"] == 1 and counts["time_events"] == 2  # 0.25 s, 0.75 s


def test_fmi1_tolerance_is_cvodes(decay: Path) -> None:
    errs = [np.max(np.abs(y[:, 0] - np.exp(-K * t))) for t, y in
            (_run(FMUComponent("d", decay, {"k": K}, tolerance=tol)) for tol in (1e-4, 1e-9))]
    assert errs[1] < 1e-4 * errs[0] and errs[1] < 1e-7


def test_fmi1_in_a_worker_and_through_the_master(decay: Path) -> None:
    _, in_process = _run(FMUComponent("d", decay, {"k": K}))
    _, worker = _run(make_fmu("d", decay, {"k": K}, isolate=True))
    assert np.array_equal(in_process, worker)
    s = System("decay")
    s.add(FMUComponent("d", decay, {"k": K}))
    res = simulate(s, MasterOptions(step=0.1), 1.0)
    assert res.status == "completed"
    assert res.recorder["d.x"][-1] == pytest.approx(in_process[-1, 0], rel=1e-12)
    assert res.recorder["d.ticks"][-1] == 4.0


def test_fmi1_co_simulation(tmp_path: Path) -> None:
    """An FMI 1.0 co-simulation FMU (tests/data/decay_fmi1_cs, exact over each step): its
    capabilities read from Implementation/CoSimulation_StandAlone; steps of any size."""
    c = FMUComponent("d", build_test_fmu("DecayCS", tmp_path, "decay_fmi1_cs"), {"k": K})
    assert (c.major, c.interface) == (1, "co-simulation")
    assert c.can_vary_step and not c.can_get_set_state and not c.can_interpolate_inputs
    c.setup(0.0)
    try:
        t = 0.0
        for h in (0.1, 0.05, 0.3):
            assert c.do_step(t, h)
            t += h
        assert c.get_outputs()[0] == pytest.approx(np.exp(-K * t), rel=1e-12)
    finally:
        c.terminate()
