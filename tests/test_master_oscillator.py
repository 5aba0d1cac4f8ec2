"""Two-mass oscillator split into two components vs its exact solution (matrix exponential):
convergence order of the coupling with extrapolation order, Jacobi vs Gauss-Seidel."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from cosim.master import MasterOptions, simulate
from cosim.master.python_components import OscillatorMass1, OscillatorMass2
from cosim.system import System

M1, K1, M2, K2, KC = 1.0, 10.0, 1.0, 10.0, 100.0
X0 = np.array([1.0, 0.0, 0.0, 0.0])
T_END = 2.0


def exact(t: float) -> np.ndarray:
    """State (x1, v1, x2, v2) of the monolithic linear system at time t."""
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(K1 + KC) / M1, 0.0, KC / M1, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [KC / M2, 0.0, -(K2 + KC) / M2, 0.0],
    ])  # fmt: skip
    return expm(a * t) @ X0


def oscillator(h: float) -> System:
    s = System("oscillator")
    s.add(OscillatorMass1("m1", m1=M1, k1=K1, x1_0=X0[0], max_substep=h / 4))
    s.add(OscillatorMass2("m2", m2=M2, k2=K2, kc=KC, max_substep=h / 4))
    s.connect("m2.F -> m1.F")
    s.connect("m1.x1 -> m2.x1")
    s.connect("m1.v1 -> m2.v1")
    return s


def final_state(h: float, algorithm: str, order: int) -> np.ndarray:
    res = simulate(oscillator(h), MasterOptions(step=h, algorithm=algorithm,
                                                extrapolation=order), T_END)  # fmt: skip
    rec = res.recorder
    assert rec.time[-1] == pytest.approx(T_END)
    return np.array([rec[n][-1] for n in ("m1.x1", "m1.v1", "m2.x2", "m2.v2")])


def error(h: float, algorithm: str, order: int) -> float:
    return float(np.max(np.abs(final_state(h, algorithm, order) - exact(T_END))))


STEPS = [4e-3, 2e-3, 1e-3]


@pytest.mark.timeout(300)
@pytest.mark.parametrize(("algorithm", "order", "slope"), [
    ("jacobi", 0, 1.0), ("jacobi", 1, 2.0), ("jacobi", 2, 3.0),
    ("gauss-seidel", 0, 1.0), ("gauss-seidel", 1, 2.0),
])  # fmt: skip
def test_global_error_order(algorithm: str, order: int, slope: float) -> None:
    """Zero-order hold: order 1; linear extrapolation: 2; quadratic (Jacobi): 3. Gauss-Seidel
    interpolates the fresh inputs linearly, which caps it at order 2."""
    errs = [error(h, algorithm, order) for h in STEPS]
    slopes = np.diff(np.log(errs)) / np.diff(np.log(STEPS))
    assert np.all(np.abs(slopes - slope) < 0.25), (errs, slopes)


@pytest.mark.timeout(300)
def test_jacobi_and_gauss_seidel_converge_to_same_answer_gs_smaller() -> None:
    for order in (0, 1):
        diffs, ratios = [], []
        for h in STEPS:
            xj, xg = final_state(h, "jacobi", order), final_state(h, "gauss-seidel", order)
            ref = exact(T_END)
            diffs.append(np.max(np.abs(xj - xg)))
            ratios.append(np.max(np.abs(xg - ref)) / np.max(np.abs(xj - ref)))
        assert diffs[-1] < diffs[0] / 3.0 ** (order + 1), diffs
        assert max(ratios) < 0.8, ratios
