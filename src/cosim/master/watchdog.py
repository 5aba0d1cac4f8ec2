"""Run-time checks that make a bad run impossible to mistake for a good one.

A :class:`Watchdog` is an observer of :meth:`Master.run` (like the recorder; combine them
with :class:`Observers`). Per accepted macro step it copies the bonded signals (bond force,
cylinder position and rate, chamber pressures) into a block buffer, one numpy ``take``;
every ``window`` steps it checks the block, vectorised (4-8 us per macro step on the
mission at 2-5 ms on a shared machine, ``benchmarks/bench_watchdog.py``):

- **coupling energy** per power bond: the cumulative sum of the per-step energy error
  ``|w_mech - w_hyd|`` (the master's ``residual_abs``) and the signed cumulative residual
  against ``rtol * gross work + atol``, where the gross work is the sum over steps of
  ``|mean bond force x displacement|`` (the work that crossed the bond either way; the
  hydraulics' ``sum |w_hyd|`` to first order), judged from ``energy_min_time`` on, every
  ``ENERGY_INTERVAL`` (0.5 s) of simulated time and at the end;
- **pressures** of bonded hydraulic components (outputs ``p_A``, ``p_B`` or
  ``<prefix>.p_A``...) outside ``[p_min, p_relief (1 + relief_margin)]`` (``p_relief`` the
  component's parameter; without one only the lower bound) in more than
  ``pressure_steps`` of any ``pressure_window`` consecutive steps: a cushion spike passes,
  a pressure that keeps leaving its physical range does not;
- **oscillation at the macro-step frequency** in the bond force and the mechanics'
  ``s_dot_<actuator>``: over a window, the mean absolute second difference of the signal
  relative to its scale (the largest magnitude so far, at least ``oscillation_floor`` of
  its unit and the signal's ``nominal``, e.g. an actuator's rated speed) above
  ``oscillation_limit``, with the roughness ``sum |d2x| / sum |dx|`` above
  ``oscillation_roughness`` (``2 sin(pi / P)`` for a sine of period P steps: 2 at the
  Nyquist frequency, 0.8 at 7.8 steps, 0.13 at 50), in ``oscillation_windows``
  consecutive windows. A physical mode sampled at a few steps a period looks the same as
  chatter: the rated speed as the scale keeps the extension's 28 Hz stick-slip (1 cm/s on
  a 0.45 m/s cylinder) from counting as chatter at 10 ms.

Non-finite values, a diverging Exudyn or FMU and a step the master cannot take raise
:class:`~cosim.errors.SimulationError` in the master already; :func:`cosim.status.failure_status`
tells divergence (``unstable``) from a broken component (``failed``).

A tripped check raises :class:`~cosim.errors.UnstableRun` naming check, bond or signal,
time, measured value and limit (``on_unstable = "stop"``, the default), or is recorded as a
warning while the run goes on (``"warn"``). :meth:`Watchdog.summary` (run.json's
``watchdog``) gives every check's worst value and limit per bond or signal, and the trips.

Thresholds (the defaults) were set on the project's own runs; the numbers are in
``README.md`` ("Watchdog"): good runs (the mission at 2 and 5 ms, the lift boom with
Gauss-Seidel up to 20 ms) stay below half of every limit; the mission at 5 ms on the
coupling before the consistent interface model (chatter from about 31 s) and plain Jacobi
on the lift boom trip.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from cosim.errors import ModelError, UnstableRun

if TYPE_CHECKING:
    from cosim.master.algorithm import Master

OnUnstable = Literal["stop", "warn"]


class UnstableWarning(UserWarning):
    """A watchdog check tripped and the run went on (``on_unstable = "warn"``)."""


def _default_floors() -> dict[str, float]:
    return {"N": 1e3, "N.m": 1e2, "m/s": 0.05, "rad/s": 0.05}


@dataclass
class WatchdogOptions:
    """Thresholds of the run-time checks, SI units (see the module docstring).

    ``enabled``: run the checks at all. ``on_unstable``: "stop" raises
    :class:`~cosim.errors.UnstableRun` at the first trip, "warn" records it and goes on.
    ``window`` (macro steps): how often the checks run and the oscillation window, at most;
    fewer where that is longer than ``window_time`` (s), but at least 32 steps.

    Coupling energy per bond, from ``energy_min_time`` (s) on: trip when the summed per-step
    error exceeds ``energy_rtol * gross + energy_atol`` (J), or the signed residual exceeds
    ``energy_signed_rtol * gross + energy_atol``.

    Pressures (Pa): out of ``[p_min, p_relief * (1 + relief_margin)]`` in more than
    ``pressure_steps`` of any ``pressure_window`` consecutive macro steps.

    Oscillation: mean ``|second difference|`` over a window / signal scale above
    ``oscillation_limit`` with roughness above ``oscillation_roughness``, in
    ``oscillation_windows`` consecutive windows; ``oscillation_floor`` is the smallest
    scale per unit (below it a signal is quiet).
    """

    enabled: bool = True
    on_unstable: OnUnstable = "stop"
    window: int = 64
    window_time: float = 0.128
    energy_rtol: float = 0.5
    energy_signed_rtol: float = 0.01
    energy_atol: float = 100.0
    energy_min_time: float = 0.5
    p_min: float = -1.0e5
    relief_margin: float = 0.1
    pressure_steps: int = 5
    pressure_window: int = 50
    oscillation_limit: float = 0.4
    oscillation_roughness: float = 0.8
    oscillation_windows: int = 2
    oscillation_floor: dict[str, float] = field(default_factory=_default_floors)

    def check(self) -> None:
        """Raise :class:`ModelError` naming the first invalid option."""
        if self.on_unstable not in ("stop", "warn"):
            raise ModelError(f"watchdog on_unstable {self.on_unstable!r} unknown (stop, warn)")
        for name in ("window", "pressure_window", "oscillation_windows"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ModelError(f"watchdog {name} must be a whole number >= 1, "
                                 f"got {getattr(self, name)!r}")
        if self.window < 3:
            raise ModelError(f"watchdog window must be >= 3 macro steps, got {self.window}")
        if not self.window_time > 0.0:
            raise ModelError(f"watchdog window_time must be > 0 s, got {self.window_time}")
        if not 0 <= self.pressure_steps < self.pressure_window:
            raise ModelError("watchdog pressure_steps must be >= 0 and below pressure_window")
        for name in ("energy_rtol", "energy_signed_rtol", "energy_atol", "energy_min_time",
                     "relief_margin", "oscillation_limit", "oscillation_roughness"):
            if not getattr(self, name) >= 0.0:
                raise ModelError(f"watchdog {name} must be >= 0, got {getattr(self, name)}")

    @classmethod
    def from_table(cls, table: dict[str, Any] | None) -> WatchdogOptions:
        """Options from a TOML ``[watchdog]`` table (keys as the fields), checked."""
        names = {f.name for f in dataclasses.fields(cls)}
        extra = set(table or {}) - names
        if extra:
            raise ModelError(f"[watchdog] has unknown keys {sorted(extra)}; known: "
                             f"{sorted(names)}")
        opts = cls(**(table or {}))
        opts.check()
        return opts


@dataclass
class BondSignals:
    """Where a power bond's signals are in the master's ``y``: the bond force, the
    mechanics' position and rate, the bonded component's chamber pressures (with their
    upper bound, Pa, or inf)."""

    bond: str
    force: int
    position: int
    rate: int | None
    pressures: list[tuple[int, float]]


def bond_signals(master: Master) -> list[BondSignals]:
    """The bonded signals of every power bond of ``master`` (order of ``master.bonds``);
    pressure upper bounds are ``p_relief`` of the component (no margin), inf without one."""
    where = {n: i for i, n in enumerate(master.signal_names)}
    out = []
    for b in master.bonds:
        pb = b.bond
        comp = master.units[b.hyd].comp
        prefix = pb.force.rpartition(".")[0]
        prefix = f"{prefix}." if prefix else ""
        params = getattr(comp, "parameters", {}) or {}
        relief = params.get(f"{prefix}p_relief", params.get("p_relief"))
        p_hi = float(relief) if relief is not None else float("inf")
        pressures = [(where[f"{comp.name}.{prefix}{p}"], p_hi) for p in ("p_A", "p_B")
                     if f"{comp.name}.{prefix}{p}" in where]  # fmt: skip
        out.append(BondSignals(pb.name, b.f_out, b.s_out,
                               where.get(f"{pb.mechanics}.s_dot_{pb.actuator}"), pressures))
    return out


class Observers:
    """Several observers of :meth:`Master.run` as one: ``record`` calls each in order."""

    def __init__(self, *observers: Any) -> None:
        self.observers = tuple(o for o in observers if o is not None)

    def record(self, t: float, y: np.ndarray) -> None:
        """Observer hook of :meth:`Master.run`."""
        for o in self.observers:
            o.record(t, y)


class Watchdog:
    """Run-time checks of a :class:`Master`'s run (see the module docstring); pass it (or
    :class:`Observers` holding it) as the observer of :meth:`Master.run`, then call
    :meth:`finish` to check the last partial window."""

    def __init__(self, master: Master, options: WatchdogOptions | None = None,
                 emit_warnings: bool = True) -> None:  # fmt: skip
        """``emit_warnings``: with ``on_unstable = "warn"``, a trip also issues an
        :class:`UnstableWarning` (it is always in :attr:`trips`)."""
        self.master = master
        self.emit_warnings = emit_warnings
        self.options = opt = options or WatchdogOptions()
        opt.check()
        self.bonds = bond_signals(master)
        names, units = master.signal_names, master.signal_units
        # buffer columns, each group a slice: positions | forces | rates | pressures
        rates = [b.rate for b in self.bonds if b.rate is not None]
        press = list(dict.fromkeys(i for b in self.bonds for i, _ in b.pressures))
        nb, nr = len(self.bonds), len(rates)
        self._S, self._F = slice(0, nb), slice(nb, 2 * nb)
        self._O, self._P = slice(nb, 2 * nb + nr), slice(2 * nb + nr, 2 * nb + nr + len(press))
        osc = [b.force for b in self.bonds] + rates
        self.osc_names = [names[i] for i in osc]
        floors = opt.oscillation_floor
        nominal = master.signal_nominal
        self._o_scale = np.array([max(floors.get(units[i], 0.0), nominal[i] or 0.0)
                                  for i in osc]) + 1e-300  # fmt: skip
        upper = {i: hi for b in self.bonds for i, hi in b.pressures}
        self.p_names = [names[i] for i in press]
        self._p_lo = np.full(len(press), opt.p_min)
        self._p_hi = np.array([upper[i] * (1.0 + opt.relief_margin) for i in press])
        self._idx = np.array([b.position for b in self.bonds] + osc + press, dtype=np.intp)
        cols = self._idx
        step = getattr(getattr(master, "options", None), "step", None)
        w = opt.window
        if step:  # about window_time of simulated time, 32 .. window steps
            w = min(w, max(32, math.ceil(opt.window_time / step - 1e-9)))
        self.window = w
        self._keep = max(2, opt.pressure_window - 1)
        self._buf = np.zeros((self._keep + w, len(cols)))
        self._rows = [self._buf[self._keep + k] for k in range(w)]
        self._times = np.zeros(self._keep + w)
        self._k = 0  # rows in the current block
        self._seen = 0  # rows checked before it (history rows valid: min(seen, keep))
        self._t0: float | None = None
        self._t_judged = -np.inf
        self.active = opt.enabled and bool(self.bonds)
        no, npr = len(osc), len(press)
        self._windows = 0
        self._gross = np.zeros(nb)
        self._e_abs = np.zeros(nb)
        self._e_signed = np.zeros(nb)
        self._e_worst = np.zeros((2, nb, 4))  # abs / signed: ratio, value, limit, t
        self._o_run = np.zeros(no, dtype=int)  # consecutive oscillating windows
        self._o_worst = np.zeros((no, 3))  # value, roughness, t
        self._p_min = np.full(npr, np.inf)
        self._p_max = np.full(npr, -np.inf)
        self._p_out = np.zeros(npr, dtype=int)  # steps out of bounds
        self._p_count = np.zeros(npr, dtype=int)  # most in one pressure_window
        self.trips: list[dict[str, Any]] = []
        self._tripped: set[tuple[str, str]] = set()

    # hot path -------------------------------------------------------------
    def record(self, t: float, y: np.ndarray) -> None:
        """Observer hook: buffer the bonded signals of the step; check every window."""
        if not self.active:
            return
        k = self._k  # (take mode "clip": the indexes are valid, straight into the row)
        y.take(self._idx, out=self._rows[k], mode="clip")
        self._times[self._keep + k] = t
        self._k = k + 1
        if k + 1 == self.window:
            self._check()

    def finish(self) -> None:
        """Check the steps since the last full window and judge the energy (call after the
        run)."""
        if not self.active:
            return
        if self._k:
            self._check()
        if self._seen:  # the energy verdict at the end
            self._judge_energy(float(self._times[self._keep - 1]), final=True)

    # checks ---------------------------------------------------------------
    def _check(self) -> None:
        n, keep = self._k, self._keep
        h = min(self._seen, keep)
        data = self._buf[keep - h : keep + n]
        times = self._times[keep - h : keep + n]
        if self._t0 is None:
            self._t0 = float(times[0])
        self._windows += 1
        try:
            self._check_pressures(data, times, h)
            self._check_oscillation(data, times, h)
            self._check_energy(data, times, h)
        finally:
            both = self._buf[: keep + n]
            self._buf[:keep] = both[n:].copy()
            tb = self._times[: keep + n]
            self._times[:keep] = tb[n:].copy()
            self._seen += n
            self._k = 0

    def _check_energy(self, data: np.ndarray, times: np.ndarray, h: int) -> None:
        start = max(h - 1, 0)  # the block's steps, each from the row before it
        f, s = data[start:, self._F], data[start:, self._S]
        if f.shape[0] > 1:
            self._gross += np.abs((f[1:] + f[:-1]) * (s[1:] - s[:-1])).sum(axis=0) * 0.5
        self._judge_energy(float(times[-1]))

    #: simulated time (s) between energy verdicts: the master's energy() sums its buffered
    #: steps at a fixed cost of about 80 us; the gross work is summed every window
    ENERGY_INTERVAL = 0.5

    def _judge_energy(self, t: float, final: bool = False) -> None:
        if t - self._t0 < self.options.energy_min_time - 1e-12:
            return
        if not final and t - self._t_judged < self.ENERGY_INTERVAL - 1e-12:
            return
        self._t_judged = t
        for j, e in enumerate(self.master.energy()):
            self._e_abs[j], self._e_signed[j] = e.residual_abs, e.residual
        opt = self.options
        for c, (value, rtol, check) in enumerate(
                ((self._e_abs, opt.energy_rtol, "energy"),
                 (np.abs(self._e_signed), opt.energy_signed_rtol, "energy-signed"))):
            limit = rtol * self._gross + opt.energy_atol
            ratio = value / limit
            worst = self._e_worst[c]
            better = ratio > worst[:, 0]
            if better.any():
                worst[better] = np.column_stack([ratio, value, limit,
                                                 np.full_like(ratio, t)])[better]
            if not (ratio > 1.0).any():
                continue
            for j in np.flatnonzero(ratio > 1.0):
                what = ("summed per-step energy error" if c == 0
                        else "signed energy residual (created > 0)")
                self._trip(check, self.bonds[j].bond, t, float(value[j]), float(limit[j]), "J",
                           f"{what} of the bond against {rtol:g} x its gross work "
                           f"{self._gross[j]:.4g} J + {opt.energy_atol:g} J: the coupling "
                           "creates or destroys energy; reduce the macro step or couple "
                           "more strongly")

    def _check_pressures(self, data: np.ndarray, times: np.ndarray, h: int) -> None:
        if not self.p_names:
            return
        p = data[:, self._P]
        block = p[h:]
        lo, hi = block.min(axis=0), block.max(axis=0)
        np.minimum(self._p_min, lo, out=self._p_min)
        np.maximum(self._p_max, hi, out=self._p_max)
        if not ((lo < self._p_lo).any() or (hi > self._p_hi).any()):
            return
        out = (p < self._p_lo) | (p > self._p_hi)
        self._p_out += out[h:].sum(axis=0)
        w = self.options.pressure_window
        cs = np.vstack([np.zeros((1, p.shape[1]), dtype=int), np.cumsum(out, axis=0)])
        rows = np.arange(h, p.shape[0])
        count = cs[rows + 1] - cs[np.maximum(rows + 1 - w, 0)]  # in the window ending there
        np.maximum(self._p_count, count.max(axis=0), out=self._p_count)
        over = count > self.options.pressure_steps
        for j in np.flatnonzero(over.any(axis=0)):
            k = h + int(np.argmax(over[:, j]))
            value = float(p[k, j])
            low = value < self._p_lo[j]
            limit = float(self._p_lo[j] if low else self._p_hi[j])
            self._trip("pressure", self.p_names[j], float(times[k]), value, limit, "Pa",
                       f"{'below' if low else 'above'} its bound in {int(count[k - h, j])} of "
                       f"the last {w} macro steps (physical range: p_min .. p_relief x "
                       f"{1 + self.options.relief_margin:g})")

    def _check_oscillation(self, data: np.ndarray, times: np.ndarray, h: int) -> None:
        x = data[max(h - 2, 0):, self._O]
        if x.shape[0] < 3:
            return
        np.maximum(self._o_scale, np.abs(x).max(axis=0), out=self._o_scale)
        d1 = x[1:] - x[:-1]
        d2 = d1[1:] - d1[:-1]
        a2 = np.abs(d2).sum(axis=0)
        value = a2 / (d2.shape[0] * self._o_scale)
        rough = a2 / np.maximum(np.abs(d1[1:]).sum(axis=0), 1e-300)
        opt = self.options
        cand = value * (rough > opt.oscillation_roughness)  # 0 where the motion is smooth
        better = cand > self._o_worst[:, 0]
        if better.any():
            self._o_worst[better] = np.column_stack(
                [value, rough, np.full_like(value, float(times[-1]))])[better]
        hit = cand > opt.oscillation_limit
        if not (hit.any() or self._o_run.any()):
            return
        self._o_run = np.where(hit, self._o_run + 1, 0)
        t = float(times[-1])
        for j in np.flatnonzero(self._o_run >= opt.oscillation_windows):
            period = np.pi / np.arcsin(min(rough[j] / 2.0, 1.0))
            self._trip("oscillation", self.osc_names[j], t, float(value[j]),
                       opt.oscillation_limit, "",
                       f"mean |second difference| / scale over {d2.shape[0]} macro steps in "
                       f"{self._o_run[j]} consecutive windows; roughness {rough[j]:.2f} "
                       f"(a period of about {period:.1f} macro steps): the coupling "
                       "chatters or a mode is under-resolved; reduce the macro step or "
                       "couple more strongly")

    def _trip(self, check: str, where: str, t: float, value: float, limit: float, unit: str,
              detail: str) -> None:
        if (check, where) in self._tripped:
            return
        self._tripped.add((check, where))
        trip = {"check": check, "where": where, "t_s": t, "value": value, "limit": limit,
                "unit": unit, "action": self.options.on_unstable}
        self.trips.append(trip)
        u = f" {unit}" if unit else ""
        message = (f"watchdog: {check} check tripped on {where} at t = {t:.6g} s: "
                   f"{value:.4g}{u} against the limit {limit:.4g}{u} ({detail})")
        trip["message"] = message
        if self.options.on_unstable == "stop":
            raise UnstableRun(message, trip)
        if self.emit_warnings:
            warnings.warn(message, UnstableWarning, stacklevel=2)

    # results --------------------------------------------------------------
    @property
    def tripped(self) -> bool:
        """Whether any check tripped."""
        return bool(self.trips)

    def summary(self) -> dict[str, Any]:
        """For run.json: options, per check and bond / signal the worst measured value and
        its limit, and the trips."""
        energy: dict[str, Any] = {}
        for j, b in enumerate(self.bonds):
            ea, es = self._e_worst[0, j], self._e_worst[1, j]
            energy[b.bond] = {
                "gross_work_J": float(self._gross[j]),
                "residual_abs_J": float(self._e_abs[j]),
                "residual_J": float(self._e_signed[j]),
                "abs": {"worst_ratio": float(ea[0]), "value_J": float(ea[1]),
                        "limit_J": float(ea[2]), "t_s": float(ea[3])},
                "signed": {"worst_ratio": float(es[0]), "value_J": float(es[1]),
                           "limit_J": float(es[2]), "t_s": float(es[3])},
            }  # fmt: skip
        pressure = {
            n: {"min_Pa": float(self._p_min[j]), "max_Pa": float(self._p_max[j]),
                "lower_Pa": float(self._p_lo[j]), "upper_Pa": float(self._p_hi[j]),
                "steps_out": int(self._p_out[j]), "most_in_window": int(self._p_count[j]),
                "limit_in_window": self.options.pressure_steps}
            for j, n in enumerate(self.p_names)
        }  # fmt: skip
        osc = {
            n: {"worst": float(self._o_worst[j, 0]), "roughness": float(self._o_worst[j, 1]),
                "t_s": float(self._o_worst[j, 2]), "limit": self.options.oscillation_limit,
                "scale": float(self._o_scale[j])}
            for j, n in enumerate(self.osc_names)
        }  # fmt: skip
        names = self.master.signal_names
        bonds = {b.bond: {"force": names[b.force], "position": names[b.position],
                          "rate": None if b.rate is None else names[b.rate],
                          "pressures": [names[i] for i, _ in b.pressures]}
                 for b in self.bonds}  # fmt: skip
        return {"enabled": self.active, "options": dataclasses.asdict(self.options),
                "window_steps": self.window, "steps_checked": self._seen, "bonds": bonds,
                "checks": {"energy": energy, "pressure": pressure, "oscillation": osc},
                "trips": self.trips}
