"""Interface stiffness by finite difference: k = -dF/ds of a hydraulic component over the
step, from a repeat of its step with the velocity input perturbed."""

from __future__ import annotations

from typing import Any

from cosim.master.bonds import Bond
from cosim.master.unit import Unit


class FiniteDifferenceStiffness:
    """The finite-difference stiffness of :class:`~cosim.master.algorithm.Master`."""

    def _fd_stiffness(self, b: Bond, u: Unit, t: float, big_h: float, f_nom: float,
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
