"""Mutation testing of the Python core with mutmut 3, outside CI: it is slow.

For each module group (the master, the FMI adapter, the kinematics, the control) the script
clones the repository at ``--rev`` into ``--work/<group>`` (never touching the checkout it
runs from), optionally takes ``tests/`` from ``--tests-rev`` (the same mutants against an
older or newer suite), builds the FMUs there, writes a ``setup.cfg`` ``[mutmut]`` section
naming the group's source files and its fast test files, and runs ``mutmut run`` under
``nice`` with a wall-time cap per group. mutmut mutates every function of those files and
runs, per mutant, only the tests that call the mutated function.

    pip install mutmut==3.8.1                        # not a test dependency: not in CI
    python benchmarks/mutation_run.py                # all groups, HEAD, 10 min a group
    python benchmarks/mutation_run.py kinematics --minutes 5
    python benchmarks/mutation_run.py --tests-rev a1c9337   # the same mutants, older tests

Module fixtures and cached helpers of the tests are made per test in the copy (see
``prepare``), so each mutant runs every test that reads what its function computed; the
slow references those fixtures read (monolithic solutions, compiled test FMUs) come from
the disk cache of tests/reference_cache.py, shared with the checkout's own test runs.

Prints one row per group: mutants, killed (failing test or timeout), survived, no test
calling it, not checked within the cap, and the score killed / (checked); the surviving
mutants' names go to ``<work>/<group>/survivors.txt`` (``cd <work>/<group> && mutmut show
<name>`` shows a diff).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# group -> (source files to mutate, fast test files that exercise them)
GROUPS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "master": (("src/cosim/master/algorithm.py", "src/cosim/master/options.py",
                "src/cosim/master/unit.py", "src/cosim/master/compile.py",
                "src/cosim/master/fast_path.py", "src/cosim/master/adaptive.py",
                "src/cosim/master/loops.py", "src/cosim/master/fd_stiffness.py",
                "src/cosim/master/bonds.py", "src/cosim/master/graph.py",
                "src/cosim/master/units.py", "src/cosim/master/ssp.py"),
               ("tests/test_master_algorithms.py", "tests/test_master_oscillator.py",
                "tests/test_master_ssp.py", "tests/test_system.py", "tests/test_master_fmu.py",
                "tests/test_mutations_master.py", "tests/test_properties_portmaps.py",
                "tests/test_bond_stiffness.py", "tests/test_master_bond_paths.py",
                "tests/test_master_connection_units.py")),
    "fmi": (("src/cosim/fmi/fmu.py", "src/cosim/fmi/access.py", "src/cosim/fmi/portmap.py",
             "src/cosim/fmi/variables.py",
             "src/cosim/fmi/instances.py", "src/cosim/fmi/tolerance.py"),
            ("tests/test_fmu.py", "tests/test_fmu_interface.py", "tests/test_fmi_types.py",
             "tests/test_mutations_fmu.py", "tests/test_extrapolation_fmu.py",
             "tests/test_fmu_failures_midrun.py", "tests/test_properties_portmaps.py",
             "tests/test_vendor_fmu.py", "tests/test_fmu_check.py", "tests/test_fmu_refusals.py",
             "tests/test_fmu_vendor_paths.py", "tests/test_fmu_fmi1.py")),
    "kinematics": (("src/cosim/kinematics/boom.py", "src/cosim/kinematics/linkage_setup.py",
                    "src/cosim/kinematics/cylinders.py", "src/cosim/kinematics/bodies.py",
                    "src/cosim/kinematics/pose_cache.py", "src/cosim/kinematics/linkage.py",
                    "src/cosim/kinematics/ik.py", "src/cosim/kinematics/dh.py"),
                   ("tests/test_kinematics.py", "tests/test_kinematics_ik.py",
                    "tests/test_kinematics_linkage.py", "tests/test_kinematics_properties.py")),
    "control": (("src/cosim/control/pid.py", "src/cosim/control/planner.py",
                 "src/cosim/control/paths.py"),
                ("tests/test_control.py", "tests/test_control_planner.py")),
}


KILLED = ("killed", "timeout", "segfault")  # mutmut's statuses of a mutant a test noticed


def _run(cmd: list[str], cwd: Path, env: dict | None = None,
         timeout: float | None = None) -> subprocess.CompletedProcess:  # fmt: skip
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)  # fmt: skip


def prepare(group: str, rev: str, tests_rev: str | None, work: Path) -> Path:
    """A clone at ``rev`` (tests from ``tests_rev``) with built FMUs and mutmut's config."""
    sources, _ = GROUPS[group]
    dest = work / group
    shutil.rmtree(dest, ignore_errors=True)
    p = _run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(dest)], work)
    if p.returncode:
        raise SystemExit(f"git clone failed: {p.stderr}")
    _run(["git", "checkout", "-q", rev], dest)
    if tests_rev:  # that revision's tests/ only (none of the later files)
        shutil.rmtree(dest / "tests")
        _run(["git", "checkout", "-q", tests_rev, "--", "tests"], dest)
    files = [s for s in sources if (dest / s).is_file()]
    configure(group, dest, files)
    env = {**_env(), "PYTHONPATH": str(dest / "src")}
    p = _run([sys.executable, "-m", "cosim", "fmus", "build"], dest, env)
    if p.returncode:
        raise SystemExit(f"{group}: FMU build failed: {p.stderr.strip()}")
    return dest


def configure(group: str, dest: Path, files: list[str]) -> None:
    """The group's test files in ``dest/tests`` made per test, and mutmut's ``setup.cfg``
    mutating ``files`` and running those tests."""
    present = [t for t in GROUPS[group][1] if (dest / t).is_file()]
    for t in present:  # mutmut credits a function to the tests that call it: a module
        # fixture or a cached helper calls it only in the first test that uses it, and a
        # mutant would then run that test alone; per test, every test that reads it runs
        path = dest / t
        text = re.sub(r'scope="(?:module|session)"(?:,\s*)?', "", path.read_text())
        path.write_text(re.sub(r"^@(?:functools\.)?cache\n", "", text, flags=re.M))
    # a property test reading a fixture, now per test: the fixture is the same for every
    # example (what hypothesis' health check warns of), which is what the test means
    (dest / "tests" / "conftest.py").write_text(
        "from hypothesis import HealthCheck, settings\n\n"
        'settings.register_profile("mutmut", suppress_health_check=[\n'
        "    HealthCheck.function_scoped_fixture])\n"
        'settings.load_profile("mutmut")\n')  # fmt: skip
    (dest / "setup.cfg").write_text(
        "[mutmut]\nsource_paths=src/\n"
        "only_mutate=\n" + "".join(f"    {s}\n" for s in files)
        + "pytest_add_cli_args_test_selection=\n" + "".join(f"    {t}\n" for t in present)
        + "pytest_add_cli_args=\n    -p\n    no:cacheprovider\n    -q\n"
        "also_copy=\n    models/\n    fmus/\n")  # fmt: skip


def rejudge(group: str, work: Path) -> Path:
    """The copy of an earlier run of ``group`` in ``work`` (its sources and mutants) with
    this checkout's ``tests/`` laid over it: its survivors are then run again."""
    dest = work / group
    if not (dest / "setup.cfg").is_file():
        raise SystemExit(f"{group}: no earlier run in {dest} to judge again")
    shutil.rmtree(dest / "tests")
    shutil.copytree(ROOT / "tests", dest / "tests",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    configure(group, dest, [s for s in GROUPS[group][0] if (dest / s).is_file()])
    return dest


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "COSIM_FMU_DIR", "COSIM_MODELS_DIR")}  # fmt: skip
    return {**env, "COSIM_ISOLATE_FMUS": "0"}


def _statuses(dest: Path) -> dict[str, str]:
    res = _run(["mutmut", "results", "--all", "true"], dest, _env())
    return {m[1]: m[2].strip() for line in res.stdout.splitlines()
            if (m := re.match(r"\s*(\S+): (.+)$", line))}  # fmt: skip


def run_group(dest: Path, minutes: float, niceness: int, sample: int,
              seed: int, only_survivors: bool = False) -> dict[str, object]:  # fmt: skip
    """mutmut's mutants of the group (and its stats: which tests call which function), then
    ``sample`` of them drawn with ``seed`` (0: all) run for at most ``minutes`` wall time
    (``only_survivors``: those of the sample not killed before); the counts, the score
    over the mutants checked, and the survivors."""
    nice = ["nice", "-n", str(niceness)]
    # an FMU's worker process (a new interpreter) imports the copy's mutated sources, not
    # the cosim the venv has installed
    env = {**_env(), "PYTHONPATH": str(dest / "mutants" / "src")}
    # a filter that matches nothing: mutmut generates the mutants and its stats, then stops
    _run([*nice, "mutmut", "run", "__generate_only__"], dest, env)
    before = _statuses(dest)
    every = sorted(before)
    chosen = random.Random(seed).sample(every, sample) if 0 < sample < len(every) else every
    todo = [k for k in chosen if before[k] not in KILLED] if only_survivors else chosen
    t0 = time.monotonic()
    cmd = [*nice, "mutmut", "run", "--max-children", "1", *todo]
    with subprocess.Popen(cmd, cwd=dest, env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL, start_new_session=True) as proc:  # fmt: skip
        try:
            proc.wait(timeout=minutes * 60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 15)  # mutmut's own process group only
            proc.wait()
    wall = time.monotonic() - t0
    status = {k: v for k, v in _statuses(dest).items() if k in set(chosen)}
    counts: dict[str, int] = {}
    for s in status.values():
        counts[s] = counts.get(s, 0) + 1
    survivors = sorted(k for k, s in status.items() if s in ("survived", "no tests"))
    (dest / "survivors.txt").write_text("".join(f"{k}: {status[k]}\n" for k in survivors))
    killed = sum(counts.get(k, 0) for k in KILLED)
    checked = killed + counts.get("survived", 0) + counts.get("no tests", 0) \
        + counts.get("suspicious", 0)
    return {"mutants": len(every), "sampled": len(chosen), "killed": killed,
            "survived": counts.get("survived", 0), "no tests": counts.get("no tests", 0),
            "suspicious": counts.get("suspicious", 0),
            "not checked": counts.get("not checked", 0),
            "score": killed / checked if checked else float("nan"), "wall_s": round(wall)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("groups", nargs="*", help="groups (default all): " + ", ".join(GROUPS))
    ap.add_argument("--rev", default="HEAD", help="commit whose sources are mutated")
    ap.add_argument("--tests-rev", default=None, help="commit whose tests/ judge them")
    ap.add_argument("--work", type=Path, default=Path("/tmp/cosim-mutmut"))
    ap.add_argument("--minutes", type=float, default=10.0, help="wall-time cap per group")
    ap.add_argument("--nice", type=int, default=15)
    ap.add_argument("--sample", type=int, default=60, help="mutants drawn per group (0: all)")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--rejudge", action="store_true",
                    help="run the mutants an earlier run in --work did not kill (survived, no "
                    "tests, not checked) again, against this checkout's tests/ (the same "
                    "sources, mutants and sample)")
    args = ap.parse_args(argv)
    unknown = set(args.groups) - set(GROUPS)
    if unknown:
        ap.error(f"unknown groups {sorted(unknown)}")
    if shutil.which("mutmut") is None:
        ap.error("mutmut is not installed: pip install mutmut==3.8.1")
    args.work.mkdir(parents=True, exist_ok=True)
    print(f"| group | mutants | sampled | killed | survived | no tests | not checked | score | "
          f"wall s |  ({args.rev}, tests {args.tests_rev or args.rev})\n"
          "|---|---|---|---|---|---|---|---|---|")
    for g in args.groups or list(GROUPS):
        dest = rejudge(g, args.work) if args.rejudge else prepare(g, args.rev, args.tests_rev,
                                                                   args.work)
        r = run_group(dest, args.minutes, args.nice, args.sample, args.seed, args.rejudge)
        (dest / "score.json").write_text(json.dumps(r, indent=1))
        cells = [r[k] for k in ("mutants", "sampled", "killed", "survived", "no tests",
                                "not checked")]  # fmt: skip
        print(f"| {g} | " + " | ".join(map(str, cells)) + f" | {r['score']:.1%} | "
              f"{r['wall_s']} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
