/* Geometry of the rack-and-pinion slew (actuator kind HydraulicSlew): a rack of pitch radius
 * r_pinion moves r_pinion * theta, so each rack cylinder of bore D displaces
 * pi/4 D^2 r_pinion per rad. */
#include "model_vars.h"

int slew_geometry(const double *v, const int *vr, HydParams *p, char *msg, size_t nmsg) {
    (void)msg;
    (void)nmsg;
    const double D = v[vr[A_D_piston]];
    p->a_A = 0.25 * HYD_PI * D * D * v[vr[A_r_pinion]]; /* m3/rad */
    p->a_B = p->a_A;
    p->s_max = 0.5 * v[vr[A_theta_range]];
    p->s_min = -p->s_max;
    return 0;
}
