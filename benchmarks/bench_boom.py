"""Throughput of the Exudyn boom component (cosim.mechanics.BoomMechanics).

Prints microseconds per macro step (set_inputs + do_step + get_outputs) at 1, 2 and 5 ms,
split into the Exudyn solver step and the Python read-out of the outputs, the ratio to real
time, and Newton iterations and Newton-matrix factorisations per step (the matrix is kept
across macro steps while it converges well). The boom is driven away from its holding forces
with interface stiffness, so the solver has real work (bodies moving, head swinging).
Target: < 40 us per 1 ms step. Each figure: the median of interleaved repeats after a
warm-up, with its min-max; a row's figures all from its median run.

Also compares the two Exudyn formulations on the same 10-link chain (pitch, slew, main, jib,
extension, two linkage links closed by a planar pin, shackle, rotator, head; four cylinder
springs): redundant rigid bodies (used by cosim.mechanics) against the minimal-coordinate
ObjectKinematicTree with markers for the cylinders and the loop-closing constraint.

Run: python benchmarks/bench_boom.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
from exudyn.rigidBodyUtilities import InertiaCuboid

from cosim.mechanics import BoomMechanics

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header, interleaved  # noqa: E402

N_STEPS = 2000
REPEATS = 5  # interleaved runs per figure after a warm-up (the machine may be shared)
WARMUP = 1


def bench_component(h: float) -> tuple[float, float, float, float, float]:
    """One run of N_STEPS macro steps at h (s): (us per macro step, of which us in
    set_inputs + do_step (the Exudyn solve) and us in get_outputs (the read-out), Newton
    iterations and Newton matrices per step). Both parts are timed around each call of the
    same loop, so they add up to the total (less the loop's own ~0.1 us)."""
    boom = BoomMechanics(q0=[0.0, 0.3, 0.4, -1.2, 0.6])
    boom.setup(0.0)
    u = np.array([p.start for p in boom.inputs])
    u[:5] += [2e3, 5e2, 8e3, -4e3, 1e3]  # move away from the holding forces
    names = [p.name for p in boom.inputs]
    k = [names.index(f"k_{a}") for a in ("pitch", "slew", "main", "jib", "ext")]
    u[k] = [2e8, 2e7, 3e8, 2e8, 5e7]  # interface stiffness of the locked cylinders
    model = boom.model
    iterations, jacobians = model.solver_counts()
    clock = time.perf_counter
    solver = readout = 0.0
    t_start = clock()
    for i in range(N_STEPS):
        t0 = clock()
        boom.set_inputs(u)
        boom.do_step(i * h, h)
        t1 = clock()
        boom.get_outputs()
        readout += clock() - t1
        solver += t1 - t0
    total = (clock() - t_start) / N_STEPS
    iterations, jacobians = np.subtract(model.solver_counts(), (iterations, jacobians)) / N_STEPS
    boom.terminate()
    return total * 1e6, solver / N_STEPS * 1e6, readout / N_STEPS * 1e6, iterations, jacobians


# ---------------------------------------------------------------------- chain comparison
#: (name, parent, joint type, joint position (m), joint axis, mass (kg), length (m))
_CHAIN = [
    ("pitch", -1, "RY", (0.0, 0.0, 0.0), (0, 1, 0), 300.0, 1.0),
    ("column", 0, "RZ", (0.0, 0.0, 0.5), (0, 0, 1), 400.0, 1.0),
    ("main", 1, "RY", (0.0, 0.0, 2.0), (0, 1, 0), 600.0, 4.0),
    ("jib", 2, "RY", (4.0, 0.0, 2.0), (0, 1, 0), 400.0, 3.0),
    ("ext", 3, "PX", (6.5, 0.0, 2.0), (1, 0, 0), 150.0, 2.0),
    ("link1", 2, "RY", (3.6, 0.0, 2.4), (0, 1, 0), 30.0, 0.4),
    ("link2", 3, "RY", (4.4, 0.0, 2.4), (0, 1, 0), 30.0, 0.4),
    ("shackle", 4, "RY", (7.5, 0.0, 2.0), (0, 1, 0), 20.0, 0.2),
    ("rotator", 7, "RX", (7.5, 0.0, 1.8), (1, 0, 0), 20.0, 0.2),
    ("head", 8, "RZ", (7.5, 0.0, 1.6), (0, 0, 1), 900.0, 1.0),
]
_LOOP = (5, 6, (4.0, 0.0, 2.4))  # links 1 and 2 share the pin at (4, 0, 2.4)
#: cylinders: (link or -1 for ground, world point), (link, world point)
_CYLINDERS = [((-1, (1.0, 0, 0)), (0, (0.5, 0, 0.3))), ((1, (0.3, 0, 1.5)), (2, (-0.5, 0, 1.8))),
              ((2, (4.0, 0, 2.9)), (5, (3.8, 0, 2.4))), ((3, (5.0, 0, 2.2)), (4, (6.0, 0, 2.2)))]


def _com(i: int) -> np.ndarray:
    """Centre of mass (m): half a length from the joint, down for the hanging links."""
    name, _, jt, p, _, _, length = _CHAIN[i]
    down = name in ("shackle", "rotator", "head")
    return np.asarray(p) + (np.array([0, 0, -length / 2]) if down else
                            np.array([length / 2, 0, 0]) if jt != "RZ" else np.zeros(3))


def _inertia(i: int) -> np.ndarray:
    m, length = _CHAIN[i][5], _CHAIN[i][6]
    return InertiaCuboid(density=m / (0.09 * length), sideLengths=[length, 0.3, 0.3]).InertiaCOM()


def _chain_redundant(mbs: exu.MainSystem) -> None:
    ground = mbs.CreateGround()
    bodies = []
    for i, (_, parent, jt, p, axis, m, _) in enumerate(_CHAIN):
        inertia = exu.rigidBodyUtilities.RigidBodyInertia(mass=m, inertiaTensor=_inertia(i),
                                                          inertiaTensorAtCOM=True)
        b = mbs.CreateRigidBody(inertia=inertia, referencePosition=_com(i), gravity=[0, 0, -9.81])
        bodies.append(b)
        items = [ground if parent < 0 else bodies[parent], b]
        make = mbs.CreatePrismaticJoint if jt[0] == "P" else mbs.CreateRevoluteJoint
        make(itemNumbers=items, position=list(p), axis=list(axis))
    a, b, p = _LOOP
    mbs.CreateGenericJoint(itemNumbers=[bodies[a], bodies[b]], position=list(p),
                           constrainedAxes=[1, 0, 1, 0, 0, 0])
    for (la, pa), (lb, pb) in _CYLINDERS:
        ia = ground if la < 0 else bodies[la]
        loc_a = np.asarray(pa) - (0 if la < 0 else _com(la))
        mbs.CreateSpringDamper(itemNumbers=[ia, bodies[lb]], localPosition0=loc_a,
                               localPosition1=np.asarray(pb) - _com(lb),
                               referenceLength=np.linalg.norm(np.subtract(pb, pa)),
                               stiffness=1e8, damping=1e5)


def _chain_tree(mbs: exu.MainSystem) -> None:
    types = {"RX": exu.JointType.RevoluteX, "RY": exu.JointType.RevoluteY,
             "RZ": exu.JointType.RevoluteZ, "PX": exu.JointType.PrismaticX}
    n = len(_CHAIN)
    offsets = [np.asarray(p) - (np.zeros(3) if parent < 0 else np.asarray(_CHAIN[parent][3]))
               for _, parent, _, p, _, _, _ in _CHAIN]
    node = mbs.AddNode(eii.NodeGenericODE2(referenceCoordinates=[0.0] * n,
                                           initialCoordinates=[0.0] * n,
                                           initialCoordinates_t=[0.0] * n,
                                           numberOfODE2Coordinates=n))
    tree = mbs.AddObject(eii.ObjectKinematicTree(
        nodeNumber=node, jointTypes=[types[c[2]] for c in _CHAIN],
        linkParents=[c[1] for c in _CHAIN],
        jointTransformations=exu.Matrix3DList([np.eye(3)] * n),
        jointOffsets=exu.Vector3DList(offsets),
        linkInertiasCOM=exu.Matrix3DList([_inertia(i) for i in range(n)]),
        linkCOMs=exu.Vector3DList([_com(i) - np.asarray(c[3]) for i, c in enumerate(_CHAIN)]),
        linkMasses=[c[5] for c in _CHAIN], gravity=[0, 0, -9.81]))
    ground = mbs.AddObject(eii.ObjectGround())

    def marker(link: int, p: tuple) -> exu.MarkerIndex:
        if link < 0:
            return mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=list(p)))
        return mbs.AddMarker(eii.MarkerKinematicTreeRigid(
            objectNumber=tree, linkNumber=link,
            localPosition=np.asarray(p) - np.asarray(_CHAIN[link][3])))

    a, b, p = _LOOP
    mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[marker(a, p), marker(b, p)],
                                         constrainedAxes=[1, 0, 1, 0, 0, 0]))
    for (la, pa), (lb, pb) in _CYLINDERS:
        mbs.AddObject(eii.ObjectConnectorSpringDamper(
            markerNumbers=[marker(la, pa), marker(lb, pb)],
            referenceLength=np.linalg.norm(np.subtract(pb, pa)), stiffness=1e8, damping=1e5))


def bench_chain(build: object, h: float = 1e-3, keep_matrix: bool = False) -> float:
    """us per 1 ms step of the 10-link chain, stepped one SolveSteps call per step;
    ``keep_matrix``: keep the Newton matrix across calls (modified Newton, as
    cosim.mechanics does) instead of a new one at each call."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    build(mbs)
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.timeIntegration.numberOfSteps, ss.timeIntegration.endTime = 1, h
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.linearSolver.reuseAnalyzedPattern = True
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.newton.useModifiedNewton = True
    solver = exu.MainSolverImplicitSecondOrder()
    solver.InitializeSolver(mbs, ss)
    made = [False]

    def keep(mbs: exu.MainSystem, t: float) -> bool:
        if made[0]:
            solver.conv.jacobianUpdateRequested = False
        made[0] = True
        return True

    if keep_matrix:
        mbs.SetPreStepUserFunction(keep)
    t0 = time.perf_counter()
    for i in range(N_STEPS):
        solver.it.endTime = (i + 1) * h
        solver.SolveSteps(mbs, ss)
    return (time.perf_counter() - t0) / N_STEPS * 1e6


def main() -> None:
    print(f"BoomMechanics, {N_STEPS} macro steps a run (Exudyn {exu.__version__}); "
          + header(REPEATS, WARMUP))
    print(f"{'h (ms)':>7} {'us/step [min-max]':>22} {'solver':>8} {'read-out':>9} "
          f"{'x real time':>12} {'Newton it.':>11} {'matrices':>9}")
    steps = (1e-3, 2e-3, 5e-3)
    runs = interleaved({h: (lambda h=h: bench_component(h)) for h in steps}, REPEATS,
                       WARMUP, key=lambda r: r[0])  # fmt: skip
    for h in steps:
        r = runs[h]
        total, solver, readout, iterations, jacobians = r.median_run
        print(f"{h * 1e3:7.1f} {r.fmt():>22} {solver:8.1f} {readout:9.1f} "
              f"{h * 1e6 / total:12.2f} {iterations:11.2f} {jacobians:9.3f}")
    print("target: < 40 us per 1 ms step")
    chain = interleaved({(b, k): (lambda b=b, k=k: bench_chain(b, keep_matrix=k))
                         for b in (_chain_redundant, _chain_tree) for k in (False, True)},
                        REPEATS, WARMUP)
    print("\n10-link chain (same topology), one SolveSteps call per 1 ms step, us/step:")
    for keep, what in ((False, "a new Newton matrix each call"),
                       (True, "the Newton matrix kept across calls")):
        red, tree = chain[_chain_redundant, keep], chain[_chain_tree, keep]
        print(f"  {what}:")
        print(f"    redundant rigid bodies:          {red.fmt()}")
        print(f"    ObjectKinematicTree + markers:   {tree.fmt()}  (ratio of medians "
              f"{tree.median / red.median:.2f})")


if __name__ == "__main__":
    main()
