"""The head's laser scanner as a co-simulation component.

Inputs: the head's position ``x, y, z`` (m, {0}; the point that is to meet the trunk axis:
the multibody head's centre of mass, the kinematic plant's claw centre) and heading ``yaw``
(rad) - the head hangs plumb, so the scan plane is horizontal. The scanner sits
``mount_offset`` (m) behind that point on the head, looking along the heading: the stem a
capture brings to the head's point stays ``mount_offset`` ahead of it, never inside the
scanner's blind range. Outputs, per slot of the :data:`N_TRUNKS` nearest extracted trunks:

- ``trunk{k}_x/_y/_z/_r`` (m): the trunk in {0} as placed from the head's true pose (for
  plots and the viewer; r = 0 marks an empty slot);
- ``trunk{k}_u/_v`` (m): the trunk axis relative to the head's point, forward and left in
  the head's frame (what the machine measures, whatever the boom does); ``trunk{k}_s``
  (m): the centre's standard uncertainty; ``trunk{k}_t`` (s): when its returns were taken;

and ``n_points`` (returns in the last scan). Felled trees (names set in :attr:`felled`)
are not scanned. The sensor's velocity during a scan is the pose change since the last.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cosim.master.component import Component, Port
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Stand, Tree
from cosim.sensing.trunks import extract_trunks

#: trunk slots of the scanner's outputs (the nearest trunks found, empty slots r = 0)
N_TRUNKS = 3
#: per slot: world x, y, z, radius; head-frame u (forward), v (left); uncertainty; time
SLOT = ("x", "y", "z", "r", "u", "v", "s", "t")
_UNITS = {"t": "s"}


class LaserComponent(Component):
    """Scans ``stand`` with ``scanner`` once per step and extracts trunks."""

    def __init__(self, name: str, scanner: LaserScanner, stand: Stand,
                 mount_offset: float = 0.0) -> None:
        super().__init__(name)
        self.scanner, self.stand, self.mount_offset = scanner, stand, mount_offset
        self.felled: set[str] = set()
        self.inputs = [Port("x", "input", "m"), Port("y", "input", "m"),
                       Port("z", "input", "m", start=2.0), Port("yaw", "input", "rad")]
        self.outputs = [Port(f"trunk{k}_{c}", "output", _UNITS.get(c, "m"), depends_on=())
                        for k in range(N_TRUNKS) for c in SLOT]
        self.outputs.append(Port("n_points", "output", "1", depends_on=()))
        self._head = np.zeros(4)
        self._last: tuple[float, np.ndarray] | None = None
        self._out = np.zeros(len(self.outputs))

    def setup(self, t0: float) -> None:
        """Loads (or compiles) the scan's kernels before the run, not in its first scan: one
        scan of a scratch trunk by a copy of the scanner (its own noise generator: the run's
        scans are untouched), its trunk extracted."""
        pose = np.eye(4)
        pose[2, 3] = 1.0
        scan = dataclasses.replace(self.scanner).scan(pose, Stand([Tree("scratch", 2.0, 0.0,
                                                                         0.3, 10.0)]))
        extract_trunks(scan)

    def set_inputs(self, values: np.ndarray) -> None:
        self._head = np.asarray(values, float).copy()

    def do_step(self, t: float, h: float) -> bool:
        x, y, z, yaw = self._head.tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        sensor = np.array([x - self.mount_offset * c, y - self.mount_offset * s, z])
        pose = np.array([[c, -s, 0.0, sensor[0]], [s, c, 0.0, sensor[1]],
                         [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])
        velocity = None
        if self._last is not None and t > self._last[0]:
            velocity = (sensor - self._last[1]) / (t - self._last[0])
        self._last = (t, sensor)
        ground = self.stand.trees[0].ground_z if self.stand.trees else 0.0
        scan = self.scanner.scan(pose, self.stand, ground, exclude=self.felled,
                                 velocity=velocity)
        out = [0.0] * len(self.outputs)
        n = len(SLOT)
        # a fit's residual is the range noise's: a noisier scanner's fits are kept too
        max_rms = max(0.03, 2.5 * self.scanner.sigma)
        found = extract_trunks(scan, ground_z=ground, max_rms=max_rms)
        for k, tr in enumerate(found[:N_TRUNKS]):
            dx, dy = tr.centre[0] - sensor[0], tr.centre[1] - sensor[1]
            u, v = c * dx + s * dy - self.mount_offset, -s * dx + c * dy
            out[n * k:n * k + n] = [*tr.centre.tolist(), tr.radius, u, v,
                                    min(tr.sigma, 1.0), t + tr.t_beam]
        out[-1] = float(np.count_nonzero(scan.valid))
        self._out = np.array(out)
        return True

    def get_outputs(self) -> np.ndarray:
        return self._out.copy()
