/* Valve-controlled hydraulic actuator: physics and the stiff integrator used inside doStep.
 *
 * The actuator is written in a generalized coordinate s: piston position in m for a cylinder,
 * slew angle in rad for a rack-and-pinion slew. a_A and a_B are the volumes displaced per unit
 * of s (m2 or m3/rad); forces are in N or N.m accordingly. Pressures are gauge pressures in Pa.
 */
#ifndef HYDCORE_H
#define HYDCORE_H

#include <stddef.h>

#define HYD_PI 3.14159265358979323846
#define HYD_SQRT2 1.41421356237309504880

enum { HYD_PA = 0, HYD_PB, HYD_XV, HYD_VV, HYD_NY }; /* state vector y */

typedef struct {
    double a_A, a_B;          /* displaced volume per unit s, chamber A / B (m2 or m3/rad) */
    double s_min, s_max;      /* end positions of the stroke (m or rad) */
    double V_dead_A, V_dead_B;/* dead volumes at the stroke ends inside the actuator (m3) */
    double V_hose_A, V_hose_B;/* hose and pipe volumes between valve and actuator (m3) */
    double beta, beta_hose, beta_cyl; /* bulk moduli of oil, hose, actuator body (Pa) */
    double p_S, p_T, p_relief;/* supply, tank and relief set pressure (Pa) */
    double K_v;               /* valve flow coefficient per metering edge (m3/(s sqrt(Pa))) */
    double dp_lam;            /* pressure drop of the laminar-turbulent transition (Pa) */
    double x_overlap;         /* spool overlap as a fraction of the full stroke (1) */
    double omega_v, zeta_v;   /* spool natural frequency (rad/s, <= 0: ideal x = u), damping */
    double C_int, C_ext;      /* internal / external leakage coefficients (m3/(s Pa)) */
    double G_relief;          /* relief valve conductance above the set pressure (m3/(s Pa)) */
    double G_makeup;          /* anti-cavitation check valve conductance below p_T (m3/(s Pa)) */
    double F_C, F_S, v_S, b_visc, v_eps; /* Coulomb, static, Stribeck speed, viscous, tanh width */
    double s_cushion, d_cushion, k_stop; /* cushion length, cushion damping, end-stop stiffness */
    double rtol;              /* relative tolerance of the internal integrator (1) */
} HydParams;

typedef struct { double u, s, s_dot; } HydInputs;

typedef struct { double F, p_A, p_B, Q_A, Q_B, P_hyd, k_h, x_v; } HydOutputs;

/* dy/dt of the chamber pressures and the spool. */
void hyd_rhs(const HydParams *p, const HydInputs *in, const double y[HYD_NY], double dy[HYD_NY]);

/* Port outputs for state y and inputs in. */
void hyd_outputs(const HydParams *p, const HydInputs *in, const double y[HYD_NY], HydOutputs *out);

/* Steady spool state for a command u (spool at rest at the clamped command). */
void hyd_spool_rest(double u, double y[HYD_NY]);

/* Integrate y over [0, H] with inputs in0 + rate * t (adaptive Rosenbrock 2(3), L-stable).
 * h_int carries the internal step size between calls. Returns 0 on success, otherwise writes
 * the reason into msg and leaves y unchanged. */
int hyd_integrate(const HydParams *p, const HydInputs *in0, const HydInputs *rate,
                  double y[HYD_NY], double H, double *h_int, char *msg, size_t nmsg);

#endif
