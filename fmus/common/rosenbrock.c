/* Rosenbrock 2(3) integrator: the ode23s scheme of Shampine & Reichelt, "The MATLAB ODE
 * suite", SIAM J. Sci. Comput. 18 (1997); L-stable, embedded error estimate, step control. */
#include "rosenbrock.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define SQRT2 1.41421356237309504880
#define MAX_SUBSTEPS 200000

static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* LU decomposition with partial pivoting of the n x n row-major matrix a (in place). */
static int lu_decompose(int n, double *a, int *piv) {
    for (int k = 0; k < n; k++) {
        int m = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > fabs(a[m * n + k])) m = i;
        if (a[m * n + k] == 0.0 || !isfinite(a[m * n + k])) return -1;
        piv[k] = m;
        if (m != k)
            for (int j = 0; j < n; j++) {
                const double tmp = a[k * n + j];
                a[k * n + j] = a[m * n + j];
                a[m * n + j] = tmp;
            }
        for (int i = k + 1; i < n; i++) {
            const double l = a[i * n + k] /= a[k * n + k];
            if (l != 0.0)
                for (int j = k + 1; j < n; j++) a[i * n + j] -= l * a[k * n + j];
        }
    }
    return 0;
}

static void lu_solve(int n, double *a, int *piv, double *b) { /* non-const: gcc -Wmaybe-uninitialized */
    for (int k = 0; k < n; k++) { /* b = P b: the row swaps, in order */
        const double tmp = b[k];
        b[k] = b[piv[k]];
        b[piv[k]] = tmp;
    }
    for (int k = 0; k < n; k++)
        for (int i = k + 1; i < n; i++) b[i] -= a[i * n + k] * b[k];
    for (int k = n - 1; k >= 0; k--) {
        for (int j = k + 1; j < n; j++) b[k] -= a[k * n + j] * b[j];
        b[k] /= a[k * n + k];
    }
}

/* One step of size h from (t, y, f0). Writes the new state and its derivative and returns the
 * scaled error norm (inf on failure). */
static double step(RosRhs f, RosJac jac, const void *ctx, int n, const double *scale,
                   double rtol, double t, double h, const double *y, const double *f0,
                   double *y1, double *f1) {
    const double d = 1.0 / (2.0 + SQRT2), e32 = 6.0 + SQRT2;
    const double sq = sqrt(DBL_EPSILON);
    double W[ROS_NMAX * ROS_NMAX], T[ROS_NMAX], yp[ROS_NMAX], fp[ROS_NMAX];
    double k1[ROS_NMAX], k2[ROS_NMAX], k3[ROS_NMAX], fm[ROS_NMAX];
    int piv[ROS_NMAX];

    jac(ctx, t, y, W); /* W = I - h d J */
    for (int i = 0; i < n * n; i++) W[i] *= -h * d;
    for (int i = 0; i < n; i++) W[i * n + i] += 1.0;
    const double dt = sq * fmax(t + h, 1e-3);
    f(ctx, t + dt, y, fp);
    for (int i = 0; i < n; i++) T[i] = (fp[i] - f0[i]) / dt;
    if (lu_decompose(n, W, piv) != 0) return INFINITY;

    for (int i = 0; i < n; i++) k1[i] = f0[i] + h * d * T[i];
    lu_solve(n, W, piv, k1);
    for (int i = 0; i < n; i++) yp[i] = y[i] + 0.5 * h * k1[i];
    f(ctx, t + 0.5 * h, yp, fm);
    for (int i = 0; i < n; i++) k2[i] = fm[i] - k1[i];
    lu_solve(n, W, piv, k2);
    for (int i = 0; i < n; i++) {
        k2[i] += k1[i];
        y1[i] = y[i] + h * k2[i];
    }
    f(ctx, t + h, y1, f1);
    for (int i = 0; i < n; i++)
        k3[i] = f1[i] - e32 * (k2[i] - fm[i]) - 2.0 * (k1[i] - f0[i]) + h * d * T[i];
    lu_solve(n, W, piv, k3);

    double err = 0.0;
    for (int i = 0; i < n; i++) {
        const double tol = rtol * (fmax(fabs(y[i]), fabs(y1[i])) + 1e-2 * scale[i]);
        err = fmax(err, fabs(h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])) / tol);
    }
    return (isfinite(err) && all_finite(y1, n) && all_finite(f1, n)) ? err : INFINITY;
}

int ros_integrate(RosRhs f, RosJac jac, const void *ctx, int n, double *y, const double *scale,
                  double rtol, double H, double *h_int, char *msg, size_t nmsg) {
    double t = 0.0, h = (*h_int > 0.0 && *h_int < H) ? *h_int : H;
    double yc[ROS_NMAX], f0[ROS_NMAX], y1[ROS_NMAX], f1[ROS_NMAX];
    const double h_min = 1e-13 * fmax(H, 1e-3);

    if (n > ROS_NMAX) {
        snprintf(msg, nmsg, "%d states exceed the integrator's limit of %d", n, ROS_NMAX);
        return -1;
    }
    memcpy(yc, y, n * sizeof *yc);
    f(ctx, 0.0, yc, f0);
    if (!all_finite(yc, n) || !all_finite(f0, n)) {
        snprintf(msg, nmsg, "non-finite state or derivative at the start of the step");
        return -1;
    }
    for (int k = 0; t < H; k++) {
        if (k >= MAX_SUBSTEPS) {
            snprintf(msg, nmsg, "more than %d internal steps in one communication step "
                     "(t = %g s of %g s)", MAX_SUBSTEPS, t, H);
            return -1;
        }
        const int last = (t + h >= H * (1.0 - 1e-12));
        const double hh = last ? H - t : h;
        const double err = step(f, jac, ctx, n, scale, rtol, t, hh, yc, f0, y1, f1);
        const double fac = isfinite(err) ? 0.8 * pow(fmax(err, 1e-10), -1.0 / 3.0) : 0.1;
        if (err <= 1.0) {
            const double h_new = hh * clamp(fac, 0.2, 5.0);
            h = (last && hh < h) ? fmax(h_new, h) : h_new; /* a clipped last step keeps h */
            t = last ? H : t + hh;
            memcpy(yc, y1, n * sizeof *yc);
            memcpy(f0, f1, n * sizeof *f0);
        } else {
            h = hh * clamp(fac, 0.1, 0.9);
            if (h < h_min) {
                snprintf(msg, nmsg, "internal step size fell below %g s at t = %g s of %g s",
                         h_min, t, H);
                return -1;
            }
        }
    }
    memcpy(y, yc, n * sizeof *yc);
    *h_int = h;
    return 0;
}
