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

This module holds the :class:`Master` and its general path (the inputs of a unit over the
step, the stepping loop, accepting a step); its other ideas are their own modules, mixed
into it: the compilation (:mod:`cosim.master.compile`), the fast path
(:mod:`cosim.master.fast_path`), the adaptive step with rollback
(:mod:`cosim.master.adaptive`), algebraic loops (:mod:`cosim.master.loops`) and
finite-difference stiffness (:mod:`cosim.master.fd_stiffness`); the options and statistics
are :mod:`cosim.master.options`, a component as stepped :mod:`cosim.master.unit`.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.errors import ModelError, SimulationError
from cosim.master.adaptive import AdaptiveStep
from cosim.master.bonds import Bond, BondEnergy, EnergyBuffer
from cosim.master.compile import Compiler
from cosim.master.fast_path import FastPath
from cosim.master.fd_stiffness import FiniteDifferenceStiffness
from cosim.master.graph import algebraic_loops, loop_groups, step_order
from cosim.master.loops import AlgebraicLoops
from cosim.master.options import MasterOptions, RunStats
from cosim.master.unit import Reject, Unit

if TYPE_CHECKING:
    from cosim.master.system import System



class Master(Compiler, FastPath, AdaptiveStep, AlgebraicLoops, FiniteDifferenceStiffness):
    """Steps a :class:`System`; see the module docstring for the algorithms."""

    def __init__(self, system: System, options: MasterOptions | None = None) -> None:
        self.system = system
        self.options = options or MasterOptions()
        self.options.check()
        comps = list(system.components.values())
        if not comps:
            raise ModelError("system has no components")
        index = {c.name: i for i, c in enumerate(comps)}
        self.units: list[Unit] = []
        off = 0
        for c in comps:
            self.units.append(Unit(c, system.rates[c.name], off))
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
                and not any(u.stiff for u in self.units))  # fmt: skip
        self._fast: list[tuple[Unit, Any, tuple[int, int] | None, bool, int]] | None = (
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
        self._law_bonds: list[tuple[Bond, Unit, float, float, float]] = []
        self._compile_steps()
        self._energy = EnergyBuffer(self.bonds)
        self.t = self._t0 = 0.0

    # life cycle -----------------------------------------------------------
    def initialize(self, t0: float) -> None:
        """Set up all components at ``t0`` (s) and propagate the initial outputs."""
        self.t, self.k, self._t0 = t0, 0, t0
        for u in self.units:
            u.comp.setup(t0)
            self.y[u.out] = [p.start for p in u.comp.outputs]
        for bond in self._law_bonds:  # after setup: an FMU knows then what it can do
            self._bind_force_law(*bond)
        self._bind_rates()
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

    def _initial_inputs(self, u: Unit) -> None:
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

    def _set_inputs(self, u: Unit, big_h: float) -> np.ndarray:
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

    def _force_rates(self, u: Unit) -> np.ndarray:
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
        from_hyd = [f_scale * rate() + uv[k_in] * yv[v_out]
                    for rate, f_scale, k_in, v_out in u.rate_terms]  # fmt: skip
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

    def _interface_force(self, u: Unit, big_h: float) -> np.ndarray:
        """The bond forces (source units) at the end of the step that the mechanics ``u``
        assumed, F0 + phi H - k ds - d ds_dot, from its new outputs: in the adaptive step
        their deviation from the hydraulics' is the coupling's local error."""
        y0, y1 = self.y, self._y_new
        ds, dv = y1[u.s_outs] - y0[u.s_outs], y1[u.v_outs] - y0[u.v_outs]
        change = u.phi * big_h - u.u[u.k_ins] * ds - u.damped * u.u[u.d_ins] * dv
        return y0[u.f_srcs] + change / u.f_scale

    def _bond_motion(self, u: Unit, big_h: float) -> None:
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
    def _check(u: Unit, out: np.ndarray, t: float) -> np.ndarray:
        """``out`` if finite, else :class:`Reject` naming the first bad output."""
        # one sum of plain floats: non-finite (or huge) values make it non-finite
        if not math.isfinite(sum(out.tolist())) and not np.isfinite(out).all():
            bad = u.comp.outputs[int(np.flatnonzero(~np.isfinite(out))[0])].name
            raise Reject(f"{u.comp.name}.{bad} is not finite at t = {t:.9g} s")
        return out

    def _outputs(self, u: Unit, t: float) -> np.ndarray:
        return self._check(u, u.comp.get_outputs(), t)

    def _done(self, u: Unit, ok: bool, t: float, big_h: float) -> None:
        """Count a do_step of ``u``; :class:`Reject` if it discarded the step."""
        self.stats.do_steps[u.comp.name] += 1
        if not ok:
            raise Reject(f"{u.comp.name} discarded the step from t = {t:.9g} s (h = {big_h:g} s)")

    def _do_step(self, u: Unit, t: float, big_h: float, values: np.ndarray) -> np.ndarray:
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
                    self.stats.do_steps[u.comp.name] += -(-self.stats.steps // u.rate)
            self._energy.flush()
            self.stats.wall_time = time.perf_counter() - wall
            self.terminate()
        return self.stats

    def _fixed_step(self, t: float, h: float) -> float:
        try:
            if self._fast is not None:
                self._fast_attempt(t, h)
                self._accept(t, h, self.y)
            else:
                self._accept(t, h, self._attempt(t, h)[0])
        except Reject as exc:
            raise SimulationError(exc.message) from None
        return h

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
