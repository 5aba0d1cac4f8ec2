"""The head's laser scanner as a co-simulation component.

Inputs: the scanner's position ``x, y, z`` (m, {0}) and heading ``yaw`` (rad) - the head
hangs plumb, so the scan plane is horizontal. Outputs: the :data:`N_TRUNKS` nearest
extracted trunks, ``trunk{k}_x/_y/_z/_r`` (m; all 0 where fewer were found, so ``r = 0``
marks an empty slot), and ``n_points``
(returns in the last scan). Felled trees (names set in :attr:`felled`) are not scanned.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.master.component import Component, Port
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Stand
from cosim.sensing.trunks import extract_trunks

#: trunk slots of the scanner's outputs (the nearest trunks found, empty slots r = 0)
N_TRUNKS = 3


class LaserComponent(Component):
    """Scans ``stand`` with ``scanner`` once per step and extracts trunks."""

    def __init__(self, name: str, scanner: LaserScanner, stand: Stand) -> None:
        super().__init__(name)
        self.scanner, self.stand = scanner, stand
        self.felled: set[str] = set()
        self.inputs = [Port("x", "input", "m"), Port("y", "input", "m"),
                       Port("z", "input", "m", start=2.0), Port("yaw", "input", "rad")]
        self.outputs = [Port(f"trunk{k}_{c}", "output", "m", depends_on=())
                        for k in range(N_TRUNKS) for c in "xyzr"]
        self.outputs.append(Port("n_points", "output", "1", depends_on=()))
        self._pose = np.eye(4)
        self._out = np.zeros(len(self.outputs))

    def set_inputs(self, values: np.ndarray) -> None:
        x, y, z, yaw = map(float, values)
        c, s = math.cos(yaw), math.sin(yaw)
        self._pose = np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z],
                               [0.0, 0.0, 0.0, 1.0]])

    def do_step(self, t: float, h: float) -> bool:
        ground = self.stand.trees[0].ground_z if self.stand.trees else 0.0
        scan = self.scanner.scan(self._pose, self.stand, ground, exclude=self.felled)
        out = [0.0] * len(self.outputs)
        for k, tr in enumerate(extract_trunks(scan, ground_z=ground)[:N_TRUNKS]):
            out[4 * k:4 * k + 4] = [*tr.centre.tolist(), tr.radius]
        out[-1] = float(np.count_nonzero(scan.valid))
        self._out = np.array(out)
        return True

    def get_outputs(self) -> np.ndarray:
        return self._out.copy()
