/* Valve-controlled hydraulic actuators on a common supply: equations.
 *
 * Valve: closed-centre 4/3 proportional valve, 2nd-order spool x'' = w^2 (u - x) - 2 z w x',
 * overlap x_overlap, orifice law Q = K_v x_e sqrt(dp) regularised below dp_lam
 * (Q = K_v x_e dp / (dp^2 + dp_lam^2)^(1/4), as Modelica's regRoot); the supply edge has a
 * load-holding check valve (no flow back into the supply line). Thresholds (check, relief and
 * make-up valves, full opening, pump regulator) are rounded over DP_KINK / X_KINK so that
 * the right-hand side has a continuous Jacobian.
 * Chambers: dp_A/dt = beta_A / V_A (Q_A - a_A s_dot - Q_int - Q_port,A),
 *           dp_B/dt = beta_B / V_B (-Q_B + a_B s_dot + Q_int - Q_port,B),
 * Q_int = C_int (p_A - p_B); Q_port = C_ext (p - p_T) + G_relief max(p - p_relief, 0)
 *   - G_makeup max(p_T - p, 0): external leakage, port relief and anti-cavitation valves;
 * 1/beta = 1/beta_oil + (V_body/V)/beta_cyl + (V_hose/V)/beta_hose (Rahikainen et al.,
 * Multibody Syst. Dyn. 50, 2020), halved by released air at P_AIR and zero at the oil's
 * cavitation pressure P_VAP (a C1 smoothstep over DP_VAP above it), where the chamber holds:
 * an expanding chamber the oil cannot follow cavitates instead of falling below vacuum, and
 * an integration step's overshoot below P_VAP returns to it in TAU_VAP.
 * Force: F = p_A a_A - p_B a_B - F_friction(s_dot) + F_end(s, s_dot). Interface outputs for
 * the mechanics' implicit solve: k_h = -dF/ds through the locked chambers, d_h = -dF/ds_dot
 * (friction slope, viscous friction, cushion damping).
 * Load-sensing pump (after Hopsan's Q-type LS pump): the regulator commands the displacement
 * fraction eps_cmd = sat(1/2 + (p_target - p_P)/dp_reg) (sat: clamp to 0..1) for the pressure
 * p_target = min(p_LS + dp_margin, p_S) (LS control and pressure cut-off at p_S); the
 * displacement follows it with the time constant tau_pump, d eps/dt = (eps_cmd - eps)/tau_pump;
 * the pump delivers Q = eps Q_pump and dp_P/dt = beta_pump / V_pump (Q - sum of the sections'
 * supply flows - Q_relief - Q_leak), Q_relief the pump line's relief valve above p_relief_P
 * (fully open, passing Q_pump, at 1.05 p_relief_P): it caps the pressure peaks of the
 * cut-off, whose displacement lags; Q_leak = (1 - eta_vol) Q_pump (p_P - p_T) / (p_S - p_T)
 * the pump's internal leakage to its case (volumetric efficiency eta_vol at full flow and
 * the cut-off): it lets the line pressure fall to a lower LS target with the displacement
 * at zero, and the regulator holds the pump at the small displacement that replaces it. p_LS is the LS line: each open section feeds it from its inlet-side
 * chamber through its LS passage and the shuttle valve chain (check valves: only while that
 * chamber is above p_LS; at most p_LS_relief, the LS relief valve), the passage's area
 * growing with the spool's opening up to X_LS, and the bleed drains it in tau_LS down to
 * what the shuttles pass: dp_LS/dt = sum_k w_k max(p_k - p_LS, 0) / LS_FILL -
 * max(p_LS - p_sh, 0) / tau_LS, w_k = min(|x_e,k| / X_LS, 1), p_sh = max_k (p_T + w_k (p_k -
 * p_T)). A fully open section holds the line at its load; a section held about closed (the
 * small corrections of a held joint) feeds it a little, on average, instead of switching its
 * whole load pressure onto the line at every crossing of closed. When the sections
 * ask for more than Q_pump, eps saturates at 1 and p_P falls below p_target.
 * Sections (comp): uncompensated (the inlet edge sees p_P - p_load: the light loads take the
 * flow first), pre-compensated (a compensator before the edge holds dp_comp across it: the
 * heaviest load stalls first when the pump saturates) or post-compensated, flow sharing
 * (LUDV: the compensator after the edge throttles from p_LS down to the section's load, every
 * edge sees p_P - p_LS and all flows scale by one factor). Compensators are ideal (no spool
 * dynamics). Sources: H. Murrenhoff, Grundlagen der Fluidtechnik (LS and LUDV systems);
 * Bosch Rexroth RE 64122 (M4 LS control blocks, flow sharing), Danfoss PVG 32 technical
 * information (pre-compensated sections); Hopsan component library (LS pump, Q-type).
 */
#include "hydcore.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "rosenbrock.h"

#define P_AIR (-0.9e5)  /* gauge pressure where the effective bulk modulus has halved (Pa) */
#define DP_AIR 1.0e4    /* width of that transition (Pa) */
#define P_VAP (-0.98e5) /* gauge pressure at which the oil cavitates (its vapour and released air,
                         * about 3 kPa absolute): the effective bulk modulus is zero there (Pa) */
#define DP_VAP 1.0e4    /* it falls to zero over this band above P_VAP (Pa) */
#define TAU_VAP 1.0e-3  /* below P_VAP (an integration step's overshoot) the pressure returns to
                         * it with this time constant (s) */
#define X_LS 5.0e-2     /* opening at which a section's LS passage is fully open (1) [E]: below it
                        * its area, and the LS line's fill from it, grow with the opening */
#define DP_KINK 1.0e4   /* cracking pressure / rounding width of valve thresholds (Pa) */
#define X_KINK 1.0e-3   /* opening width over which overlap and full opening are rounded (1) */
#define LS_FILL 2.0e-3  /* time constant of the LS line filling through the shuttles (s) [E] */

typedef struct {
    double x_v, V_A, V_B, beta_A, beta_B;
    double Q_A, Q_B;           /* valve flow into A, valve flow out of B (m3/s) */
    double Q_loss_A, Q_loss_B; /* internal + external leakage + port valves out of each chamber */
    double Q_P, p_LS;          /* flow drawn from the supply line, load-sensing pressure */
} Chambers;

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* max(x, 0) rounded quadratically over |x| < w (C1, exact outside): valves that open at a
 * threshold (relief, check, make-up, saturation) get a continuous Jacobian, which the
 * Rosenbrock method needs for its error estimate. */
static double ramp(double x, double w) {
    if (x >= w) return x;
    if (x <= -w) return 0.0;
    return (x + w) * (x + w) / (4.0 * w);
}

/* clamp(x, 0, 1) rounded the same way at both ends. */
static double sat01(double x, double w) { return ramp(x, w) - ramp(x - 1.0, w); }

/* clamp(x, 0, 1), exactly 0 for x <= 0 and rounded below 1. */
static double sat_top(double x, double w) { return x <= 0.0 ? 0.0 : 1.0 - ramp(1.0 - x, w); }

/* Pressure difference driving a valve that cracks at dp = 0 (closed exactly for dp <= 0,
 * dp - DP_KINK above 2 DP_KINK: a cracking pressure of DP_KINK). */
static double cracked(double dp) { return ramp(dp - DP_KINK, DP_KINK); }

static double reg_sqrt(double dp, double dp_lam) { return dp / sqrt(sqrt(dp * dp + dp_lam * dp_lam)); }

/* 1 above P_VAP + DP_VAP, 0 at and below P_VAP, a C1 smoothstep between: a chamber that
 * expands faster than oil reaches it cavitates at P_VAP instead of falling below vacuum. */
static double vapour(double pr) {
    const double z = (pr - P_VAP) / DP_VAP;
    if (z >= 1.0) return 1.0;
    if (z <= 0.0) return 0.0;
    return z * z * (3.0 - 2.0 * z);
}

static double beta_eff(const HydParams *p, double V_body, double V_hose, double pr) {
    const double V = V_body + V_hose;
    const double inv = 1.0 / p->beta + (V_body / V) / p->beta_cyl + (V_hose / V) / p->beta_hose;
    return vapour(pr) / (inv * (1.0 + exp(-(pr - P_AIR) / DP_AIR)));
}

/* Pressure rate (Pa/s) back up to P_VAP from below it, rounded over DP_KINK / 10 above. */
static double vapour_return(double pr) { return ramp(P_VAP - pr, 0.1 * DP_KINK) / TAU_VAP; }

/* Signed metering-edge opening (-1..1) of spool position x after the overlap. */
static double opening(const HydParams *p, double x) {
    const double a = sat_top((fabs(x) - p->x_overlap) / (1.0 - p->x_overlap), X_KINK);
    return x >= 0.0 ? a : -a;
}

/* Flow out of a chamber at pressure pr through external leakage, the port relief valve
 * (to tank above p_relief) and its anti-cavitation check valve (from tank below p_T). */
static double port_valves(const HydParams *p, double pr) {
    return p->C_ext * (pr - p->p_T) + p->G_relief * cracked(pr - p->p_relief) -
           p->G_makeup * cracked(p->p_T - pr);
}

/* min(a, b), rounded over DP_KINK where they meet. */
static double smin(double a, double b) { return a - ramp(a - b, DP_KINK); }

/* max(a, b), exact where a >= b, rounded over DP_KINK above it (b - DP_KINK / 2 for b >
 * a + DP_KINK): the LS line a is the highest load, so the section that sets it sees
 * exactly p_P - p_LS across its edge. */
static double max_over(double a, double b) {
    const double x = b - a;
    if (x <= 0.0) return a;
    return a + (x < DP_KINK ? x * x / (2.0 * DP_KINK) : x - 0.5 * DP_KINK);
}

/* What a section's inlet edge sees: the supply (pump line) pressure, the LS line pressure
 * and how the section is compensated. */
typedef struct {
    double p_P, p_LS;
    int comp;
    double dp_comp;
} Inlet;

/* Spool position of an actuator: its state, or the command for an ideal spool. */
static double spool(const HydParams *p, const HydInputs *in, const double y[HYD_NY]) {
    return p->omega_v > 0.0 ? y[HYD_XV] : clamp(in->u, -1.0, 1.0);
}

/* Pressure a section's LS port passes to the shuttle network: its inlet-side chamber once
 * the spool is open by X_LS, blending towards tank as it closes (what the LS line drains
 * towards). */
static double section_load(const HydParams *p, const HydInputs *in, const double y[HYD_NY]) {
    const double xe = opening(p, spool(p, in, y));
    const double w_LS = sat_top(fabs(xe) / X_LS, X_KINK);
    return p->p_T + w_LS * ((xe >= 0.0 ? y[HYD_PA] : y[HYD_PB]) - p->p_T);
}

/* What one section feeds the LS line (d p_LS / dt, Pa/s): its LS passage (opening with the
 * spool, fully open at X_LS) passes its inlet-side chamber through the shuttle chain's check
 * valves while that chamber is above p_LS (up to the LS relief): the line fills within
 * LS_FILL through a fully open passage and within LS_FILL X_LS / |x_e| through a spool
 * just cracked open. */
static double section_ls_fill(const HydSystem *sys, const HydParams *p, const HydInputs *in,
                              const double y[HYD_NY], double p_LS) {
    const double xe = opening(p, spool(p, in, y));
    const double w = sat_top(fabs(xe) / X_LS, X_KINK);
    const double p_load = smin(xe >= 0.0 ? y[HYD_PA] : y[HYD_PB], sys->p_LS_relief);
    return w * ramp(p_load - p_LS, DP_KINK) / LS_FILL;
}

/* Pressure drop across the inlet metering edge towards a chamber at p_load. Uncompensated:
 * p_P - p_load. Pre-compensated: the compensator upstream of the edge holds dp_comp while
 * p_P - p_load allows it. Post-compensated (LUDV): the compensator downstream of the edge
 * throttles from the LS line pressure (the highest load) down to its own load, so every
 * edge sees p_P - p_LS and, when the pump saturates, every section's flow drops by the same
 * factor; a load above the LS line (an LS relief at work) is reached through the load-holding
 * check valve only. */
static double inlet_drop(const Inlet *v, double p_load) {
    switch (v->comp) {
    case HYD_COMP_PRE: return smin(v->dp_comp, v->p_P - p_load);
    case HYD_COMP_POST: return v->p_P - max_over(v->p_LS, p_load);
    default: return v->p_P - p_load;
    }
}

static void chambers(const HydParams *p, const HydInputs *in, const double y[HYD_NY],
                     const Inlet *v, Chambers *c) {
    const double s = clamp(in->s, p->s_min, p->s_max);
    const double Vb_A = p->V_dead_A + p->a_A * (s - p->s_min);
    const double Vb_B = p->V_dead_B + p->a_B * (p->s_max - s);
    const double p_A = y[HYD_PA], p_B = y[HYD_PB];
    c->x_v = spool(p, in, y);
    c->V_A = Vb_A + p->V_hose_A;
    c->V_B = Vb_B + p->V_hose_B;
    c->beta_A = beta_eff(p, Vb_A, p->V_hose_A, p_A);
    c->beta_B = beta_eff(p, Vb_B, p->V_hose_B, p_B);
    const double xe = opening(p, c->x_v);
    if (xe >= 0.0) { /* P -> A, B -> T */
        c->Q_A = p->K_v * xe * reg_sqrt(cracked(inlet_drop(v, p_A)), p->dp_lam);
        c->Q_B = p->K_v * xe * reg_sqrt(p_B - p->p_T, p->dp_lam);
        c->Q_P = c->Q_A;
    } else {         /* A -> T, P -> B */
        c->Q_A = p->K_v * xe * reg_sqrt(p_A - p->p_T, p->dp_lam);
        c->Q_B = p->K_v * xe * reg_sqrt(cracked(inlet_drop(v, p_B)), p->dp_lam);
        c->Q_P = -c->Q_B;
    }
    c->p_LS = section_load(p, in, y);
    const double Q_int = p->C_int * (p_A - p_B);
    c->Q_loss_A = Q_int + port_valves(p, p_A);
    c->Q_loss_B = -Q_int + port_valves(p, p_B);
}

static void actuator_rhs(const HydParams *p, const HydInputs *in, const double y[HYD_NY],
                         const Inlet *v, double dy[HYD_NY], Chambers *c) {
    chambers(p, in, y, v, c);
    dy[HYD_PA] = c->beta_A / c->V_A * (c->Q_A - p->a_A * in->s_dot - c->Q_loss_A) +
                 vapour_return(y[HYD_PA]);
    dy[HYD_PB] = c->beta_B / c->V_B * (-c->Q_B + p->a_B * in->s_dot - c->Q_loss_B) +
                 vapour_return(y[HYD_PB]);
    if (p->omega_v > 0.0) {
        const double w = p->omega_v;
        dy[HYD_XV] = y[HYD_VV];
        dy[HYD_VV] = w * w * (clamp(in->u, -1.0, 1.0) - y[HYD_XV]) - 2.0 * p->zeta_v * w * y[HYD_VV];
    } else {
        dy[HYD_XV] = 0.0;
        dy[HYD_VV] = 0.0;
    }
}

int hyd_ny(const HydSystem *sys) { return HYD_NY * sys->n_act + (sys->pump ? 3 : 0); }

/* Index of the pump line pressure; the displacement and the LS line pressure follow it. */
static int pump_index(const HydSystem *sys) { return HYD_NY * sys->n_act; }

static double supply_pressure(const HydSystem *sys, const double *y) {
    return sys->pump ? y[pump_index(sys)] : sys->p_S;
}

/* What the shuttle chain passes to the LS line: the highest section load (rounded), limited
 * by the LS relief valve on the pump. */
static double ls_line(const HydSystem *sys, const double load[]) {
    double p = sys->p_T;
    for (int k = 0; k < sys->n_act; k++) p += ramp(load[k] - p, DP_KINK);
    return sys->pump ? smin(p, sys->p_LS_relief) : p;
}

/* The pump regulator's displacement command (0..1): LS control towards p_LS + dp_margin,
 * pressure cut-off at p_S, proportional over dp_reg. */
static double pump_command(const HydSystem *sys, double p_P, double p_LS) {
    const double target = smin(p_LS + sys->dp_margin, sys->p_S);
    return sat01(0.5 + (target - p_P) / sys->dp_reg, 0.02);
}

/* Flow through the pump line's relief valve to tank at pump pressure p_P. */
static double pump_relief(const HydSystem *sys, double p_P) {
    return sys->G_relief_P * cracked(p_P - sys->p_relief_P);
}

/* The pump's internal leakage from its line to its case at pump pressure p_P. */
static double pump_leak(const HydSystem *sys, double p_P) { return sys->G_leak_P * (p_P - sys->p_T); }

/* Delivered flow at displacement fraction eps: never above displacement x speed. */
static double pump_flow(const HydSystem *sys, double eps) {
    return sys->Q_pump * clamp(eps, 0.0, 1.0);
}

void hyd_initial_state(const HydSystem *sys, const HydInputs in[], double *y) {
    for (int k = 0; k < sys->n_act; k++) {
        double *yk = y + HYD_NY * k;
        yk[HYD_PA] = sys->act[k].p_A0;
        yk[HYD_PB] = sys->act[k].p_B0;
        yk[HYD_XV] = clamp(in[k].u, -1.0, 1.0);
        yk[HYD_VV] = 0.0;
    }
    if (sys->pump) {
        const int P = pump_index(sys);
        y[P] = sys->p_T + sys->dp_margin + 0.5 * sys->dp_reg;
        y[P + 1] = pump_command(sys, y[P], sys->p_T);
        y[P + 2] = sys->p_T;
    }
}

/* One actuator's derivatives, what it takes from the supply, what its LS port sees and (on
 * the pump) how fast it fills the LS line. */
typedef struct {
    double dy[HYD_NY];
    double Q_P, p_LS, fill_LS;
} Section;

static void section(const HydSystem *sys, int k, const HydInputs *in, const double *yk,
                    const Inlet *v, Section *r) {
    Chambers c;
    actuator_rhs(&sys->act[k], in, yk, v, r->dy, &c);
    r->Q_P = c.Q_P;
    r->p_LS = c.p_LS;
    r->fill_LS = sys->pump ? section_ls_fill(sys, &sys->act[k], in, yk, v->p_LS) : 0.0;
}

/* The LS line pressure the compensators and the pump see: its state on the pump, else
 * what the shuttles pass (p_sh). */
static double ls_pressure(const HydSystem *sys, const double *y, double p_sh) {
    return sys->pump ? y[pump_index(sys) + 2] : p_sh;
}

/* Every section at state y: their derivatives, what the shuttle chain passes (p_sh), the
 * total flow they draw from the supply line and their fill rate of the LS line (Pa/s). */
static void sections(const HydSystem *sys, const HydInputs in[], const double *y, Section r[],
                     double *p_sh, double *Q_P, double *fill_LS) {
    double load[HYD_MAX_ACT];
    for (int k = 0; k < sys->n_act; k++) load[k] = section_load(&sys->act[k], &in[k], y + HYD_NY * k);
    *p_sh = ls_line(sys, load);
    const Inlet v = {supply_pressure(sys, y), ls_pressure(sys, y, *p_sh), sys->comp,
                     sys->dp_comp};
    *Q_P = 0.0;
    *fill_LS = 0.0;
    for (int k = 0; k < sys->n_act; k++) {
        section(sys, k, &in[k], y + HYD_NY * k, &v, &r[k]);
        *Q_P += r[k].Q_P;
        *fill_LS += r[k].fill_LS;
    }
}

/* d/dt of the pump line pressure, the displacement fraction and the LS line pressure
 * (filled by the sections at fill_LS, Pa/s, draining through the bleed in tau_LS down to
 * what the shuttles pass, p_sh). */
static void pump_rhs(const HydSystem *sys, const double *y, double p_sh, double fill_LS,
                     double Q_P, double dy[3]) {
    const int P = pump_index(sys);
    const double p_P = y[P], eps = y[P + 1], p_LS = y[P + 2];
    dy[0] = sys->beta_pump / sys->V_pump *
            (pump_flow(sys, eps) - Q_P - pump_relief(sys, p_P) - pump_leak(sys, p_P));
    dy[1] = (pump_command(sys, p_P, p_LS) - eps) / sys->tau_pump;
    dy[2] = fill_LS - ramp(p_LS - p_sh, DP_KINK) / sys->tau_LS;
}

void hyd_rhs(const HydSystem *sys, const HydInputs in[], const double *y, double *dy) {
    Section r[HYD_MAX_ACT];
    double p_sh, Q_P, fill_LS;
    sections(sys, in, y, r, &p_sh, &Q_P, &fill_LS);
    for (int k = 0; k < sys->n_act; k++) memcpy(dy + HYD_NY * k, r[k].dy, sizeof r[k].dy);
    if (sys->pump) pump_rhs(sys, y, p_sh, fill_LS, Q_P, dy + pump_index(sys));
}

/* Smooth Stribeck + viscous friction opposing s_dot. */
static double friction(const HydParams *p, double v) {
    const double r = v / p->v_S;
    return (p->F_C + (p->F_S - p->F_C) * exp(-r * r)) * tanh(v / p->v_eps) + p->b_visc * v;
}

/* d(friction)/d(s_dot), clipped at zero (the Stribeck drop is not damping the mechanics can
 * integrate implicitly). */
static double friction_slope(const HydParams *p, double v) {
    const double r = v / p->v_S, e = exp(-r * r), th = tanh(v / p->v_eps);
    const double level = p->F_C + (p->F_S - p->F_C) * e;
    const double slope = level * (1.0 - th * th) / p->v_eps
                         - (p->F_S - p->F_C) * e * 2.0 * r / p->v_S * th + p->b_visc;
    return fmax(slope, 0.0);
}

/* Cushion damping acting at (s, v): on the side the actuator is moving into. */
static double cushion_damping(const HydParams *p, double s, double v) {
    if (p->s_cushion <= 0.0) return 0.0;
    const double w_lo = clamp((p->s_min + p->s_cushion - s) / p->s_cushion, 0.0, 1.0);
    const double w_hi = clamp((s - p->s_max + p->s_cushion) / p->s_cushion, 0.0, 1.0);
    return p->d_cushion * (v < 0.0 ? w_lo : v > 0.0 ? w_hi : fmax(w_lo, w_hi));
}

/* End cushions (damping growing linearly over the last s_cushion, only against motion into
 * the end) and stiff end stops beyond the stroke ends. */
static double end_force(const HydParams *p, double s, double v) {
    double F = p->k_stop * (fmax(p->s_min - s, 0.0) - fmax(s - p->s_max, 0.0));
    if (p->s_cushion > 0.0) {
        const double w_lo = clamp((p->s_min + p->s_cushion - s) / p->s_cushion, 0.0, 1.0);
        const double w_hi = clamp((s - p->s_max + p->s_cushion) / p->s_cushion, 0.0, 1.0);
        F -= p->d_cushion * (w_lo * fmin(v, 0.0) + w_hi * fmax(v, 0.0));
    }
    return F;
}

void hyd_outputs(const HydSystem *sys, const HydInputs in[], const double *y, HydOutputs out[],
                 HydSupply *supply) {
    Section r[HYD_MAX_ACT];
    double Q_P, p_sh, fill_LS;
    sections(sys, in, y, r, &p_sh, &Q_P, &fill_LS);
    const double p_LS = ls_pressure(sys, y, p_sh);
    const Inlet v = {supply_pressure(sys, y), p_LS, sys->comp, sys->dp_comp};
    for (int k = 0; k < sys->n_act; k++) {
        const HydParams *p = &sys->act[k];
        const double *yk = y + HYD_NY * k;
        HydOutputs *o = &out[k];
        Chambers c;
        chambers(p, &in[k], yk, &v, &c);
        o->p_A = yk[HYD_PA];
        o->p_B = yk[HYD_PB];
        o->Q_A = c.Q_A;
        o->Q_B = c.Q_B;
        o->x_v = c.x_v;
        o->F = o->p_A * p->a_A - o->p_B * p->a_B - friction(p, in[k].s_dot) +
               end_force(p, in[k].s, in[k].s_dot);
        o->P_hyd = o->p_A * c.Q_A - o->p_B * c.Q_B;
        o->k_h = c.beta_A * p->a_A * p->a_A / c.V_A + c.beta_B * p->a_B * p->a_B / c.V_B;
        o->d_h = friction_slope(p, in[k].s_dot) + cushion_damping(p, in[k].s, in[k].s_dot);
    }
    supply->p_P = v.p_P;
    supply->p_LS = p_LS;
    supply->eps = sys->pump ? y[pump_index(sys) + 1] : 0.0;
    supply->Q_P = sys->pump ? pump_flow(sys, supply->eps) : Q_P;
    supply->P_shaft = sys->pump ? v.p_P * supply->Q_P / sys->eta_hm : 0.0;
    supply->Q_relief = sys->pump ? pump_relief(sys, v.p_P) : 0.0;
    supply->Q_leak = sys->pump ? pump_leak(sys, v.p_P) : 0.0;
}

/* ---- integration over a communication step ------------------------------------------- */

typedef struct {
    const HydSystem *sys;
    const HydInputs *in0, *rate;
    double scale[ROS_NMAX];
} StepContext;

static void inputs_at(const StepContext *c, double t, HydInputs in[]) {
    for (int k = 0; k < c->sys->n_act; k++) {
        in[k].u = c->in0[k].u + c->rate[k].u * t;
        in[k].s = c->in0[k].s + c->rate[k].s * t;
        in[k].s_dot = c->in0[k].s_dot + c->rate[k].s_dot * t;
    }
}

static void rhs_at(const void *ctx, double t, const double *y, double *dy) {
    HydInputs in[HYD_MAX_ACT];
    inputs_at(ctx, t, in);
    hyd_rhs(((const StepContext *)ctx)->sys, in, y, dy);
}

/* dfdy by forward differences that use the structure: a section's states act on its own
 * derivatives and on the pump's (through its flow and its fill of the LS line) only, so each
 * of their columns costs one section; the pump line and LS line pressures act on every
 * section. */
static void jacobian_at(const void *ctx, double t, const double *y, double *J) {
    const StepContext *c = ctx;
    const HydSystem *sys = c->sys;
    const int n = hyd_ny(sys), P = pump_index(sys);
    const double sq = sqrt(DBL_EPSILON);
    HydInputs in[HYD_MAX_ACT];
    Section base[HYD_MAX_ACT], pert[HYD_MAX_ACT];
    double load[HYD_MAX_ACT], yp[ROS_NMAX], fP[3] = {0.0, 0.0, 0.0}, gP[3], p_sh, Q_P, fill_LS;
    inputs_at(c, t, in);
    sections(sys, in, y, base, &p_sh, &Q_P, &fill_LS);
    if (sys->pump) pump_rhs(sys, y, p_sh, fill_LS, Q_P, fP);
    for (int k = 0; k < sys->n_act; k++) load[k] = base[k].p_LS;
    memset(J, 0, (size_t)n * n * sizeof *J);
    memcpy(yp, y, (size_t)n * sizeof *y);
    for (int col = 0; col < n; col++) {
        const double dj = sq * fmax(fabs(y[col]), c->scale[col]);
        double p_sh2 = p_sh, Q_P2 = Q_P, fill2 = fill_LS;
        yp[col] = y[col] + dj;
        memcpy(pert, base, sizeof(Section) * sys->n_act);
        if (col < P) { /* a section's state */
            const int k = col / HYD_NY;
            const double keep = load[k];
            const Inlet v = {supply_pressure(sys, y), ls_pressure(sys, y, p_sh), sys->comp,
                             sys->dp_comp};
            load[k] = section_load(&sys->act[k], &in[k], yp + HYD_NY * k);
            p_sh2 = ls_line(sys, load);
            load[k] = keep;
            section(sys, k, &in[k], yp + HYD_NY * k, &v, &pert[k]);
            Q_P2 += pert[k].Q_P - base[k].Q_P;
            fill2 += pert[k].fill_LS - base[k].fill_LS;
        } else if (col != P + 1) { /* the pump line or LS line pressure */
            sections(sys, in, yp, pert, &p_sh2, &Q_P2, &fill2);
        }
        for (int m = 0; m < sys->n_act; m++)
            for (int i = 0; i < HYD_NY; i++)
                J[(HYD_NY * m + i) * n + col] = (pert[m].dy[i] - base[m].dy[i]) / dj;
        if (sys->pump) {
            pump_rhs(sys, yp, p_sh2, fill2, Q_P2, gP);
            for (int i = 0; i < 3; i++) J[(P + i) * n + col] = (gP[i] - fP[i]) / dj;
        }
        yp[col] = y[col];
    }
}

int hyd_integrate(const HydSystem *sys, const HydInputs in0[], const HydInputs rate[], double *y,
                  double H, double *h_int, char *msg, size_t nmsg) {
    StepContext ctx = {sys, in0, rate, {0}};
    const int n = hyd_ny(sys);
    for (int k = 0; k < sys->n_act; k++) {
        ctx.scale[HYD_NY * k + HYD_PA] = sys->p_S;
        ctx.scale[HYD_NY * k + HYD_PB] = sys->p_S;
        ctx.scale[HYD_NY * k + HYD_XV] = 1.0;
        ctx.scale[HYD_NY * k + HYD_VV] = fmax(sys->act[k].omega_v, 1.0);
    }
    if (sys->pump) {
        ctx.scale[n - 3] = sys->p_S;
        ctx.scale[n - 2] = 1.0;
        ctx.scale[n - 1] = sys->p_S;
    }
    return ros_integrate(rhs_at, jacobian_at, &ctx, n, y, ctx.scale, sys->rtol, H, h_int, msg,
                         nmsg);
}
