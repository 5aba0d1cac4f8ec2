"""Bond force laws followed at a mechanics' solver steps (``MasterOptions.force_laws``).

Over a macro step actuator i pushes with the linear interface model ``push_i - k_i (s_i -
s0_i) - d_i s_dot_i`` (``push_i`` holding ``F_i + d_i s_dot0_i``). Where its hydraulics give
their force law F_i(s, s_dot) at their state of the macro step's start, the mechanics puts
the law's change since that start, ``F_i(s, s_dot) - F_i(s0, s_dot0)``, in place of the
linear damper's ``-d_i (s_dot - s_dot0)`` before every solver step (explicit over one solver
step; the damper stays implicit within it). Friction and end stops are then followed at the
solver step, not frozen over the macro step: a Stribeck drop frozen for 10 ms turns the
extension's 28 Hz stick-slip into chatter that spreads to the other cylinders.
"""

from __future__ import annotations

from collections.abc import Callable, MutableSequence, Sequence

import numpy as np


class ForceLaws:
    """The force laws of a mechanics' actuators, by actuator index."""

    def __init__(self) -> None:
        self.laws: dict[int, Callable[[float, float], float]] = {}
        self._push: list[float] = []
        self._d: list[float] = []
        self._v0: list[float] = []
        self._base: dict[int, float] | None = None

    def __bool__(self) -> bool:
        return bool(self.laws)

    def set(self, i: int, law: Callable[[float, float], float] | None) -> None:
        """Actuator ``i``'s force F(s, s_dot) (N or N m); None: the linear model alone."""
        if law is None:
            self.laws.pop(i, None)
        else:
            self.laws[i] = law

    def start(self, push: Sequence[float], d: Sequence[float], s_dot0: Sequence[float]) -> None:
        """A macro step begins: each actuator's push (N, N m), interface damping (N s/m,
        N m s/rad) and rate s_dot0 (m/s, rad/s) at its start."""
        self._push, self._d, self._v0 = (x.tolist() if isinstance(x, np.ndarray) else list(x)
                                         for x in (push, d, s_dot0))
        self._base = None

    def pushes(self, s: Sequence[float], s_dot: Sequence[float]) -> dict[int, float]:
        """:meth:`follow` as a dict: the pushes of the actuators with a law by index (none
        at the macro step's first solver step)."""
        push: dict[int, float] = {}
        self.follow(s, s_dot, push)
        return push

    def follow(self, s: Sequence[float], s_dot: Sequence[float],
               push: MutableSequence[float] | dict[int, float]) -> None:
        """Before a solver step at ``s``, ``s_dot`` (by actuator index): into ``push`` the
        pushes of the actuators with a law, in place of those at the macro step's start;
        none at its first solver step (there the laws' values at s0, s_dot0 are taken)."""
        if self._base is None:
            self._base = {i: law(float(s[i]), float(s_dot[i])) for i, law in self.laws.items()}
            return
        push0, d, v0, base = self._push, self._d, self._v0, self._base
        for i, law in self.laws.items():
            v = float(s_dot[i])
            push[i] = push0[i] + law(float(s[i]), v) - base[i] + d[i] * (v - v0[i])
