"""The kinematic plant's step, compiled (:func:`cosim.jit.njit`): the ideal actuators' spools
and strokes over one step, the joints by the linkages' exact inverse and the head by the D-H
chain (:class:`cosim.mission.plant.KinematicBoom`), in the Python code's operations and
order."""

from __future__ import annotations

import numpy as np

from cosim.jit import njit
from cosim.kinematics.chain import dh_frames
from cosim.kinematics.linkage_kernels import joints

#: rows of the plant's parameters (:func:`plant_step`'s ``par``)
K_V, C_LO, C_HI, Q_LO, Q_HI, THETA0, REVOLUTE = range(7)


@njit
def plant_step(state: np.ndarray, u: np.ndarray, par: np.ndarray, linkage: np.ndarray,
               mid: np.ndarray, psi_mid: float, chain: np.ndarray, frames: np.ndarray,
               decay: float, tau: float, h: float, hang: float, advance: bool,
               out: np.ndarray) -> bool:
    """With ``advance``, one step ``h`` (s) of the state (2, 5: the cylinder variables c in
    m or rad, the spools x_v) for valve commands ``u`` (5,): each spool follows u with the
    time constant ``tau`` (s; ``decay`` = exp(-h / tau)), c moves by the exact integral of
    K_v x_v, then stops at its end stops. Then into ``out`` (13,): the joints (the
    linkages ``linkage`` inverted on the branches nearest ``mid`` and ``psi_mid``), c and
    the head ``hang`` (m) plumb below the tool of the D-H ``chain``
    (:func:`~cosim.kinematics.step_kernel.step_params`) at the joints clipped to their
    range; ``par`` (7, 5): K_v, c's end stops, the joints' range, the D-H offsets and the
    revolute flags. False where a linkage cannot be assembled."""
    c, x_v = state[0], state[1]
    if advance:
        for i in range(5):
            ci, x, ui, k_v = c[i], x_v[i], u[i], par[K_V, i]
            # min(max(.., lo), hi) as Python takes it (a NaN stays)
            v = ci + k_v * (ui * h + (x - ui) * tau * (1 - decay))
            if par[C_LO, i] > v:
                v = par[C_LO, i]
            if par[C_HI, i] < v:
                v = par[C_HI, i]
            c[i] = v
            x_v[i] = ui + (x - ui) * decay
    q = out[:5]
    if not joints(linkage, c, mid, psi_mid, q):
        return False
    q_in = np.empty(5)  # at an end stop a joint may pass its range by the stroke's spare
    for i in range(5):
        v = q[i]
        if par[Q_LO, i] > v:
            v = par[Q_LO, i]
        if par[Q_HI, i] < v:
            v = par[Q_HI, i]
        q_in[i] = v
    dh_frames(par[THETA0], q_in, par[REVOLUTE], chain[:5], chain[5], chain[6], frames)
    for i in range(5):
        out[5 + i] = c[i]
    out[10], out[11], out[12] = frames[6, 0, 3], frames[6, 1, 3], frames[6, 2, 3] - hang
    return True
