/* Valve-controlled hydraulic actuator: equations and the integrator used inside doStep.
 *
 * Valve: closed-centre 4/3 proportional valve, 2nd-order spool x'' = w^2 (u - x) - 2 z w x',
 * overlap x_overlap, orifice law Q = K_v x_e sqrt(dp) regularised below dp_lam
 * (Q = K_v x_e dp / (dp^2 + dp_lam^2)^(1/4), as Modelica's regRoot).
 * Chambers: dp_A/dt = beta_A / V_A (Q_A - a_A s_dot - Q_int - Q_port,A),
 *           dp_B/dt = beta_B / V_B (-Q_B + a_B s_dot + Q_int - Q_port,B),
 * Q_int = C_int (p_A - p_B); Q_port = C_ext (p - p_T) + G_relief max(p - p_relief, 0)
 *   - G_makeup max(p_T - p, 0): external leakage, port relief and anti-cavitation valves;
 * with 1/beta = 1/beta_oil + (V_body/V)/beta_cyl + (V_hose/V)/beta_hose
 * (Rahikainen et al., Multibody Syst. Dyn. 50, 2020), reduced smoothly towards zero as the
 * pressure approaches vapour pressure, so that chambers cannot be pulled far below it.
 * Force: F = p_A a_A - p_B a_B - F_friction(s_dot) + F_end(s, s_dot).
 */
#include "hydcore.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define P_AIR (-0.9e5)  /* gauge pressure where the effective bulk modulus has halved (Pa) */
#define DP_AIR 1.0e4    /* width of that transition (Pa) */
#define MAX_SUBSTEPS 200000

typedef struct {
    double x_v, V_A, V_B, beta_A, beta_B;
    double Q_A, Q_B;         /* valve flow into A, valve flow out of B (m3/s) */
    double Q_loss_A, Q_loss_B; /* internal + external leakage + relief out of each chamber */
} Chambers;

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static double reg_sqrt(double dp, double dp_lam) { return dp / sqrt(sqrt(dp * dp + dp_lam * dp_lam)); }

static double beta_eff(const HydParams *p, double V_body, double V_hose, double pr) {
    const double V = V_body + V_hose;
    const double inv = 1.0 / p->beta + (V_body / V) / p->beta_cyl + (V_hose / V) / p->beta_hose;
    return 1.0 / (inv * (1.0 + exp(-(pr - P_AIR) / DP_AIR)));
}

/* Signed metering-edge opening (-1..1) of spool position x after the overlap. */
static double opening(const HydParams *p, double x) {
    const double a = (fabs(x) - p->x_overlap) / (1.0 - p->x_overlap);
    if (a <= 0.0) return 0.0;
    return x > 0.0 ? fmin(a, 1.0) : -fmin(a, 1.0);
}

/* Flow out of a chamber at pressure pr through external leakage, the port relief valve
 * (to tank above p_relief) and its anti-cavitation check valve (from tank below p_T). */
static double port_valves(const HydParams *p, double pr) {
    return p->C_ext * (pr - p->p_T) + p->G_relief * fmax(pr - p->p_relief, 0.0) -
           p->G_makeup * fmax(p->p_T - pr, 0.0);
}

static void chambers(const HydParams *p, const HydInputs *in, const double y[HYD_NY],
                     Chambers *c) {
    const double s = clamp(in->s, p->s_min, p->s_max);
    const double Vb_A = p->V_dead_A + p->a_A * (s - p->s_min);
    const double Vb_B = p->V_dead_B + p->a_B * (p->s_max - s);
    const double p_A = y[HYD_PA], p_B = y[HYD_PB];
    c->x_v = p->omega_v > 0.0 ? y[HYD_XV] : clamp(in->u, -1.0, 1.0);
    c->V_A = Vb_A + p->V_hose_A;
    c->V_B = Vb_B + p->V_hose_B;
    c->beta_A = beta_eff(p, Vb_A, p->V_hose_A, p_A);
    c->beta_B = beta_eff(p, Vb_B, p->V_hose_B, p_B);
    const double xe = opening(p, c->x_v);
    if (xe >= 0.0) { /* P -> A, B -> T */
        c->Q_A = p->K_v * xe * reg_sqrt(p->p_S - p_A, p->dp_lam);
        c->Q_B = p->K_v * xe * reg_sqrt(p_B - p->p_T, p->dp_lam);
    } else {         /* A -> T, P -> B */
        c->Q_A = p->K_v * xe * reg_sqrt(p_A - p->p_T, p->dp_lam);
        c->Q_B = p->K_v * xe * reg_sqrt(p->p_S - p_B, p->dp_lam);
    }
    const double Q_int = p->C_int * (p_A - p_B);
    c->Q_loss_A = Q_int + port_valves(p, p_A);
    c->Q_loss_B = -Q_int + port_valves(p, p_B);
}

void hyd_rhs(const HydParams *p, const HydInputs *in, const double y[HYD_NY], double dy[HYD_NY]) {
    Chambers c;
    chambers(p, in, y, &c);
    dy[HYD_PA] = c.beta_A / c.V_A * (c.Q_A - p->a_A * in->s_dot - c.Q_loss_A);
    dy[HYD_PB] = c.beta_B / c.V_B * (-c.Q_B + p->a_B * in->s_dot - c.Q_loss_B);
    if (p->omega_v > 0.0) {
        const double w = p->omega_v;
        dy[HYD_XV] = y[HYD_VV];
        dy[HYD_VV] = w * w * (clamp(in->u, -1.0, 1.0) - y[HYD_XV]) - 2.0 * p->zeta_v * w * y[HYD_VV];
    } else {
        dy[HYD_XV] = 0.0;
        dy[HYD_VV] = 0.0;
    }
}

/* Smooth Stribeck + viscous friction opposing s_dot. */
static double friction(const HydParams *p, double v) {
    const double r = v / p->v_S;
    return (p->F_C + (p->F_S - p->F_C) * exp(-r * r)) * tanh(v / p->v_eps) + p->b_visc * v;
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

void hyd_outputs(const HydParams *p, const HydInputs *in, const double y[HYD_NY], HydOutputs *o) {
    Chambers c;
    chambers(p, in, y, &c);
    o->p_A = y[HYD_PA];
    o->p_B = y[HYD_PB];
    o->Q_A = c.Q_A;
    o->Q_B = c.Q_B;
    o->x_v = c.x_v;
    o->F = o->p_A * p->a_A - o->p_B * p->a_B - friction(p, in->s_dot) + end_force(p, in->s, in->s_dot);
    o->P_hyd = o->p_A * c.Q_A - o->p_B * c.Q_B;
    o->k_h = c.beta_A * p->a_A * p->a_A / c.V_A + c.beta_B * p->a_B * p->a_B / c.V_B;
}

void hyd_spool_rest(double u, double y[HYD_NY]) {
    y[HYD_XV] = clamp(u, -1.0, 1.0);
    y[HYD_VV] = 0.0;
}

/* ---- integrator ---------------------------------------------------------------------- */

static void rhs_at(const HydParams *p, const HydInputs *in0, const HydInputs *rate, double t,
                   const double y[HYD_NY], double dy[HYD_NY]) {
    const HydInputs in = {in0->u + rate->u * t, in0->s + rate->s * t, in0->s_dot + rate->s_dot * t};
    hyd_rhs(p, &in, y, dy);
}

static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* LU decomposition with partial pivoting of the HYD_NY x HYD_NY matrix a (in place). */
static int lu_decompose(double a[HYD_NY][HYD_NY], int piv[HYD_NY]) {
    for (int k = 0; k < HYD_NY; k++) {
        int m = k;
        for (int i = k + 1; i < HYD_NY; i++)
            if (fabs(a[i][k]) > fabs(a[m][k])) m = i;
        if (a[m][k] == 0.0 || !isfinite(a[m][k])) return -1;
        piv[k] = m;
        if (m != k)
            for (int j = 0; j < HYD_NY; j++) {
                const double tmp = a[k][j];
                a[k][j] = a[m][j];
                a[m][j] = tmp;
            }
        for (int i = k + 1; i < HYD_NY; i++) {
            a[i][k] /= a[k][k];
            for (int j = k + 1; j < HYD_NY; j++) a[i][j] -= a[i][k] * a[k][j];
        }
    }
    return 0;
}

static void lu_solve(double a[HYD_NY][HYD_NY], const int piv[HYD_NY], double b[HYD_NY]) {
    for (int k = 0; k < HYD_NY; k++) {
        const double tmp = b[k];
        b[k] = b[piv[k]];
        b[piv[k]] = tmp;
        for (int i = k + 1; i < HYD_NY; i++) b[i] -= a[i][k] * b[k];
    }
    for (int k = HYD_NY - 1; k >= 0; k--) {
        for (int j = k + 1; j < HYD_NY; j++) b[k] -= a[k][j] * b[j];
        b[k] /= a[k][k];
    }
}

/* One Rosenbrock 2(3) step of size h from (t, y, f0) (Shampine & Reichelt, "The MATLAB ODE
 * suite", SIAM J. Sci. Comput. 18, 1997: the ode23s scheme; L-stable). Writes the new state
 * and its derivative and returns the scaled error norm (inf on failure). */
static double rosenbrock_step(const HydParams *p, const HydInputs *in0, const HydInputs *rate,
                              double t, double h, const double y[HYD_NY], const double f0[HYD_NY],
                              double y1[HYD_NY], double f1[HYD_NY]) {
    const double d = 1.0 / (2.0 + HYD_SQRT2), e32 = 6.0 + HYD_SQRT2;
    const double scale[HYD_NY] = {p->p_S, p->p_S, 1.0, fmax(p->omega_v, 1.0)};
    const double sq = sqrt(DBL_EPSILON);
    double W[HYD_NY][HYD_NY], T[HYD_NY], yp[HYD_NY], fp[HYD_NY];
    int piv[HYD_NY];

    for (int j = 0; j < HYD_NY; j++) { /* W = I - h d J, J by forward differences */
        memcpy(yp, y, sizeof yp);
        const double dj = sq * fmax(fabs(y[j]), scale[j]);
        yp[j] += dj;
        rhs_at(p, in0, rate, t, yp, fp);
        for (int i = 0; i < HYD_NY; i++) W[i][j] = (i == j) - h * d * (fp[i] - f0[i]) / dj;
    }
    const double dt = sq * fmax(t + h, 1e-3);
    rhs_at(p, in0, rate, t + dt, y, fp);
    for (int i = 0; i < HYD_NY; i++) T[i] = (fp[i] - f0[i]) / dt;
    if (lu_decompose(W, piv) != 0) return INFINITY;

    double k1[HYD_NY], k2[HYD_NY], k3[HYD_NY], fm[HYD_NY];
    for (int i = 0; i < HYD_NY; i++) k1[i] = f0[i] + h * d * T[i];
    lu_solve(W, piv, k1);
    for (int i = 0; i < HYD_NY; i++) yp[i] = y[i] + 0.5 * h * k1[i];
    rhs_at(p, in0, rate, t + 0.5 * h, yp, fm);
    for (int i = 0; i < HYD_NY; i++) k2[i] = fm[i] - k1[i];
    lu_solve(W, piv, k2);
    for (int i = 0; i < HYD_NY; i++) {
        k2[i] += k1[i];
        y1[i] = y[i] + h * k2[i];
    }
    rhs_at(p, in0, rate, t + h, y1, f1);
    for (int i = 0; i < HYD_NY; i++)
        k3[i] = f1[i] - e32 * (k2[i] - fm[i]) - 2.0 * (k1[i] - f0[i]) + h * d * T[i];
    lu_solve(W, piv, k3);

    double err = 0.0;
    for (int i = 0; i < HYD_NY; i++) {
        const double tol = p->rtol * (fmax(fabs(y[i]), fabs(y1[i])) + 1e-2 * scale[i]);
        err = fmax(err, fabs(h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])) / tol);
    }
    return (isfinite(err) && all_finite(y1, HYD_NY) && all_finite(f1, HYD_NY)) ? err : INFINITY;
}

int hyd_integrate(const HydParams *p, const HydInputs *in0, const HydInputs *rate,
                  double y[HYD_NY], double H, double *h_int, char *msg, size_t nmsg) {
    double t = 0.0, h = (*h_int > 0.0 && *h_int < H) ? *h_int : H;
    double yc[HYD_NY], f0[HYD_NY], y1[HYD_NY], f1[HYD_NY];
    const double h_min = 1e-13 * fmax(H, 1e-3);

    memcpy(yc, y, sizeof yc);
    rhs_at(p, in0, rate, 0.0, yc, f0);
    if (!all_finite(yc, HYD_NY) || !all_finite(f0, HYD_NY)) {
        snprintf(msg, nmsg, "non-finite state or derivative at the start of the step "
                 "(p_A = %g Pa, p_B = %g Pa, check the inputs u, s, s_dot)", yc[HYD_PA], yc[HYD_PB]);
        return -1;
    }
    for (int n = 0; t < H; n++) {
        if (n >= MAX_SUBSTEPS) {
            snprintf(msg, nmsg, "more than %d internal steps in one communication step "
                     "(t = %g s of %g s)", MAX_SUBSTEPS, t, H);
            return -1;
        }
        const int last = (t + h >= H * (1.0 - 1e-12));
        const double hh = last ? H - t : h;
        const double err = rosenbrock_step(p, in0, rate, t, hh, yc, f0, y1, f1);
        const double fac = isfinite(err) ? 0.8 * pow(fmax(err, 1e-10), -1.0 / 3.0) : 0.1;
        if (err <= 1.0) {
            const double h_new = hh * clamp(fac, 0.2, 5.0);
            h = (last && hh < h) ? fmax(h_new, h) : h_new; /* a clipped last step keeps h */
            t = last ? H : t + hh;
            memcpy(yc, y1, sizeof yc);
            memcpy(f0, f1, sizeof f0);
        } else {
            h = hh * clamp(fac, 0.1, 0.9);
            if (h < h_min) {
                snprintf(msg, nmsg, "internal step size fell below %g s at t = %g s of %g s "
                         "(p_A = %g Pa, p_B = %g Pa)", h_min, t, H, yc[HYD_PA], yc[HYD_PB]);
                return -1;
            }
        }
    }
    memcpy(y, yc, sizeof yc);
    *h_int = h;
    return 0;
}
