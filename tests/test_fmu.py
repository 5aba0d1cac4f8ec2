"""Physics and FMI behaviour of the HydraulicCylinder / HydraulicSlew FMUs.

The FMUs are driven directly through fmpy (independent of cosim.fmi.fmu). The
reference is a separate Python implementation of the model equations (documented in
fmus/common/hydcore.c; tests/hydref.py, shared with the coupling reference) integrated by
scipy's Radau at rtol 1e-9.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
)
from fmpy.fmi3 import FMU3Slave
from hydref import Cylinder, areas
from scipy.integrate import solve_ivp

from cosim.hydraulics.build import fmu_path

OUTPUTS = ("F", "p_A", "p_B", "Q_A", "Q_B", "P_hyd", "k_h", "x_v")


class Actuator:
    """A minimal fmpy driver: one FMU instance, names instead of value references."""

    def __init__(self, path: Path, unzipdir: Path, fmi3: bool = False, **params: float):
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.start = {v.name: float(v.start) for v in self.md.modelVariables if v.start}
        self.fmi3 = fmi3
        self.messages: list[str] = []
        ident = self.md.coSimulation.modelIdentifier
        if fmi3:
            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=str(unzipdir),
                                 modelIdentifier=ident, instanceName="a")
            self.fmu.instantiate()
        else:
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzipdir),
                                 modelIdentifier=ident, instanceName="a")
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(self._log)
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
            self._cb = cb
            self.fmu.instantiate(callbacks=cb)
            self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        self.params = {**self.start, **params}
        self.t = 0.0

    def _log(self, env, name, status, category, message) -> None:
        self.messages.append(message.decode())

    def set(self, **values: float) -> None:
        if values:
            vrs = [self.vr[k] for k in values]
            if self.fmi3:
                self.fmu.setFloat64(vrs, list(values.values()))
            else:
                self.fmu.setReal(vrs, list(values.values()))

    def get(self, *names: str) -> np.ndarray:
        vrs = [self.vr[k] for k in names]
        return np.array(self.fmu.getFloat64(vrs) if self.fmi3 else self.fmu.getReal(vrs))

    def init(self) -> Actuator:
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def step(self, h: float) -> None:
        self.fmu.doStep(self.t, h)
        self.t += h

    def run(self, t_end: float, h: float, prefix: str = "", **inputs: float) -> np.ndarray:
        """Step to t_end with inputs held; returns the outputs OUTPUTS (of the actuator
        ``prefix``) at the end."""
        self.set(**inputs)
        for _ in range(round((t_end - self.t) / h)):
            self.step(h)
        return self.get(*(prefix + n for n in OUTPUTS))

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def _calloc(n, size):
    return _libc.calloc(n, size)


def _free(ptr):
    _libc.free(ptr)


@pytest.fixture(scope="session")
def unzipped() -> Iterator[dict[tuple[str, str], tuple[Path, Path]]]:
    """Build (once) and extract the FMUs: {(model, fmi_version): (fmu, unzipdir)}."""
    dirs: dict[tuple[str, str], tuple[Path, Path]] = {}
    tmp = Path(tempfile.mkdtemp(prefix="cosim-test-fmu-"))
    for model in ("HydraulicCylinder", "HydraulicSlew", "HydraulicCrane"):
        for version in ("2.0", "3.0"):
            p = fmu_path(model, version)
            dirs[model, version] = p, Path(extract(p, tmp / f"{model}-{version}"))
    yield dirs
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture
def make(unzipped):
    """Factory of initialised-or-not actuator instances; closes them after the test."""
    made: list[Actuator] = []

    def factory(model="HydraulicCylinder", version="2.0", **params) -> Actuator:
        path, d = unzipped[model, version]
        a = Actuator(path, d, fmi3=version == "3.0", **params)
        made.append(a)
        return a

    yield factory
    for a in made:
        try:
            a.close()
        except Exception:  # an instance left in the error state cannot terminate
            a.fmu.freeInstance()


# ---- blocked piston, holding, flow balance -------------------------------------------------


@pytest.mark.parametrize("u", [1.0, -1.0])
def test_blocked_piston_full_command_settles_at_supply(make, u):
    a = make(s_dot=0.0).init()
    F, p_A, p_B = a.run(1.0, 1e-3, u=u)[:3]
    p_S, p_T = a.params["p_S"], a.params["p_T"]
    high, low = (p_A, p_B) if u > 0 else (p_B, p_A)
    assert abs(high - p_S) < 0.01 * p_S
    assert abs(low - p_T) < 0.01 * p_S
    A_A, A_B = areas(a.params)
    assert F == pytest.approx(p_A * A_A - p_B * A_B, rel=1e-12)
    assert np.sign(F) == np.sign(u)


def test_closed_valve_holds_pressures_without_leakage(make):
    a = make(C_int=0.0, C_ext=0.0, p_A0=12e6, p_B0=4e6).init()
    _, p_A, p_B = a.run(1.0, 5e-3, u=0.0, s_dot=0.0)[:3]
    assert p_A == pytest.approx(12e6, rel=1e-9)
    assert p_B == pytest.approx(4e6, rel=1e-9)


def test_closed_valve_internal_leakage_decays_as_analytic_exponential(make):
    """Blocked and closed: d(p_A - p_B)/dt = -C_int (beta_A/V_A + beta_B/V_B) (p_A - p_B)."""
    C = 2e-12
    a = make(C_int=C, C_ext=0.0, p_A0=12e6, p_B0=4e6).init()
    p = a.params
    A_A, A_B = areas(p)
    s = p["s"]

    def beta(V_body, V_hose):
        V = V_body + V_hose
        return 1 / (1 / p["beta"] + V_body / V / p["beta_cyl"] + V_hose / V / p["beta_hose"])

    VbA, VbB = p["V_dead_A"] + A_A * s, p["V_dead_B"] + A_B * (p["stroke"] - s)
    VA, VB = VbA + p["V_hose_A"], VbB + p["V_hose_B"]
    rate = C * (beta(VbA, p["V_hose_A"]) / VA + beta(VbB, p["V_hose_B"]) / VB)
    _, p_A, p_B = a.run(2.0, 5e-3, u=0.0, s_dot=0.0)[:3]
    assert p_A - p_B == pytest.approx(8e6 * math.exp(-rate * 2.0), rel=1e-4)
    assert p_A - p_B < 0.9 * 8e6  # the leakage is visible at all


def test_prescribed_speed_flow_balance(make):
    """Steady extension: Q_A = A_A s_dot and Q_B = A_B s_dot (the volumes' rate of change)."""
    s_dot = 0.05
    a = make(u=0.5, s=0.2, s_dot=s_dot, p_A0=15e6, p_B0=2e6).init()
    a.fmu.setRealInputDerivatives([a.vr["s"]], [1], [s_dot])
    out = dict(zip(OUTPUTS, a.run(1.5, 1e-3), strict=True))
    A_A, A_B = areas(a.params)
    assert out["Q_A"] == pytest.approx(A_A * s_dot, rel=0.01)
    assert out["Q_B"] == pytest.approx(A_B * s_dot, rel=0.01)
    assert a.get("s")[0] == pytest.approx(0.2 + 1.5 * s_dot, rel=1e-9)  # s followed ds/dt
    assert out["P_hyd"] == pytest.approx(out["p_A"] * out["Q_A"] - out["p_B"] * out["Q_B"])


@pytest.mark.parametrize("model", ["HydraulicCylinder", "HydraulicSlew"])
def test_a_chamber_the_oil_cannot_follow_cavitates_above_vacuum_and_refills(make, model):
    """Valve closed, the piston pulled out faster than the make-up valve refills chamber A
    (absolute zero is -101325 Pa gauge): p_A falls to the oil's cavitation pressure and stays
    there, above vacuum, the chamber no stiffer than its rod side; stopped, the make-up valve
    fills it back to the tank pressure."""
    v = 0.4 if model == "HydraulicCylinder" else 5.0  # m/s or rad/s
    a = make(model, u=0.0, C_int=0.0, s=0.2, s_dot=v, p_A0=2e6, p_B0=2e6).init()
    a.fmu.setRealInputDerivatives([a.vr["s"]], [1], [v])
    p_A = [a.run(a.t + 0.01, 1e-3)[1] for _ in range(30)]
    assert min(p_A) > -0.99e5  # above vacuum (and the watchdog's -1e5 Pa)
    assert max(p_A[10:]) < -0.97e5  # cavitated: held at about -0.98e5 Pa gauge
    a.set(s=a.get("s")[0], s_dot=0.0)
    a.fmu.setRealInputDerivatives([a.vr["s"]], [1], [0.0])
    p_T = a.params["p_T"]
    assert a.run(a.t + 0.2, 1e-3)[1] == pytest.approx(p_T, rel=0.05)  # refilled from tank


@pytest.mark.parametrize("omega_v", [0.0, -1.0])
def test_ideal_spool_follows_command_at_once(make, omega_v):
    a = make(omega_v=omega_v, u=0.3, p_A0=5e6).init()
    assert a.get("x_v")[0] == 0.3
    a.set(u=-0.7)
    assert a.get("x_v")[0] == -0.7 and a.get("Q_A")[0] < 0  # A drains at once
    dyn = make(u=0.3).init()
    dyn.set(u=-0.7)
    dyn.step(1e-3)
    assert -0.7 < dyn.get("x_v")[0] < 0.3  # the default spool lags


@pytest.mark.parametrize("model", ["HydraulicCylinder", "HydraulicSlew"])
def test_k_h_is_the_locked_stiffness_seen_by_the_mechanics(make, model):
    """Valve closed, no leakage or friction: moving the piston by ds changes F by -k_h ds."""
    a = make(model, u=0.0, C_int=0.0, F_C=0.0, F_S=0.0, b_visc=0.0, p_A0=10e6, p_B0=5e6).init()
    v, dt = 0.01, 1e-5
    a.set(s_dot=v)
    a.fmu.setRealInputDerivatives([a.vr["s"]], [1], [v])
    F0, k_h = a.get("F", "k_h")
    a.step(dt)
    assert (a.get("F")[0] - F0) / (v * dt) == pytest.approx(-k_h, rel=1e-3)


def test_slew_torque_from_rack_areas(make):
    a = make("HydraulicSlew", s_dot=0.0).init()
    F, p_A, p_B = a.run(1.0, 1e-3, u=1.0)[:3]
    p = a.params
    area_arm = math.pi / 4 * p["D_piston"] ** 2 * p["r_pinion"]  # m3/rad
    assert p_A == pytest.approx(p["p_S"], rel=0.01)
    assert F == pytest.approx((p_A - p_B) * area_arm, rel=1e-12)


# ---- against an independent implementation ---------------------------------------------------


def reference_rhs(p: dict[str, float]):
    """dy/dt of (p_A, p_B, x_v, v_v) as written in fmus/common/hydcore.c (tests/hydref.py),
    the piston moving at s_dot from s0."""
    cyl = Cylinder(p, defaults=False)

    def rhs(t, y, u, s0, s_dot):
        return cyl.rhs(y, u, min(max(s0 + s_dot * t, 0.0), p["stroke"]), s_dot)

    return rhs


# valve-step sequences over 2 s: (t_switch, u); piston blocked or extending at 40 mm/s
SCENARIOS = {
    "blocked": (0.0, [(0.0, 0.0), (0.1, 0.6), (0.6, -0.4), (1.2, 0.15), (1.6, 0.0)]),
    "moving": (0.04, [(0.0, 0.5), (0.5, 0.9), (1.0, 0.3), (1.5, 0.7)]),
}
_reference_cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def reference_solution(name: str, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Radau (rtol 1e-9) pressures on a 0.5 ms grid for a scenario, cached per session."""
    if name not in _reference_cache:
        s_dot, seq = SCENARIOS[name]
        rhs = reference_rhs(p)
        y = [p["p_A0"], p["p_B0"], seq[0][1], 0.0]
        ts, ps = [], []
        bounds = [t for t, _ in seq[1:]] + [2.0]
        for (t0, u), t1 in zip(seq, bounds, strict=True):
            grid = np.arange(round((t1 - t0) / 5e-4) + 1) * 5e-4 + t0
            s0 = p["s"] + s_dot * t0

            def f(t, y, u=u, t0=t0, s0=s0):
                return rhs(t - t0, y, u, s0, s_dot)

            sol = solve_ivp(f, (t0, t1), y, method="Radau", rtol=1e-9,
                            atol=[1e-3, 1e-3, 1e-12, 1e-10], t_eval=grid)
            assert sol.success
            ts.append(sol.t[1:] if ts else sol.t)
            ps.append(sol.y[:2, 1:] if len(ps) else sol.y[:2])
            y = sol.y[:, -1]
        _reference_cache[name] = np.concatenate(ts), np.concatenate(ps, axis=1)
    return _reference_cache[name]


def fmu_trajectory(a: Actuator, name: str, h: float) -> tuple[np.ndarray, np.ndarray]:
    s_dot, seq = SCENARIOS[name]
    a.set(s_dot=s_dot)
    a.fmu.setRealInputDerivatives([a.vr["s"]], [1], [s_dot])
    switches = {round(t / h): u for t, u in seq}
    ts, ps = [0.0], [a.get("p_A", "p_B")]
    for k in range(round(2.0 / h)):
        if k in switches:
            a.set(u=switches[k])
        a.step(h)
        ts.append(a.t)
        ps.append(a.get("p_A", "p_B"))
    return np.array(ts), np.array(ps).T


@pytest.mark.parametrize("h", [1e-4, 5e-4, 5e-3, 1e-2])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_pressures_match_independent_radau_solution(make, scenario, h):
    a = make(u=SCENARIOS[scenario][1][0][1], s=0.3, p_A0=8e6, p_B0=3e6).init()
    t_ref, p_ref = reference_solution(scenario, a.params)
    t, p = fmu_trajectory(a, scenario, h)
    keep = np.isclose(t / 5e-4, np.rint(t / 5e-4), atol=1e-6)  # points on the reference grid
    t, p = t[keep], p[:, keep]
    idx = np.rint(t / 5e-4).astype(int)
    assert np.allclose(t_ref[idx], t, atol=1e-9)
    # relative error per point, with the tank-side pressures measured against 1 MPa
    rel = np.abs(p - p_ref[:, idx]) / np.maximum(np.abs(p_ref[:, idx]), 1e6)
    assert rel.max() < 5e-3, f"max relative pressure error {rel.max():.2e}"
    assert np.ptp(p_ref[0]) > 5e6  # the sequence exercises the chambers


def test_variable_communication_steps_match_radau_solution(make):
    """Steps drawn from 0.5..10 ms in random order (hitting the valve switches)."""
    a = make(u=0.0, s=0.3, p_A0=8e6, p_B0=3e6).init()
    t_ref, p_ref = reference_solution("blocked", a.params)
    switches = {round(t / 5e-4): u for t, u in SCENARIOS["blocked"][1]}  # in 0.5 ms units
    rng = np.random.default_rng(3)
    k, err = 0, 0.0
    while k < 4000:
        nxt = min([j for j in switches if j > k] + [4000])
        n = min(int(rng.choice([1, 2, 5, 10, 20])), nxt - k)
        if k in switches:
            a.set(u=switches[k])
        a.step(n * 5e-4)
        k += n
        err = max(err, np.max(np.abs(a.get("p_A", "p_B") - p_ref[:, k])
                              / np.maximum(np.abs(p_ref[:, k]), 1e6)))
    assert a.t == pytest.approx(2.0) and err < 5e-3


# ---- FMI features ------------------------------------------------------------------------


def _trajectory(a: Actuator, n: int, h: float) -> np.ndarray:
    rows = []
    for _ in range(n):
        a.set(u=0.8 * math.sin(7.0 * a.t), s_dot=0.05 * math.cos(3.0 * a.t))
        a.step(h)
        rows.append(a.get(*OUTPUTS))
    return np.array(rows)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_restored_state_reproduces_trajectory_exactly(make, version):
    a = make(version=version).init()
    f = a.fmu
    get, put, free, ser, deser = (
        (f.getFMUState, f.setFMUState, f.freeFMUState, f.serializeFMUState, f.deserializeFMUState)
        if a.fmi3 else
        (f.getFMUstate, f.setFMUstate, f.freeFMUstate, f.serializeFMUstate, f.deSerializeFMUstate))
    _trajectory(a, 200, 1e-3)
    state = get()
    t0 = a.t
    first = _trajectory(a, 300, 1e-3)
    put(state)
    a.t = t0
    again = _trajectory(a, 300, 1e-3)
    assert np.array_equal(first, again)
    blob = ser(state)
    free(state)
    put(deser(blob))
    a.t = t0
    assert np.array_equal(first, _trajectory(a, 300, 1e-3))


def test_fmi3_agrees_with_fmi2(make):
    runs = [_trajectory(make(version=v).init(), 400, 1e-3) for v in ("2.0", "3.0")]
    assert np.allclose(runs[0], runs[1], rtol=1e-12, atol=0.0)
    assert np.ptp(runs[0][:, 1]) > 1e6


@pytest.mark.parametrize(
    ("params", "name"),
    [({"D_piston": -0.1}, "D_piston"), ({"D_rod": 0.14}, "D_rod"), ({"D_rod": 0.2}, "D_rod"),
     ({"beta": 0.0}, "beta"), ({"p_S": 1e5, "p_T": 2e5}, "p_S")],
)
def test_invalid_parameters_fail_initialization_naming_them(make, params, name):
    a = make(**params)
    a.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as err:
        a.fmu.exitInitializationMode()
    assert err.value.status == fmi2Error
    assert any(name in m for m in a.messages), a.messages


def test_non_finite_input_is_rejected(make):
    a = make().init()
    with pytest.raises(FMICallException) as err:
        a.set(s_dot=float("nan"))
    assert err.value.status == fmi2Error
    assert any("s_dot" in m for m in a.messages)


def test_failing_step_is_discarded_keeping_the_state(make):
    """An input ramp that cannot be integrated (s_dot'' = 1e300 m/s2) gives Discard with a log
    message; the state stays at the start of the step and the FMU goes on with sane inputs."""
    a = make(u=0.5, p_A0=5e6).init()
    a.step(1e-3)
    before = a.get(*OUTPUTS)
    a.fmu.setRealInputDerivatives([a.vr["s_dot"]], [1], [1e300])
    with pytest.raises(FMICallException) as err:
        a.fmu.doStep(a.t, 1.0)
    assert err.value.status == 2 and "doStep" in a.messages[-1]  # fmi2Discard
    assert np.array_equal(a.get(*OUTPUTS), before) and np.isfinite(before).all()
    a.fmu.setRealInputDerivatives([a.vr["s_dot"]], [1], [0.0])
    a.step(1e-3)
    assert np.isfinite(a.get(*OUTPUTS)).all()


def test_directional_derivative_of_force_wrt_velocity_is_friction_slope(make):
    a = make(s_dot=0.003).init()
    a.step(1e-3)
    p = a.params
    v = 0.003
    g = p["F_C"] + (p["F_S"] - p["F_C"]) * math.exp(-((v / p["v_S"]) ** 2))
    dg = (p["F_S"] - p["F_C"]) * math.exp(-((v / p["v_S"]) ** 2)) * (-2 * v / p["v_S"] ** 2)
    t = math.tanh(v / p["v_eps"])
    slope = dg * t + g * (1 - t * t) / p["v_eps"] + p["b_visc"]
    dF = a.fmu.getDirectionalDerivative([a.vr["F"]], [a.vr["s_dot"]], [1.0])[0]
    assert dF == pytest.approx(-slope, rel=1e-5)


def test_output_derivative_of_pressure_matches_short_step(make):
    a = make(u=0.3, p_A0=5e6, p_B0=5e6).init()
    a.step(2e-3)
    dp = a.fmu.getRealOutputDerivatives([a.vr["p_A"]], [1])[0]
    p0 = a.get("p_A")[0]
    a.step(1e-6)
    assert (a.get("p_A")[0] - p0) / 1e-6 == pytest.approx(dp, rel=1e-3)
    assert abs(dp) > 1e6  # the chamber is being pressurised


# ---- whole crane: five sections on a load-sensing pump --------------------------------------

G = 9.81


def lift(a: Actuator, masses: dict[str, float], t_end: float, h: float = 5e-4,
         **commands: float) -> dict[str, float]:
    """Co-simulate vertical masses on the crane's cylinders (Gauss-Seidel, mechanics first:
    m s'' = F - m g); returns each actuator's mean velocity over the second half."""
    s = {k: a.get(f"{k}.s")[0] for k in masses}
    v = dict.fromkeys(masses, 0.0)
    half = {k: 0.0 for k in masses}
    a.set(**commands)
    n = round(t_end / h)
    for i in range(n):
        F = dict(zip(masses, a.get(*(f"{k}.F" for k in masses)), strict=True))
        for k, m in masses.items():
            v[k] += h * (F[k] / m - G)
            s[k] += h * v[k]
        a.set(**{f"{k}.s": s[k] for k in masses}, **{f"{k}.s_dot": v[k] for k in masses})
        a.step(h)
        if i == n // 2:
            half = dict(s)
    return {k: (s[k] - half[k]) / (t_end - (n // 2 + 1) * h) for k in masses}


def holding(a_params: dict[str, float], masses: dict[str, float]) -> dict[str, float]:
    """Initial chamber pressures that hold the masses still (p_B at tank pressure)."""
    out = {}
    for k, m in masses.items():
        A_A = math.pi / 4 * a_params[f"{k}.D_piston"] ** 2
        A_B = A_A - math.pi / 4 * a_params[f"{k}.D_rod"] ** 2
        p_B = a_params["p_T"]
        out[f"{k}.p_B0"] = p_B
        out[f"{k}.p_A0"] = (m * G + p_B * A_B) / A_A
    return out


def crane(make, masses: dict[str, float], **params: float) -> Actuator:
    probe = make("HydraulicCrane")
    start = {**probe.start, **params}
    # zero friction keeps the holding pressures exact
    frictionless = {f"{k}.{f}": 0.0 for k in masses for f in ("F_C", "F_S", "b_visc")}
    return make("HydraulicCrane", **params, **frictionless, **holding(start, masses)).init()


def test_crane_holds_loads_without_a_jerk(make):
    masses = {"main": 12000.0, "jib": 5000.0}
    a = crane(make, masses)
    v = lift(a, masses, 0.5)
    assert max(abs(x) for x in v.values()) < 1e-4
    assert abs(a.get("main.s")[0] - a.start["main.s"]) < 1e-4


def test_crane_lifting_speed_is_load_independent_below_saturation(make):
    """Load sensing: the pump keeps p_P at p_LS + dp_margin, so the main section's flow and
    speed follow the command, whatever the load (within the regulator's band)."""
    speeds = []
    for m in (6000.0, 18000.0):
        a = crane(make, {"main": m})
        v = lift(a, {"main": m}, 1.5, **{"main.u": 0.4})["main"]
        p_P, p_LS, Q_P = a.get("p_P", "p_LS", "Q_P")
        p = a.params
        assert p_P - p_LS == pytest.approx(p["dp_margin"], abs=p["dp_reg"])
        assert Q_P < 0.9 * p["Q_pump"]  # not saturated
        speeds.append(v)
    A_A = math.pi / 4 * a.params["main.D_piston"] ** 2
    K = a.params["main.Q_nom"] / math.sqrt(a.params["main.dp_nom"])
    # orifice law at the LS margin: Q = K u sqrt(dp_margin +- dp_reg / 2)
    assert speeds[0] == pytest.approx(K * 0.4 * math.sqrt(a.params["dp_margin"]) / A_A, rel=0.1)
    assert speeds[1] == pytest.approx(speeds[0], rel=0.05)


def test_crane_ls_line_fills_through_a_cracked_spool_slowly(make):
    """A held joint's corrections open its spool by a few tenths of a percent about closed.
    Its LS passage is then barely open and feeds the LS line slowly: the line's pressure
    follows the balance of fill and bleed (fmus/common/hydcore.c), integrated here in
    Python from the FMU's own chamber pressure, instead of switching to the section's load
    within 2 ms at every crossing of closed (which made the pump hunt with the held joint's
    corrections and the mission's answer depend on the macro step)."""
    p_A0, x_e = 12.0e6, 0.005
    a = make("HydraulicCrane", **{"pitch.omega_v": 0.0, "pitch.p_A0": p_A0,
                                  "pitch.s_dot": 0.0}).init()
    p_T, tau_LS = a.params["p_T"], a.params["tau_LS"]
    ls_fill, x_ls = 2.0e-3, 5.0e-2  # s, 1: LS_FILL and X_LS of hydcore.c
    w = x_e / x_ls
    a.set(**{"pitch.u": x_e})
    h, ref, rows = 1e-4, p_T, []
    for _ in range(500):  # 50 ms
        p_A = a.get("pitch.p_A")[0]
        p_sh = p_T + w * (p_A - p_T)
        for _ in range(10):  # the documented balance, explicit Euler at h / 10
            ref += h / 10 * (w * max(p_A - ref, 0.0) / ls_fill - max(ref - p_sh, 0.0) / tau_LS)
        a.step(h)
        rows.append((a.get("p_LS")[0], ref, p_A))
    p_LS, ref_LS, p_A = np.array(rows).T
    assert np.abs(p_LS - ref_LS).max() < 0.01 * p_A0
    assert p_LS[19] < p_T + 0.3 * (p_A[19] - p_T)  # 2 ms: through a fully open passage 63 %
    assert p_LS[-1] > p_T + 0.8 * (p_A[-1] - p_T)  # 50 ms: most of the way


def test_crane_pump_line_falls_to_its_standby_pressure_through_the_pump_leakage(make):
    """The main section lifts 12 t, then closes: the LS line bleeds down to tank and the
    pump, its displacement at zero, loses its line pressure through its internal leakage
    ((1 - eta_vol) Q_pump (p_P - p_T) / (p_S - p_T)) until the regulator holds the small
    displacement that replaces it: the standby pressure x = p_P - p_T solves x = dp_margin
    + dp_reg (1/2 - (1 - eta_vol) x / (p_S - p_T)). Without the leakage the line kept the
    lift's pressure, and the next small opening met a margin its history had left."""
    masses = {"main": 12000.0}
    a = crane(make, masses)
    lift(a, masses, 0.3, **{"main.u": 0.5})
    p_lift = a.get("p_P")[0]
    a.set(**{"main.u": 0.0, "main.s_dot": 0.0})
    for _ in range(300):  # 3 s
        a.step(1e-2)
    p = a.params
    m, r, leak = p["dp_margin"], p["dp_reg"], (1.0 - p["eta_vol"]) / (p["p_S"] - p["p_T"])
    x = (m + 0.5 * r) / (1.0 + r * leak)
    assert p_lift > p["p_T"] + x + 2e6  # the lift's pressure was well above standby
    assert a.get("p_P")[0] - p["p_T"] == pytest.approx(x, rel=0.01)
    assert a.get("Q_leak_P")[0] == pytest.approx(leak * p["Q_pump"] * x, rel=0.01)


@pytest.mark.parametrize("compensator", [0.0, 1.0, 2.0])
def test_crane_pump_flow_saturates_and_is_shared(make, compensator):
    """Three sections fully open on a 1.5 l/s pump lifting 12, 3 and 1 t: the pump runs at
    full displacement, below its LS target, and all its flow goes into the cylinders.
    Uncompensated (0) and pre-compensated (1, dp_comp across each open edge while the pump
    can) the heaviest load gets the least flow; post-compensated (2, flow sharing) every
    section gets the same fraction of its nominal flow K_v sqrt(dp) (within 1 %)."""
    masses = {"main": 12000.0, "jib": 3000.0, "ext": 1000.0}
    Q_pump = 1.5e-3
    a = crane(make, masses, Q_pump=Q_pump, compensator=compensator)
    v = lift(a, masses, 1.5, **{"main.u": 1.0, "jib.u": 1.0, "ext.u": 1.0})
    p_P, p_LS, Q_P = a.get("p_P", "p_LS", "Q_P")
    assert Q_P == pytest.approx(Q_pump, rel=1e-6)  # the pump is at full displacement
    assert p_P < p_LS + a.params["dp_margin"] - 0.5 * a.params["dp_reg"]  # below LS target
    flows = {k: v[k] * math.pi / 4 * a.params[f"{k}.D_piston"] ** 2 for k in masses}
    assert sum(flows.values()) == pytest.approx(Q_pump, rel=0.02)  # all pump flow is used
    if compensator < 2.0:
        assert flows["main"] < 0.5 * flows["ext"]  # the heaviest load gets the least flow
    else:
        share = [flows[k] * math.sqrt(a.params[f"{k}.dp_nom"]) / a.params[f"{k}.Q_nom"]
                 for k in masses]
        assert max(share) - min(share) < 0.01 * max(share), share


def test_crane_pump_relief_caps_the_cut_off_peak(make):
    """The main section lifts 12 t at full opening on a 3 l/s pump, then closes: the pump's
    displacement lags its regulator (tau_pump), so the line pressure overshoots; the pump
    line's relief valve spills the excess and caps it within 6 % of its setting (without
    it, up to eps Q_pump tau_pump beta_pump / V_pump, some 100 MPa more). The line has no
    leakage: dead-headed, it stays near the relief setting while the displacement winds
    down and then holds what it has."""
    masses = {"main": 12000.0}
    a = crane(make, masses, Q_pump=3e-3, tau_pump=0.15)  # 0.12-0.15 s swing (Hopsan)
    lift(a, masses, 0.4, **{"main.u": 1.0})
    assert a.get("eps_P")[0] > 0.3  # delivering
    a.set(**{"main.u": 0.0})
    peak, spilt = 0.0, 0.0
    for _ in range(200):  # 1 s
        a.step(5e-3)
        p_P, Q_r = a.get("p_P", "Q_relief_P")
        peak, spilt = max(peak, p_P), max(spilt, Q_r)
    p_relief = a.params["p_relief_P"]
    assert a.params["p_S"] < peak < 1.06 * p_relief and spilt > 0.0
    assert a.get("eps_P")[0] < 0.01  # the regulator took the displacement back


def test_crane_fmi3_agrees_with_fmi2(make):
    runs = []
    for version in ("2.0", "3.0"):
        a = make("HydraulicCrane", version).init()
        rows = []
        for _ in range(200):
            a.set(**{"main.u": 0.6 * math.sin(9 * a.t), "slew.u": 0.5, "ext.s_dot": -0.02})
            a.step(1e-3)
            rows.append(a.get("p_P", "Q_P", "main.F", "slew.F", "ext.p_A"))
        runs.append(np.array(rows))
    assert np.allclose(runs[0], runs[1], rtol=1e-12, atol=0.0)
