"""The reduced boom's compiled kernels (:mod:`cosim.mechanics.reduced_kernel`,
:mod:`cosim.mechanics.tree_kernel`) against independent references: the jib links' terms
against their matrix form in NumPy, the tree's frames and the head's motion against Exudyn's
own markers, and a transient with force laws stepped compiled against the same kernels run
as Python (docs/performance.md states the tolerances)."""

from __future__ import annotations

import math

import exudyn as exu
import numpy as np
import pytest

from cosim.kinematics.boom import BoomKinematics
from cosim.mechanics import MechanicsData, reduced, tree_kernel
from cosim.mechanics import linkage_inertia as inertia_module
from cosim.mechanics.reduced import ReducedBoomModel

KIN = BoomKinematics.from_toml("harvester.toml")
MECH = MechanicsData.from_toml("harvester.toml")
Q0 = KIN.joint_limits.mean(axis=1)
_OUT = exu.OutputVariableType


def _terms_numpy(links: inertia_module.LinkageInertia, q: np.ndarray, q_dot: np.ndarray,
                 axes: np.ndarray, origins: np.ndarray, frame3: np.ndarray,
                 A_last: np.ndarray | None, dt: float) -> tuple[np.ndarray, ...]:
    """M_L = A^T W A and A^T force of the two links by NumPy's products: A (12, 5) the
    Jacobians J_v, J_w of each link, W its mass and world inertia, force its weight, its
    gyroscopic torque and the velocity products -W (A - A_last) q_dot / dt."""
    r, r_rate, angle, angle_rate = links.planar(float(q[3]))
    R3, o3 = frame3[:3, :3], frame3[:3, 3]
    A, W, force = np.zeros((12, 5)), np.zeros((12, 12)), np.zeros(12)
    for k in range(2):
        p = R3 @ r[k] + o3
        v, w = slice(6 * k, 6 * k + 3), slice(6 * k + 3, 6 * k + 6)
        A[v, :3] = np.cross(axes, p - origins).T
        A[w, :3] = axes.T
        A[v, 3], A[w, 3] = R3 @ r_rate[k], angle_rate[k] * R3[:, 2]
        c, s = math.cos(angle[k]), math.sin(angle[k])
        R = R3 @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        Iw = R @ links.links[k].inertia @ R.T
        W[v, v], W[w, w] = links.links[k].mass * np.eye(3), Iw
        omega = A[w] @ q_dot
        force[v] = links.links[k].mass * MECH.gravity
        force[w] = -np.cross(omega, Iw @ omega)
    if A_last is not None:
        force -= W @ ((A - A_last) @ q_dot) / dt
    return A.T @ W @ A, A.T @ force, A


def test_jib_links_terms_equal_their_matrix_form() -> None:
    """Mass matrix and generalized force of the links (weight, gyroscopic torques, velocity
    products) within 1e-12 of their largest entry of NumPy's matrix products, at 40 poses
    and rates, each after a first evaluation 5 ms earlier."""
    model = ReducedBoomModel(KIN, MECH, Q0)
    gen = np.random.default_rng(3)
    lo, hi = KIN.joint_limits.T
    sd = model.mbs.systemData
    for _ in range(40):
        q, q_dot = gen.uniform(lo, hi), gen.normal(0.0, 0.3, 5)
        x = np.zeros(8)
        x[:5] = q - Q0
        sd.SetODE2Coordinates(x, exu.ConfigurationType.Current)
        model._moves += 1
        axes, origins, frame3 = model._main_chain()
        model.linkage.reset()
        first = model.linkage.terms(0.0, q, q_dot, axes, origins, frame3, MECH.gravity)
        q_next = q + 0.005 * q_dot
        x[:5] = q_next - Q0
        sd.SetODE2Coordinates(x, exu.ConfigurationType.Current)
        model._moves += 1
        chain = model._main_chain()
        M, f, _ = model.linkage.terms(0.005, q_next, q_dot, *chain, MECH.gravity)
        M0_ref, f0_ref, A0 = _terms_numpy(model.linkage, q, q_dot, axes, origins, frame3,
                                          None, 0.0)
        M_ref, f_ref, _ = _terms_numpy(model.linkage, q_next, q_dot, *chain, A0, 0.005)
        for got, ref in ((first[0], M0_ref), (first[1], f0_ref), (M, M_ref), (f, f_ref)):
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def test_tree_frames_and_read_out_equal_exudyns_markers() -> None:
    """At 30 random states of the tree: every link's frame (rotation, origin) within 1e-13
    of Exudyn's marker on it, the read-out's head centre of mass and velocity within 1e-12
    m, m/s of the head's marker, the main chain's axes, points and frame {3} likewise."""
    model = ReducedBoomModel(KIN, MECH, Q0)
    sd, get = model.mbs.systemData, model.mbs.GetMarkerOutput
    gen = np.random.default_rng(11)
    for _ in range(30):
        x, v = gen.normal(0.0, 0.3, 8), gen.normal(0.0, 0.5, 8)
        x[4] = gen.uniform(-0.3, 0.5)
        sd.SetODE2Coordinates(x, exu.ConfigurationType.Current)
        sd.SetODE2Coordinates_t(v, exu.ConfigurationType.Current)
        model._moves += 1
        R, o = np.empty((8, 3, 3)), np.empty((8, 3))
        tree_kernel.link_frames(model._rot, model._off, 4, x, R, o)
        for i in range(8):
            marker = model._origin_marker[i]
            assert np.abs(R[i] - np.reshape(get(marker, _OUT.RotationMatrix), (3, 3))).max() < 1e-13
            assert np.abs(o[i] - np.asarray(get(marker, _OUT.Position))).max() < 1e-13
        out, head = model.readout(), model._com_marker[7]
        assert np.abs(out[15:18] - np.asarray(get(head, _OUT.Position))).max() < 1e-12
        assert np.abs(out[20:23] - np.asarray(get(head, _OUT.Velocity))).max() < 1e-12
        axes, origins, frame3 = model._main_chain()
        assert np.abs(axes - R[:3, :, 2]).max() < 1e-13 and np.abs(origins - o[:3]).max() < 1e-13
        T = np.eye(4)
        T[:3, :3] = np.reshape(get(model._origin_marker[2], _OUT.RotationMatrix), (3, 3))
        T[:3, 3] = get(model._origin_marker[2], _OUT.Position)
        assert np.abs(frame3 - T @ model._main_to_dh3).max() < 1e-12


def _law_transient() -> np.ndarray:
    """0.6 s of stiff interface springs pulling every actuator off the build pose, each
    actuator following a nonlinear force law (a Stribeck-like drop and an end stop) at the
    solver steps: the read-outs (n, 23) at each 10 ms macro step."""
    model = ReducedBoomModel(KIN, MECH, Q0)
    forces = model.hold()
    k, d = np.array([5e6, 2e6, 5e6, 5e6, 2e6]), np.array([5e4, 2e4, 5e4, 5e4, 2e4])
    target = KIN.to_cylinders(Q0) + np.array([0.01, 0.05, -0.015, 0.02, 0.05])
    for i in range(5):
        model.set_force_law(i, lambda s, s_dot, i=i: forces[i] - 300.0 * math.tanh(
            s_dot / 1e-3) * (1.0 + math.exp(-(s_dot / 5e-3) ** 2)) - 1e7 * max(s - target[i], 0.0))
    out, s_dot = [], np.zeros(5)
    for n in range(60):
        model.set_actuators(forces, k, target, d, s_dot, np.full(5, 100.0))
        model.step(n * 0.01, 0.01)
        out.append(model.readout())
        s_dot = out[-1][5:10]
    return np.array(out)


def test_compiled_steps_equal_the_kernels_run_as_python(monkeypatch: pytest.MonkeyPatch,
                                                         ) -> None:
    """The transient with force laws: read-outs with the kernels compiled and with the same
    kernels run as Python (their ``py_func``) within 1e-12 (m, rad, m/s, rad/s; bit-equal
    on the development machine)."""
    compiled = _law_transient()
    for module, names in ((reduced, ("interface_start", "joint_cylinders", "joint_forces",
                                     "joint_springs", "moved", "link_frames", "tree_readout")),
                          (tree_kernel, ("link_frames",)), (inertia_module, ("linkage_terms",))):
        for name in names:
            monkeypatch.setattr(module, name, getattr(module, name).py_func)
    python = _law_transient()
    assert np.ptp(compiled[:, 10:15], axis=0).min() > 1e-3  # every joint moves
    assert np.abs(compiled - python).max() < 1e-12
