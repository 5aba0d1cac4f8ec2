"""The full-fidelity mission at the default macro step (5 ms) and at 10 ms against a 1 ms run,
over the first capture and the start of felling (8 s): the coupling and the boom's solver
steps are converged (issue 8). The whole 60 s mission at 2, 5 and 10 ms is
benchmarks/bench_mission_convergence.py.

Achieved (this machine): head 0.045 mm apart, event times identical, net cylinder work
within 0.02 % for the moving cylinders (the held pitch cylinder: 0.3 J of 0.5 J). With the
boom's forces held as a staircase over each macro step (before the ramp), the jib's work was
about 5 % off at 5 ms over the first capture: the 1 % bound below catches that; 0.5 mm for the
head is 10x what is achieved and 10x tighter than issue 8's 5 mm.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.mission import run_mission

STOP = 8.0  # s


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for h, laws in ((1e-3, True), (5e-3, True), (1e-2, True), (1e-2, False)):
        folder = tmp_path_factory.mktemp(f"h{h:g}{laws}")
        run = run_mission(out_dir=folder, macro_step=h, plots=False, on_unstable="warn",
                          overrides={"simulation.stop_time": STOP,
                                     "simulation.force_laws": laws})  # fmt: skip
        out[h if laws else (h, "no force laws")] = run
    return out


def test_default_step_is_5ms(runs) -> None:
    assert runs[5e-3].result.info["options"]["step"] == 5e-3
    assert runs[5e-3].result.info["options"]["coupling"] == "consistent"


def test_head_and_events_converged(runs) -> None:
    fine, coarse = runs[1e-3], runs[5e-3]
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
    fine = {e["bond"]: e["hydraulics_work_J"] for e in runs[1e-3].result.energy}
    coarse = {e["bond"]: e["hydraulics_work_J"] for e in runs[5e-3].result.energy}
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
    run has it too). At 10 ms the boom follows each cylinder's friction at its 2.5 ms solver
    steps (force laws): no watchdog trip, the head within 0.5 mm (0.1 mm achieved), the
    spread of the extension's and the pitch cylinder's rates within 20 % of the 1 ms run's
    (7 % and 10 % achieved). Friction frozen over each macro step (force laws off), the
    stick-slip turns into chatter that spreads to the held pitch cylinder (its spread 2.5x
    the 1 ms run's by 8 s, 4.2x over the 60 s mission; the onset moves with small changes
    of the run): the bound of 1.5x catches that."""
    fine, coarse, frozen = runs[1e-3], runs[1e-2], runs[(1e-2, "no force laws")]
    assert coarse.result.info["watchdog"]["trips"] == []
    a, b = fine.result.recorder, coarse.result.recorder
    n = min(a.time.size, b.time.size)
    head = np.sqrt(sum((a[f"boom.head_{c}"][:n] - b[f"boom.head_{c}"][:n]) ** 2 for c in "xyz"))
    assert head.max() < 5e-4, head.max()
    for signal in ("boom.s_dot_ext", "boom.s_dot_pitch"):
        ref = _spread(fine, signal)
        assert _spread(coarse, signal) == pytest.approx(ref, rel=0.2), signal
    assert _spread(frozen, "boom.s_dot_pitch") > 1.5 * _spread(fine, "boom.s_dot_pitch")
