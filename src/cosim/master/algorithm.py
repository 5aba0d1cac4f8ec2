"""Master algorithms: fixed-step Jacobi and Gauss-Seidel, multi-rate, input extrapolation
of order 0/1/2, adaptive macro step with rollback, iterated algebraic loops, interface
stiffness by finite difference, and energy diagnostics of power bonds.

All outputs live in one numpy vector ``y``; each component reads its inputs through index
arrays built once. Over a macro step [t, t + H] a component gets for each input the
polynomial v0 + d1 tau + d2 tau^2 / 2: extrapolated from the last accepted values for
sources not yet stepped, interpolated between y(t) and y(t + h) for sources that have
(Gauss-Seidel). Components that cannot take input derivatives get the polynomial's mean
over the step, which keeps the order of the coupling, or, for inputs with direct
feedthrough to an output, its value at the end of the step (consistent outputs).

Power bonds with an interface stiffness (Gauss-Seidel, mechanics first) share one interface
model over the step (``coupling = "consistent"``): the mechanics gets the bond force as
F(t) + phi tau with its derivative phi, the force rate at frozen motion, and applies
-k (s - s(t)) - d (s_dot - s_dot(t)) implicitly (the hydraulics' ``k_h`` and ``d_h``); the
hydraulics then gets the displacement the mechanics made (s from s(t) to s(t + H), s_dot of
mean (s(t + H) - s(t)) / H). In the adaptive step the bond force's deviation from that model
at the step end is its error. ``"predicted"`` keeps the earlier spring about
s(t) + s_dot(t) tau with phi = k s_dot(t) (coupling-notes.md).

Each step is numpy gathers on index arrays compiled before the run: a unit's input values
come from ``[y(t) | y(t + h)]`` in one gather (held inputs and zero-order hold read the
newest values), their derivatives from ``[live | extrapolated | 0]``, where the live entries
of a source become its interpolation slope once it has stepped. What a bond adds (the
hydraulics' s and s_dot, the force rates) is a few operations on plain numbers per bond,
compiled with it: numpy's cost per call exceeds the arithmetic of one-element arrays. Bond
energies are buffered per step and summed in blocks, sequentially, as step-by-step sums
would be.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from cosim.errors import ModelError, SimulationError
from cosim.master.bonds import Bond, BondEnergy, EnergyBuffer
from cosim.master.component import Component
from cosim.master.graph import algebraic_loops, feeds_through, loop_groups, step_order

if TYPE_CHECKING:
    from cosim.master.system import PowerBond, System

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


class _Reject(Exception):
    """A component discarded a step or produced a non-finite output (retry smaller)."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class _Unit:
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
        # output index array, scale of the force, k_x input, s_dot_x in y)
        self.rate_srcs: list[tuple[int, Component, np.ndarray, float, int, int]] = []
        # their units, once each: their other inputs (valve commands) are set to what they
        # will step with before their force rates are taken
        self.rate_units: list[_Unit] = []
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
        self.mean_v: list[tuple[int, _Unit, int, float]] = []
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


class Master:
    """Steps a :class:`System`; see the module docstring for the algorithms."""

    def __init__(self, system: System, options: MasterOptions | None = None) -> None:
        self.system = system
        self.options = options or MasterOptions()
        self.options.check()
        comps = list(system.components.values())
        if not comps:
            raise ModelError("system has no components")
        index = {c.name: i for i, c in enumerate(comps)}
        self.units: list[_Unit] = []
        off = 0
        for c in comps:
            self.units.append(_Unit(c, system.rates[c.name], off))
            off += len(c.outputs)
        self.y = np.zeros(off)
        self.signal_names = [f"{c.name}.{p.name}" for c in comps for p in c.outputs]
        self.signal_units = [p.unit for c in comps for p in c.outputs]
        self.signal_nominal = [p.nominal for c in comps for p in c.outputs]
        self._atol = np.array([self.options.atol_units.get(u, self.options.atol)
                               for u in self.signal_units])  # fmt: skip
        self._compile_connections(index)
        self.bonds = [self._compile_bond(b, index) for b in system.bonds]
        self.loops = algebraic_loops(system)
        groups = loop_groups(system, self.loops)
        for g in groups:
            cannot = [n for n in g if not system.components[n].can_get_set_state]
            if cannot:
                loop = next(" -> ".join(lp) for lp in self.loops if set(lp) & set(
                    f"{n}.{p.name}" for n in g for p in system.components[n].outputs))
                raise ModelError(
                    f"algebraic loop {loop}: cannot iterate it because {', '.join(cannot)} "
                    "cannot save its state; break the loop (declare no feedthrough or add "
                    "a delay) or use components that support rollback"
                )
            if any(system.rates[n] != 1 for n in g):
                raise ModelError(f"algebraic loop through {', '.join(g)}: all must have rate 1")
        sched = step_order(system, groups)
        self.schedule = [[index[n] for n in unit] for unit in sched]
        if self.options.adaptive:
            cannot = [c.name for c in comps if not c.can_get_set_state]
            if cannot:
                raise ModelError(f"adaptive step needs rollback but {', '.join(cannot)} cannot "
                                 "save its state; use a fixed step")  # fmt: skip
            if any(u.rate != 1 for u in self.units):
                raise ModelError("adaptive step and multi-rate components cannot be combined")
            fixed = [c.name for c in comps if not c.can_vary_step]
            if fixed:
                raise ModelError(f"adaptive step needs components that take any step size, but "
                                 f"{', '.join(fixed)} cannot vary its communication step; use "
                                 "a fixed step")  # fmt: skip
        self.stats = RunStats(do_steps={c.name: 0 for c in comps})
        opt = self.options
        fast = (not opt.adaptive and opt.extrapolation == 0 and not self.loops
                and all(u.rate == 1 and not u.stiff for u in self.units))  # fmt: skip
        self._fast: list[tuple[_Unit, Any, tuple[int, int] | None, bool]] | None = (
            [] if fast else None)  # fmt: skip
        self._hist_t: list[float] = []
        self._hist_y: list[np.ndarray] = []
        self._yscale = np.zeros(off)
        self._order = opt.extrapolation
        self._w = np.zeros(2 * off)  # [y(t) | y(t + h)] of the macro step being taken
        self._y_new = self._w[off:]
        self._wv = memoryview(self._w)  # its plain numbers
        self._d1 = np.zeros(2 * off + 1)  # input derivatives: [live | frozen | 0]
        self._d2 = np.zeros(2 * off + 1)
        self._law_bonds: list[tuple[Bond, _Unit, float, float, float]] = []
        self._compile_steps()
        self._energy = EnergyBuffer(self.bonds)
        self.t = self._t0 = 0.0

    # compilation ----------------------------------------------------------
    def _compile_connections(self, index: dict[str, int]) -> None:
        per: dict[int, list[tuple[int, int, int, float, float]]] = {
            i: [] for i in range(len(self.units))}
        for c in self.system.connections:
            su, du = self.units[index[c.src]], index[c.dst]
            src = su.off + su.comp.output_index(c.src_port)
            per[du].append((self.units[du].comp.input_index(c.dst_port), src, index[c.src],
                            c.scale, c.offset))  # fmt: skip
        for i, rows in per.items():
            u = self.units[i]
            if rows:
                dst, src, sunit, scale, offset = zip(*rows, strict=True)
                u.dst = np.array(dst, dtype=np.intp)
                u.src = np.array(src, dtype=np.intp)
                u.src_unit = np.array(sunit, dtype=np.intp)
                u.scale = np.array(scale, dtype=float)
                u.offset = np.array(offset, dtype=float)
                u.held = np.array([self.units[s].rate > 1 for s in sunit], dtype=bool)
                u.feedthrough = np.array([feeds_through(u.comp, u.comp.inputs[d].name)
                                          for d in dst], dtype=bool)  # fmt: skip
                u.c1 = np.where(u.feedthrough, 1.0, 0.5)
                u.c2 = np.where(u.feedthrough, 0.5, 1.0 / 6.0)

    def _compile_bond(self, b: PowerBond, index: dict[str, int]) -> Bond:
        mi, hi = index[b.mechanics], index[b.hydraulics]
        mech, hyd = self.units[mi], self.units[hi]
        k_in = mech.comp.input_index(f"k_{b.actuator}") if b.mode != "none" else None
        d_in = mech.comp.input_index(f"d_{b.actuator}") if b.damped else None
        f_local = hyd.comp.output_index(b.force)
        cb = Bond(
            bond=b, mech=mi, hyd=hi,
            f_in=mech.comp.input_index(f"F_{b.actuator}"), k_in=k_in,
            s_out=mech.off + mech.comp.output_index(f"s_{b.actuator}"),
            f_out=hyd.off + f_local,
            s_in=hyd.comp.input_index(b.position), v_in=hyd.comp.input_index(b.velocity),
            f_local=f_local, d_in=d_in,
            sd_out=mech.off + mech.comp.output_index(f"s_dot_{b.actuator}"),
            energy=BondEnergy(b.name),
        )  # fmt: skip
        if k_in is not None:
            cb.f_scale = f_scale = float(mech.scale[mech.dst == cb.f_in][0])
            if hyd.comp.can_get_output_rates and self.options.coupling == "consistent":
                mech.rate_srcs.append((len(mech.stiff), hyd.comp,
                                       np.array([f_local], dtype=np.intp), f_scale, k_in,
                                       cb.sd_out))  # fmt: skip
                if hyd not in mech.rate_units:
                    mech.rate_units.append(hyd)
            mech.stiff.append((cb.f_in, k_in, -1 if d_in is None else d_in, cb.sd_out,
                               cb.s_out, cb.f_out, f_scale))  # fmt: skip
            if mech.dst.size:  # force, stiffness and damping are held, never extrapolated:
                # the interface model predicts the force over the step
                mech.held = (mech.held | (mech.dst == cb.f_in) | (mech.dst == k_in)
                             | (mech.dst == d_in))  # fmt: skip
        if b.mode == "finite-difference":
            assert k_in is not None
            mech.fd_k.append((k_in, cb))
        return cb

    def _compile_steps(self) -> None:
        """Index arrays of the general path (see the module docstring). A unit reads the
        newest values (Gauss-Seidel, or inside an algebraic loop) or those at the step start
        (Jacobi); its sources are fresh if scheduled before it."""
        n, order = self.y.size, self.options.extrapolation
        pos: dict[int, int] = {}
        start: dict[int, int] = {}  # position of the first unit of its loop group
        newest: dict[int, bool] = {}
        for unit in self.schedule:
            first = len(pos)
            for i in unit:
                pos[i], start[i] = len(pos), first
                newest[i] = self.options.algorithm == "gauss-seidel" or len(unit) > 1
        for i, u in enumerate(self.units):
            u.scaled, u.shifted = bool(np.any(u.scale != 1.0)), bool(np.any(u.offset != 0.0))
            u.fd_bonds = [b for b in self.bonds
                          if b.hyd == i and b.bond.mode == "finite-difference"]  # fmt: skip
            self._compile_bond_inputs(u, i, pos)
            if order == 0 and not u.stiff and not u.bond_in:  # inputs = their mean
                u.u_mean = u.u
            u.takes_du = u.comp.can_interpolate_inputs and bool(order or u.stiff or u.bond_in)
            if u.bond_in or u.stiff:
                u.views = (memoryview(u.u), memoryview(u.u_mean), memoryview(u.du_buf))
            u.idle = u.src.size == 0 and not u.fd_k and not u.stiff
            cols = list(zip(*u.stiff, strict=True)) or [()] * 7
            u.f_ins, u.k_ins, u.d_ins, u.v_outs, u.s_outs, u.f_srcs = (
                np.array(c, dtype=np.intp) for c in cols[:6])  # fmt: skip
            u.f_scale = np.array(cols[6], dtype=float)
            u.damped = (u.d_ins >= 0).astype(float)
            u.d_ins = np.maximum(u.d_ins, 0)
            new = n if newest[i] else 0
            if order == 0:
                u.vidx = u.src + new
            else:
                u.vidx = np.where(u.held, u.src + new, u.src)
                u.didx = np.where(u.held, 2 * n, u.src + (n - new))
                for j in u.src_unit[~u.held]:
                    self.units[j].slope = self.units[j].slope or newest[i]
            pending = np.array([not newest[i] or pos[int(j)] >= start[i] for j in u.src_unit],
                               dtype=bool)  # fmt: skip
            u.pidx = u.src[pending]
            u.pdidx = np.where(u.held, 2 * n, u.src + n)[pending]
            # bond forces among them: predicted by the interface model, not extrapolated
            where = {int(src): j for j, src in enumerate(u.pidx)}
            u.p_stiff = np.array([where.get(int(f), -1) for f in u.f_srcs], dtype=np.intp)

    def _compile_bond_inputs(self, u: _Unit, i: int, pos: dict[int, int]) -> None:
        """Consistent coupling: the s and s_dot inputs of unit ``i`` that are the hydraulic
        side of a bond with interface stiffness whose mechanics steps before it at the same
        rate (Gauss-Seidel), so that the hydraulics sees the mechanics' new displacement."""
        if self.options.coupling != "consistent" or self.options.algorithm != "gauss-seidel":
            return
        for b in self.bonds:
            if (b.hyd != i or b.k_in is None or pos[b.mech] >= pos[i]
                    or self.units[b.mech].rate != u.rate):  # fmt: skip
                continue
            j = int(np.flatnonzero(u.dst == b.s_in)[0])
            s_scale, s_off = float(u.scale[j]), float(u.offset[j])
            v_scale = float(u.scale[np.flatnonzero(u.dst == b.v_in)[0]])
            n = self.y.size
            u.bond_in.append((b.s_in, b.v_in, b.s_out, n + b.s_out, n + b.sd_out, s_scale,
                              s_off, v_scale))  # fmt: skip
            self._law_bonds.append((b, u, s_scale, s_off, v_scale))
            if not u.comp.can_interpolate_inputs:
                mech = self.units[b.mech]
                pos_f = next(k for k, st in enumerate(mech.stiff) if st[0] == b.f_in)
                mech.mean_v.append((pos_f, u, b.v_in, v_scale))

    def _bind_force_law(self, b: Bond, hyd: _Unit, s_scale: float, s_off: float,
                        v_scale: float) -> None:
        """Give the mechanics of bond ``b`` the hydraulics' force law F(s, s_dot) at its
        present state, where both can (``force_laws``): the mechanics then follows friction
        and end stops (nonlinear, e.g. Stribeck's drop near rest, that d_h cannot hold)
        through the step instead of freezing them at the step start."""
        mech = self.units[b.mech]
        if not mech.comp.can_take_force_laws:
            return
        law = None
        # only where the hydraulics take the boom's motion as a ramp: an FMU holding s_dot at
        # the step's mean (FMI 3) has its force moved along d_h instead (lift boom with losses
        # at 10 ms, FMI 3: 2.0 mm / 30 % with the law, 0.47 mm / 6.5 % without)
        if (self.options.force_laws and hyd.comp.can_evaluate_outputs and b.d_in is not None
                and hyd.comp.can_interpolate_inputs
                and feeds_through(hyd.comp, b.bond.velocity)):
            f_scale = b.f_scale
            comp, ins = hyd.comp, np.array([b.s_in, b.v_in], dtype=np.intp)
            outs, trial = np.array([b.f_local], dtype=np.intp), np.zeros(2)

            def law(s: float, s_dot: float) -> float:
                trial[0], trial[1] = s_scale * s + s_off, v_scale * s_dot
                return f_scale * float(comp.evaluate_outputs(ins, trial, outs)[0])
        mech.comp.set_force_law(b.bond.actuator, law)

    # life cycle -----------------------------------------------------------
    def initialize(self, t0: float) -> None:
        """Set up all components at ``t0`` (s) and propagate the initial outputs."""
        self.t, self.k, self._t0 = t0, 0, t0
        for u in self.units:
            u.comp.setup(t0)
            self.y[u.out] = [p.start for p in u.comp.outputs]
        for bond in self._law_bonds:  # after setup: an FMU knows then what it can do
            self._bind_force_law(*bond)
        for unit in self.schedule:
            for _ in range(2 if len(unit) > 1 else 1):
                for i in unit:
                    u = self.units[i]
                    self._initial_inputs(u)
                    self.y[u.out] = self._outputs(u, t0)
        self._hist_t, self._hist_y = [t0], [self.y.copy()]
        self._yscale = np.abs(self.y)

    def terminate(self) -> None:
        """Terminate every component (errors there are not masking the run's outcome)."""
        for u in self.units:
            try:
                u.comp.terminate()
            except Exception:  # noqa: BLE001 - terminate must reach every component
                pass

    # inputs ---------------------------------------------------------------
    def _extrapolate(self) -> None:
        """d/dt and d2/dt2 at the last accepted time of the polynomial through history,
        into the frozen and live derivatives."""
        if not self._order:
            return
        ts, ys = self._hist_t, self._hist_y
        order = min(self._order, len(ts) - 1)
        d1: np.ndarray | float = 0.0
        d2: np.ndarray | float = 0.0
        if order > 0:
            d1 = f01 = (ys[0] - ys[1]) / (ts[0] - ts[1])
        if order == 2:
            f12 = (ys[1] - ys[2]) / (ts[1] - ts[2])
            f012 = (f01 - f12) / (ts[0] - ts[2])
            d1, d2 = f01 + f012 * (ts[0] - ts[1]), 2.0 * f012
        n = self.y.size
        self._d1[:n] = self._d1[n : 2 * n] = d1
        if self._order == 2:  # (else always zero)
            self._d2[:n] = self._d2[n : 2 * n] = d2

    def _initial_inputs(self, u: _Unit) -> None:
        """Inputs from ``y`` during the initialisation, without derivatives."""
        if u.src.size:
            vals = self.y[u.src]
            u.u[u.dst] = u.convert(vals)
        for k_in, b in u.fd_k:
            u.u[k_in] = b.k
        if u.u_mean is not u.u:
            u.u_mean[:] = u.u
        u.du = None
        u.comp.set_inputs(u.u)

    def _set_inputs(self, u: _Unit, big_h: float) -> np.ndarray:
        """Inputs of ``u`` for a step of ``big_h``: zero-order hold of the newest values, or
        the polynomial of the module docstring; plus the force rate of interface stiffness.
        ``u.u_mean`` gets the inputs' mean (or end value) over the step, ``u.du``/``u.ddu``
        the derivatives if the component takes them; returns the values to set."""
        if u.idle:
            u.du = None
            return u.u
        u.u[u.dst] = u.convert(self._w[u.vidx])
        for k_in, b in u.fd_k:
            u.u[k_in] = b.k
        if u.u_mean is not u.u:
            u.u_mean[:] = u.u
        u.du = u.du_buf if u.takes_du else None
        if self._order:
            u.coefficients(big_h)
            d1 = self._d1[u.didx]
            if self._order == 2:
                d2 = self._d2[u.didx]
                inc = d1 * u.c1h + d2 * u.c2hh
            else:
                inc = d1 * u.c1h
            u.u_mean[u.dst] += u.scale * inc if u.scaled else inc
            if u.du is not None:
                u.du[u.dst] = u.scale * d1 if u.scaled else d1
                if self._order == 2:
                    u.ddu[u.dst] = u.scale * d2 if u.scaled else d2
        elif u.du is not None and u.stiff:  # (bond motion sets its entries anew)
            u.du[:] = 0.0
        if u.stiff:
            for j, hyd, v_in, v_scale in u.mean_v:  # the force at s_dot(t), not at the mean
                corr = u.damped[j] * u.u[u.d_ins[j]] * (
                    self.y[u.v_outs[j]] - hyd.u_mean[v_in] / v_scale)
                u.u[u.f_ins[j]] -= corr
                u.u_mean[u.f_ins[j]] -= corr
            u.phi = rates = self._force_rates(u)
            u.u_mean[u.f_ins] += rates * (0.5 * big_h)  # (= rates * big_h / 2 exactly)
            if u.du is not None:
                u.du[u.f_ins] += rates
        if u.bond_in:
            self._bond_motion(u, big_h)
        return u.u if u.du is not None else u.u_mean

    def _force_rates(self, u: _Unit) -> np.ndarray:
        """Rates (N/s) of the bond forces on the mechanics ``u`` at frozen motion, for
        F0 + phi tau - k (s - s0) over the step. "predicted": phi = k s_dot0, a spring about
        the position the step-start velocity predicts (the flow feeds that velocity exactly).
        "consistent": phi = dF/dt + k s_dot(t), the force rate at frozen motion (flow and
        valve), from the hydraulics' output derivative at held inputs where it has one,
        taken with the inputs it will step with (a valve command that switches at t
        changes the flow, hence the force rate, from t on: the lossless lift boom at 5 ms
        0.090 mm / 1.12 % against the monolithic reference with the old command,
        0.024 mm / 0.24 % with the new one);
        else from the unit's previous step, (dF + k ds + d ds_dot) / dt, without what the
        spring and the damper explain (an extrapolated damper force would be an explicit
        damper, unstable for d H / m > 2: cushions, friction near rest). The output
        derivative is better: a secant over a step through friction's kink at rest is not
        the tangent d, and its rest would be extrapolated as an explicit force."""
        y1 = self.y
        if self.options.coupling == "predicted":
            return u.u[u.k_ins] * y1[u.v_outs]
        if self.t != u.t_start:  # a new step (not a retry after a rollback)
            u.t_prev, u.y_prev = u.t_start, u.y_start
            u.t_start, u.y_start = self.t, y1
        assert u.views is not None  # (a unit with interface stiffness)
        uu, uv, yv = u.u, u.views[0], self._wv  # (y1 is the first half of yv)
        for hyd in u.rate_units:  # the rate at the inputs the hydraulics will step with
            if hyd.src.size:
                hyd.u[hyd.dst] = hyd.convert(self._w[hyd.vidx])
                hyd.comp.set_inputs(hyd.u)
        from_hyd = [f_scale * comp.output_rates(idx).item(0) + uv[k_in] * yv[v_out]
                    for _, comp, idx, f_scale, k_in, v_out in u.rate_srcs]  # fmt: skip
        if len(from_hyd) == u.f_ins.size:  # (rate_srcs in the order of the bonds)
            return np.array(from_hyd)
        y0 = u.y_prev
        if y0 is None or not self.t > u.t_prev:
            rates = np.zeros(u.f_ins.size)
        else:
            df = u.f_scale * (y1[u.f_srcs] - y0[u.f_srcs])
            df += uu[u.k_ins] * (y1[u.s_outs] - y0[u.s_outs])
            df += u.damped * uu[u.d_ins] * (y1[u.v_outs] - y0[u.v_outs])
            rates = df / (self.t - u.t_prev)
        for (j, *_), rate in zip(u.rate_srcs, from_hyd, strict=True):
            rates[j] = rate
        return rates

    def _interface_force(self, u: _Unit, big_h: float) -> np.ndarray:
        """The bond forces (source units) at the end of the step that the mechanics ``u``
        assumed, F0 + phi H - k ds - d ds_dot, from its new outputs: in the adaptive step
        their deviation from the hydraulics' is the coupling's local error."""
        y0, y1 = self.y, self._y_new
        ds, dv = y1[u.s_outs] - y0[u.s_outs], y1[u.v_outs] - y0[u.v_outs]
        change = u.phi * big_h - u.u[u.k_ins] * ds - u.damped * u.u[u.d_ins] * dv
        return y0[u.f_srcs] + change / u.f_scale

    def _bond_motion(self, u: _Unit, big_h: float) -> None:
        """The hydraulic side of bonds (consistent coupling): the displacement the
        mechanics made over the step, s from s(t) to s(t + H) and s_dot with mean
        (s(t + H) - s(t)) / H, so the chambers see the volume change the mechanics did; as
        a line ending at s_dot(t + H) where the component interpolates inputs, else held (its
        force then belongs to that mean velocity: the mechanics moves it to its own s_dot(t)
        along d_h)."""
        assert u.views is not None
        w, (uu, um, dv) = self._wv, u.views
        du = dv if u.du is not None else None
        for s_in, v_in, s_t, s_th, v_th, s_scale, s_off, v_scale in u.bond_in:
            s0 = s_scale * w[s_t] + s_off
            s1 = s_scale * w[s_th] + s_off
            sd1 = v_scale * w[v_th]
            v_mean = (s1 - s0) / big_h
            if du is not None:
                uu[s_in], uu[v_in] = s0, 2.0 * v_mean - sd1
                du[s_in], du[v_in] = v_mean, 2.0 * (sd1 - v_mean) / big_h
            else:
                uu[s_in], uu[v_in] = s1, v_mean
                um[s_in] = s1
            um[v_in] = v_mean

    @staticmethod
    def _check(u: _Unit, out: np.ndarray, t: float) -> np.ndarray:
        """``out`` if finite, else :class:`_Reject` naming the first bad output."""
        # one sum of plain floats: non-finite (or huge) values make it non-finite
        if not math.isfinite(sum(out.tolist())) and not np.isfinite(out).all():
            bad = u.comp.outputs[int(np.flatnonzero(~np.isfinite(out))[0])].name
            raise _Reject(f"{u.comp.name}.{bad} is not finite at t = {t:.9g} s")
        return out

    def _outputs(self, u: _Unit, t: float) -> np.ndarray:
        return self._check(u, u.comp.get_outputs(), t)

    def _done(self, u: _Unit, ok: bool, t: float, big_h: float) -> None:
        """Count a do_step of ``u``; :class:`_Reject` if it discarded the step."""
        self.stats.do_steps[u.comp.name] += 1
        if not ok:
            raise _Reject(f"{u.comp.name} discarded the step from t = {t:.9g} s (h = {big_h:g} s)")

    def _do_step(self, u: _Unit, t: float, big_h: float, values: np.ndarray) -> np.ndarray:
        """Hand ``values`` (and the unit's derivatives, if any) to the component, step it
        and return its outputs, checked."""
        comp = u.comp
        comp.set_inputs(values)
        if u.du is not None:
            comp.set_input_derivatives(u.du, 1)
            if self._order == 2 and comp.max_input_derivative_order >= 2 and u.ddu.any():
                comp.set_input_derivatives(u.ddu, 2)
        self._done(u, comp.do_step(t, big_h), t, big_h)
        return self._check(u, comp.get_outputs(), t + big_h)

    # stepping -------------------------------------------------------------
    def _fd_stiffness(self, b: Bond, u: _Unit, t: float, big_h: float, f_nom: float,
                      before: Any) -> None:
        """k = -dF/ds over the step: repeat the hydraulics' step from the snapshot ``before``
        with the velocity input raised by ``fd_velocity``, then restore the nominal state."""
        comp = u.comp
        after = comp.get_state()
        comp.set_state(before)
        dv = self.options.fd_velocity
        pert = (u.u if u.du is not None else u.u_mean).copy()
        pert[b.v_in] += dv
        f_pert = self._do_step(u, t, big_h, pert)[b.f_local]
        comp.set_state(after)
        comp.free_state(after)
        k = -(f_pert - f_nom) / (dv * big_h)
        if k < 0.0:  # not a spring the mechanics can take: used as 0, reported
            neg = self.stats.negative_stiffness.setdefault(
                b.bond.name, {"count": 0, "min_N_per_m": k, "first_t_s": t})
            neg["count"] += 1
            neg["min_N_per_m"] = min(neg["min_N_per_m"], k)
        b.k = max(0.0, k)

    def _step_unit(self, i: int, t: float, h: float,
                   pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None) -> None:
        """Step component ``i`` if due; for the adaptive step (``pending`` given), note the
        extrapolated inputs (their sources step later) to compare with the sources' new
        values."""
        u = self.units[i]
        if self.k % u.rate:
            return
        big_h = h * u.rate
        values = self._set_inputs(u, big_h)
        if u.step is not None:  # sets the inputs (u.u), steps, writes the outputs in y_new
            self._done(u, u.step(t, big_h), t, big_h)
            out = self._check(u, self._y_new[u.out], t + big_h)
        else:
            before = u.comp.get_state() if u.fd_bonds else None
            out = self._do_step(u, t, big_h, values)
            for b in u.fd_bonds:
                self._fd_stiffness(b, u, t, big_h, float(out[b.f_local]), before)
            if u.fd_bonds:
                u.comp.free_state(before)
            self._y_new[u.out] = out
        if u.slope:
            self._d1[u.out] = (out - self.y[u.out]) / h
            if self._order == 2:
                self._d2[u.out] = 0.0
        if pending is not None and u.pidx.size:
            src = u.pidx
            pred = self.y[src] + self._d1[u.pdidx] * big_h + 0.5 * self._d2[u.pdidx] * big_h**2
            if u.stiff and (u.p_stiff >= 0).all():
                pred[u.p_stiff] = self._interface_force(u, big_h)
            tol = self._atol[src] + self.options.rtol * np.maximum(self._yscale[src],
                                                                   np.abs(pred))  # fmt: skip
            pending.append((src, pred, tol))

    def _attempt(self, t: float, h: float) -> tuple[np.ndarray, float]:
        """One macro step from ``t``; returns y(t + h) and (adaptive step) the error ratio
        (<= 1 accepts)."""
        n = self.y.size
        self._w[:n] = self._y_new[:] = self.y
        self._extrapolate()
        adaptive = self.options.adaptive
        pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = (
            [] if adaptive else None)  # fmt: skip
        for unit in self.schedule:
            if len(unit) == 1:
                self._step_unit(unit[0], t, h, pending)
            else:
                self._iterate_loop(unit, t, h, pending)
        y_new = self._y_new.copy()
        err = 0.0
        if not adaptive:
            return y_new, err
        for src, pred, tol in pending or ():
            err = max(err, float(np.max(np.abs(y_new[src] - pred) / tol)))
        if self.bonds:  # energy the coupling creates or destroys in this step
            e_tol = self.options.atol_units.get("J", self.options.atol)
            w_mech, w_hyd = self._energy.work(self._energy.current(y_new),
                                              self.y[self._energy.sf], h)  # fmt: skip
            scale = e_tol + self.options.rtol * np.maximum(np.abs(w_mech), np.abs(w_hyd))
            err = max(err, float(np.max(np.abs(w_mech - w_hyd) / scale)))
        return y_new, err

    def _iterate_loop(self, unit: list[int], t: float, h: float,
                      pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None) -> None:
        states = [self.units[i].comp.get_state() for i in unit]
        idx = np.concatenate([np.arange(self.units[i].off, self.units[i].off + self.units[i].n_out)
                              for i in unit])  # fmt: skip
        prev = None
        for it in range(self.options.loop_max_iter):
            self.stats.loop_iterations += 1
            n_pending = len(pending) if pending is not None else 0
            for i in unit:
                self._step_unit(i, t, h, pending)
            cur = self._y_new[idx].copy()
            if prev is not None and np.all(
                np.abs(cur - prev) <= self.options.loop_tol * (1.0 + np.abs(cur))
            ):
                self._free(unit, states)
                return
            prev = cur
            if it < self.options.loop_max_iter - 1:
                if pending is not None:
                    del pending[n_pending:]
                for i, s in zip(unit, states, strict=True):
                    self.units[i].comp.set_state(s)
        self._free(unit, states)
        names = ", ".join(self.units[i].comp.name for i in unit)
        raise SimulationError(f"algebraic loop through {names} did not converge at "
                              f"t = {t:.9g} s in {self.options.loop_max_iter} iterations; "
                              "reduce the step or raise loop_max_iter")  # fmt: skip

    def _free(self, which: list[int], states: list[Any]) -> None:
        for i, s in zip(which, states, strict=True):
            self.units[i].comp.free_state(s)

    def _accept(self, t: float, h: float, y_new: np.ndarray) -> None:
        if self.bonds:
            self._energy.record(y_new, h)
        self.y = y_new
        self.k += 1
        self.t = self._t0 + self.k * h if not self.options.adaptive else t + h
        if self.options.adaptive:
            self._yscale = np.maximum(self._yscale, np.abs(y_new))
        if self._order:
            self._hist_t = [self.t, *self._hist_t[:2]]
            self._hist_y = [y_new, *self._hist_y[:2]]
        st = self.stats
        st.steps += 1
        st.h_min, st.h_max, st.t_end = min(st.h_min, h), max(st.h_max, h), self.t

    def run(self, t0: float, stop: float, observer: Any = None) -> RunStats:
        """Initialise and step to ``stop`` (s). ``observer.record(t, y)`` (if given) sees
        every accepted step. Raises :class:`SimulationError` naming component, signal and
        time on a failure; the components are terminated either way."""
        if not stop > t0:
            raise ModelError(f"stop time {stop} s must be after the start time {t0} s")
        wall = time.perf_counter()
        opt = self.options
        try:
            self.initialize(t0)
            self._bind_fast()
            self._bind_steps()
            self._energy.bind(self.units, self.y)
            self.stats.t_end = t0
            if observer is not None:
                observer.record(t0, self.y)
            h = opt.step
            eps = 1e-12 * max(1.0, abs(stop))
            while self.t < stop - eps:
                t = self.t
                h_try = min(h, stop - t, self._to_event(t)) if opt.adaptive else opt.step
                if not opt.adaptive and t + h_try > stop + eps:
                    break
                h = self._adaptive_step(t, h_try) if opt.adaptive else self._fixed_step(t, h_try)
                if observer is not None:
                    observer.record(self.t, self.y)
        finally:
            if self._fast is not None:
                for u in self.units:
                    self.stats.do_steps[u.comp.name] += self.stats.steps
            self._energy.flush()
            self.stats.wall_time = time.perf_counter() - wall
            self.terminate()
        return self.stats

    def _to_event(self, t: float) -> float:
        """Adaptive step: the time (s) from ``t`` to the next scheduled event of any
        component (a valve switch), so that no step straddles one; inf if none."""
        t_ev = min(u.comp.next_event_time(t) for u in self.units)
        return t_ev - t if t_ev - t > 1e-12 * max(1.0, abs(t)) else math.inf

    def _fixed_step(self, t: float, h: float) -> float:
        try:
            if self._fast is not None:
                self._fast_attempt(t, h)
                self._accept(t, h, self.y)
            else:
                self._accept(t, h, self._attempt(t, h)[0])
        except _Reject as exc:
            raise SimulationError(exc.message) from None
        return h

    def _bind_steps(self) -> None:
        """General path: zero-copy steps (:meth:`Component.fast_step` into y(t + h)) for
        units that set their inputs as they are, without derivatives: zero-order hold, no
        interface stiffness, no finite-difference bond, not in an algebraic loop."""
        if self._fast is not None or self._order:
            return
        for unit in self.schedule:
            u = self.units[unit[0]]
            if len(unit) > 1 or u.stiff or u.fd_bonds or u.bond_in:
                continue
            bound = u.comp.fast_step(self._w, self.y.size + u.off)
            if bound is not None:
                bound[1][:] = u.u
                u.u = u.u_mean = bound[1]
                u.step = bound[0]

    def _bind_fast(self) -> None:
        """Per scheduled unit: (unit, fast step function or None, its input array)."""
        if self._fast is None:
            return
        self._fast = []
        for unit in self.schedule:
            u = self.units[unit[0]]
            bound = u.comp.fast_step(self.y, u.off)
            if bound is not None:
                bound[1][:] = u.u
                u.u = bound[1]
            u.u_mean = u.u
            plain = not u.scaled and not u.shifted
            # one plain connection: a scalar copy, the cheapest exchange
            scalar = (int(u.dst[0]), int(u.src[0])) if plain and u.src.size == 1 else None
            self._fast.append((u, None if bound is None else bound[0], scalar,
                               u.src.size > 0 and scalar is None))  # fmt: skip

    def _fast_attempt(self, t: float, h: float) -> None:
        """The fixed-step, zero-order-hold case without loops or interface stiffness: ``y``
        updated in place, inputs gathered from it (Jacobi: from a copy of the old values)."""
        y = self.y
        y_in = y.copy() if self.options.algorithm == "jacobi" else y
        for u, step, scalar, gather in self._fast:
            if scalar is not None:
                u.u[scalar[0]] = y_in[scalar[1]]
            elif gather:
                u.u[u.dst] = y_in[u.src] * u.scale + u.offset
            if step is not None:
                ok = step(t, h)
            else:
                u.comp.set_inputs(u.u)
                ok = u.comp.do_step(t, h)
                if ok:
                    y[u.off : u.off + u.n_out] = self._outputs(u, t + h)
            if not ok:
                raise _Reject(f"{u.comp.name} discarded the step from t = {t:.9g} s "
                              f"(h = {h:g} s)")  # fmt: skip
        if not np.isfinite(y).all():
            bad = int(np.flatnonzero(~np.isfinite(y))[0])
            raise _Reject(f"{self.signal_names[bad]} is not finite at t = {t + h:.9g} s")

    def _adaptive_step(self, t: float, h: float) -> float:
        """Try steps from ``h`` down until one is accepted; returns the next step."""
        opt = self.options
        expo = -1.0 / (opt.extrapolation + 1.0)
        states = [u.comp.get_state() for u in self.units]
        everyone = list(range(len(self.units)))
        while True:
            try:
                y_new, err = self._attempt(t, h)
                failure = None
            except _Reject as exc:
                err, failure = float("inf"), exc.message
            if err <= 1.0 or h <= opt.step_min * (1 + 1e-9):
                self._free(everyone, states)
                if failure is not None:
                    raise SimulationError(f"{failure} (at the minimum step {h:g} s)")
                self.stats.forced += err > 1.0
                self._accept(t, h, y_new)
                factor = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**expo))
                return float(np.clip(h * factor, opt.step_min, opt.step_max))
            self.stats.rejected += 1
            for u, s in zip(self.units, states, strict=True):
                u.comp.set_state(s)
            factor = 0.25 if failure else min(0.9, max(0.2, 0.9 * err**expo))
            h = max(opt.step_min, h * factor)

    # results --------------------------------------------------------------
    def energy(self) -> list[BondEnergy]:
        """Energy diagnostics of every power bond so far."""
        self._energy.flush()
        return [b.energy for b in self.bonds]

    def signal_index(self, ref: str) -> int:
        """Index of output ``comp.port`` in ``y``."""
        try:
            return self.signal_names.index(ref)
        except ValueError:
            raise ModelError(f"unknown output signal {ref!r}; outputs are "
                             f"{', '.join(self.signal_names)}") from None  # fmt: skip
