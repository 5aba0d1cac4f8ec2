/* Geometry of the double-acting differential cylinder (HydraulicCylinder). */
#include <math.h>
#include <stdio.h>

#include "engine.h"

int model_geometry(const double *v, HydParams *p, char *msg, size_t nmsg) {
    const double D = v[VR_D_piston], d = v[VR_D_rod];
    if (!(d < D)) {
        snprintf(msg, nmsg, "parameter D_rod = %g m must be below D_piston = %g m", d, D);
        return -1;
    }
    p->a_A = 0.25 * HYD_PI * D * D;           /* piston area (m2) */
    p->a_B = 0.25 * HYD_PI * (D * D - d * d); /* annulus area (m2) */
    p->s_min = 0.0;
    p->s_max = v[VR_stroke];
    return 0;
}
