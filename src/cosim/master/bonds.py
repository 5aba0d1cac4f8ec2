"""Power bonds in the master: what a bond connects (indexes into the master's output
vector and the units' inputs) and the energy bookkeeping of each bond, buffered per accepted
macro step and summed in step order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from cosim.master.system import PowerBond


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
class Bond:
    """A power bond as the master indexes it: its units, their inputs and outputs, and the
    finite-difference stiffness ``k`` (N/m) where the bond makes one."""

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
    d_in: int | None  # mechanics input d_x
    sd_out: int  # global y index of s_dot_x
    f_scale: float = 1.0  # the connection's factor from the hydraulic force to F_x
    k: float = 0.0
    energy: BondEnergy = field(default_factory=lambda: BondEnergy(""))


class EnergyBuffer:
    """Per accepted step the bond quantities (mean F_x, k_x, d_x and s_dot inputs; s_x,
    s_dot_x and the hydraulic force after the step; h); :meth:`flush` adds their work to the
    energies."""

    BLOCK = 256  # steps
    NQ = 7  # quantities per bond and step, before h

    def __init__(self, bonds: list[Bond]) -> None:
        self.bonds = bonds
        nb = len(bonds)
        self.rows = np.zeros((self.BLOCK, self.NQ * nb + 1))
        self.n = 0
        self.sf = np.array([b.s_out for b in bonds] + [b.sd_out for b in bonds]
                           + [b.f_out for b in bonds], dtype=np.intp)  # fmt: skip
        self.last = np.zeros(3 * nb)  # s_x, s_dot_x, force before the first buffered step
        self.arrays: list[np.ndarray] = []
        self.idx = np.zeros(0, dtype=np.intp)

    def bind(self, units: Sequence[Any], y: np.ndarray) -> None:
        """Index the units' mean-input arrays (as the run will use them), then ``y``."""
        members = sorted({i for b in self.bonds for i in (b.mech, b.hyd)})
        self.arrays = [units[i].u_mean for i in members] + [np.zeros(1)]
        start, zero = {}, 0  # where each member's inputs and the zero start
        for i in members:
            start[i], zero = zero, zero + units[i].u_mean.size
        idx = ([start[b.mech] + b.f_in for b in self.bonds]
               + [zero if b.k_in is None else start[b.mech] + b.k_in for b in self.bonds]
               + [zero if b.d_in is None else start[b.mech] + b.d_in for b in self.bonds]
               + [start[b.hyd] + b.v_in for b in self.bonds]
               + list(zero + 1 + self.sf))  # fmt: skip
        self.idx = np.array(idx, dtype=np.intp)
        self.last = y[self.sf]
        self.n = 0

    def current(self, y_new: np.ndarray) -> np.ndarray:
        """The quantities of the step ending in ``y_new`` (one row without h)."""
        return np.concatenate([*self.arrays, y_new])[self.idx]

    def record(self, y_new: np.ndarray, h: float) -> None:
        """Buffer the accepted step ending in ``y_new``."""
        row = self.rows[self.n]
        # (mode "clip": the indexes are valid; numpy then takes straight into ``out``)
        np.concatenate([*self.arrays, y_new]).take(self.idx, out=row[:-1], mode="clip")
        row[-1] = h
        self.n += 1
        if self.n == self.BLOCK:
            self.flush()

    @staticmethod
    def work(q: np.ndarray, before: np.ndarray,
             h: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Work (J) per bond over each step (rows of ``q``, or one row) received by the
        mechanics (its force F_x - k_x (s - s0) - d_x (s_dot - s_dot0) over its motion, the
        velocity linear over the step) and delivered by the hydraulics (its mean force over
        the displacement its velocity input implies); ``before``: s_x, s_dot_x and force
        before the (first) step."""
        nb = before.size // 3
        f, k, d, v = (q[..., j * nb : (j + 1) * nb] for j in range(4))
        new = q[..., 4 * nb :]
        old = np.vstack([before, new[:-1]]) if q.ndim == 2 else before
        s_old, sd_old, f_old = old[..., :nb], old[..., nb : 2 * nb], old[..., 2 * nb :]
        s_new, sd_new, f_new = new[..., :nb], new[..., nb : 2 * nb], new[..., 2 * nb :]
        ds, dv = s_new - s_old, sd_new - sd_old
        w_mech = f * ds - 0.5 * k * ds * ds - d * h * dv * (0.5 * sd_old + dv / 3.0)
        w_hyd = 0.5 * (f_old + f_new) * v * h
        return w_mech, w_hyd

    def flush(self) -> None:
        """Add the buffered steps' work to the bonds' energies (summed in step order)."""
        if not self.n:
            return
        rows = self.rows[: self.n]
        w_mech, w_hyd = self.work(rows[:, :-1], self.last, rows[:, -1:])
        self.last = rows[-1, 4 * len(self.bonds) : -1].copy()
        self.n = 0
        energies = [b.energy for b in self.bonds]
        so_far = [[e.mechanics_work for e in energies] + [e.hydraulics_work for e in energies]
                  + [e.residual_abs for e in energies]]  # fmt: skip
        terms = np.hstack([w_mech, w_hyd, np.abs(w_mech - w_hyd)])
        # a running sum, step by step (np.sum would add in another order)
        total = np.add.accumulate(np.vstack([so_far, terms]))[-1].tolist()
        nb = len(energies)
        for j, e in enumerate(energies):
            e.mechanics_work, e.hydraulics_work = total[j], total[nb + j]
            e.residual_abs = total[2 * nb + j]
