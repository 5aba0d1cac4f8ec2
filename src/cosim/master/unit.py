"""One component as the master steps it (:class:`Unit`: the index arrays of where its
inputs come from in the output vector ``y``, compiled before the run) and the rejected step
(:class:`Reject`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from cosim.master.bonds import Bond
from cosim.master.component import Component


class Reject(Exception):
    """A component discarded a step or produced a non-finite output (retry smaller)."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class Unit:
    """Index arrays of one component: where its inputs come from in ``y``."""

    def __init__(self, comp: Component, rate: int, off: int) -> None:
        self.comp = comp
        self.rate = rate
        self.off = off
        self.n_out = len(comp.outputs)
        self.u = np.array([p.start for p in comp.inputs], dtype=float)
        self.u_mean = self.u.copy()
        self.du: np.ndarray | None = None
        self.du_buf = np.zeros(len(comp.inputs))
        self.ddu = np.zeros(len(comp.inputs))
        self.c1 = np.zeros(0)  # end value (1, 1/2) or mean (1/2, 1/6) of v0 + d1 t + d2 t2/2
        self.c2 = np.zeros(0)
        self.dst = np.zeros(0, dtype=np.intp)
        self.src = np.zeros(0, dtype=np.intp)
        self.src_unit = np.zeros(0, dtype=np.intp)
        self.scale = np.zeros(0)
        self.offset = np.zeros(0)
        self.held = np.zeros(0, dtype=bool)
        self.feedthrough = np.zeros(0, dtype=bool)
        self.fd_k: list[tuple[int, Bond]] = []
        # (F_x input, k_x input, d_x input or -1, s_dot_x in y, s_x in y, force in y, scale)
        self.stiff: list[tuple[int, int, int, int, int, int, float]] = []
        # compiled by Master._compile_steps
        self.scaled = False  # a connection has a scale other than 1
        self.shifted = False  # a connection has an offset
        self.idle = True  # no connected inputs, no interface stiffness
        self.vidx = np.zeros(0, dtype=np.intp)  # input values in [y_old | y_new]
        self.didx = np.zeros(0, dtype=np.intp)  # input derivatives in [live | frozen | 0]
        self.pidx = np.zeros(0, dtype=np.intp)  # adaptive: sources not yet stepped, in y,
        self.pdidx = np.zeros(0, dtype=np.intp)  # and their extrapolated derivatives
        self.f_ins = np.zeros(0, dtype=np.intp)  # stiff bonds: F_x, k_x and d_x inputs (d_x:
        self.k_ins = np.zeros(0, dtype=np.intp)  # 0 where none), s_dot_x, s_x and the
        self.d_ins = np.zeros(0, dtype=np.intp)  # hydraulic force in y, its scale
        self.damped = np.zeros(0)  # 1.0 where the bond has a damping input
        self.v_outs = np.zeros(0, dtype=np.intp)
        self.s_outs = np.zeros(0, dtype=np.intp)
        self.f_srcs = np.zeros(0, dtype=np.intp)
        self.f_scale = np.zeros(0)
        self.phi = np.zeros(0)  # the force rates of the step being taken (N/s)
        # bonds whose hydraulics gives output rates: (position in stiff, component, its
        # output index, scale of the force, k_x input, s_dot_x in y); and as bound after
        # the components' setup, (the output's rate, scale, k_x input, s_dot_x in y)
        self.rate_srcs: list[tuple[int, Component, int, float, int, int]] = []
        self.rate_terms: list[tuple[Callable[[], float], float, int, int]] = []
        # their units, once each: their other inputs (valve commands) are set to what they
        # will step with before their force rates are taken
        self.rate_units: list[Unit] = []
        self.p_stiff = np.zeros(0, dtype=np.intp)  # bond forces among the pending sources
        self.t_start = self.t_prev = math.nan  # consistent coupling: this and the last step
        self.y_start: np.ndarray | None = None  # start, and ``y`` there
        self.y_prev: np.ndarray | None = None
        # consistent coupling, as the hydraulics of bonds, per bond: s and s_dot inputs, the
        # indexes in [y(t) | y(t + h)] of s_x(t), s_x(t + h) and s_dot_x(t + h), the scale
        # and offset of the s connection and the scale of the s_dot one (plain numbers: a
        # bond is a few scalar operations a step)
        self.bond_in: list[tuple[int, int, int, int, int, float, float, float]] = []
        self.takes_du = False  # gets input derivatives (interpolates, and has some)
        # u, u_mean and du_buf as plain numbers, for the bond work (these arrays are the
        # unit's own for the run: a bonded unit has no zero-copy step)
        self.views: tuple[memoryview, memoryview, memoryview] | None = None
        # as the mechanics of such bonds whose hydraulics holds s_dot at its mean over the
        # step (no input derivatives): (position in stiff, hydraulics, its s_dot input, scale)
        self.mean_v: list[tuple[int, Unit, int, float]] = []
        self.fd_bonds: list[Bond] = []  # finite-difference bonds with this unit as hydraulics
        self.slope = False  # consumers read the live derivatives of its outputs
        self.step: Any = None  # bound Component.fast_step writing into y(t + h), if any
        self.out = slice(off, off + self.n_out)
        self.c_h = -1.0  # the big_h of c1h = c1 big_h and c2hh = c2 big_h^2
        self.c1h = np.zeros(0)
        self.c2hh = np.zeros(0)

    def convert(self, values: np.ndarray) -> np.ndarray:
        """Source values to input values: scale * values + offset."""
        if self.scaled:
            values = self.scale * values
        return values + self.offset if self.shifted else values

    def coefficients(self, big_h: float) -> None:
        """c1 big_h and c2 big_h^2 for steps of ``big_h``."""
        if big_h != self.c_h:
            self.c_h, self.c1h, self.c2hh = big_h, self.c1 * big_h, self.c2 * big_h * big_h
