/* Adaptive, L-stable Rosenbrock 2(3) integrator for small stiff systems (dense Jacobian from
 * the caller). Used inside doStep. */
#ifndef ROSENBROCK_H
#define ROSENBROCK_H

#include <stddef.h>

#define ROS_NMAX 48

/* dy/dt = f(t, y) for the context ctx. */
typedef void (*RosRhs)(const void *ctx, double t, const double *y, double *dy);
/* J = df/dy (row-major n x n); the method needs it accurate (not a W-method). */
typedef void (*RosJac)(const void *ctx, double t, const double *y, double *J);

/* Integrate the n states y over [0, H]. scale[i] is the typical magnitude of y[i] (absolute
 * tolerance rtol * 1e-2 * scale[i]). h_int carries the internal step size between calls.
 * Returns 0, or writes the reason into msg and leaves y unchanged. */
int ros_integrate(RosRhs f, RosJac jac, const void *ctx, int n, double *y, const double *scale,
                  double rtol, double H, double *h_int, char *msg, size_t nmsg);

#endif
