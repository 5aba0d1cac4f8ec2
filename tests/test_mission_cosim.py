"""The mission's first capture at full fidelity: Exudyn boom + hydraulic FMUs + controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.mission import run_mission
from cosim.sensing.stand import load_stand

#: the first capture ends at about 9-10 s (the head servo's final approach, the swing
#: damped after the shaped arrival) and the tests judge the hold 2 s after it
CAPTURE = {"simulation.stop_time": 12.0}
pytestmark = pytest.mark.timeout(300)  # two full-fidelity runs of 12 s


@pytest.fixture(scope="module", params=[0.002, 0.005], ids=["H=2ms", "H=5ms"])
def capture(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp(f"cosim{request.param}")
    return run_mission(out_dir=out, fidelity="cosim", plots=False,
                       overrides={**CAPTURE, "simulation.step": request.param})


def test_capture_reaches_trunk_and_settles(capture) -> None:
    """The measured tip ends above the true trunk (from the stand file) and holds still."""
    sup, rec, kin = capture.supervisor, capture.result.recorder, capture.kin
    assert len(sup.capture_errors) == 1, [e.message for e in sup.events]
    c = sup.control
    tree = load_stand("stand.toml").by_name("aspen1")
    target = tree.point_at_height(c["grip_height"]) + [0, 0, c["hang_length"]]
    t = rec.time
    t_cap = next(e.t for e in sup.events if e.message.startswith("captured"))
    k = int(np.searchsorted(t, t_cap + 2.0))
    q_hold = np.array([rec[f"boom.q{i}"][k] for i in range(1, 6)])
    assert np.linalg.norm(kin.forward(q_hold)[:3, 3] - target) < c["settle_tol"]
    # while the head is held for felling, the boom is calm: theta3 within 1 mrad
    hold = (t > t_cap + 1.0) & (t < t_cap + 3.0)  # the fell phase lasts 3.2 s
    assert hold.sum() > 10 and np.ptp(rec["boom.q3"][hold]) < 1e-3


def test_tracking_within_half_a_degree(capture) -> None:
    """Joints against the controller's desired joints over the capture: achieved at both
    steps, max / median, slew 0.36 / 0.16 deg, main 0.095 / 0.040, jib 0.14 / 0.065; bounded
    at half a degree (the paper's tracking class) for the max and 0.2 deg for the median."""
    rec = capture.result.recorder
    for i in (2, 3, 4):
        err = np.abs(rec[f"boom.q{i}"] - rec[f"ctrl.q_des{i}"])
        assert err.max() < np.deg2rad(0.5), f"q{i}"
        assert np.median(err) < np.deg2rad(0.2), f"q{i}"


def test_coupling_energy_and_pressures(capture, request: pytest.FixtureRequest) -> None:
    """Every power bond agrees with itself on the work of every macro step, and the chamber
    pressures stay inside tank .. relief (fully open at 1.05 p_relief = 27.3 MPa: 1.06).

    ``residual_abs_J`` of a bond is the sum over macro steps of |w_mech - w_hyd| (what the
    net residual cancels over out-and-back moves). Achieved at 2 / 5 ms over this
    capture (J of per-step error; work): pitch (held) 0.015 / 0.039 (0.3-0.6 J), slew
    0.030 / 0.17 (64 J), main 0.018 / 0.094 (4.6 kJ), jib 0.069 / 0.43 (5.3 kJ), ext
    0.30 / 0.65 (563 J). Bounds:

    - every bond: 3e-3 (H / 5 ms) of its work + 0.1 J: 1.7-2.7x the achieved for slew,
      ext and pitch (0.1 J, 2.6x the held pitch's error, whose work is too small to scale
      with); the error falls at least linearly with H (ext, the slowest: 2.2x for 2.5x);
    - bonds above 1 kJ: 2.5e-4 (H / 5 ms)^2 of their work: their errors are second order
      in H (5.1x and 6.2x for 2.5x), 3.1x the jib's at both steps.

    The earlier "predicted" coupling had 85-390 % of the pitch bond's work and 5.8-10.6 % of
    all work; today it trips the watchdog on the pitch cylinder's pressure at 4.4 s."""
    h = request.node.callspec.params["capture"]  # the macro step (s)
    energy = {e["bond"]: e for e in capture.result.energy}
    assert set(energy) == {f"boom.{a}" for a in ("pitch", "slew", "main", "jib", "ext")}
    assert sum(abs(energy[f"boom.{a}"]["hydraulics_work_J"]) > 1e3 for a in ("main", "jib")) == 2
    for name, e in energy.items():
        work = max(abs(e["hydraulics_work_J"]), abs(e["mechanics_work_J"]))
        assert e["residual_abs_J"] <= 3e-3 * (h / 5e-3) * work + 0.1, (name, e)
        assert abs(e["residual_J"]) <= e["residual_abs_J"] + 1e-12, (name, e)
        if work > 1e3:
            assert e["residual_abs_J"] <= 2.5e-4 * (h / 5e-3) ** 2 * work, (name, e)
    rec = capture.result.recorder
    for a in ("pitch", "main", "jib", "ext"):
        for p in ("p_A", "p_B"):
            v = rec[f"cyl_{a}.{p}"]
            assert v.min() > 0.0 and v.max() < 26.0e6 * 1.06, (a, p)


def test_run_folder(capture) -> None:
    folder = Path(capture.folder)
    assert (folder / "signals.csv").is_file() and (folder / "run.json").is_file()


def test_capture_judged_on_the_real_head(capture) -> None:
    """run.json's capture record gives the real (Exudyn) head's distance from the real trunk
    axis beside the encoder-based tip error; recomputed here from the recorded head and the
    stand file: they agree, the grip is within grip_tol, and the truth is not the encoders'
    number (the head hangs and swings off the encoders' tip by more than a centimetre on
    the way)."""
    import json

    info = json.loads((Path(capture.folder) / "run.json").read_text())
    (cap,) = info["mission"]["captures"]
    assert cap["tree"] == "aspen1"
    tree = load_stand("stand.toml").by_name("aspen1")
    rec = capture.result.recorder
    t = rec.time
    head = np.column_stack([rec[f"boom.head_{c}"] for c in "xyz"])
    k = int(np.searchsorted(t, cap["t_s"]))
    axis = tree.point_at_height(head[k, 2])
    d = float(np.hypot(*(head[k, :2] - axis[:2])))
    assert abs(d - cap["axis_error_m"]) < 2e-3
    assert 0.0 < cap["axis_error_m"] <= cap["axis_error_hold_max_m"] < cap["grip_tol_m"]
    # the truth is not the encoders': on the way the real head swings centimetres off the
    # encoders' tip (3.5 cm achieved), at capture the two are 0.2-3 mm apart
    q = np.column_stack([rec[f"boom.q{i}"] for i in range(1, 6)])
    way = t <= cap["t_s"]
    tips = np.array([capture.kin.forward(qk)[:2, 3] for qk in q[way]])
    assert np.hypot(*(head[way, :2] - tips).T).max() > 0.01
    assert cap["encoder_error_m"] == capture.supervisor.capture_errors[0]
    # the head is above the ground all along
    assert head[:, 2].min() > tree.ground_z
    assert info["status"] in ("incomplete", "completed")


def test_ctrl_c_inside_the_boom_solver_ends_interrupted(tmp_path: Path) -> None:
    """A KeyboardInterrupt raised inside Exudyn's pre-step hook (where Ctrl-C lands in much
    of a run) is not a failed step: the run ends ``interrupted`` with its results written,
    not ``unstable``."""
    import json

    def ctrl_c_at(system, sup):
        def hook(t: float) -> None:
            if t > 0.3:
                raise KeyboardInterrupt
        system.components["boom"].model.pre_step_hooks.append(hook)

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_mission(out_dir=out, overrides={"simulation.stop_time": 2.0}, observe=ctrl_c_at)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted", info["failure"]
    assert 0.25 <= info["t_end_s"] <= 0.31
    assert (out / "events.json").is_file()
