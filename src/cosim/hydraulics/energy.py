"""What a valve section draws from its supply: the flow, whose integral times the supply
pressure is the hydraulic energy a run costs."""

from __future__ import annotations

import numpy as np


def supply_flow(Q_A: np.ndarray, Q_B: np.ndarray, x_v: np.ndarray) -> np.ndarray:
    """The flow (m3/s) a valve section draws from its supply port: ``Q_A`` with the spool on
    the P->A side (``x_v >= 0``), ``-Q_B`` on the P->B side; the load-holding check valve
    lets none flow back, so it is never negative."""
    return np.maximum(np.where(x_v >= 0.0, Q_A, -Q_B), 0.0)
