"""The mission's first capture at full fidelity: Exudyn boom + hydraulic FMUs + controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.mission import run_mission
from cosim.sensing.stand import load_stand

CAPTURE = {"simulation.stop_time": 8.0}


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


def test_coupling_energy_and_pressures(capture) -> None:
    """The Gauss-Seidel power bonds neither create nor destroy noticeable energy, and the
    chamber pressures stay inside tank .. relief."""
    energy = capture.result.energy
    total = sum(abs(e["hydraulics_work_J"]) for e in energy)
    assert total > 1e3  # the boom did real work (J)
    for e in energy:
        assert abs(e["residual_J"]) < 0.01 * total, e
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
    number (the head hangs and swings: the two differ by more than a millimetre)."""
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
    assert abs(cap["axis_error_m"] - cap["encoder_error_m"]) > 1e-3
    assert cap["encoder_error_m"] == capture.supervisor.capture_errors[0]
    # the head is above the ground all along
    assert head[:, 2].min() > tree.ground_z
    assert info["status"] in ("incomplete", "completed")
