"""Global sensitivity of a study's metrics to its parameters, with SALib.

From a ``saltelli`` plan: Sobol indices, first order ``S1`` (the share of the metric's
variance the parameter explains alone) and total order ``ST`` (with all its interactions),
each with its 95 % bootstrap half-width. From a ``morris`` plan: the elementary effects'
mean of magnitudes ``mu_star`` (in the metric's unit per unit-cube width of the
parameter, i.e. per its range or per its distribution's probability span), their mean
``mu`` and spread ``sigma``. Indices are computed in the plan's unit hypercube, so they
hold for the parameters' distributions as the study file gives them.

The estimators take whole groups of cases: a Saltelli base sample's ``d + 2`` cases, a
Morris trajectory's ``d + 1``. A case without a value of the metric (a run that did not
finish) takes its group out; the indices come from the finished groups, and each record
says how many cases they used (``cases``, of ``cases_planned``).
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
    """One record per parameter with the indices of ``metric`` over the groups of cases
    that all have it (see the module); a :class:`ModelError` if the plan has no analysis,
    the cases are not all there, or fewer than two groups have the metric throughout."""
    if sweep.mode not in METHODS:
        raise ModelError(f"sensitivity needs plan = \"saltelli\" (Sobol indices) or "
                         f"\"morris\"; this study's plan is {sweep.mode!r}")
    y = metric_values(rows, metric)
    n = len(sweep.cases())
    if len(y) != n:
        raise ModelError(f"sensitivity of {metric}: {len(y)} of {n} cases finished; rerun "
                         "the study to finish them")
    d = len(sweep.names)
    size = d + 2 if sweep.mode == "saltelli" else d + 1  # cases a group
    whole = np.isfinite(y).reshape(-1, size).all(axis=1)
    if whole.sum() < 2:
        raise ModelError(f"sensitivity of {metric}: {int(whole.sum())} of {len(whole)} groups "
                         f"of {size} cases have a value in every case (a case without one "
                         "did not finish); the estimators need two at least")
    keep = np.repeat(whole, size)
    problem = sweep.problem()
    seed = sweep.seed if seed is None else seed
    if sweep.mode == "saltelli":
        from SALib.analyze import sobol

        res = sobol.analyze(problem, y[keep], calc_second_order=False, seed=seed)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        from SALib.analyze import morris

        res = morris.analyze(problem, sweep.unit_samples()[keep], y[keep],
                             num_levels=sweep.levels, seed=seed)
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
    counts = {"cases": int(keep.sum()), "cases_planned": n}
    return [{"metric": metric, "parameter": name, "method": METHODS[sweep.mode],
             **{k: float(res[k][j]) for k in keys}, **counts}
            for j, name in enumerate(sweep.names)]
