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
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from cosim.errors import ModelError, SimulationError
from cosim.master.component import Component
from cosim.master.graph import algebraic_loops, feeds_through, loop_groups, step_order

if TYPE_CHECKING:
    from cosim.system import PowerBond, System

Algorithm = Literal["jacobi", "gauss-seidel"]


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

    def check(self) -> None:
        """Raise :class:`ModelError` naming the first invalid option."""
        if not self.step > 0.0:
            raise ModelError(f"macro step must be > 0 s, got {self.step}")
        if self.algorithm not in ("jacobi", "gauss-seidel"):
            raise ModelError(f"algorithm {self.algorithm!r} unknown (jacobi, gauss-seidel)")
        if self.extrapolation not in (0, 1, 2):
            raise ModelError(f"extrapolation order must be 0, 1 or 2, got {self.extrapolation}")
        if self.adaptive and not (0 < self.step_min <= self.step <= self.step_max):
            raise ModelError("adaptive step needs 0 < step_min <= step <= step_max")


@dataclass
class BondEnergy:
    """Energy (J) over the run of one power bond: what the hydraulics delivered, what the
    mechanics received, and their difference (created by the coupling when > 0)."""

    name: str
    hydraulics_work: float = 0.0
    mechanics_work: float = 0.0
    residual_abs: float = 0.0

    @property
    def residual(self) -> float:
        """Energy created by the coupling (J): mechanics work minus hydraulic work."""
        return self.mechanics_work - self.hydraulics_work

    def as_dict(self) -> dict[str, float | str]:
        """For run.json."""
        return {
            "bond": self.name,
            "hydraulics_work_J": self.hydraulics_work,
            "mechanics_work_J": self.mechanics_work,
            "residual_J": self.residual,
            "residual_abs_J": self.residual_abs,
        }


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
        self.fd_k: list[tuple[int, _Bond]] = []
        self.stiff: list[tuple[int, int, int]] = []  # (F_x input, k_x input, s_dot_x in y)


@dataclass
class _Bond:
    bond: PowerBond
    mech: int
    hyd: int
    f_in: int  # mechanics input F_x
    k_in: int | None  # mechanics input k_x
    s_out: int  # global y index of s_x
    f_out: int  # global y index of the hydraulic force
    s_in: int  # hydraulics input s
    v_in: int  # hydraulics input s_dot
    f_local: int  # hydraulic force in the hydraulics' outputs
    k: float = 0.0
    energy: BondEnergy = field(default_factory=lambda: BondEnergy(""))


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
        self.stats = RunStats(do_steps={c.name: 0 for c in comps})
        opt = self.options
        fast = (not opt.adaptive and opt.extrapolation == 0 and not self.loops
                and all(u.rate == 1 and not u.stiff for u in self.units))  # fmt: skip
        self._fast: list[tuple[_Unit, Any, tuple[int, int] | None, bool]] | None = (
            [] if fast else None)  # fmt: skip
        self._hist_t: list[float] = []
        self._hist_y: list[np.ndarray] = []
        self._yscale = np.zeros(off)
        self.t = self._t0 = 0.0
        self.k = 0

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

    def _compile_bond(self, b: PowerBond, index: dict[str, int]) -> _Bond:
        mi, hi = index[b.mechanics], index[b.hydraulics]
        mech, hyd = self.units[mi], self.units[hi]
        k_in = mech.comp.input_index(f"k_{b.actuator}") if b.mode != "none" else None
        f_local = hyd.comp.output_index(b.force)
        cb = _Bond(
            bond=b, mech=mi, hyd=hi,
            f_in=mech.comp.input_index(f"F_{b.actuator}"), k_in=k_in,
            s_out=mech.off + mech.comp.output_index(f"s_{b.actuator}"),
            f_out=hyd.off + f_local,
            s_in=hyd.comp.input_index(b.position), v_in=hyd.comp.input_index(b.velocity),
            f_local=f_local, energy=BondEnergy(b.name),
        )  # fmt: skip
        if k_in is not None:
            mech.stiff.append((cb.f_in, k_in, mech.off + mech.comp.output_index(
                f"s_dot_{b.actuator}")))
            if mech.dst.size:  # a stiffness is held, never extrapolated
                mech.held = mech.held | (mech.dst == k_in)
        if b.mode == "finite-difference":
            assert k_in is not None
            mech.fd_k.append((k_in, cb))
        return cb

    # life cycle -----------------------------------------------------------
    def initialize(self, t0: float) -> None:
        """Set up all components at ``t0`` (s) and propagate the initial outputs."""
        self.t, self.k, self._t0 = t0, 0, t0
        for u in self.units:
            u.comp.setup(t0)
            self.y[u.off : u.off + u.n_out] = [p.start for p in u.comp.outputs]
        for unit in self.schedule:
            for _ in range(2 if len(unit) > 1 else 1):
                for i in unit:
                    u = self.units[i]
                    self._apply_inputs(u, self.y, self.y, None, 0.0, 0.0)
                    self.y[u.off : u.off + u.n_out] = self._outputs(u, t0)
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
    def _extrapolation(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """d/dt and d2/dt2 at the last accepted time of the polynomial through history."""
        ts, ys = self._hist_t, self._hist_y
        order = min(order, len(ts) - 1)
        zero = np.zeros_like(self.y)
        if order == 0:
            return zero, zero
        f01 = (ys[0] - ys[1]) / (ts[0] - ts[1])
        if order == 1:
            return f01, zero
        f12 = (ys[1] - ys[2]) / (ts[1] - ts[2])
        f012 = (f01 - f12) / (ts[0] - ts[2])
        return f01 + f012 * (ts[0] - ts[1]), 2.0 * f012

    def _apply_inputs(
        self,
        u: _Unit,
        y_old: np.ndarray,
        y_new: np.ndarray,
        fresh: np.ndarray | None,
        h: float,
        big_h: float,
        d1g: np.ndarray | None = None,
        d2g: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Set the inputs of ``u`` for a step of ``big_h``; returns the polynomial
        (v0, d1, d2) of the extrapolated inputs in source units, for the error estimate."""
        if u.src.size == 0 and not u.fd_k and not u.stiff:
            u.du = None
            self._push(u, u.u)
            return None
        if self.options.extrapolation == 0 and not self.options.adaptive:
            self._apply_hold(u, y_old, y_new, fresh, big_h)
            return None
        v0 = y_old[u.src].copy()
        d1 = np.zeros_like(v0) if d1g is None else d1g[u.src]
        d2 = np.zeros_like(v0) if d2g is None else d2g[u.src]
        d1[u.held] = 0.0
        d2[u.held] = 0.0
        poly = (v0.copy(), d1.copy(), d2.copy()) if self.options.adaptive else None
        if fresh is not None:
            fr = fresh[u.src_unit]
            if fr.any():
                new = y_new[u.src[fr]]
                if self.options.extrapolation == 0 or h == 0.0:
                    v0[fr], d1[fr] = new, 0.0
                else:
                    d1[fr] = np.where(u.held[fr], 0.0, (new - v0[fr]) / h)
                    v0[fr] = np.where(u.held[fr], new, v0[fr])
                d2[fr] = 0.0
        s = u.scale
        u.u[u.dst] = s * v0 + u.offset
        for k_in, b in u.fd_k:
            u.u[k_in] = b.k
        u.u_mean = u.u.copy()  # end value (feedthrough) or mean over the step:
        u.u_mean[u.dst] += s * (d1 * (u.c1 * big_h) + d2 * (u.c2 * big_h * big_h))
        force_rate = self._force_rates(u, y_old)
        for f_in, rate in force_rate:
            u.u_mean[f_in] += rate * big_h / 2
        if u.comp.can_interpolate_inputs and big_h > 0.0:
            u.du = u.du_buf
            u.du[u.dst] = s * d1
            for f_in, rate in force_rate:
                u.du[f_in] += rate
            u.ddu[u.dst] = s * d2
            self._push(u, u.u)
        else:
            u.du = None
            self._push(u, u.u_mean)
        return poly

    def _apply_hold(self, u: _Unit, y_old: np.ndarray, y_new: np.ndarray,
                    fresh: np.ndarray | None, big_h: float) -> None:  # fmt: skip
        """:meth:`_apply_inputs` for zero-order hold: latest values, no derivatives but the
        force rate of interface stiffness."""
        vals = y_old[u.src] if fresh is None else np.where(
            fresh[u.src_unit], y_new[u.src], y_old[u.src])  # fmt: skip
        u.u[u.dst] = u.scale * vals + u.offset
        for k_in, b in u.fd_k:
            u.u[k_in] = b.k
        u.u_mean = u.u.copy()
        u.du = None
        if u.stiff and big_h > 0.0:
            rates = self._force_rates(u, y_old)
            if u.comp.can_interpolate_inputs:
                u.du = u.du_buf
                u.du[:] = 0.0
                u.ddu[:] = 0.0
                for f_in, rate in rates:
                    u.du[f_in] = rate
            for f_in, rate in rates:
                u.u_mean[f_in] += rate * big_h / 2
        self._push(u, u.u if u.du is not None else u.u_mean)

    @staticmethod
    def _force_rates(u: _Unit, y_old: np.ndarray) -> list[tuple[int, float]]:
        """(F_x input, k s_dot0) per stiff bond: the interface stiffness acts on the
        deviation from the motion at the step start, F0 - k (s - s0 - s_dot0 tau)
        = (F0 + k s_dot0 tau) - k (s - s0)."""
        return [(f_in, float(u.u[k_in] * y_old[v_out])) for f_in, k_in, v_out in u.stiff]

    @staticmethod
    def _push(u: _Unit, values: np.ndarray) -> None:
        """Hand input values (and the unit's derivatives, if any) to the component."""
        u.comp.set_inputs(values)
        if u.du is not None:
            u.comp.set_input_derivatives(u.du, 1)
            if u.ddu.any():
                u.comp.set_input_derivatives(u.ddu, 2)

    def _outputs(self, u: _Unit, t: float) -> np.ndarray:
        out = u.comp.get_outputs()
        if not np.isfinite(out).all():
            bad = u.comp.outputs[int(np.flatnonzero(~np.isfinite(out))[0])].name
            raise _Reject(f"{u.comp.name}.{bad} is not finite at t = {t:.9g} s")
        return out

    def _do_step(self, u: _Unit, t: float, big_h: float) -> np.ndarray:
        ok = u.comp.do_step(t, big_h)
        self.stats.do_steps[u.comp.name] += 1
        if not ok:
            raise _Reject(f"{u.comp.name} discarded the step from t = {t:.9g} s (h = {big_h:g} s)")
        return self._outputs(u, t + big_h)

    # stepping -------------------------------------------------------------
    def _fd_stiffness(self, b: _Bond, u: _Unit, t: float, big_h: float, f_nom: float,
                      before: Any) -> None:
        """k = -dF/ds over the step: repeat the hydraulics' step from the snapshot ``before``
        with the velocity input raised by ``fd_velocity``, then restore the nominal state."""
        comp = u.comp
        after = comp.get_state()
        comp.set_state(before)
        dv = self.options.fd_velocity
        pert = (u.u if u.du is not None else u.u_mean).copy()
        pert[b.v_in] += dv
        self._push(u, pert)
        f_pert = self._do_step(u, t, big_h)[b.f_local]
        comp.set_state(after)
        comp.free_state(after)
        b.k = max(0.0, -(f_pert - f_nom) / (dv * big_h))

    def _step_unit(self, i: int, t: float, h: float, ctx: dict[str, Any]) -> None:
        """Step component ``i`` if due; for the adaptive step, note the extrapolated inputs
        (their sources step later) to compare with the sources' new values."""
        u = self.units[i]
        if self.k % u.rate:
            return
        big_h = h * u.rate
        gs = self.options.algorithm == "gauss-seidel" or ctx["in_loop"]
        poly = self._apply_inputs(u, ctx["y_old"], ctx["y_new"], ctx["fresh"] if gs else None,
                                  h, big_h, ctx["d1"], ctx["d2"])  # fmt: skip
        fd = [b for b in self.bonds if b.hyd == i and b.bond.mode == "finite-difference"]
        before = u.comp.get_state() if fd else None
        out = self._do_step(u, t, big_h)
        for b in fd:
            self._fd_stiffness(b, u, t, big_h, float(out[b.f_local]), before)
        if fd:
            u.comp.free_state(before)
        ctx["y_new"][u.off : u.off + u.n_out] = out
        ctx["fresh"][i] = True
        if poly is None:
            return
        v0, d1, d2 = poly
        pending = ~ctx["fresh_before"][u.src_unit] if gs else np.ones(u.src.size, bool)
        if pending.any():
            pred = (v0 + d1 * big_h + 0.5 * d2 * big_h**2)[pending]
            src = u.src[pending]
            tol = self._atol[src] + self.options.rtol * np.maximum(self._yscale[src],
                                                                   np.abs(pred))  # fmt: skip
            ctx["pending"].append((src, pred, tol))

    def _attempt(self, t: float, h: float) -> tuple[np.ndarray, float]:
        """One macro step from ``t``; returns y(t + h) and the error ratio (<= 1 accepts)."""
        y_old = self.y
        d1, d2 = self._extrapolation(self.options.extrapolation)
        n = len(self.units)
        ctx: dict[str, Any] = {
            "y_old": y_old, "y_new": y_old.copy(), "fresh": np.zeros(n, bool),
            "d1": d1, "d2": d2, "in_loop": False, "pending": [],
        }  # fmt: skip
        for unit in self.schedule:
            ctx["fresh_before"] = ctx["fresh"].copy()
            if len(unit) == 1:
                self._step_unit(unit[0], t, h, ctx)
            else:
                self._iterate_loop(unit, t, h, ctx)
        err = 0.0
        for src, pred, tol in ctx["pending"]:
            err = max(err, float(np.max(np.abs(ctx["y_new"][src] - pred) / tol)))
        if self.options.adaptive:  # energy the coupling creates or destroys in this step
            e_tol = self.options.atol_units.get("J", self.options.atol)
            for b in self.bonds:
                w_mech, w_hyd = self._bond_work(b, y_old, ctx["y_new"], h)
                scale = e_tol + self.options.rtol * max(abs(w_mech), abs(w_hyd))
                err = max(err, abs(w_mech - w_hyd) / scale)
        return ctx["y_new"], err

    def _iterate_loop(self, unit: list[int], t: float, h: float, ctx: dict[str, Any]) -> None:
        states = [self.units[i].comp.get_state() for i in unit]
        ctx["in_loop"] = True
        idx = np.concatenate([np.arange(self.units[i].off, self.units[i].off + self.units[i].n_out)
                              for i in unit])  # fmt: skip
        prev = None
        for it in range(self.options.loop_max_iter):
            self.stats.loop_iterations += 1
            pending = len(ctx["pending"])
            for i in unit:
                self._step_unit(i, t, h, ctx)
            cur = ctx["y_new"][idx].copy()
            if prev is not None and np.all(
                np.abs(cur - prev) <= self.options.loop_tol * (1.0 + np.abs(cur))
            ):
                ctx["in_loop"] = False
                self._free(unit, states)
                return
            prev = cur
            if it < self.options.loop_max_iter - 1:
                del ctx["pending"][pending:]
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

    def _bond_work(self, b: _Bond, y_old: np.ndarray, y_new: np.ndarray,
                   h: float) -> tuple[float, float]:  # fmt: skip
        """Work (J) over the step received by the mechanics (its force, less the interface
        stiffness, over its displacement) and delivered by the hydraulics (its mean force
        over the displacement its velocity input implies)."""
        mech, hyd = self.units[b.mech], self.units[b.hyd]
        ds = y_new[b.s_out] - y_old[b.s_out]
        k = mech.u_mean[b.k_in] if b.k_in is not None else 0.0
        w_mech = mech.u_mean[b.f_in] * ds - 0.5 * k * ds * ds
        w_hyd = 0.5 * (y_old[b.f_out] + y_new[b.f_out]) * hyd.u_mean[b.v_in] * h
        return float(w_mech), float(w_hyd)

    def _accept(self, t: float, h: float, y_new: np.ndarray,
                y_old: np.ndarray | None = None) -> None:  # fmt: skip
        y_old = self.y if y_old is None else y_old
        for b in self.bonds:
            w_mech, w_hyd = self._bond_work(b, y_old, y_new, h)
            b.energy.mechanics_work += w_mech
            b.energy.hydraulics_work += w_hyd
            b.energy.residual_abs += abs(w_mech - w_hyd)
        self.y = y_new
        self.k += 1
        self.t = self._t0 + self.k * h if not self.options.adaptive else t + h
        if self._fast is None:
            self._yscale = np.maximum(self._yscale, np.abs(y_new))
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
            self.stats.t_end = t0
            if observer is not None:
                observer.record(t0, self.y)
            h = opt.step
            eps = 1e-12 * max(1.0, abs(stop))
            while self.t < stop - eps:
                t = self.t
                h_try = min(h, stop - t) if opt.adaptive else opt.step
                if not opt.adaptive and t + h_try > stop + eps:
                    break
                h = self._adaptive_step(t, h_try) if opt.adaptive else self._fixed_step(t, h_try)
                if observer is not None:
                    observer.record(self.t, self.y)
        finally:
            if self._fast is not None:
                for u in self.units:
                    self.stats.do_steps[u.comp.name] += self.stats.steps
            self.stats.wall_time = time.perf_counter() - wall
            self.terminate()
        return self.stats

    def _fixed_step(self, t: float, h: float) -> float:
        try:
            if self._fast is not None:
                y_old = self._fast_attempt(t, h)
                self._accept(t, h, self.y, y_old)
            else:
                self._accept(t, h, self._attempt(t, h)[0])
        except _Reject as exc:
            raise SimulationError(exc.message) from None
        return h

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
            plain = bool(np.all(u.scale == 1.0) and np.all(u.offset == 0.0))
            # one plain connection: a scalar copy, the cheapest exchange
            scalar = (int(u.dst[0]), int(u.src[0])) if plain and u.src.size == 1 else None
            self._fast.append((u, None if bound is None else bound[0], scalar,
                               u.src.size > 0 and scalar is None))  # fmt: skip

    def _fast_attempt(self, t: float, h: float) -> np.ndarray:
        """The fixed-step, zero-order-hold case without loops or interface stiffness: ``y``
        updated in place, inputs gathered from it (Jacobi: from the copy of the old values,
        which is returned)."""
        y = self.y
        y_old = y.copy()
        y_in = y_old if self.options.algorithm == "jacobi" else y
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
        return y_old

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
        return [b.energy for b in self.bonds]

    def signal_index(self, ref: str) -> int:
        """Index of output ``comp.port`` in ``y``."""
        try:
            return self.signal_names.index(ref)
        except ValueError:
            raise ModelError(f"unknown output signal {ref!r}; outputs are "
                             f"{', '.join(self.signal_names)}") from None  # fmt: skip
