"""Mutation probe: does the test suite notice a broken product?

Each named fault is one textual change to the sources (Python or the FMUs' C, whose FMUs
the copy then rebuilds on first use). For every fault the script clones the repository at
``--rev`` into its own folder under ``--work`` (never touching the checkout it runs from),
optionally lays the checkout's current ``tests/`` over it (``--tests-from-worktree``),
applies the fault, and runs the named test files with ``PYTHONPATH`` on the copy's ``src``.
A fault is *caught* when at least one test fails; the failing tests are listed.

    python benchmarks/mutation_probe.py                      # all faults, HEAD
    python benchmarks/mutation_probe.py relief bond-order    # some of them
    python benchmarks/mutation_probe.py --rev 813188f        # an older suite
    python benchmarks/mutation_probe.py --tests tests/test_fmu.py relief

Outside CI: each fault runs its test files afresh (FMU rebuilds, missions), 1-5 min each.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Fault:
    name: str
    what: str
    edits: tuple[tuple[str, str, str], ...]  # (file, exact old text, new text)
    tests: tuple[str, ...]  # the test files relevant to it


FAULTS = (
    Fault("relief", "FMU port relief valve removed",
          (("fmus/common/hydcore.c", "p->G_relief * cracked(pr - p->p_relief)", "0.0"),),
          ("tests/test_fmu.py", "tests/test_fmu_interface.py", "tests/test_mutations_fmu.py",
           "tests/test_boom_hydraulics.py")),
    Fault("stops-cushions", "FMU end stops and cushions removed",
          (("fmus/common/hydcore.c", "if (p->s_cushion <= 0.0) return 0.0;", "return 0.0;"),
           ("fmus/common/hydcore.c",
            "double F = p->k_stop * (fmax(p->s_min - s, 0.0) - fmax(s - p->s_max, 0.0));\n"
            "    if (p->s_cushion > 0.0) {",
            "double F = 0.0;\n    if (0) {")),
          ("tests/test_fmu.py", "tests/test_fmu_interface.py", "tests/test_mutations_fmu.py",
           "tests/test_boom_hydraulics.py")),
    Fault("bond-order", "bond order reversed (hydraulics stepped before the mechanics: the "
          "schedule re-sorted in Master)",
          (("src/cosim/master/algorithm.py", "sched = step_order(system, groups)\n",
            "sched = sorted(step_order(system, groups), key=lambda u: not set(u) & "
            "{b.hydraulics for b in system.bonds})\n"),),
          ("tests/test_master_algorithms.py", "tests/test_master_fmu.py",
           "tests/test_mutations_master.py", "tests/test_coupling_reference.py",
           "tests/test_mission_cosim.py")),
    Fault("bond-rule", "bond edge reversed in graph.step_order (decides only where the "
          "hydraulics declares no feedthrough from s: elsewhere the s -> F feedthrough orders "
          "the mechanics first anyway)",
          (("src/cosim/master/graph.py",
            "a, b = unit_of[bond.mechanics], unit_of[bond.hydraulics]",
            "b, a = unit_of[bond.mechanics], unit_of[bond.hydraulics]"),),
          ("tests/test_master_algorithms.py", "tests/test_master_fmu.py",
           "tests/test_mutations_master.py", "tests/test_coupling_reference.py")),
    Fault("ssp-factor", "SSP import transformation factor x0.1",
          (("src/cosim/master/ssp.py", 'float(lin.get("factor", "1")) * f_dst / f_src',
            '0.1 * float(lin.get("factor", "1")) * f_dst / f_src'),),
          ("tests/test_master_ssp.py", "tests/test_mutations_master.py")),
    Fault("laser-bias", "laser target biased by 5 cm",
          (("src/cosim/control/supervisor.py",
            "centre = np.array([trunks[k, 0], trunks[k, 1], z_grip])",
            "centre = np.array([trunks[k, 0] + 0.05, trunks[k, 1], z_grip])"),),
          ("tests/test_mission.py", "tests/test_sensing.py", "tests/test_control.py",
           "tests/test_mutations_mission.py")),
    Fault("rate-limiter", "joint-rate limiter disabled (in the mission: kinematics unit "
          "tests excluded)",
          (("src/cosim/kinematics/boom.py",
            "factor = 1.0 if ratio <= 1.0 else 1.0 / ratio", "factor = 1.0"),),
          ("tests/test_mission.py", "tests/test_control.py", "tests/test_mutations_mission.py")),
    Fault("rate-clamp", "controller's valve clamp at the joint-rate limit removed (the PID "
          "drives a joint past the limit the planner keeps)",
          (("src/cosim/control/controller.py",
            "return np.minimum(1.0, dcdq * lim / self._K_v)", "return np.ones(5)"),),
          ("tests/test_control.py", "tests/test_mutations_mission.py")),
    Fault("anti-windup", "PID integrates while clamped below full command",
          (("src/cosim/control/pid.py", "sat = abs(u) >= m and", "sat = abs(u) >= 1.0 and"),),
          ("tests/test_control.py", "tests/test_control_planner.py")),
    Fault("portmap-offset", "FMU adapter: a port map's offset dropped from the outputs",
          (("src/cosim/fmi/fmu.py",
            "y = self._np_out * self._f_out + self._o_out if self._scaled",
            "y = self._np_out * self._f_out if self._scaled"),),
          ("tests/test_fmu.py", "tests/test_fmu_interface.py", "tests/test_vendor_fmu.py",
           "tests/test_fmu_check.py", "tests/test_properties_portmaps.py")),
    Fault("planner-speed", "capture planner ignores its acceleration ramp",
          (("src/cosim/control/planner.py",
            "self.speed = min(self.vel, self.speed + self.acc * self.dt,",
            "self.speed = min(self.vel, self.vel,"),),
          ("tests/test_control.py", "tests/test_control_planner.py")),
    Fault("case-key-files", "study case key without the model files' digests (a resume "
          "after a model-file edit returns the old file's results)",
          (("src/cosim/studies/sweep.py", '{"case": case, "files": files or {}}',
            '{"case": case}'),),
          ("tests/test_study_resume.py",)),
    Fault("boom-clock", "Exudyn's time not reset to the master's at each macro step",
          (("src/cosim/mechanics/model.py",
            "it.currentTime = it.startTime = self._t_macro = t\n"
            "        self.mbs.systemData.SetTime(t, _CURRENT)\n",
            "self._t_macro = t\n"),),
          ("tests/test_boom_clock.py", "tests/test_mechanics.py")),
    Fault("worker-timeout", "isolated FMU worker's per-call timeout ignored (waits 5000 s)",
          (("src/cosim/fmi/worker.py", "self._conn.poll(self.timeout + extra)",
            "self._conn.poll(5000.0)"),),
          ("tests/test_fmu_isolation.py",)),
    Fault("unstable-exit", "status unstable exits 0",
          (("src/cosim/status.py", "UNSTABLE: 3,", "UNSTABLE: 0,"),),
          ("tests/test_exit_codes.py",)),
    Fault("pressure-check", "watchdog's pressure check removed",
          (("src/cosim/master/watchdog.py", "            self._check_pressures(data, times, h)\n",
            ""),),
          ("tests/test_watchdog.py",)),
)


def _run(cmd: list[str], cwd: Path, env: dict | None = None, timeout: float = 1800) -> tuple[
        int, str]:  # fmt: skip
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout + p.stderr


def probe(fault: Fault, rev: str, work: Path, overlay: bool, tests: list[str] | None,
          keep: bool) -> tuple[bool | None, list[str], str]:  # fmt: skip
    """(caught, failing tests, note); caught None when the fault did not apply."""
    dest = work / fault.name
    shutil.rmtree(dest, ignore_errors=True)
    code, out = _run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(dest)], work)
    if code:
        raise SystemExit(f"git clone failed: {out}")
    _run(["git", "checkout", "-q", rev], dest)
    if overlay:
        shutil.rmtree(dest / "tests")
        shutil.copytree(ROOT / "tests", dest / "tests",
                        ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for file, old, new in fault.edits:
        path = dest / file
        text = path.read_text()
        if text.count(old) != 1:
            return None, [], f"{file}: the text to change occurs {text.count(old)} times"
        path.write_text(text.replace(old, new))
    files = [t for t in (tests or fault.tests) if (dest / t).is_file()]
    env = {**os.environ, "PYTHONPATH": str(dest / "src"), "COSIM_FMU_DIR": str(dest / "fmus")}
    env.pop("COSIM_MODELS_DIR", None)
    code, out = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rfE",
                      *files], dest, env)  # fmt: skip
    # a test id, parameters with spaces included, up to pytest's " - message"
    failed = sorted(set(re.findall(r"^FAILED (.+?)(?: - .*)?$", out, re.M)))
    errors = sorted(set(re.findall(r"^ERROR (.+?)(?: - .*)?$", out, re.M)))
    if not keep:
        shutil.rmtree(dest, ignore_errors=True)
    tail = out.strip().splitlines()[-1] if out.strip() else ""
    return bool(failed or errors or code not in (0, 5)), failed + errors, tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("faults", nargs="*", help="names of faults (default: all): "
                    + ", ".join(f.name for f in FAULTS))  # fmt: skip
    ap.add_argument("--rev", default="HEAD", help="commit to clone (default HEAD)")
    ap.add_argument("--tests", nargs="*", help="test files instead of each fault's own")
    ap.add_argument("--tests-from-worktree", action="store_true",
                    help="use this checkout's tests/ (uncommitted tests too)")
    ap.add_argument("--work", type=Path, default=None, help="folder for the copies")
    ap.add_argument("--keep", action="store_true", help="keep the copies")
    args = ap.parse_args(argv)
    chosen = [f for f in FAULTS if not args.faults or f.name in args.faults]
    unknown = set(args.faults) - {f.name for f in FAULTS}
    if unknown:
        ap.error(f"unknown faults {sorted(unknown)}")
    work = args.work or Path(tempfile.mkdtemp(prefix="cosim-mutants-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"| fault | caught | by | ({args.rev}, copies in {work}) |\n|---|---|---|---|")
    missed = 0
    for f in chosen:
        caught, by, note = probe(f, args.rev, work, args.tests_from_worktree, args.tests,
                                 args.keep)  # fmt: skip
        missed += caught is False
        verdict = {None: "not applied", True: "yes", False: "**no**"}[caught]
        print(f"| {f.what} | {verdict} | {', '.join(by) or '-'} | {note} |", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
