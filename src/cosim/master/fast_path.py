"""The master's fast path: fixed step, zero-order hold, no algebraic loop and no interface
stiffness; ``y`` is updated in place, each unit's inputs a scalar copy, one take (all its
inputs plainly connected, in order) or one gather."""

from __future__ import annotations

import math

import numpy as np

from cosim.master.unit import Reject


class FastPath:
    """The fast path of :class:`~cosim.master.algorithm.Master`."""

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
            # every input plainly connected, in order: one take into the inputs
            whole = plain and scalar is None and np.array_equal(u.dst, np.arange(u.u.size))
            gather = 2 if whole else int(u.src.size > 0 and scalar is None)
            self._fast.append((u, None if bound is None else bound[0], scalar, gather,
                               u.rate))  # fmt: skip

    def _fast_attempt(self, t: float, h: float) -> None:
        """The fixed-step, zero-order-hold case without loops or interface stiffness: ``y``
        updated in place, inputs gathered from it (Jacobi: from a copy of the old values); a
        unit of rate r steps over r macro steps in every r-th, its outputs held between."""
        y, k = self.y, self.k
        y_in = y.copy() if self.options.algorithm == "jacobi" else y
        for u, step, scalar, gather, rate in self._fast:
            if rate != 1:
                if k % rate:
                    continue
                big_h = h * rate
            else:
                big_h = h
            if scalar is not None:
                u.u[scalar[0]] = y_in[scalar[1]]
            elif gather == 2:
                y_in.take(u.src, out=u.u, mode="clip")  # (valid indices: no check)
            elif gather:
                u.u[u.dst] = u.convert(y_in[u.src])
            if step is not None:
                ok = step(t, big_h)
            else:
                u.comp.set_inputs(u.u)
                ok = u.comp.do_step(t, big_h)
                if ok:
                    y[u.off : u.off + u.n_out] = self._outputs(u, t + big_h)
            if not ok:
                raise Reject(f"{u.comp.name} discarded the step from t = {t:.9g} s "
                              f"(h = {big_h:g} s)")  # fmt: skip
        if not math.isfinite(y.dot(y)) and not np.isfinite(y).all():  # (a dot: fast)
            bad = int(np.flatnonzero(~np.isfinite(y))[0])
            raise Reject(f"{self.signal_names[bad]} is not finite at t = {t + h:.9g} s")
