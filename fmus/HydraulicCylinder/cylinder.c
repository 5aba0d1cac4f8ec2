/* Geometry of the double-acting differential cylinder (actuator kind HydraulicCylinder). */
#include <stdio.h>

#include "model_vars.h"

int cylinder_geometry(const double *v, const int *vr, HydParams *p, char *msg, size_t nmsg) {
    const double D = v[vr[A_D_piston]], d = v[vr[A_D_rod]];
    if (!(d < D)) {
        snprintf(msg, nmsg, "parameter %s = %g m must be below %s = %g m", VAR_NAME[vr[A_D_rod]],
                 d, VAR_NAME[vr[A_D_piston]], D);
        return -1;
    }
    p->a_A = 0.25 * HYD_PI * D * D;           /* piston area (m2) */
    p->a_B = 0.25 * HYD_PI * (D * D - d * d); /* annulus area (m2) */
    p->s_min = 0.0;
    p->s_max = v[vr[A_stroke]];
    return 0;
}
