"""The kinematic fidelity's compiled periods against the Python path they replace: the
planner's and the path follower's periods (:mod:`cosim.kinematics.step_kernel`) against
the resolver's Python path, the controller's inner loop (:mod:`cosim.control.inner_loop`)
against the kinematics' cylinder transforms, rate limit and the PIDs' step, the kinematic
plant's step (:mod:`cosim.mission.plant_kernel`) against its formulas on the kinematics'
inverse and forward transforms, the servo's head estimate at a scan's time against a
search of its whole history, and the full-fidelity additions (the swing damping's rates,
the valves' force feedback) against the Python they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.control.controller import ActuatorModel, BoomController
from cosim.control.paths import ArcPath, StraightPath
from cosim.control.pid import DiscretePID
from cosim.control.planner import CapturePlanner, LimitError, PathFollower, RateResolver
from cosim.control.servo import HeadServo
from cosim.control.supervisor import MissionSupervisor
from cosim.kinematics import BoomKinematics
from cosim.mission.plant import KinematicBoom
from cosim.sensing.stand import Stand

Q0 = np.array([0.0, 0.1, 0.35, -0.6, 0.4])


@pytest.fixture(scope="module")
def kin() -> BoomKinematics:
    return BoomKinematics.from_toml("harvester.toml")


class PythonResolver(RateResolver):
    """The resolver with its kernels off: every period by the Python path."""

    compiled = False


def _pair(kin: BoomKinematics, cls: type) -> tuple:
    return tuple(cls(resolver, vel=0.6, acc=0.5, tol=0.005, dt=0.01)
                 for resolver in (RateResolver(kin), PythonResolver(kin)))


def test_capture_and_path_periods_equal_the_python_path(kin: BoomKinematics) -> None:
    """A capture's approach to a target 1.5 m off (ramp up, cruise, ramp down, arrival) and
    a straight line then an arc: each period's joints and rates within 1e-12 of the Python
    path's (rad, m; rad/s, m/s), arrival and the path's end at the same period."""
    compiled, python = _pair(kin, CapturePlanner)
    target = kin.tip(Q0) + [0.9, -1.0, 0.6]
    for planner in (compiled, python):
        planner.begin(Q0)
    for _ in range(800):
        (qa, va, da), (qb, vb, db) = compiled.step(target), python.step(target)
        assert np.abs(qa - qb).max() < 1e-12 and np.abs(va - vb).max() < 1e-12
        assert da == db and compiled.speed == pytest.approx(python.speed, abs=1e-12)
        if da:
            break
    assert da and np.linalg.norm(kin.tip(qa) - target) < 0.005
    compiled, python = _pair(kin, PathFollower)
    tip = kin.tip(Q0)
    line = StraightPath(tip, tip + [-0.8, 1.2, 0.3], 0.6, 0.5)
    arc = ArcPath(kin.frames(Q0)[1][:3, 3], line.end, -0.7, 0.2, 0.6, 0.5)
    for path in (line, arc):
        for follower in (compiled, python):
            follower.begin_path(follower.q_des if path is arc else Q0, path)
        steps = 0
        while True:
            (qa, va, da), (qb, vb, db) = compiled.step_path(), python.step_path()
            assert np.abs(qa - qb).max() < 1e-12 and np.abs(va - vb).max() < 1e-12
            assert da == db
            steps += 1
            if da:
                break
        assert steps == pytest.approx(path.duration / 0.01, abs=3)


def test_a_period_past_a_limit_raises_as_the_python_path(kin: BoomKinematics) -> None:
    """A target beyond the extension's stroke: the compiled period stops at the same period
    with the Python path's error naming the joint."""
    compiled, python = _pair(kin, CapturePlanner)
    target = kin.tip(Q0) + [8.0, 0.0, 0.0]
    errors = []
    for planner in (compiled, python):
        planner.begin(Q0)
        with pytest.raises(LimitError) as err:
            for _ in range(3000):
                planner.step(target)
        errors.append((str(err.value), planner.q_des.tolist()))
    assert errors[0] == errors[1] and "would leave its range" in errors[0][0]


def _controller(kin: BoomKinematics) -> BoomController:
    sup = MissionSupervisor(kin, Stand([]), [], {"dt": 0.01})
    actuators = {a: ActuatorModel(k, w) for a, k, w in zip(
        ("pitch", "slew", "main", "jib", "ext"), (0.1, 0.4, 0.12, 0.15, 0.3),
        (60.0, 25.0, 40.0, 45.0, 50.0), strict=True)}
    return BoomController("ctrl", sup, actuators, Q0)


def test_inner_loop_equals_the_python_inner_loop(kin: BoomKinematics) -> None:
    """Random measured and desired joints over 100 periods: the commands and the PIDs'
    state within 1e-12 of the cylinder transforms, the rate limit near the measured joints
    and :meth:`DiscretePID.step` in Python."""
    from cosim.control.inner_loop import inner_loop

    ctrl = _controller(kin)
    ref = DiscretePID(ctrl.gains, feedforward=1.0 / ctrl._K_v)
    gen = np.random.default_rng(11)
    lo, hi = kin.joint_limits.T
    lim, h = kin.joint_rate_limits, 0.01
    for k in range(100):
        q = gen.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
        q_des = q + gen.normal(0, 0.01, 5)
        qdot = gen.normal(0, 0.1, 5)
        out, u_max = np.empty(12), np.empty(5)
        assert inner_loop(q, q_des, qdot, h, *ctrl._loop, ctrl.pid.gains_array,
                          ctrl.pid.state_array, ctrl.pid.started, np.empty((8, 5)), u_max, out)
        ctrl.pid.started = True
        c_des, dcdq_des = kin.cylinder_state(q_des)
        bound = np.minimum(1.0, kin.min_cylinder_rates(q, lim * (h + ctrl._lag)) * lim
                           / ctrl._K_v)
        u = ref.step(c_des - kin.cylinder_state(q)[0], h, rate_ref=dcdq_des * qdot,
                     u_max=bound)
        assert np.abs(out[:5] - u).max() < 1e-12 and np.abs(u_max - bound).max() < 1e-12
        assert np.array_equal(out[5:10], q_des)
        assert np.abs(ctrl.pid.state_array - ref.state_array).max() < 1e-12, k
    q_bad = Q0.copy()
    q_bad[2] = hi[2] + 0.1
    assert not inner_loop(Q0, q_bad, np.zeros(5), h, *ctrl._loop, ctrl.pid.gains_array,
                          ctrl.pid.state_array, True, np.empty((8, 5)), u_max, out)


def test_kinematic_plant_step_equals_its_formulas(kin: BoomKinematics) -> None:
    """200 steps of random valve commands, some driving actuators onto their end stops: the
    cylinder variables by the spool's exact integral and the stops, the joints by
    ``to_joints``, the head under the tool of ``forward`` at the joints in range, within
    1e-12 (m, rad)."""
    K_v = np.array([0.5, 1.0, 0.5, 0.5, 0.5])  # (fast: onto the end stops and back)
    q_lo, q_hi = kin.joint_limits.T
    q0 = q_lo + 0.95 * (q_hi - q_lo)
    boom = KinematicBoom("boom", kin, q0, K_v, tau_v=0.03, hang_length=1.25)
    c, x_v = kin.to_cylinders(q0), np.zeros(5)
    lo, hi = kin.cylinder_limits.T
    gen = np.random.default_rng(2)
    stops = 0
    for k in range(200):
        u = np.clip(gen.normal(0.0, 0.8, 5) + (1.0 if k % 50 < 25 else -1.0), -1, 1)
        boom.set_inputs(u)
        boom.do_step(0.01 * k, 0.01)
        a = math.exp(-0.01 / 0.03)
        c = np.clip(c + K_v * (u * 0.01 + (x_v - u) * 0.03 * (1 - a)), lo, hi)
        x_v = u + (x_v - u) * a
        stops += int(((c == lo) | (c == hi)).any())
        q = kin.to_joints(c)
        head = kin.forward(np.clip(q, *kin.joint_limits.T))[:3, 3] - [0.0, 0.0, 1.25]
        y = boom.get_outputs()
        assert np.abs(y - np.concatenate([q, c, head])).max() < 1e-12, k
    assert stops > 20 and np.abs(boom.x_v - x_v).max() < 1e-15


def test_head_estimate_at_a_scan_is_the_nearest_record() -> None:
    """Recorded times with repeats and gaps: the estimate taken at any time is the nearest
    record, the oldest of equally near ones (a search of the whole history)."""
    servo = HeadServo(kin=None)  # type: ignore[arg-type]
    gen = np.random.default_rng(8)
    times = np.cumsum(gen.choice([0.0, 0.01, 0.01, 0.03], 300))
    servo._times.extend(times.tolist())
    for t in [*gen.uniform(-0.1, times[-1] + 0.1, 400), *times[::7], *(times[:-1:5] + 0.005)]:
        k_ref = min(range(len(times)), key=lambda k: (abs(times[k] - t), k))
        assert servo._nearest(float(t)) == k_ref


def test_compiled_path_samples_equal_the_paths() -> None:
    """Straight lines and arcs (rising, a triangular speed profile too) sampled from before
    their start to after their end: the compiled sample equals ``Path.sample`` to 1e-14 m and
    1e-15 m/s."""
    from cosim.control.path_kernel import path_sample

    start, centre = np.array([5.0, -1.0, 2.5]), np.array([0.2, 0.1, 1.9])
    paths = [StraightPath(start, start + [-2.0, 3.0, 0.4], 0.6, 0.5),
             StraightPath(start, start + [0.05, 0.0, 0.0], 0.6, 0.5),
             ArcPath(centre, start, -1.1, 0.0, 0.6, 0.5), ArcPath(centre, start, 0.4, 0.7)]
    p, v = np.empty(3), np.empty(3)
    for path in paths:
        for t in np.linspace(-0.1, path.duration + 0.1, 97):
            path_sample(path.kernel_params, float(t), p, v)
            p_ref, v_ref = path.sample(float(t))
            assert np.abs(p - p_ref).max() <= 1e-14 and np.abs(v - v_ref).max() <= 1e-15


def test_swing_damping_rates_equal_the_kinematics_python_path(kin: BoomKinematics) -> None:
    """The resolver's compiled rates (:func:`~cosim.kinematics.step_kernel.pose_rates`) are
    the kinematics' damped rates then their one-factor limit, bit for bit, over random poses
    and tip velocities, the limit active in some; a velocity that is not finite raises the
    Python path's error."""
    rng = np.random.default_rng(3)
    resolver, python = RateResolver(kin, held=(0,)), PythonResolver(kin, held=(0,))
    lo, hi = kin.joint_limits.T
    limited = 0
    for _ in range(200):
        q = lo + (hi - lo) * rng.uniform(0.05, 0.95, 5)
        v = rng.normal(size=3) * rng.choice([0.05, 0.5, 5.0])
        want = kin.limit_rates(kin.rates(q, v, damping=resolver.damping, locked=(0,)))
        limited += want[1] < 1.0
        np.testing.assert_array_equal(resolver.rates(q, v), want[0])
        np.testing.assert_array_equal(python.rates(q, v), want[0])
    assert 20 < limited < 180
    with pytest.raises(ValueError, match="finite"):
        resolver.rates(Q0, np.array([0.1, math.nan, 0.0]))


def _force_feedback_python(u: list[float], F: list[float], k: list[float], F_lp: list[float],
                           h: float, tau_hp: float, omega_h: list[float], K_v: list[float],
                           u_max: list[float]) -> tuple[list[float], list[float]]:
    """The controller's force feedback as it was written in plain floats (the reference)."""
    F_lp = [lp + (f - lp) * h / (tau_hp + h) for lp, f in zip(F_lp, F, strict=True)]
    out = []
    for x, w, kv, k_i, f, lp, m in zip(u, omega_h, K_v, k, F, F_lp, u_max, strict=True):
        gain = w / (kv * max(k_i, 1e-9)) if k_i > 0 else 0.0
        out.append(min(max(x - gain * (f - lp), -m), m))
    return out, F_lp


def test_force_feedback_kernel_equals_the_plain_float_formulas() -> None:
    """The compiled force feedback (:func:`~cosim.control.inner_loop.force_feedback`) gives
    the plain-float formulas' commands and low-passed forces bit for bit over 300 periods:
    stiffnesses zero, negative, tiny and NaN among them, commands clipped both ways, an
    actuator without feedback (omega_h 0), the first period from the forces themselves."""
    from cosim.control.inner_loop import force_feedback

    rng = np.random.default_rng(5)
    omega_h, K_v = np.array([60.0, 0.0, 45.0, 50.0, 80.0]), rng.uniform(0.01, 0.5, 5)
    F_lp, ref_lp, clipped = np.zeros(5), None, 0
    for n in range(300):
        F = rng.normal(size=5) * 1e4
        k = rng.choice([0.0, -1.0, 1e-12, math.nan, 1e6, 3e7], 5)
        u, u_max = rng.normal(size=5) * 0.6, rng.uniform(0.2, 1.0, 5)
        want, ref_lp = _force_feedback_python(u.tolist(), F.tolist(), k.tolist(),
                                              F.tolist() if ref_lp is None else ref_lp, 0.01,
                                              0.5, omega_h.tolist(), K_v.tolist(),
                                              u_max.tolist())
        out = np.concatenate([u, np.zeros(7)])
        force_feedback(F, k, 0.01, 0.5, omega_h, K_v, n > 0, F_lp, u_max, out)
        np.testing.assert_array_equal(out[:5], want)
        np.testing.assert_array_equal(F_lp, ref_lp)
        clipped += int(np.sum(np.abs(out[:5]) == u_max))
    assert clipped > 100
