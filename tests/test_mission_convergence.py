"""The full-fidelity mission at the default macro step (10 ms, the boom's solver steps 5 ms)
against a 1 ms run, over the first capture and the start of felling (9.2 s; the
capture ends at about 8.9 s by the head servo): the coupling and
the boom's solver steps are converged. The whole 60 s mission at 5 and 10 ms is
benchmarks/bench_mission_convergence.py (head 0.37 mm, events exact, net work within 1.2 %).

Achieved here over 8 s: see each test. With the boom's forces held as a staircase over each
macro step (before the ramp), the jib's work was about 5 % off at 5 ms over the first
capture: the 1 % bound below catches that; 0.5 mm for the head is 10x tighter than the target of
the coupling, 5 mm.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.mission import run_mission

# its module fixtures (reference runs) take tens of seconds on a loaded machine
pytestmark = pytest.mark.timeout(300)

STOP = 9.2  # s


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The 1 ms run, the default (10 ms, solver steps 5 ms) and 10 ms with 2.5 ms solver
    steps."""
    cases = {"1 ms": (1e-3, None), "default": (None, None), "2.5 ms solver": (None, 2.5e-3)}
    out = {}
    for name, (h, solver_step) in cases.items():
        folder = tmp_path_factory.mktemp(name.replace(" ", "_"))
        overrides = {"simulation.stop_time": STOP}
        if solver_step is not None:
            overrides["simulation.solver_step"] = solver_step
        out[name] = run_mission(out_dir=folder, macro_step=h, plots=False, on_unstable="warn",
                                refine=False,
                                overrides=overrides)
    return out


def test_default_step_is_10ms(runs) -> None:
    info = runs["default"].result.info
    assert info["options"]["step"] == 1e-2 and info["options"]["coupling"] == "consistent"
    assert info["config"]["simulation"]["solver_step"] == 5e-3


def test_head_and_events_converged(runs) -> None:
    fine, coarse = runs["1 ms"], runs["default"]
    a, b = fine.result.recorder, coarse.result.recorder
    n = min(a.time.size, b.time.size)
    assert np.allclose(a.time[:n], b.time[:n])
    head = np.sqrt(sum((a[f"boom.head_{c}"][:n] - b[f"boom.head_{c}"][:n]) ** 2 for c in "xyz"))
    assert head.max() < 5e-4, head.max()
    events_fine = [(e.kind, e.message.split(":")[0]) for e in fine.supervisor.events]
    events_coarse = [(e.kind, e.message.split(":")[0]) for e in coarse.supervisor.events]
    assert events_fine == events_coarse and len(events_fine) >= 3
    shift = max(abs(e.t - f.t) for e, f in zip(fine.supervisor.events,
                                                coarse.supervisor.events, strict=True))
    assert shift <= 0.05


def test_net_work_per_cylinder_converged(runs) -> None:
    """Net work per cylinder within 1 % of the 1 ms run where the cylinder moves (|W| above
    1 % of the gross work of all cylinders); within 1 % of that gross work where it does not
    (the held pitch)."""
    fine = {e["bond"]: e["hydraulics_work_J"] for e in runs["1 ms"].result.energy}
    coarse = {e["bond"]: e["hydraulics_work_J"] for e in runs["default"].result.energy}
    gross = sum(abs(w) for w in fine.values())
    assert gross > 1000.0  # the first capture moves main, jib and extension
    for bond, w in fine.items():
        bound = 0.01 * (abs(w) if abs(w) > 0.01 * gross else gross)
        assert abs(coarse[bond] - w) < bound, (bond, coarse[bond], w)


def _spread(run, signal: str, after: float = 1.5) -> float:
    """Standard deviation of ``signal`` on the recorder's 20 ms rows after ``after`` (s): the
    rows sample the 28 Hz stick-slip at phases spread over its period, so this measures its
    amplitude at any macro step (the motion's share is the same in every run)."""
    rec = run.result.recorder
    return float(np.std(rec[signal][rec.time > after]))


def test_10ms_follows_the_extension_stick_slip(runs) -> None:
    """From 1.5 s the extension creeps in stick-slip at 28 Hz (Stribeck friction; the 1 ms
    run has it too). At 10 ms the boom follows each cylinder's friction at its solver steps
    (force laws): no watchdog trip, the head within 0.5 mm (0.27 mm achieved), and the
    spread of the extension's and the held pitch cylinder's rates within 20 % of the 1 ms
    run's with 2.5 ms solver steps (3 % and 2 % achieved), with the default's 5 ms ones
    extension within 20 % (3 %) and pitch within 60 % (13 %). With the extension's valve
    on force feedback (which fed its oil column, test_the_extension_valve_does_not_feed_its_
    oil_column) the friction frozen over each macro step turned the stick-slip into chatter
    that spread to the pitch cylinder (2.5-2.9x its spread by 8 s; tests/test_refinement.py
    keeps that case); without it the frozen friction stays within 1.23x (2.5 ms solver
    steps) and 0.79x (5 ms), the head within 0.27 mm."""
    fine = runs["1 ms"]
    a = fine.result.recorder
    bounds = {"default": {"boom.s_dot_ext": 0.2, "boom.s_dot_pitch": 0.6},
              "2.5 ms solver": {"boom.s_dot_ext": 0.2, "boom.s_dot_pitch": 0.2}}
    for name, rel in bounds.items():
        coarse = runs[name]
        assert coarse.result.info["watchdog"]["trips"] == [], name
        b = coarse.result.recorder
        n = min(a.time.size, b.time.size)
        head = np.sqrt(sum((a[f"boom.head_{c}"][:n] - b[f"boom.head_{c}"][:n]) ** 2
                           for c in "xyz"))  # fmt: skip
        assert head.max() < 5e-4, (name, head.max())
        for signal, r in rel.items():
            ref = _spread(fine, signal)
            assert _spread(coarse, signal) == pytest.approx(ref, rel=r), (name, signal)


def _ring(run, signal: str, after: float = 1.5) -> float:
    """RMS (unit of ``signal``) of ``signal`` about its 0.1 s centred moving mean after
    ``after`` (s), on the recorder's rows: the extension's 29 Hz oil-column ring."""
    rec = run.result.recorder
    t, x = rec.time, rec[signal]
    n = max(1, round(0.1 / float(np.median(np.diff(t)))))
    mean = np.convolve(x, np.ones(n) / n, mode="same")
    keep = (t > after) & (np.arange(t.size) >= n) & (np.arange(t.size) < t.size - n)
    return float(np.sqrt(np.mean((x - mean)[keep] ** 2)))


def test_the_extension_valve_does_not_feed_its_oil_column(runs) -> None:
    """The telescope's oil column rings at 29 Hz (k_h 8.7e6 N/m on about 270 kg). The 100 Hz
    valve loop with its 35 Hz spool lags about 130 degrees there (half a control period,
    52 degrees; the spool, 78), so a force feedback on the extension's valve feeds that mode
    instead of damping it; the mission's extension takes none
    (``[control.actuators.ext] force_feedback = false``). Its valve command then carries
    only the PID's share of the ring: 0.00074 / 0.00073 at 1 / 10 ms (over 1.5-8.5 s, about
    a 0.1 s mean), where the force feedback put 0.0021 / 0.0025 into it; the extension's
    rate rang at 7.6 / 9.1 mm/s then, 2.6 / 1.8 mm/s now. With the servo off the ring grew
    at 10 ms until the watchdog stopped the mission at 47 s; an operator's script at 18 s."""
    for name in ("1 ms", "default"):
        assert _ring(runs[name], "ctrl.u_ext") < 1.5e-3, name
