"""An independent Python implementation of the valve-controlled cylinder of
``fmus/common/hydcore.c`` (one actuator on a constant supply), for references that check
the HydraulicCylinder FMU and the co-simulation against the same equations.

Written from the equations documented in hydcore.c, not from its code paths; scalar
``math`` (no numpy) so that a stiff solver can call it often. Gauge pressures in Pa, SI.

- Spool: 2nd order x'' = w^2 (u - x) - 2 z w x' (u clamped to -1..1); ideal (x = u) for
  omega_v <= 0.
- Opening after the overlap: sign(x) sat_top((|x| - x_overlap) / (1 - x_overlap)), rounded
  below full opening over X_KINK.
- Orifice law Q = K_v x_e dp / (dp^2 + dp_lam^2)^(1/4); the supply edge has a load-holding
  check valve cracking at DP_KINK (rounded over DP_KINK).
- Chambers: dp_A/dt = beta_A / V_A (Q_A - a_A s_dot - Q_int - Q_port,A), and B alike with
  Q_int = C_int (p_A - p_B) and Q_port = C_ext (p - p_T) + relief (Q_nom at 1.05 p_relief)
  - make-up from tank (Q_nom at dp_makeup below p_T).
- Effective bulk modulus 1/beta = 1/beta_oil + (V_body/V)/beta_cyl + (V_hose/V)/beta_hose,
  divided by 1 + exp(-(p - P_AIR)/DP_AIR) (air released near vapour pressure).
- Force F = p_A a_A - p_B a_B - friction(s_dot) + end force (stops beyond the stroke,
  cushion damping into the ends); friction (F_C + (F_S - F_C) exp(-(v/v_S)^2)) tanh(v/v_eps)
  + b_visc v.
"""

from __future__ import annotations

import math
from functools import cache

P_AIR = -0.9e5  # Pa: gauge pressure where the effective bulk modulus has halved
DP_AIR = 1.0e4  # Pa: width of that transition
DP_KINK = 1.0e4  # Pa: cracking pressure / rounding of the check, relief and make-up valves
X_KINK = 1.0e-3  # rounding of the full opening

PA, PB, XV, VV = range(4)  # states of the cylinder


@cache
def fmu_defaults(model: str = "HydraulicCylinder") -> dict[str, float]:
    """Start values of the FMU's real variables (its parameters' defaults), by name."""
    from fmpy import read_model_description

    from cosim.hydraulics.build import fmu_path

    md = read_model_description(fmu_path(model))
    return {v.name: float(v.start) for v in md.modelVariables
            if v.start is not None and v.type == "Real"}  # fmt: skip


def areas(p: dict[str, float]) -> tuple[float, float]:
    """Piston-side and rod-side areas (m2) of a cylinder with parameters ``p``."""
    return math.pi / 4 * p["D_piston"] ** 2, math.pi / 4 * (p["D_piston"] ** 2 - p["D_rod"] ** 2)


def ramp(x: float, w: float) -> float:
    """max(x, 0) rounded quadratically over |x| < w."""
    return x if x >= w else 0.0 if x <= -w else (x + w) ** 2 / (4 * w)


def sat_top(x: float, w: float) -> float:
    """clamp(x, 0, 1): exactly 0 for x <= 0, rounded below 1."""
    return 0.0 if x <= 0.0 else 1.0 - ramp(1.0 - x, w)


def cracked(dp: float) -> float:
    """Pressure difference driving a valve that cracks at dp = 0 (closed for dp <= 0)."""
    return ramp(dp - DP_KINK, DP_KINK)


class Cylinder:
    """The HydraulicCylinder FMU's equations for the parameters ``params`` (FMU names;
    missing ones take the FMU's defaults). State y = (p_A, p_B, x_v, v_v)."""

    def __init__(self, params: dict[str, float] | None = None, defaults: bool = True) -> None:
        p = {**(fmu_defaults() if defaults else {}), **(params or {})}
        self.p = p
        self.a_A, self.a_B = areas(p)
        self.s_min, self.s_max = 0.0, p["stroke"]
        self.K_v = p["Q_nom"] / math.sqrt(p["dp_nom"])
        self.G_relief = p["Q_nom"] / (0.05 * p["p_relief"])
        self.G_makeup = p["Q_nom"] / p["dp_makeup"]
        self.dynamic_spool = p["omega_v"] > 0.0

    # pieces ---------------------------------------------------------------------------
    def beta_eff(self, V_body: float, V_hose: float, pr: float) -> float:
        p = self.p
        V = V_body + V_hose
        inv = 1 / p["beta"] + V_body / V / p["beta_cyl"] + V_hose / V / p["beta_hose"]
        return 1 / (inv * (1 + math.exp(-(pr - P_AIR) / DP_AIR)))

    def opening(self, x: float) -> float:
        """Signed metering-edge opening of spool position x after the overlap."""
        xo = self.p["x_overlap"]
        a = sat_top((abs(x) - xo) / (1 - xo), X_KINK)
        return a if x >= 0 else -a

    def orifice(self, xe: float, dp: float) -> float:
        return self.K_v * xe * dp / math.sqrt(math.sqrt(dp * dp + self.p["dp_lam"] ** 2))

    def port(self, pr: float) -> float:
        """Flow out of a chamber: external leakage, relief valve, anti-cavitation valve."""
        p = self.p
        return (p["C_ext"] * (pr - p["p_T"]) + self.G_relief * cracked(pr - p["p_relief"])
                - self.G_makeup * cracked(p["p_T"] - pr))  # fmt: skip

    def spool(self, y, u: float) -> float:
        return y[XV] if self.dynamic_spool else min(max(u, -1.0), 1.0)

    def volumes(self, s: float) -> tuple[float, float]:
        """Body volumes (without hoses) of chambers A and B at piston position s."""
        s = min(max(s, self.s_min), self.s_max)
        return (self.p["V_dead_A"] + self.a_A * (s - self.s_min),
                self.p["V_dead_B"] + self.a_B * (self.s_max - s))  # fmt: skip

    def flows(self, y, u: float) -> tuple[float, float]:
        """Valve flow into A and out of B (m3/s)."""
        p = self.p
        p_A, p_B = y[PA], y[PB]
        xe = self.opening(self.spool(y, u))
        if xe >= 0:  # P -> A, B -> T; the supply edge has a load-holding check valve
            return (self.orifice(xe, cracked(p["p_S"] - p_A)),
                    self.orifice(xe, p_B - p["p_T"]))  # fmt: skip
        return self.orifice(xe, p_A - p["p_T"]), self.orifice(xe, cracked(p["p_S"] - p_B))

    def friction(self, v: float) -> float:
        p = self.p
        r = v / p["v_S"]
        return ((p["F_C"] + (p["F_S"] - p["F_C"]) * math.exp(-r * r)) * math.tanh(v / p["v_eps"])
                + p["b_visc"] * v)  # fmt: skip

    def end_force(self, s: float, v: float) -> float:
        p = self.p
        F = p["k_stop"] * (max(self.s_min - s, 0.0) - max(s - self.s_max, 0.0))
        sc = p["s_cushion"]
        if sc > 0.0:
            w_lo = min(max((self.s_min + sc - s) / sc, 0.0), 1.0)
            w_hi = min(max((s - self.s_max + sc) / sc, 0.0), 1.0)
            F -= p["d_cushion"] * (w_lo * min(v, 0.0) + w_hi * max(v, 0.0))
        return F

    # the model --------------------------------------------------------------------------
    def initial_state(self, u: float = 0.0) -> list[float]:
        return [self.p["p_A0"], self.p["p_B0"], min(max(u, -1.0), 1.0), 0.0]

    def rhs(self, y, u: float, s: float, s_dot: float) -> list[float]:
        """dy/dt at valve command u, piston position s (m) and velocity s_dot (m/s)."""
        p = self.p
        p_A, p_B = y[PA], y[PB]
        VbA, VbB = self.volumes(s)
        Q_A, Q_B = self.flows(y, u)
        Q_int = p["C_int"] * (p_A - p_B)
        VA, VB = VbA + p["V_hose_A"], VbB + p["V_hose_B"]
        dp_A = self.beta_eff(VbA, p["V_hose_A"], p_A) / VA * (
            Q_A - self.a_A * s_dot - Q_int - self.port(p_A))
        dp_B = self.beta_eff(VbB, p["V_hose_B"], p_B) / VB * (
            -Q_B + self.a_B * s_dot + Q_int - self.port(p_B))
        if not self.dynamic_spool:
            return [dp_A, dp_B, 0.0, 0.0]
        w, z = p["omega_v"], p["zeta_v"]
        return [dp_A, dp_B, y[VV], w * w * (min(max(u, -1.0), 1.0) - y[XV]) - 2 * z * w * y[VV]]

    def force(self, y, s: float, s_dot: float) -> float:
        """Actuator force on the mechanics (N, pushing positive)."""
        return (y[PA] * self.a_A - y[PB] * self.a_B - self.friction(s_dot)
                + self.end_force(s, s_dot))  # fmt: skip

    def k_h(self, y, s: float) -> float:
        """Locked-cylinder hydraulic stiffness (N/m)."""
        p = self.p
        VbA, VbB = self.volumes(s)
        VA, VB = VbA + p["V_hose_A"], VbB + p["V_hose_B"]
        return (self.beta_eff(VbA, p["V_hose_A"], y[PA]) * self.a_A**2 / VA
                + self.beta_eff(VbB, p["V_hose_B"], y[PB]) * self.a_B**2 / VB)  # fmt: skip
