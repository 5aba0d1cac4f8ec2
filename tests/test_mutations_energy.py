"""Per-bond, per-step coupling energy of the full-fidelity mission (issue 15: only the net
residual over the whole run, summed over all bonds, was asserted; it cancels over
out-and-back moves, so a coupling that creates and destroys energy step by step passed).

``residual_abs_J`` of a bond is the sum over macro steps of |w_mech - w_hyd|, the work the
boom and the FMU disagree on in each step. First 8 s of the mission (the first capture) at
the default 5 ms, consistent coupling. Achieved per bond (J of per-step error / J of work):
pitch (held) 0.039 / 0.21, slew 0.17 / 64, main 0.094 / 4594, jib 0.43 / 5348,
ext 0.65 / 563. Bound per bond: 3e-3 of its work plus 0.1 J: 1.7-2.7x the achieved for
the slew, ext and pitch bonds (the floor 0.1 J is 2.6x the held pitch bond's error, whose
work is too small to scale with), loose for main and jib (their errors are 2e-5 and 8e-5 of
their work, asserted separately below 5e-4 of the work for those above 1 kJ). The earlier
"predicted" coupling had 85-390 % of the pitch bond's work and 5.8-10.6 % of all work (issue 15;
today it trips the watchdog on the pitch cylinder's pressure at 4.4 s of this run).
"""

from __future__ import annotations

import pytest

from cosim.mission import run_mission


@pytest.fixture(scope="module")
def energy(tmp_path_factory):
    run = run_mission(out_dir=tmp_path_factory.mktemp("m8"), plots=False,
                      overrides={"simulation.stop_time": 8.0})  # fmt: skip
    assert run.result.status == "incomplete"  # stopped after the first capture, as asked
    return {e["bond"]: e for e in run.result.energy}


def test_every_bond_agrees_on_the_work_of_every_step(energy) -> None:
    assert set(energy) == {f"boom.{a}" for a in ("pitch", "slew", "main", "jib", "ext")}
    for name, e in energy.items():
        work = max(abs(e["hydraulics_work_J"]), abs(e["mechanics_work_J"]))
        assert e["residual_abs_J"] <= 3e-3 * work + 0.1, (name, e)
        assert abs(e["residual_J"]) <= e["residual_abs_J"] + 1e-12, (name, e)
        if work > 1e3:
            assert e["residual_abs_J"] <= 5e-4 * work, (name, e)


def test_the_bonds_carry_work(energy) -> None:
    """The capture moves main, jib and extension (kJ of work): the bounds above bind."""
    assert sum(abs(energy[f"boom.{a}"]["hydraulics_work_J"]) > 1e3 for a in ("main", "jib")) == 2
    assert abs(energy["boom.ext"]["hydraulics_work_J"]) > 100.0
