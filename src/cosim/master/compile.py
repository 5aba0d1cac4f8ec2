"""Compiling a system for the master before the run: the index arrays of the connections,
the power bonds' interface model, the gathers of the general path, the force laws and the
zero-copy steps (see :mod:`cosim.master.algorithm`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cosim.master.bonds import Bond, BondEnergy
from cosim.master.graph import feeds_through
from cosim.master.unit import Unit

if TYPE_CHECKING:
    from cosim.master.system import PowerBond


class Compiler:
    """What :class:`~cosim.master.algorithm.Master` compiles before the run."""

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
                mech.rate_srcs.append((len(mech.stiff), hyd.comp, f_local, f_scale, k_in,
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

    def _compile_bond_inputs(self, u: Unit, i: int, pos: dict[int, int]) -> None:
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

    def _bind_rates(self) -> None:
        """The hydraulics' output rates of the bonds as plain-float calls (after the
        components' setup: an FMU's buffers exist then)."""
        for u in self.units:
            u.rate_terms = [(comp.output_rate(out), f_scale, k_in, v_out)
                            for _, comp, out, f_scale, k_in, v_out in u.rate_srcs]

    def _bind_force_law(self, b: Bond, hyd: Unit, s_scale: float, s_off: float,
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
            f_scale, force = b.f_scale, hyd.comp.trial_output((b.s_in, b.v_in), b.f_local)

            def law(s: float, s_dot: float) -> float:
                return f_scale * force(s_scale * s + s_off, v_scale * s_dot)
        mech.comp.set_force_law(b.bond.actuator, law)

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
