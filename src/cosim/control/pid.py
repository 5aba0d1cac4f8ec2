"""Discrete PID per actuator (the paper's inner loop), tuned with python-control.

The plant seen by one valve is, to first order, an integrator with a hydraulic resonance:
``G(s) = K_v / (s (s^2/omega_h^2 + 2 zeta_h s/omega_h + 1))`` from valve command u (1) to
cylinder stroke (m), where ``K_v`` (m/s) is the no-load piston speed at full command and
``omega_h`` (rad/s) the hydraulic natural frequency. :func:`tune_pid` places the crossover
well below ``omega_h`` and checks the margins of the sampled loop. Tuned gains are kept
in the user cache (:func:`cosim.paths.cache_dir`), keyed by the tuning's inputs, so a run
imports python-control (about 1 s with scipy.signal) only when the actuator data change.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cosim.control.pid_kernel import pid_step
from cosim.errors import ModelError
from cosim.paths import cache_dir

if TYPE_CHECKING:
    import control

#: changes whenever the tuning rule does, so gains cached by an older rule are not reused
_TUNING_RULE = 1


@dataclass(frozen=True)
class PIDGains:
    """Gains of a parallel PID: ``Kp`` (1/m), ``Ki`` (1/(m s)), ``Kd`` (s/m), derivative
    filter time ``Tf`` (s), and the margins of the loop they were tuned for."""

    Kp: float
    Ki: float
    Kd: float
    Tf: float
    gain_margin: float = float("nan")
    phase_margin_deg: float = float("nan")
    crossover: float = float("nan")


def plant(K_v: float, omega_h: float, zeta_h: float) -> control.TransferFunction:
    """Valve command -> stroke transfer function (m per unit command)."""
    import control

    return control.tf([K_v], [1.0 / omega_h**2, 2.0 * zeta_h / omega_h, 1.0, 0.0])


def tune_pid(K_v: float, omega_h: float, zeta_h: float, dt: float,
             crossover_ratio: float = 0.15, min_phase_margin_deg: float = 45.0,
             min_gain_margin: float = 2.0) -> PIDGains:
    """PI gains for one actuator: crossover at ``crossover_ratio * omega_h`` (rad/s), lowered
    step by step until the ZOH-sampled loop at period ``dt`` (s) has the requested margins;
    integral corner a decade below the crossover.

    Raises :class:`ModelError` when no crossover meets the margins. The gains come from the
    user cache when these inputs were tuned before (:func:`cached_gains`).
    """
    for name, v in (("K_v", K_v), ("omega_h", omega_h), ("zeta_h", zeta_h), ("dt", dt)):
        if not (np.isfinite(v) and v > 0):
            raise ModelError(f"PID tuning: {name}={v} must be positive and finite")
    inputs = [K_v, omega_h, zeta_h, dt, crossover_ratio, min_phase_margin_deg, min_gain_margin]
    return cached_gains([float(x) for x in inputs], lambda: _tune(*inputs))


def cached_gains(inputs: list[float], tune: Callable[[], PIDGains]) -> PIDGains:
    """The gains ``tune()`` gives for ``inputs``, from the user cache (``pid/<sha256 of the
    inputs>.json``) if they were tuned before, else tuned and stored there; a cache that
    cannot be read or written is skipped (the gains are then tuned every run)."""
    key = hashlib.sha256(json.dumps([_TUNING_RULE, *inputs]).encode()).hexdigest()
    path = cache_dir() / "pid" / f"{key}.json"
    try:
        stored = json.loads(path.read_text())
        if stored.get("inputs") == inputs:
            return PIDGains(**stored["gains"])
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        pass
    gains = tune()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"inputs": inputs, "gains": dataclasses.asdict(gains)}))
        os.replace(tmp, path)
    except OSError:
        pass
    return gains


def _tune(K_v: float, omega_h: float, zeta_h: float, dt: float, crossover_ratio: float,
          min_phase_margin_deg: float, min_gain_margin: float) -> PIDGains:
    """:func:`tune_pid` without the cache."""
    import control

    G = plant(K_v, omega_h, zeta_h)
    ratio = crossover_ratio
    for _ in range(12):  # lower the crossover until the sampled loop has its margins
        wc = ratio * omega_h
        Kp = wc / K_v
        Ki = Kp * wc / 10.0
        loop = control.sample_system(control.tf([Kp, Ki], [1.0, 0.0]) * G, dt, method="zoh")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # python-control's 'frd' fallback
            gm, pm, _, wcp = control.margin(loop)
        gm = float(gm) if np.isfinite(gm) else float("inf")
        if pm >= min_phase_margin_deg and gm >= min_gain_margin:
            return PIDGains(Kp, Ki, 0.0, 0.0, gm, float(pm), float(wcp))
        ratio *= 0.8
    raise ModelError(
        f"PID tuning: no crossover down to {ratio / 0.8:.3f} omega_h gives phase margin "
        f"{min_phase_margin_deg:.0f} deg and gain margin {min_gain_margin} at dt={dt} s "
        f"(last: {pm:.0f} deg, {gm:.2f}); shorten the control period")


class DiscretePID:
    """Vector of discrete PIDs (one per actuator) with output clamping to [-1, 1],
    conditional-integration anti-windup and a first-order filtered derivative.

    The actuators are stepped by a compiled kernel (:func:`cosim.control.pid_kernel.pid_step`),
    element by element in plain float arithmetic."""

    def __init__(self, gains: list[PIDGains], feedforward: np.ndarray | None = None) -> None:
        self.Kp = np.array([g.Kp for g in gains])
        self.Ki = np.array([g.Ki for g in gains])
        self.Kd = np.array([g.Kd for g in gains])
        self.Tf = np.array([g.Tf for g in gains])
        self.feedforward = np.zeros(len(gains)) if feedforward is None else feedforward
        #: per actuator (rows): Kp, Ki, Kd, Tf, feedforward gain
        self._gains = np.array([self.Kp, self.Ki, self.Kd, self.Tf,
                                _array(self.feedforward, len(gains))], dtype=float)
        self.reset()

    def reset(self) -> None:
        """Clear integrator and derivative memory."""
        n = len(self.Kp)
        #: per actuator: the integral, the filtered derivative and the last error
        self._state = np.zeros((3, n))
        #: an error seen (the derivative starts at the second step)
        self.started = False

    @property
    def gains_array(self) -> np.ndarray:
        """The gains (5, n) of :func:`~cosim.control.pid_kernel.pid_step`, read-only."""
        return self._gains

    @property
    def state_array(self) -> np.ndarray:
        """The state (3, n) that :func:`~cosim.control.pid_kernel.pid_step` updates in place
        (a caller stepping it so sets :attr:`started`)."""
        return self._state

    @property
    def integral(self) -> np.ndarray:
        """The integrated error (m s or rad s) per actuator."""
        return self._state[0].copy()

    def step(self, error: np.ndarray, dt: float, rate_ref: np.ndarray | None = None,
             u_max: np.ndarray | float = 1.0) -> np.ndarray:
        """Valve commands (1, in [-u_max, u_max], u_max <= 1) for ``error`` = reference -
        measurement (m or rad) over one period ``dt`` (s); ``rate_ref`` (m/s) adds velocity
        feedforward. The integrator holds where the command is clamped (anti-windup)."""
        e = np.ascontiguousarray(error, dtype=float)
        n = self._state.shape[1]
        if e.shape != (n,):  # before any state changes: a refused call leaves none
            raise ValueError(f"PID step: {e.size} errors for {n} actuators")
        u = np.empty(n)
        pid_step(self._gains, self._state, self.started, e, float(dt),
                 np.zeros(n) if rate_ref is None else _array(rate_ref, n), _array(u_max, n), u)
        self.started = True
        return u


def _array(x: np.ndarray | float, n: int) -> np.ndarray:
    """``x`` (a scalar or an array that broadcasts to (n,)) as a float array (n,)."""
    if isinstance(x, np.ndarray) and x.shape == (n,) and x.dtype == float:
        return x
    return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n,)))
