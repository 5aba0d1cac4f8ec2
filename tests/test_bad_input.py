"""Bad input through the command line: one line on stderr naming the input and the fix,
exit 2, no traceback, nothing written (the schemas of cosim.schema, ``cosim check``).

The corpus of careless and hostile inputs that used to run, be ignored or end in a
traceback: the options through the real interpreter (``python -m cosim``), the bad files
and the mutations of every shipped model file through :func:`cosim.cli.main` in this
process (the same parser and error handling, without an interpreter start per case).
None of them runs a simulation.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.paths import model_file


def cosim(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [src, *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


def listing(folder: Path) -> set[Path]:
    return {p.relative_to(folder) for p in folder.rglob("*")}


def one_line(returncode: int, stderr: str, needle: str) -> str:
    err = stderr.strip()
    assert returncode == 2, (returncode, err)
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("cosim: error: ") and needle in err, err
    return err


def mutated(folder: Path, name: str, old: str, new: str) -> Path:
    """A copy of model file ``name`` in ``folder`` with ``old`` replaced by ``new``."""
    text = model_file(name).read_text()
    assert old in text, (name, old)
    path = folder / name
    path.write_text(text.replace(old, new, 1))
    return path


# -- the bad-input corpus, through the real interpreter -------------------------------------
# (file, old, new): a scenario-side edit run by `cosim run --scenario` (or the file the
# scenario names), what the line must name
RUN_CORPUS = [
    ("mission.toml", "vel = 0.6 ", "vell = 0.6 ", "did you mean 'vel'"),
    ("mission.toml", "stop_time = 60.0 ", "stop_tme = 5 ", "did you mean 'stop_time'"),
    ("mission.toml", "[sensing]", "[watchdgo]\n[sensing]", "did you mean 'watchdog'"),
    ("mission.toml", "stop_time = 60.0 ", "stop_time = 0.001 ", "one macro step"),
    ("mission.toml", "to = [4.0, 5.0, 2.6]", "to = [40.0, 5.0, 2.6]", "beyond the boom's reach"),
    ("stand.toml", "height = 19.0", "heigth = 19.0", "did you mean 'height'"),
    ("stand.toml", "x = 5.6\ny = -3.6", "x = 6.2\ny = 2.4", "overlap"),
    ("hydraulics.toml", "Q_nom = 2.0e-3", "Q_nmo = 2.0e-3", "did you mean 'Q_nom'"),
    ("hydraulics.toml", "p_S = 24.0e6", "p_S = -24.0e6", "common.p_S"),
    ("hydraulics.toml", "D_rod = 0.09", "D_rod = 0.2", "D_piston"),
    ("harvester.toml", "mass = 560.0", "mass = 1e308", "mechanics.bodies.main.mass"),
    ("mission.toml", 'tree = "aspen2"', 'tree = "aspen9"', "tree = 'aspen9': no such tree"),
    ("hydraulics.toml", 'fmu = "HydraulicSlew"', 'fmu = "HydraulicSlw"',
     "did you mean 'HydraulicSlew'"),
    ("hydraulics.toml", 'fmu = "HydraulicSlew"', 'fmu = "Acme/Vendor.fmu"',
     "[actuator.slew] fmu = 'Acme/Vendor.fmu': no such file"),
]
INCLUDE_KEY = {"stand.toml": "stand", "hydraulics.toml": "hydraulics",
               "harvester.toml": "kinematics"}


@pytest.mark.parametrize(("name", "old", "new", "needle"), RUN_CORPUS,
                         ids=[f"{n}:{new.split()[0]}" for n, _, new, _ in RUN_CORPUS])
def test_a_bad_file_ends_cosim_run_before_the_run_folder(tmp_path, capsys, monkeypatch,
                                                         name, old, new, needle) -> None:
    path = mutated(tmp_path, name, old, new)
    if name == "mission.toml":
        args = ["run", "--scenario", str(path)]
    else:
        args = ["run", "--set", f'machine.{INCLUDE_KEY[name]}="{path}"']
    before = listing(tmp_path)
    monkeypatch.chdir(tmp_path)
    code = main([*args, "--out", str(tmp_path / "out")])
    out = capsys.readouterr()
    one_line(code, out.err, needle)
    assert out.out == "" and listing(tmp_path) == before  # nothing written


def test_an_fmu_that_is_no_zip_ends_cosim_run_leaving_no_folder(tmp_path, capsys,
                                                               monkeypatch) -> None:
    """Found as the run sets up its FMUs (after its folder was made): the folder, and the
    parent made for it, are removed again."""
    path = mutated(tmp_path, "hydraulics.toml", 'fmu = "HydraulicSlew"', 'fmu = "junk.fmu"')
    (tmp_path / "junk.fmu").write_text("not a zip\n")
    before = listing(tmp_path)
    monkeypatch.chdir(tmp_path)
    code = main(["run", "--set", f'machine.hydraulics="{path}"', "--fidelity", "cosim",
                 "--out", str(tmp_path / "runs" / "out")])
    out = capsys.readouterr()
    one_line(code, out.err, "junk.fmu is not a valid zip archive")
    assert listing(tmp_path) == before


@pytest.mark.parametrize(("args", "needle"), [
    (["run", "--set", "simulation.force_laws=no"], "--set simulation.force_laws=no"),
    (["run", "--set", "control=1"], "control is a table"),
    (["run", "--set", "control.actuators.main=3"], "control.actuators.main is a table"),
    (["run", "--set", "simulation.stop_time=0.001"], "one macro step"),
    (["run", "--set", "hydraulics.supply.dp_marign=2.5e6"],
     "--set hydraulics.supply.dp_marign=2500000.0: hydraulics.toml has no key 'dp_marign' "
     "in [supply]; did you mean 'dp_margin'?"),
    (["run", "--set", "hydraulics.suply.dp_margin=2.5e6"], "has no table [suply]"),
    (["run", "--set", "hydraulics.supply.dp_margin=-1"],
     "--set hydraulics.supply.dp_margin=-1: out of range"),
    (["run", "--scenario", "."], "is a folder"),
    (["simulate", "oscillator.toml", "--step", "0.5", "--stop", "0.01"], "--stop 0.01"),
    (["check", "."], "is a folder"),
])
def test_bad_options_are_one_line_before_anything_runs(tmp_path, args, needle) -> None:
    res = cosim(*args, *(["--out", str(tmp_path / "out")] if args[0] != "check" else []),
                cwd=tmp_path)
    one_line(res.returncode, res.stderr, needle)
    assert listing(tmp_path) == set()


@pytest.mark.parametrize(("value", "needle"), [
    ("simulation.refine=[0.02]", "--set simulation.refine: 0.02 s must be > 0 and divide"),
    ("simulation.refine=[0.001, 0.002]", "--set simulation.refine = [0.001, 0.002]: the macro "
                                         "steps must decrease"),
    ('initial.q=[0, 0, 0.55, -1.55, "a"]', '--set initial.q=... (initial.q #5 = "a"): needs'),
    ("machine.held_joints=[9]", "--set machine.held_joints=... (machine.held_joints #1 = 9): "
                                "out of range"),
])
def test_a_bad_list_by_set_names_the_option_before_the_run_folder(tmp_path, capsys, value,
                                                                  needle) -> None:
    """A list set on the command line: its bad entry named as part of the ``--set``, and
    the step ladder's steps checked with the rest, before the run folder is made."""
    code = main(["run", "--set", value, "--out", str(tmp_path / "out")])
    one_line(code, capsys.readouterr().err, needle)
    assert listing(tmp_path) == set()


@pytest.mark.parametrize(("args", "needle"), [
    (["run", "--scenario", "harvester.toml"], "harvester.toml is a machine file, not a "
                                              "scenario; give a scenario (such as "),
    (["simulate", "mission.toml"], "mission.toml is a scenario, not a system file"),
    (["sweep", "lift_boom.toml"], "lift_boom.toml is a system file, not a study file"),
    (["run", "--set", 'machine.kinematics="stand.toml"'], "stand.toml is a stand file, not a "
                                                           "machine file"),
    (["check", "harvester.toml", "--kind", "stand"], "is a machine file, not a stand file"),
])
def test_a_file_of_another_kind_is_named_as_such(tmp_path, capsys, monkeypatch, args,
                                                 needle) -> None:
    """A machine file given as the scenario was "unknown key 'kinematics' in the top
    level; known: chassis, control ..."."""
    monkeypatch.chdir(tmp_path)
    code = main([*args, *(["--out", str(tmp_path / "out")] if args[0] != "check" else [])])
    one_line(code, capsys.readouterr().err, needle)
    assert listing(tmp_path) == set()


def test_negative_mass_in_simulate_and_view_into_a_folder(tmp_path) -> None:
    osc = mutated(tmp_path, "oscillator.toml", "m1 = 1.0", "m1 = -1.0")
    res = cosim("simulate", str(osc), "--out", str(tmp_path / "out"), cwd=tmp_path)
    one_line(res.returncode, res.stderr, "components.m1.parameters.m1")
    assert not (tmp_path / "out").exists()
    (tmp_path / "page").mkdir()
    res = cosim("view", str(tmp_path), "--out", str(tmp_path / "page"), "--no-open",
                cwd=tmp_path)
    one_line(res.returncode, res.stderr, "--out")
    assert listing(tmp_path) == {Path("oscillator.toml"), Path("page")}


def test_an_unknown_port_ends_cosim_simulate_leaving_no_folder(tmp_path, capsys) -> None:
    """Found as the system is built (after its folder was made): the folder is removed."""
    osc = mutated(tmp_path, "oscillator.toml", '"m1.x1 -> m2.x1"', '"m1.x9 -> m2.x1"')
    code = main(["simulate", str(osc), "--out", str(tmp_path / "out")])
    one_line(code, capsys.readouterr().err, "component 'm1' has no output 'x9'")
    assert listing(tmp_path) == {Path("oscillator.toml")}


def test_the_readme_scenario_path_works_outside_the_checkout(tmp_path) -> None:
    res = cosim("check", "models/harvest_stand.toml", cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.startswith("OK"), res.stderr


# -- every shipped model file is valid; mutations of each are one line --------------------
SHIPPED = ["mission.toml", "harvest_stand.toml", "harvester.toml", "hydraulics.toml",
           "stand.toml", "lift_boom.toml", "lift_boom_losses.toml", "oscillator.toml",
           "study_supply.toml", "sweep_vel.toml"]


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_model_file_checks_ok(name, capsys) -> None:
    assert main(["check", name]) == 0
    out = capsys.readouterr()
    assert out.out.startswith(f"OK: {name} is a valid ") and out.err == ""


MUTATIONS = [
    # scenario
    ("mission.toml", "vel = 0.6 ", 'vel = "fast" ', "control.vel"),
    ("mission.toml", "dt = 0.01 ", "dt = 0.0 ", "control.dt"),
    ("mission.toml", 'fidelity = "cosim"', 'fidelity = "cosmi"', "did you mean 'cosim'"),
    ("mission.toml", 'algorithm = "gauss-seidel"', 'algorithm = "gauss"',
     "simulation.algorithm"),
    ("mission.toml", 'coupling = "consistent"', "coupling = 1", "simulation.coupling"),
    ("mission.toml", "error_bar = false", 'error_bar = "no"', "true or false"),
    ("mission.toml", "force_laws = true", "force_laws = 1", "true or false"),
    ("mission.toml", "tolerance = {}", "tolerance = { head = 0.005 }",
     "did you mean 'head_m'"),
    ("mission.toml", "tolerance = {}", "tolerance = { head_m = -1 }", "head_m"),
    ("mission.toml", "refine = [0.005, 0.002, 0.001]", 'refine = [0.005, "x"]',
     "simulation.refine"),
    ("mission.toml", "q = [0.0, 0.0, 0.55, -1.55, 0.1]", "q = [0.0, 0.55]", "initial.q"),
    ("mission.toml", "held_joints = [0]", "held_joints = [7]", "held_joints"),
    ("mission.toml", 'kind = "fell"\nduration = 3.2', 'kind = "fell"', "lacks duration"),
    ("mission.toml", 'kind = "capture"', 'kind = "captur"', "did you mean 'capture'"),
    ("mission.toml", 'tree = "aspen1"', 'tree = "aspen1"\nspeed = 3', "unknown key 'speed'"),
    ("mission.toml", "rate = 10 ", "rate = -10 ", "sensing.rate"),
    ("mission.toml", "max_range = 15.0", "max_range = nan", "finite number"),
    ("mission.toml", "[control.actuators.ext]", "[control.actuators.extension]",
     "did you mean 'ext'"),
    ("mission.toml", "omega_h = 20.0", "omega_h = 0", "omega_h"),
    ("mission.toml", "step = 0.01 ", "step = 0.003 ", "control.dt"),
    ("mission.toml", "[sensing]", "[sensnig]", "did you mean 'sensing'"),
    ("mission.toml", 'kinematics = "harvester.toml"', 'kinematics = "nothere.toml"',
     "nothere.toml"),
    ("mission.toml", "via = [4.5, 3.0, 3.0]", "via = [14.5, 3.0, 3.0]", "reach"),
    ("mission.toml", 'tree = "aspen1"', 'tree = "Aspen1"', "did you mean 'aspen1'"),
    ("harvest_stand.toml", "dbh_min = 0.07 ", "dbh_min = 0.5 ", "dbh_mean"),
    ("harvest_stand.toml", 'species = "pine"', 'species = "oak"', "stand.species"),
    ("harvest_stand.toml", "speed = 1.0 ", "sped = 1.0 ", "did you mean 'speed'"),
    # machine
    ("harvester.toml", "mass = 560.0", "mass = -560.0", "mechanics.bodies.main.mass"),
    ("harvester.toml", "[-0.35, 1.22]", "[1.22, -0.35]", "reversed"),
    ("harvester.toml", "inertia = [11.7, 991.7, 995.0]", "inertia = [11.7, 991.7, 2995.0]",
     "rigid body"),
    ("harvester.toml", "rocker_branch = 1 ", "rocker_branch = 2 ", "rocker_branch"),
    ("harvester.toml", "l_GJ = 0.70", "l_GJ = -0.70", "linkage.l_GJ"),
    ("harvester.toml", 'joint_types = "RRRRP"', 'joint_types = "RRRRR"', "joint_types"),
    ("harvester.toml", "[mechanics.bodies.jib]", "[mechanics.bodies.jibb]",
     "did you mean 'jib'"),
    ("harvester.toml", "com_below = 0.60", "com_belw = 0.60", "did you mean 'com_below'"),
    # hydraulics
    ("hydraulics.toml", 'kind = "constant"\ndisp', 'kind = "pump"\ndisp', "supply.kind"),
    ("hydraulics.toml", "[actuator.ext]", "[actuator.extension]", "did you mean 'ext'"),
    ("hydraulics.toml", "p_T = 0.3e6", "p_T = 30e6", "common.p_T"),
    ("hydraulics.toml", 'fmu = "HydraulicSlew"', "fmu = 3", "actuator.slew.fmu"),
    ("hydraulics.toml", 'fmu = "HydraulicCylinder"', 'fmu = "cylinder.fmu"',
     "[actuator.pitch] fmu = 'cylinder.fmu': no such file"),
    ("hydraulics.toml", "r_pinion = 0.14", "r_pinon = 0.14", "did you mean 'r_pinion'"),
    ("hydraulics.toml", "[actuator.main]", '[actuator.main]\nport_map = { uu = "valveCommand" }',
     "did you mean 'u'"),
    ("hydraulics.toml", "[actuator.main]", '[actuator.main]\nunits = { pA = "bar" }',
     "did you mean 'p_A'"),
    # stand
    ("stand.toml", "dbh = 0.26", "dbh = 3.0", "tree #1.dbh"),
    ("stand.toml", 'name = "aspen2"', 'name = "aspen1"', "unique"),
    ("stand.toml", "ground_z = 0.0", 'ground_z = "flat"', "ground_z"),
    ("stand.toml", "lean = 0.04", "lean = 2.0", "tree #2.lean"),
    # system
    ("oscillator.toml", "kc = 100.0", "kcc = 100.0", "did you mean 'kc'"),
    ("oscillator.toml", '"m2.F -> m1.F"', '"m3.F -> m1.F"', "no component 'm3'"),
    ("oscillator.toml", "extrapolation = 1", "extrapolation = 3", "simulation.extrapolation"),
    ("oscillator.toml", "[recorder]", "[recordr]", "did you mean 'recorder'"),
    ("oscillator.toml", "stop_time = 5.0", "stop_time = 1e-4", "one macro step"),
    ("lift_boom.toml", "D_rod = 0.063", "D_rd = 0.063", "did you mean 'D_rod'"),
    ("lift_boom.toml", "beta = 1.2e9", "beta = 0", "components.cyl.parameters.beta"),
    ("lift_boom.toml", "max_substep = 5e-4", "max_substep = 0", "max_substep"),
    ("lift_boom.toml", "max_substep = 5e-4", "max_substep = 5e-4, com = 9.0", "length"),
    # study
    ("study_supply.toml", 'plan = "lhs"', 'plan = "lsh"', "did you mean 'lhs'"),
    ("study_supply.toml", "samples = 12", "samples = 0", "study.samples"),
    ("study_supply.toml", "[fixed]", "[fixd]", "did you mean 'fixed'"),
    ("study_supply.toml", "case_timeout = 3600.0", "case_timout = 3600.0",
     "did you mean 'case_timeout'"),
    # study: the values of its cases, as cosim sweep checks them
    ("sweep_vel.toml", '"control.vel" = [', '"control.vell" = [', "case 0: study value "
     "control.vell=0.4: unknown key 'vell' in [control]; did you mean 'vel'?"),
    ("sweep_vel.toml", "[0.4, 0.6, 0.8]", "[0.4, 6.0]", "case 1: study value control.vel=6"),
    ("sweep_vel.toml", 'fidelity = "cosim"', 'fidelity = "cosmi"', "fidelity = 'cosmi'"),
    ("study_supply.toml", "min = 0.4, max = 0.9", "min = 0.9, max = 0.4",
     "min = 0.9 must be below max = 0.4"),
]


@pytest.mark.parametrize(("name", "old", "new", "needle"), MUTATIONS,
                         ids=[f"{n}:{new.split()[0][:20]}" for n, _, new, _ in MUTATIONS])
def test_cosim_check_finds_each_mutation_in_one_line(tmp_path, capsys, name, old, new,
                                                     needle) -> None:
    path = mutated(tmp_path, name, old, new)
    code = main(["check", str(path)])
    out = capsys.readouterr()
    assert out.out == ""
    err = out.err.strip().splitlines()[0] if out.err.strip() else ""
    one_line(code, err, needle)
    assert listing(tmp_path) == {Path(name)}


def test_set_parses_booleans_as_booleans(capsys) -> None:
    from cosim.commands.values import set_overrides
    from cosim.mission import load_scenario

    sc = load_scenario("mission.toml")
    assert sc.with_overrides(set_overrides(["simulation.force_laws=false"])).data[
        "simulation"]["force_laws"] is False
    for word in ("no", "off", "0", '"false"'):
        with pytest.raises(Exception, match="true or false|needs true"):
            sc.with_overrides(set_overrides([f"simulation.force_laws={word}"]))


def test_the_schemas_know_the_keys_the_code_reads() -> None:
    """The system file's [simulation] and every [watchdog] list the options' fields, the
    scenario's tolerance keys those of the error bar, [stand] those of StandSpec."""
    from cosim.master.algorithm import MasterOptions
    from cosim.master.watchdog import WatchdogOptions
    from cosim.mission.error_bar import TOLERANCES
    from cosim.schema import run, scenario, system
    from cosim.sensing.standgen import StandSpec

    def fields(cls: type) -> set[str]:
        return {f.name for f in dataclasses.fields(cls)}

    assert set(system.SIMULATION["properties"]) == fields(MasterOptions) | {"start_time",
                                                                           "stop_time"}
    assert set(run.WATCHDOG["properties"]) == fields(WatchdogOptions)
    assert set(scenario.TOLERANCES) == set(TOLERANCES)
    assert set(scenario.STAND["properties"]) == fields(StandSpec)


def test_the_reference_pages_in_docs_match_the_schemas() -> None:
    from cosim.schema.docs import page
    from cosim.schema.kinds import MODULES

    docs = Path(__file__).resolve().parents[1] / "docs"
    for name in MODULES:
        assert (docs / f"schema-{name}.md").read_text() == page(name), (
            f"docs/schema-{name}.md is stale: python -m cosim.schema.docs docs")


def test_cosim_check_takes_every_kind_it_has_a_schema_for(tmp_path, capsys) -> None:
    """``--kind`` offers every kind of cosim.schema (the port map file's was missing)."""
    from cosim.schema.kinds import MODULES

    (tmp_path / "map.toml").write_text("stroke = 0.8\n")  # no table tells its kind
    for name in MODULES:
        code = main(["check", str(tmp_path / "map.toml"), "--kind", name])
        assert "invalid choice" not in capsys.readouterr().err
        assert (code == 0) == (name == "portmap"), name


@pytest.mark.parametrize(("study", "needle"), [
    ('[sweep]\nmode = "grid"\n[parameters]\n"control.vell" = [0.4]\n',
     "case 0: study value control.vell=0.4: unknown key 'vell' in [control]; did you mean"),
    ('[study]\nplan = "grid"\n[parameters]\n"hydraulics.supply.displacement" = [-1.0]\n',
     "study parameter hydraulics.supply.displacement=-1: out of range"),
    ('[study]\nplan = "grid"\n[parameters]\n"simulation.force_laws" = ["no"]\n',
     "simulation.force_laws=no: needs true or false"),
    ('[study]\nplan = "lhs"\nsamples = 2\n[parameters]\n"control.vel" = 0.5\n',
     "'control.vel' = 0.5: give a range {min = .., max = ..}, a distribution"),
])
def test_a_bad_study_case_ends_the_sweep_before_its_folder(tmp_path, capsys, study,
                                                           needle) -> None:
    (tmp_path / "s.toml").write_text(study)
    code = main(["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "-q"])
    one_line(code, capsys.readouterr().err, needle)
    assert listing(tmp_path) == {Path("s.toml")}


def test_a_corrupt_run_and_a_folder_as_fmu_are_one_line(tmp_path, capsys) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text('{"status": "completed"}')
    (run / "signals.csv").write_text("time [s],boom.q1 [rad]\n0,1\n0.1,zz\n")
    before = listing(tmp_path)
    one_line(main(["view", str(run), "--no-open"]), capsys.readouterr().err,
             "signals.csv is corrupt (could not convert string 'zz'")
    one_line(main(["fmus", "info", str(run)]), capsys.readouterr().err,
             "is a folder; name the .fmu file")
    (tmp_path / "junk.ssp").write_text("not a zip\n")
    before = listing(tmp_path)
    one_line(main(["simulate", str(tmp_path / "junk.ssp"), "--out", str(tmp_path / "out")]),
             capsys.readouterr().err, "junk.ssp is not a valid zip archive (File is not a zip "
                                      "file); the file is corrupt or not an SSP")
    assert listing(tmp_path) == before


@pytest.mark.parametrize(("args", "needle"), [
    (["view", ".", "--rate", "0"], "--rate: 0 must be a number > 0 (Hz), e.g. 10"),
    (["view", ".", "--speed", "-2", "--video", "v.mp4"], "(x real time), e.g. 4"),
    (["view", ".", "--fps", "x", "--video", "v.mp4"], "'x' is not a number; give frames/s"),
    (["run", "--step", "0"], "--step: 0 must be a number > 0 (s), e.g. 0.01"),
])
def test_a_bad_number_option_names_its_unit(tmp_path, capsys, monkeypatch, args,
                                            needle) -> None:
    """--rate is in Hz, --speed a factor, --fps frames/s (they were all "seconds")."""
    monkeypatch.chdir(tmp_path)
    one_line(main(args), capsys.readouterr().err, needle)
    assert listing(tmp_path) == set()


@pytest.mark.parametrize("args", [["run", "--fidelity", "kinematic", "--out", "{long}"],
                                  ["check", "{long}.toml"], ["sweep", "{long}.toml"],
                                  ["simulate", "{long}.toml"]], ids=lambda a: a[0])
def test_a_file_name_too_long_is_one_line(tmp_path, capsys, monkeypatch, args) -> None:
    """A path no file can have (255 bytes at most a name) was a traceback (OSError)."""
    monkeypatch.chdir(tmp_path)
    long = "x" * 300
    code = main([a.format(long=long) for a in args])
    one_line(code, capsys.readouterr().err, "characters): File name too long; give another path")
    assert listing(tmp_path) == set()


def test_a_csv_stand_with_two_trees_at_one_spot_is_refused(tmp_path, capsys) -> None:
    (tmp_path / "s.csv").write_text("name,x,y,dbh,height\na,5.0,1.0,0.3,18\nb,5.1,1.0,0.3,18\n")
    one_line(main(["check", str(tmp_path / "s.csv")]), capsys.readouterr().err,
             "trees 'a' (#1) and 'b' (#2) overlap")


def test_the_supply_schema_knows_every_key_the_supply_reads() -> None:
    """The hydraulics schema's [supply] table and cosim.hydraulics.supply agree on the keys
    (a key the loader reads but the schema refuses would make a valid file bad input)."""
    from cosim.hydraulics import supply
    from cosim.schema.hydraulics import SUPPLY

    keys = set(SUPPLY["properties"])
    assert {*supply._REQUIRED, *supply._OPTIONAL, "kind", "compensator"} <= keys
