"""A full-fidelity study checks its stop time on kinematic runs at its corners before any
case runs: a stop time the slowest corner does not reach is bad input naming the corner
and the stop time to set, before any case runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.cli import main
from cosim.studies.plans import Sweep
from cosim.studies.stop_check import (
    LONGER,
    MARGIN,
    check_stop_time,
    corner_plan,
    corners,
    passed_before,
    plan_key,
    record_pass,
)


def test_corners_are_every_combination_of_each_parameters_ends() -> None:
    cases = [{"a": 1.0, "b": 5, "k": "x"}, {"a": 3.0, "b": 2, "k": "y"},
             {"a": 2.0, "b": 5, "k": "x"}]
    got = corners(cases, ["a", "b", "k"])
    assert len(got) == 8 and {(c["a"], c["b"], c["k"]) for c in got} == {
        (a, b, k) for a in (1.0, 3.0) for b in (2, 5) for k in ("x", "y")}
    assert corners([{"a": 1.0}, {"a": 1.0}], ["a"]) == [{"a": 1.0}]


def test_only_full_fidelity_studies_with_one_stop_time_are_checked() -> None:
    vel = {"control.vel": [0.6, 0.8, 0.7]}
    assert corner_plan(Sweep(vel, fixed={"fidelity": "kinematic"})) is None
    assert corner_plan(Sweep({**vel, "simulation.stop_time": [50.0, 60.0, 70.0]},
                             mode="zip")) is None
    plan, stop = corner_plan(Sweep(vel, fixed={"simulation.stop_time": 80.0,
                                               "simulation.tolerance": {"head_m": 0.005}}))
    assert stop == 80.0 and [c["control.vel"] for c in plan.cases()] == [0.6, 0.8]
    assert plan.fixed == {"fidelity": "kinematic", "simulation.stop_time": LONGER * 80.0,
                          "simulation.refine": []}  # no error bar, no ladder


def test_a_passed_check_is_kept_for_the_same_corners_only(tmp_path: Path) -> None:
    """A resumed study skips the check it passed; another stop time or another corner
    value is another check."""
    def key(stop: float, vel: list[float]) -> str:
        return plan_key(corner_plan(Sweep({"control.vel": vel},
                                          fixed={"simulation.stop_time": stop}))[0])

    record_pass(tmp_path, key(60.0, [0.6, 0.9]), "covered")
    assert passed_before(tmp_path, key(60.0, [0.9, 0.7, 0.6])) == "covered"  # same corners
    assert passed_before(tmp_path, key(70.0, [0.6, 0.9])) is None
    assert passed_before(tmp_path, key(60.0, [0.5, 0.9])) is None
    assert passed_before(tmp_path / "elsewhere", key(60.0, [0.6, 0.9])) is None


@pytest.mark.timeout(180)
def test_a_stop_time_the_slowest_corner_covers_passes() -> None:
    """At 0.9 m/s the kinematic mission ends at about 50 s, so 70 s covers it by 1.2x."""
    plan, stop = corner_plan(Sweep({"control.vel": [0.9]},
                                   fixed={"simulation.stop_time": 70.0}))
    problem, note = check_stop_time(plan, stop, workers=1)
    assert problem is None and "covers the slowest corner" in note
    t = float(note.rsplit(" at ", 1)[1].split(" s")[0])
    assert 30.0 < t and MARGIN * t <= 70.0


@pytest.mark.timeout(120)
def test_a_short_stop_time_is_bad_input_before_the_study(tmp_path: Path, capsys) -> None:
    """Stop 8 s: neither corner (0.5, 0.8 m/s) ends its kinematic mission by 12 s."""
    (tmp_path / "s.toml").write_text(
        '[study]\nplan = "lhs"\nsamples = 3\nseed = 1\n[parameters]\n'
        '"control.vel" = { min = 0.5, max = 0.8 }\n[fixed]\n"simulation.stop_time" = 8.0\n')
    code = main(["sweep", str(tmp_path / "s.toml"), "--workers", "2",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and "Traceback" not in "\n".join(err)
    assert err[0].startswith("cosim: checking the stop time: 2 kinematic runs")
    assert err[-1].startswith("cosim: error: sweep file s.toml: simulation.stop_time = 8 s "
                              "does not cover the slowest corner of the study "
                              "(control.vel=0.5")
    assert "has not ended its kinematic mission by 12 s" in err[-1]
    assert 'set "simulation.stop_time" = 20 or more in [fixed]' in err[-1]
    assert not (tmp_path / "out").exists()  # no case ran, no folder left
