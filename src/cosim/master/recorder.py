"""Recorder and run folder: ``signals.csv`` (time plus one column per signal, unit in the
header) and ``run.json`` (configuration, versions, FMU GUIDs and hashes, step statistics,
wall time, real-time factor, coupling energy residuals, and the failure if any).
"""

from __future__ import annotations

import dataclasses
import json
import platform
import sys
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.errors import SimulationError
from cosim.master.algorithm import Master, MasterOptions, RunStats

if TYPE_CHECKING:
    from cosim.system import System


class Recorder:
    """Keeps chosen outputs (``comp.port``; default all) at an output ``interval`` (s;
    ``None`` = every macro step): the first macro step at or after each multiple of it."""

    def __init__(self, master: Master, signals: list[str] | None = None,
                 interval: float | None = None) -> None:  # fmt: skip
        self.names = list(signals) if signals else list(master.signal_names)
        self.index = np.array([master.signal_index(n) for n in self.names], dtype=np.intp)
        self.units = [master.signal_units[i] for i in self.index]
        if interval is not None and not interval > 0.0:
            raise SimulationError(f"recorder interval must be > 0 s, got {interval}")
        self.interval = interval
        self._next = -np.inf
        self._t: list[float] = []
        self._rows: list[np.ndarray] = []

    def record(self, t: float, y: np.ndarray) -> None:
        """Observer hook of :meth:`Master.run`."""
        if self.interval is None:
            self._t.append(t)
            self._rows.append(y[self.index])
            return
        if t >= self._next - 1e-9 * self.interval:
            self._t.append(t)
            self._rows.append(y[self.index])
            self._next = (np.floor(t / self.interval + 1e-9) + 1.0) * self.interval

    @property
    def time(self) -> np.ndarray:
        """Recorded times (s)."""
        return np.asarray(self._t)

    def __getitem__(self, name: str) -> np.ndarray:
        """Recorded values of signal ``comp.port``."""
        if name not in self.names:
            raise KeyError(f"signal {name!r} was not recorded; recorded: {', '.join(self.names)}")
        j = self.names.index(name)
        return np.array([r[j] for r in self._rows])

    def write_csv(self, path: Path) -> None:
        """``time [s], comp.port [unit], ...``"""
        header = ",".join(["time [s]"] + [f"{n} [{u}]" for n, u in zip(self.names, self.units,
                                                                        strict=True)])
        rows = np.array(self._rows).reshape(len(self._t), len(self.names))
        data = np.column_stack([self.time, rows])
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.12g")


def _json_safe(obj: Any) -> Any:
    """Replace non-finite floats (not valid JSON) by None, recursively."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    return obj


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("cosim", "numpy", "scipy", "fmpy", "exudyn"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


@dataclass
class RunResult:
    """What a run produced: the recorder, step statistics, energy diagnostics, failure."""

    recorder: Recorder
    stats: RunStats
    energy: list[dict[str, Any]]
    failure: str | None = None
    folder: Path | None = None
    info: dict[str, Any] = field(default_factory=dict)


def simulate(
    system: System,
    options: MasterOptions,
    stop: float,
    t0: float = 0.0,
    out_dir: str | Path | None = None,
    signals: list[str] | None = None,
    interval: float | None = None,
    config: dict[str, Any] | None = None,
    raise_on_failure: bool = True,
) -> RunResult:
    """Run ``system`` from ``t0`` to ``stop`` (s); write the run folder if ``out_dir``.

    A failed run still writes what it computed, with the failure in ``run.json``; then
    the :class:`SimulationError` is raised (unless ``raise_on_failure`` is False).
    """
    master = Master(system, options)
    rec = Recorder(master, signals, interval)
    failure = None
    try:
        master.run(t0, stop, rec)
    except SimulationError as exc:
        failure = str(exc)
    result = RunResult(rec, master.stats, [e.as_dict() for e in master.energy()], failure)
    result.info = {
        "system": system.name,
        "status": "failed" if failure else "completed",
        "failure": failure,
        "t0_s": t0,
        "stop_s": stop,
        "options": dataclasses.asdict(options),
        "config": config or {},
        "components": {
            name: {"class": f"{type(c).__module__}:{type(c).__name__}",
                   "source": system.sources.get(name), "rate": system.rates[name],
                   "parameters": dict(c.parameters), **c.metadata()}
            for name, c in system.components.items()
        },  # fmt: skip
        "connections": [str(c) for c in system.connections],
        "bonds": [dataclasses.asdict(b) for b in system.bonds],
        "schedule": [[master.units[i].comp.name for i in u] for u in master.schedule],
        "algebraic_loops": master.loops,
        "unconnected_inputs": system.unconnected_inputs(),
        "versions": _versions(),
        "step_stats": master.stats.as_dict(t0),
        "coupling_energy": result.energy,
    }
    if out_dir is not None:
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        rec.write_csv(folder / "signals.csv")
        text = json.dumps(_json_safe(result.info), indent=2, default=str)
        (folder / "run.json").write_text(text + "\n")
        result.folder = folder
    if failure and raise_on_failure:
        raise SimulationError(failure)
    return result


def options_from_table(table: dict[str, Any]) -> MasterOptions:
    """:class:`MasterOptions` from a TOML ``[simulation]`` table (without the times)."""
    names = {f.name for f in dataclasses.fields(MasterOptions)}
    extra = set(table) - names - {"start_time", "stop_time"}
    if extra:
        raise SimulationError(f"[simulation] has unknown keys {sorted(extra)}; known: "
                              f"{sorted(names | {'start_time', 'stop_time'})}")  # fmt: skip
    return MasterOptions(**{k: v for k, v in table.items() if k in names})


def run_file(
    path: str | Path,
    out_dir: str | Path | None = None,
    stop: float | None = None,
    step: float | None = None,
) -> RunResult:
    """Build the system of a TOML file (or an SSP ``.ssp``/``.ssd``) and run it as its
    ``[simulation]`` and ``[recorder]`` tables say; ``stop``/``step`` (s) override them."""
    from cosim.system import load_system

    if str(path).lower().endswith((".ssp", ".ssd")):
        from cosim.master.ssp import import_ssp

        system, data = import_ssp(path)
    else:
        system, data = load_system(path)
    sim = dict(data.get("simulation", {}))
    if step is not None:
        sim["step"] = step
    options = options_from_table(sim)
    stop_time = stop if stop is not None else sim.get("stop_time")
    if stop_time is None:
        raise SimulationError(f"{path}: no stop time; set [simulation] stop_time or --stop")
    rec = data.get("recorder", {})
    return simulate(system, options, float(stop_time), float(sim.get("start_time", 0.0)),
                    out_dir=out_dir, signals=rec.get("signals"), interval=rec.get("interval"),
                    config=data)  # fmt: skip
