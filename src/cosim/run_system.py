"""Run a system file (TOML, or an SSP ``.ssp``/``.ssd``) as its ``[simulation]``,
``[recorder]`` and ``[watchdog]`` tables say: ``cosim simulate``'s logic, with the optional
error bar from a companion run at half the macro step."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import RunResult, simulate, write_run_json
from cosim.master.refinement import signal_errors
from cosim.master.watchdog import WatchdogOptions
from cosim.status import COMPLETED
from cosim.system import load_system


def options_from_table(table: dict[str, Any]) -> MasterOptions:
    """:class:`MasterOptions` from a TOML ``[simulation]`` table (without the times)."""
    names = {f.name for f in dataclasses.fields(MasterOptions)}
    extra = set(table) - names - {"start_time", "stop_time"}
    if extra:
        raise ModelError(f"[simulation] has unknown keys {sorted(extra)}; known: "
                              f"{sorted(names | {'start_time', 'stop_time'})}")  # fmt: skip
    return MasterOptions(**{k: v for k, v in table.items() if k in names})


class _Progress:
    """An observer calling ``report(t, stop)`` every 1 % of the simulated time."""

    def __init__(self, report: Any, stop: float) -> None:
        self.report, self.stop, self.next = report, stop, -math.inf

    def record(self, t: float, y: np.ndarray) -> None:
        if t >= self.next:
            self.report(t, self.stop)
            self.next = t + 0.01 * self.stop


def run_file(
    path: str | Path,
    out_dir: str | Path | None = None,
    stop: float | None = None,
    step: float | None = None,
    on_unstable: str | None = None,
    raise_on_failure: bool = True,
    progress: Any = None,
    error_bar: bool = False,
    notify: Callable[[str], None] | None = None,
) -> RunResult:
    """Build the system of a TOML file (or an SSP ``.ssp``/``.ssd``) and run it as its
    ``[simulation]``, ``[recorder]`` and ``[watchdog]`` tables say; ``stop``/``step`` (s)
    and ``on_unstable`` ("stop", "warn") override them. ``progress(t, stop)`` (if given) is
    called about every 1 % of the run's simulated time; ``notify(message)`` hears the
    preflight's warnings. ``error_bar``: run the file again
    at half the macro step (into ``out_dir/error_bar``) and put each recorded signal's
    estimated error into ``info["error_estimate"]`` (and run.json;
    :func:`cosim.master.refinement.signal_errors`), unless the run failed or went unstable."""
    result = _run_file(path, out_dir, stop, step, on_unstable, raise_on_failure, progress,
                       notify)
    if error_bar and result.status == COMPLETED:
        h = float(result.info["options"]["step"])
        fine = _run_file(path, None if out_dir is None else Path(out_dir) / "error_bar", stop,
                         h / 2.0, on_unstable, False, None, None)
        result.info["error_estimate"] = {**signal_errors(result, fine, 2.0),
                                         "companion": {"step_s": h / 2.0,
                                                       "status": fine.status}}
        if result.folder is not None:
            write_run_json(result.folder, result.info)
    return result


def _run_file(path: str | Path, out_dir: str | Path | None, stop: float | None,
              step: float | None, on_unstable: str | None, raise_on_failure: bool,
              progress: Any, notify: Callable[[str], None] | None) -> RunResult:
    """:func:`run_file` without the error bar."""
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
        raise ModelError(f"{path}: no stop time; set [simulation] stop_time or --stop")
    table = dict(data.get("watchdog", {}))
    if on_unstable is not None:
        table["on_unstable"] = on_unstable
    dog = WatchdogOptions.from_table(table)
    rec = data.get("recorder", {})
    return simulate(system, options, float(stop_time), float(sim.get("start_time", 0.0)),
                    out_dir=out_dir, signals=rec.get("signals"), interval=rec.get("interval"),
                    config=data, raise_on_failure=raise_on_failure, watchdog=dog,
                    observer=None if progress is None else _Progress(progress, float(stop_time)),
                    notify=notify)

