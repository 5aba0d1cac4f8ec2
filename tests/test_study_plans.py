"""Study plans and sensitivity: Latin hypercube strata, distributions, seeds, clear errors,
and SALib's Sobol and Morris indices through the study machinery against analytic values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.errors import ModelError
from cosim.studies.plans import Sweep
from cosim.studies.report import pareto_front, write_study
from cosim.studies.sensitivity import analyze
from cosim.studies.sweep import run_sweep

PI = math.pi


def ishigami(case: dict, out_dir: Path) -> dict[str, float]:
    """The Ishigami function (a = 7, b = 0.1) of x1, x2, x3 uniform on [-pi, pi]."""
    x1, x2, x3 = case["x1"], case["x2"], case["x3"]
    return {"y": math.sin(x1) + 7.0 * math.sin(x2) ** 2 + 0.1 * x3**4 * math.sin(x1)}


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[list[float], list[float]]:
    """Analytic first and total order Sobol indices of the Ishigami function."""
    v1 = 0.5 * (1 + b * PI**4 / 5) ** 2
    v2 = a * a / 8
    v13 = b * b * PI**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return [v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]


def test_latin_hypercube_hits_every_stratum_once_and_seeds_reproduce() -> None:
    n = 12
    s = Sweep({"a": {"min": 2.0, "max": 5.0}, "b": {"min": -1.0, "max": 1.0},
               "c": {"dist": "normal", "mean": 10.0, "sd": 2.0}}, mode="lhs", samples=n,
              seed=4, fixed={"fidelity": "kinematic"})
    cases = s.cases()
    assert len(cases) == n and all(c["fidelity"] == "kinematic" for c in cases)
    for name, lo, hi in (("a", 2.0, 5.0), ("b", -1.0, 1.0)):
        strata = sorted(int((c[name] - lo) / (hi - lo) * n) for c in cases)
        assert strata == list(range(n)), name  # each of the n equal bins exactly once
    from scipy.stats import norm

    strata = sorted(int(norm.cdf(c["c"], 10.0, 2.0) * n) for c in cases)
    assert strata == list(range(n))  # the normal's equal-probability bins, each once
    again = Sweep(dict(s.parameters), mode="lhs", samples=n, seed=4).cases()
    other = Sweep(dict(s.parameters), mode="lhs", samples=n, seed=5).cases()
    assert [c["a"] for c in again] == [c["a"] for c in cases]
    assert [c["a"] for c in other] != [c["a"] for c in cases]


def test_distributions_follow_their_laws() -> None:
    s = Sweep({"n": {"dist": "normal", "mean": 3.0, "sd": 0.5},
               "l": {"dist": "lognormal", "median": 2.0, "sigma": 0.4},
               "d": {"dist": "discrete", "values": [0.1, 0.2, 0.4, 0.8]}},
              mode="sobol", samples=1024, seed=1)
    cases = s.cases()
    n = np.array([c["n"] for c in cases])
    ln = np.log([c["l"] for c in cases])
    assert n.mean() == pytest.approx(3.0, abs=0.01) and n.std() == pytest.approx(0.5, rel=0.02)
    assert np.median(ln) == pytest.approx(math.log(2.0), abs=0.01)
    assert ln.std() == pytest.approx(0.4, rel=0.02)
    counts = {v: sum(c["d"] == v for c in cases) for v in (0.1, 0.2, 0.4, 0.8)}
    assert counts == {0.1: 256, 0.2: 256, 0.4: 256, 0.8: 256}  # Sobol: balanced in 2^k


@pytest.mark.parametrize(("params", "kw", "match"), [
    ({"v": {"min": 1.0, "max": 0.5}}, {"mode": "lhs", "samples": 4}, r"'v': min = 1.0 must be"),
    ({"v": {"min": 1.0, "mx": 2.0}}, {"mode": "lhs", "samples": 4}, r"'v'.*unknown \['mx'\]"),
    ({"v": {"dist": "gauss", "mean": 1}}, {"mode": "lhs", "samples": 4}, r"'v': dist = 'gauss'"),
    ({"v": {"dist": "normal", "mean": 1, "sd": 0}}, {"mode": "lhs", "samples": 4}, "sd = 0"),
    ({"v": {"min": 0, "max": 1}}, {"mode": "sobol", "samples": 12},
     r"samples = 12 must be a power of 2.*e.g. 8 or 16"),
    ({"v": {"min": 0, "max": 1}}, {"mode": "lhs"}, "samples = a whole number"),
    ({"v": {"min": 0, "max": 1}}, {"mode": "grid"}, "'v' needs a non-empty list"),
    ({"v": [1]}, {"mode": "latin"}, "plan 'latin' unknown"),
])
def test_a_careless_plan_names_its_key(params: dict, kw: dict, match: str) -> None:
    with pytest.raises(ModelError, match=match):
        Sweep(params, **kw)


def test_study_file_unknown_option_is_named(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text('[study]\nplan = "lhs"\nsamples = 4\nparetto = ["a", "b"]\n'
                 '[parameters]\nx = { min = 0, max = 1 }\n')
    with pytest.raises(ModelError, match=r"unknown key 'paretto' in \[study\]; did you "
                                         "mean 'pareto'"):
        Sweep.from_toml(f)


def test_sobol_indices_of_ishigami_match_the_analytic_values(tmp_path: Path) -> None:
    """A Saltelli plan (N = 1024, 5120 cases) run through run_sweep and SALib: S1 and ST of
    the Ishigami function within 0.05 of the analytic values (seeds 1-8 stay within 0.022;
    the indices differ from each other by 0.11 or more)."""
    s = Sweep({k: {"min": -PI, "max": PI} for k in ("x1", "x2", "x3")}, mode="saltelli",
              samples=1024, seed=3, options={"sensitivity": ["y"]})
    res = run_sweep(ishigami, s, tmp_path, executor="serial")
    assert len(res.rows) == 1024 * 5 and res.status == "completed"
    rec = analyze(s, res.rows, "y")
    s1, st = ishigami_indices()
    assert [r["S1"] for r in rec] == pytest.approx(s1, abs=0.05)
    assert [r["ST"] for r in rec] == pytest.approx(st, abs=0.05)
    out = write_study(s, res.rows, tmp_path)
    assert (tmp_path / "sensitivity.csv").is_file() and (tmp_path / "sensitivity.png").is_file()
    assert "| y | x2 |" in (tmp_path / "study.md").read_text()
    assert len(out["sensitivity"]) == 3


def test_morris_effects_of_a_linear_model_are_its_slopes(tmp_path: Path) -> None:
    """y = 3 a - 2 b + 0 c: every elementary effect of a is 3 x its range (mu* = 3 x 4),
    of b 2 x its range, of c zero, with no spread (sigma 0)."""
    s = Sweep({"a": {"min": 1.0, "max": 5.0}, "b": {"min": 0.0, "max": 0.5},
               "c": {"min": 0.0, "max": 1.0}}, mode="morris", samples=10, seed=2)
    res = run_sweep(lambda c, _: {"y": 3 * c["a"] - 2 * c["b"]}, s, tmp_path, executor="thread")
    rec = {r["parameter"]: r for r in analyze(s, res.rows, "y")}
    assert len(res.rows) == 10 * 4
    assert rec["a"]["mu_star"] == pytest.approx(12.0) and rec["a"]["mu"] == pytest.approx(12.0)
    assert rec["b"]["mu_star"] == pytest.approx(1.0) and rec["b"]["mu"] == pytest.approx(-1.0)
    assert rec["c"]["mu_star"] == pytest.approx(0.0, abs=1e-12)
    assert max(r["sigma"] for r in rec.values()) < 1e-9
    with pytest.raises(ModelError, match="plan is 'lhs'"):
        analyze(Sweep(dict(s.parameters), mode="lhs", samples=4), res.rows, "y")


def test_sensitivity_on_the_finished_cases_states_their_count(tmp_path: Path) -> None:
    """Cases without the metric (runs that did not finish) take their group out: the
    Morris slopes of the linear model are still exact from the 8 whole trajectories left
    of 10, and the Ishigami S1 of the whole Saltelli groups left (800-1000 of 1024; every case
    with x1 > 2.9 dropped, about 3.5 %) within 0.05 of the analytic values; each record
    says how many cases it used."""
    s = Sweep({"a": {"min": 1.0, "max": 5.0}, "b": {"min": 0.0, "max": 0.5},
               "c": {"min": 0.0, "max": 1.0}}, mode="morris", samples=10, seed=2)
    res = run_sweep(lambda c, _: {"y": 3 * c["a"] - 2 * c["b"]}, s, tmp_path / "m",
                    executor="thread")
    rows = [dict(r, y=math.nan) if r["case"] in (5, 22) else r for r in res.rows]
    rec = {r["parameter"]: r for r in analyze(s, rows, "y")}
    assert rec["a"]["mu_star"] == pytest.approx(12.0) and rec["b"]["mu"] == pytest.approx(-1.0)
    assert rec["a"]["cases"] == 8 * 4 and rec["a"]["cases_planned"] == 40
    s = Sweep({k: {"min": -PI, "max": PI} for k in ("x1", "x2", "x3")}, mode="saltelli",
              samples=1024, seed=3)
    res = run_sweep(ishigami, s, tmp_path / "s", executor="serial")
    rows = [dict(r, y=math.nan) if r["x1"] > 2.9 else r for r in res.rows]
    rec = analyze(s, rows, "y")
    kept = rec[0]["cases"] // 5
    assert 800 < kept < 1000 and rec[0]["cases_planned"] == 5120
    assert [r["S1"] for r in rec] == pytest.approx(ishigami_indices()[0], abs=0.05)
    with pytest.raises(ModelError, match="0 of 1024 groups"):
        analyze(s, [dict(r, y=math.nan) for r in res.rows], "y")


def test_pareto_front_is_the_set_no_case_beats(tmp_path: Path) -> None:
    rows = [{"case": i, "status": st, "t": t, "e": e} for i, (st, t, e) in enumerate([
        ("completed", 1.0, 5.0), ("completed", 2.0, 3.0), ("completed", 2.5, 3.5),
        ("completed", 4.0, 1.0), ("failed", 0.5, 0.5), ("completed-with-violations", 1.0, 1.0),
        ("completed", 4.0, 1.0)])]
    front = pareto_front(rows, "t", "e")
    assert [r["case"] for r in front] == [0, 1, 3, 6]  # 2 is beaten by 1; 4, 5 not trusted
    s = Sweep({"t": [1.0]}, options={"pareto": ["t", "e"]})
    write_study(s, rows, tmp_path)
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "results.parquet")
    assert table.column("e").to_pylist() == [r["e"] for r in rows]
    assert table.column("case").to_pylist() == list(range(7))  # int64
    assert table.column("status").to_pylist()[4] == "failed"
    assert (tmp_path / "pareto.png").is_file()
    with pytest.raises(ModelError, match="no metric 'energy'"):
        write_study(Sweep({"t": [1.0]}, options={"pareto": ["t", "energy"]}), rows, tmp_path)


def test_a_scenario_named_by_a_study_is_the_one_next_to_it(tmp_path: Path, monkeypatch,
                                                           capsys) -> None:
    """A study run from another folder, whose working folder holds a mission.toml of its
    own: its cases run the scenario beside the study file (stop time 4 s: incomplete), not
    the working folder's or the package's (60 s: the kinematic mission completes)."""
    import json

    from cosim.cli import main
    from cosim.paths import model_file

    site, other = tmp_path / "site", tmp_path / "elsewhere"
    site.mkdir()
    other.mkdir()
    text = model_file("mission.toml").read_text()
    (site / "mission.toml").write_text(text.replace("stop_time = 60.0 ", "stop_time = 4.0 "))
    (other / "mission.toml").write_text(text)
    (site / "study.toml").write_text('[study]\nplan = "grid"\n[parameters]\n'
                                     '"control.vel" = [0.6]\n[fixed]\n'
                                     'scenario = "mission.toml"\nfidelity = "kinematic"\n')
    monkeypatch.chdir(other)
    assert Sweep.from_toml(site / "study.toml").cases()[0]["scenario"] == str(
        (site / "mission.toml").resolve())
    code = main(["sweep", str(site / "study.toml"), "--out", str(tmp_path / "out"), "-q"])
    run = json.loads((tmp_path / "out" / "case0000" / "run.json").read_text())
    assert (code, run["status"]) == (5, "incomplete"), capsys.readouterr().err
    assert run["model_files"]["scenario"]["path"] == str((site / "mission.toml").resolve())
