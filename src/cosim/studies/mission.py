"""The mission as a study case: scenario overrides in, performance metrics out."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def mission_case(case: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Run the mission with ``case`` (dotted scenario overrides; ``scenario`` and
    ``fidelity`` keys choose the file and the plant) and return its metrics: mission
    time and first capture time (s), peak joint rates (rad/s, m/s), the largest capture
    tip error (encoders, m), the real head's largest distance from the trunk axis (m), the
    number of violations, the wall time (s) and the run's ``status`` (completed,
    completed-with-violations, incomplete; an unstable or failed run raises)."""
    from cosim.mission.run import run_mission

    case = dict(case)
    scenario = case.pop("scenario", "mission.toml")
    fidelity = case.pop("fidelity", None)
    run = run_mission(scenario, out_dir, fidelity=fidelity, overrides=case, plots=False)
    rec, sup = run.result.recorder, run.supervisor
    q = np.column_stack([rec[f"boom.q{i}"] for i in range(1, 6)])
    qdot = np.abs(np.gradient(q, rec.time, axis=0)).max(axis=0)
    captured = [e.t for e in sup.events if e.message.startswith("captured")]
    out = {"mission_time_s": sup.t_complete if sup.t_complete is not None else float("nan"),
           "first_capture_s": captured[0] if captured else float("nan"),
           "capture_error_max_m": max(sup.capture_errors, default=float("nan")),
           "wall_s": run.result.stats.wall_time, "status": run.result.status}
    truth = run.result.info.get("mission", {}).get("captures", [])
    out["capture_axis_error_max_m"] = max((c["axis_error_hold_max_m"] for c in truth),
                                          default=float("nan"))
    out["violations"] = len(run.result.info.get("violations", []))
    out.update({f"max_rate_q{i + 1}": float(qdot[i]) for i in range(5)})
    return out
