"""Study plans: which cases a design study runs.

A study file has ``[study]`` (or ``[sweep]``) with the plan, ``[parameters]`` and
``[fixed]``::

    [study]
    plan = "lhs"          # grid | zip | lhs | sobol | saltelli | morris
    samples = 16          # lhs, sobol: cases; saltelli: base N (N (d + 2) cases); morris:
    seed = 1              #   trajectories (r (d + 1) cases)
    [parameters]
    "control.vel" = { min = 0.4, max = 0.9 }                  # uniform (dist = "uniform")
    "control.acc" = { dist = "normal", mean = 0.3, sd = 0.03 }
    "sensing.sigma" = { dist = "lognormal", median = 0.01, sigma = 0.3 }  # sigma of ln x
    "control.tol" = { dist = "discrete", values = [0.02, 0.03] }
    [fixed]
    fidelity = "kinematic"

Grid and zip take lists of values. The sampled plans draw points ``u`` in the unit
hypercube (``scipy.stats.qmc``: Latin hypercube, scrambled Sobol; Saltelli and Morris
through SALib, for the sensitivity analyses of :mod:`cosim.studies.sensitivity`) and map
each coordinate through its parameter's inverse distribution function. ``seed`` makes the
plan reproducible.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.paths import load_toml
from cosim.schema.study import PLANS

SAMPLED = ("lhs", "sobol", "saltelli", "morris")
DISTRIBUTIONS = {"uniform": ("min", "max"), "normal": ("mean", "sd"),
                 "lognormal": ("median", "sigma"), "discrete": ("values",)}
_EPS = 1e-12  # unit-cube coordinates are kept inside (eps, 1 - eps) for the unbounded laws


@dataclass(frozen=True)
class Distribution:
    """A parameter's distribution: ``kind`` (uniform, normal, lognormal, discrete) and its
    arguments (min/max, mean/sd, median/sigma of ln x, values)."""

    name: str
    kind: str
    args: dict[str, Any]

    @classmethod
    def parse(cls, name: str, spec: Any, where: str) -> Distribution:
        """From a study file's entry: a table (``{min = 0.4, max = 0.9}``, ``{dist =
        "normal", mean = .., sd = ..}``) or a list (discrete values)."""
        if isinstance(spec, list):
            spec = {"dist": "discrete", "values": spec}
        if not isinstance(spec, dict):
            raise ModelError(f"{where}: parameter {name!r} = {spec!r}: give a range {{min = .., "
                             "max = ..}, a distribution {dist = \"normal\", mean = .., sd = ..}"
                             " or a list of values")
        spec = dict(spec)
        kind = spec.pop("dist", "uniform")
        if kind not in DISTRIBUTIONS:
            raise ModelError(f"{where}: parameter {name!r}: dist = {kind!r} unknown; use one of "
                             f"{', '.join(DISTRIBUTIONS)}")
        need = DISTRIBUTIONS[kind]
        extra, missing = set(spec) - set(need), [k for k in need if k not in spec]
        if extra or missing:
            raise ModelError(f"{where}: parameter {name!r} ({kind}) needs exactly "
                             f"{', '.join(need)}; " + (f"unknown {sorted(extra)}" if extra else
                                                       f"missing {missing}"))
        if kind == "discrete":
            if not isinstance(spec["values"], list) or not spec["values"]:
                raise ModelError(f"{where}: parameter {name!r}: values must be a non-empty list")
            return cls(name, kind, spec)
        for k in need:
            v = spec[k]
            if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)):
                raise ModelError(f"{where}: parameter {name!r}: {k} = {v!r} must be a number")
        if kind == "uniform" and not spec["min"] < spec["max"]:
            raise ModelError(f"{where}: parameter {name!r}: min = {spec['min']} must be below "
                             f"max = {spec['max']}")
        if kind == "normal" and not spec["sd"] > 0:
            raise ModelError(f"{where}: parameter {name!r}: sd = {spec['sd']} must be > 0")
        if kind == "lognormal" and not (spec["median"] > 0 and spec["sigma"] > 0):
            raise ModelError(f"{where}: parameter {name!r}: median and sigma must be > 0")
        return cls(name, kind, spec)

    def ppf(self, u: np.ndarray) -> list[Any]:
        """The values at unit-cube coordinates ``u`` (the inverse distribution function)."""
        from scipy.stats import norm

        a = self.args
        if self.kind == "discrete":
            vals = a["values"]
            idx = np.minimum((np.asarray(u) * len(vals)).astype(int), len(vals) - 1)
            return [vals[i] for i in idx]
        u = np.clip(np.asarray(u, float), _EPS, 1.0 - _EPS)
        if self.kind == "uniform":
            x = a["min"] + u * (a["max"] - a["min"])
        elif self.kind == "normal":
            x = norm.ppf(u, a["mean"], a["sd"])
        else:
            x = a["median"] * np.exp(a["sigma"] * norm.ppf(u))
        return [float(v) for v in x]


@dataclass
class Sweep:
    """A study plan: ``parameters`` (lists for grid / zip; ranges, distributions or lists
    for the sampled plans), the ``mode`` (one of :data:`PLANS`), ``samples`` and ``seed``
    of the sampled plans, ``levels`` of Morris, and ``fixed`` values of every case."""

    parameters: dict[str, Any]
    mode: str = "grid"
    fixed: dict[str, Any] = field(default_factory=dict)
    samples: int | None = None
    seed: int | None = None
    levels: int = 4
    where: str = "sweep"
    options: dict[str, Any] = field(default_factory=dict)  # the rest of [study]: outputs

    def __post_init__(self) -> None:
        w = self.where
        if self.mode not in PLANS:
            raise ModelError(f"{w}: plan {self.mode!r} unknown (use one of {', '.join(PLANS)})")
        if not self.parameters:
            raise ModelError(f"{w}: no parameters (add [parameters] name = [values] or "
                             "name = {min = .., max = ..})")
        if self.mode in ("grid", "zip"):
            for name, values in self.parameters.items():
                if not isinstance(values, list) or not values:
                    raise ModelError(f"{w}: sweep parameter {name!r} needs a non-empty list of "
                                     f"values for plan {self.mode!r} (ranges and distributions "
                                     "need plan = lhs, sobol, saltelli or morris)")
            if self.mode == "zip" and len({len(v) for v in self.parameters.values()}) != 1:
                lens = {k: len(v) for k, v in self.parameters.items()}
                raise ModelError(f"{w}: sweep mode 'zip' needs equally long value lists, got "
                                 f"{lens}")
            return
        self.distributions = [Distribution.parse(n, s, w) for n, s in self.parameters.items()]
        if not (isinstance(self.samples, int) and self.samples >= 1):
            raise ModelError(f"{w}: plan {self.mode!r} needs samples = a whole number >= 1 "
                             f"(got {self.samples!r})")
        if self.mode in ("sobol", "saltelli") and self.samples & (self.samples - 1):
            up = 1 << (self.samples - 1).bit_length()
            raise ModelError(f"{w}: plan {self.mode!r}: samples = {self.samples} must be a power "
                             f"of 2 for a balanced Sobol sequence (e.g. {up // 2 or 1} or {up})")
        if self.mode == "morris" and not (isinstance(self.levels, int) and self.levels >= 2
                                          and self.levels % 2 == 0):
            raise ModelError(f"{w}: plan 'morris': levels = {self.levels!r} must be an even "
                             "number >= 2 (e.g. 4)")
        if self.seed is not None and not isinstance(self.seed, int):
            raise ModelError(f"{w}: seed = {self.seed!r} must be a whole number")

    @property
    def names(self) -> list[str]:
        """The varied parameters, in the file's order."""
        return list(self.parameters)

    def problem(self) -> dict[str, Any]:
        """The SALib problem of the sampled plans: the unit hypercube of the parameters."""
        return {"num_vars": len(self.names), "names": self.names,
                "bounds": [[0.0, 1.0]] * len(self.names)}

    def unit_samples(self) -> np.ndarray:
        """The sampled plans' points in the unit hypercube, one row per case."""
        from scipy.stats import qmc

        d, n = len(self.names), int(self.samples or 0)
        if self.mode == "lhs":
            return qmc.LatinHypercube(d, seed=self.seed).random(n)
        if self.mode == "sobol":
            return qmc.Sobol(d, seed=self.seed).random_base2(int(math.log2(n)))
        if self.mode == "saltelli":
            from SALib.sample import sobol

            return sobol.sample(self.problem(), n, calc_second_order=False, seed=self.seed)
        if self.mode == "morris":
            from SALib.sample import morris

            return morris.sample(self.problem(), n, num_levels=self.levels, seed=self.seed)
        raise ModelError(f"{self.where}: plan {self.mode!r} has no unit samples")

    def cases(self) -> list[dict[str, Any]]:
        """All cases, each the fixed values updated by one point of the plan."""
        names = self.names
        if self.mode in ("grid", "zip"):
            combos: Iterator[tuple[Any, ...]] = (
                itertools.product(*self.parameters.values()) if self.mode == "grid"
                else zip(*self.parameters.values(), strict=True))
        else:
            u = self.unit_samples()
            cols = [dist.ppf(u[:, j]) for j, dist in enumerate(self.distributions)]
            combos = zip(*cols, strict=True)
        return [{**self.fixed, **dict(zip(names, c, strict=True))} for c in combos]

    @classmethod
    def from_toml(cls, path: str | Path) -> Sweep:
        """Read ``[study]`` (or ``[sweep]``: ``plan`` or ``mode``, ``samples``, ``seed``,
        ``levels`` and output options), ``[parameters]`` and ``[fixed]`` from a TOML file."""
        data, p = load_toml(path, "sweep file")  # its keys checked by cosim.schema.study
        head = dict(data.get("study", data.get("sweep", {})))
        mode = head.pop("plan", head.pop("mode", "grid"))
        kw = {k: head.pop(k) for k in ("samples", "seed", "levels") if k in head}
        parameters, fixed = dict(data.get("parameters", {})), dict(data.get("fixed", {}))
        if "scenario" in fixed:
            fixed["scenario"] = _next_to(p, fixed["scenario"])
        if isinstance(parameters.get("scenario"), list):
            parameters["scenario"] = [_next_to(p, s) for s in parameters["scenario"]]
        return cls(parameters=parameters, mode=mode, fixed=fixed, where=f"sweep file {p.name}",
                   options=head, **kw)


def _next_to(study: Path, scenario: Any) -> Any:
    """A scenario a study file names: the file next to the study file where there is one
    (its absolute path, so every case and worker reads it from any working folder), else
    as given (the working folder, then the package's models)."""
    if isinstance(scenario, str) and (study.parent / scenario).is_file():
        return str((study.parent / scenario).resolve())
    return scenario
