"""Global sensitivity of a study's metrics to its parameters, with SALib.

From a ``saltelli`` plan: Sobol indices, first order ``S1`` (the share of the metric's
variance the parameter explains alone) and total order ``ST`` (with all its interactions),
each with its 95 % bootstrap half-width. From a ``morris`` plan: the elementary effects'
mean of magnitudes ``mu_star`` (in the metric's unit per unit-cube width of the
parameter, i.e. per its range or per its distribution's probability span), their mean
``mu`` and spread ``sigma``. Indices are computed in the plan's unit hypercube, so they
hold for the parameters' distributions as the study file gives them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.studies.plans import Sweep

METHODS = {"saltelli": "sobol", "morris": "morris"}


def metric_values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    """``metric`` of every row, in case order (NaN where a case has none)."""
    out = []
    for r in sorted(rows, key=lambda r: r["case"]):
        v = r.get(metric)
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            out.append(math.nan)
    return np.asarray(out)


def analyze(sweep: Sweep, rows: list[dict[str, Any]], metric: str,
            seed: int | None = None) -> list[dict[str, Any]]:
    """One record per parameter with the indices of ``metric`` (see the module); a
    :class:`ModelError` if the plan has no analysis, the cases are not all there, or a case
    has no value of the metric (a failed run: the estimators need every case)."""
    if sweep.mode not in METHODS:
        raise ModelError(f"sensitivity needs plan = \"saltelli\" (Sobol indices) or "
                         f"\"morris\"; this study's plan is {sweep.mode!r}")
    y = metric_values(rows, metric)
    n = len(sweep.cases())
    if len(y) != n:
        raise ModelError(f"sensitivity of {metric}: {len(y)} of {n} cases finished; rerun "
                         "the study to finish them")
    bad = np.flatnonzero(~np.isfinite(y))
    if len(bad):
        raise ModelError(f"sensitivity of {metric}: {len(bad)} cases have no value (first: "
                         f"case {bad[0]}); the estimators need every case")
    problem = sweep.problem()
    seed = sweep.seed if seed is None else seed
    if sweep.mode == "saltelli":
        from SALib.analyze import sobol

        res = sobol.analyze(problem, y, calc_second_order=False, seed=seed)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        from SALib.analyze import morris

        res = morris.analyze(problem, sweep.unit_samples(), y, num_levels=sweep.levels,
                             seed=seed)
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
    return [{"metric": metric, "parameter": name, "method": METHODS[sweep.mode],
             **{k: float(res[k][j]) for k in keys}} for j, name in enumerate(sweep.names)]
