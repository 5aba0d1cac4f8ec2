"""The master's settings (:class:`MasterOptions`) and the step statistics of a run
(:class:`RunStats`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from cosim.errors import ModelError

Algorithm = Literal["jacobi", "gauss-seidel"]
Coupling = Literal["consistent", "predicted"]


@dataclass
class MasterOptions:
    """Settings of a run. Times in s.

    ``extrapolation``: order of the input polynomial for sources not yet stepped (0 hold,
    1 linear, 2 quadratic). ``adaptive``: vary the macro step between ``step_min`` and
    ``step_max`` so that the predicted-vs-actual input error stays below
    ``atol + rtol * |signal|max`` (``atol_units`` overrides ``atol`` for signals of a unit,
    e.g. ``{"N": 1.0}``) and the energy each power bond creates or destroys in a step below
    ``atol_units["J"] + rtol * |work in the step|``; needs every component to save its state.
    ``loop_tol``/``loop_max_iter``: fixed-point iteration of algebraic loops.
    ``fd_velocity`` (m/s): velocity perturbation of a finite-difference interface stiffness.
    ``coupling``: the interface model of power bonds with a stiffness (see
    :class:`Master`): "consistent" (default) or "predicted" (the spring centred on the
    position predicted from the step-start velocity, as in coupling-notes.md).
    ``force_laws``: in the consistent coupling, a mechanics that takes them re-evaluates
    each bond force's direct feedthrough (the hydraulics' output at trial s, s_dot at its
    present state: friction, end stops) at every one of its solver steps.
    """

    step: float = 1e-3
    algorithm: Algorithm = "gauss-seidel"
    extrapolation: int = 0
    adaptive: bool = False
    rtol: float = 1e-3
    atol: float = 1e-9
    atol_units: dict[str, float] = field(default_factory=dict)
    step_min: float = 1e-7
    step_max: float = float("inf")
    loop_tol: float = 1e-10
    loop_max_iter: int = 50
    fd_velocity: float = 1e-3
    coupling: Coupling = "consistent"
    force_laws: bool = True

    def check(self) -> None:
        """Raise :class:`ModelError` naming the first invalid option."""
        if not self.step > 0.0:
            raise ModelError(f"macro step must be > 0 s, got {self.step}")
        if self.algorithm not in ("jacobi", "gauss-seidel"):
            raise ModelError(f"algorithm {self.algorithm!r} unknown (jacobi, gauss-seidel)")
        if self.coupling not in ("consistent", "predicted"):
            raise ModelError(f"coupling {self.coupling!r} unknown (consistent, predicted)")
        if self.extrapolation not in (0, 1, 2):
            raise ModelError(f"extrapolation order must be 0, 1 or 2, got {self.extrapolation}")
        if self.adaptive and not (0 < self.step_min <= self.step <= self.step_max):
            raise ModelError("adaptive step needs 0 < step_min <= step <= step_max")


@dataclass
class RunStats:
    """Step statistics of a run."""

    steps: int = 0
    rejected: int = 0
    forced: int = 0  # steps accepted at step_min although above the tolerance
    loop_iterations: int = 0
    h_min: float = float("inf")
    h_max: float = 0.0
    do_steps: dict[str, int] = field(default_factory=dict)
    wall_time: float = 0.0
    t_end: float = 0.0
    # finite-difference stiffness that came out negative (used as 0), per bond: how often,
    # the most negative value (N/m) and when first (s)
    negative_stiffness: dict[str, dict[str, float]] = field(default_factory=dict)

    def as_dict(self, t0: float) -> dict[str, Any]:
        """For run.json (with the real-time factor, simulated / wall time)."""
        sim = self.t_end - t0
        return {
            "macro_steps": self.steps,
            "rejected_steps": self.rejected,
            "steps_forced_at_step_min": self.forced,
            "loop_iterations": self.loop_iterations,
            "step_min_s": self.h_min if self.steps else None,
            "step_max_s": self.h_max if self.steps else None,
            "do_step_calls": self.do_steps,
            "negative_fd_stiffness": self.negative_stiffness,
            "wall_time_s": self.wall_time,
            "real_time_factor": sim / self.wall_time if self.wall_time > 0 else None,
        }
