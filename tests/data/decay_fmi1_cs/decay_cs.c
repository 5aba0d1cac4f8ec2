/* Test FMU, FMI 1.0 co-simulation: x' = -k (x - u) from x0, stepped exactly over each
 * communication step with the input u held: x <- u + (x - u) exp(-k h). Chained (one's x
 * the next one's u) it makes a system whose result under a fixed-step Jacobi master is
 * known in closed form. Value references: 0 x, 1 u, 2 k, 3 x0. */
#include <math.h>
#include <stdlib.h>

#include "fmi1Functions.h"

#define ID(name) DecayCS_fmi##name
#define EXPORT __attribute__((visibility("default")))

typedef struct {
    double v[4], t;
} Slave;

EXPORT const char *ID(GetTypesPlatform)(void) { return "standard32"; }
EXPORT const char *ID(GetVersion)(void) { return "1.0"; }

EXPORT fmi1Component ID(InstantiateSlave)(fmi1String name, fmi1String guid, fmi1String location,
                                          fmi1String mime, fmi1Real timeout, fmi1Boolean visible,
                                          fmi1Boolean interactive, fmi1CallbackFunctions cb,
                                          fmi1Boolean logging) {
    (void)name; (void)guid; (void)location; (void)mime; (void)timeout; (void)visible;
    (void)interactive; (void)cb; (void)logging;
    Slave *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->v[2] = 1.0;
    s->v[3] = 1.0;
    return s;
}

EXPORT fmi1Status ID(InitializeSlave)(fmi1Component c, fmi1Real t0, fmi1Boolean stop_defined,
                                      fmi1Real stop) {
    Slave *s = c;
    (void)stop_defined; (void)stop;
    s->t = t0;
    s->v[0] = s->v[3];
    return fmi1OK;
}

EXPORT fmi1Status ID(DoStep)(fmi1Component c, fmi1Real t, fmi1Real h, fmi1Boolean new_step) {
    Slave *s = c;
    (void)new_step;
    if (fabs(t - s->t) > 1e-9 * (1.0 + fabs(t)) || !(h > 0.0)) return fmi1Error;
    s->v[0] = s->v[1] + (s->v[0] - s->v[1]) * exp(-s->v[2] * h);
    s->t = t + h;
    return fmi1OK;
}

EXPORT fmi1Status ID(GetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Real v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 3) return fmi1Error;
        v[i] = ((Slave *)c)->v[vr[i]];
    }
    return fmi1OK;
}

EXPORT fmi1Status ID(SetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Real v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 1 || vr[i] > 3) return fmi1Error;
        ((Slave *)c)->v[vr[i]] = v[i];
    }
    return fmi1OK;
}

#define NONE(fn, T)                                                                       \
    EXPORT fmi1Status ID(fn)(fmi1Component c, const fmi1ValueReference vr[], size_t n, T v[]) { \
        (void)c; (void)vr; (void)v;                                                       \
        return n ? fmi1Error : fmi1OK;                                                    \
    }
NONE(GetInteger, fmi1Integer)
NONE(GetBoolean, fmi1Boolean)
NONE(GetString, fmi1String)
NONE(SetInteger, const fmi1Integer)
NONE(SetBoolean, const fmi1Boolean)
NONE(SetString, const fmi1String)

EXPORT fmi1Status ID(SetDebugLogging)(fmi1Component c, fmi1Boolean on) { (void)c; (void)on; return fmi1OK; }
EXPORT fmi1Status ID(TerminateSlave)(fmi1Component c) { (void)c; return fmi1OK; }
EXPORT fmi1Status ID(ResetSlave)(fmi1Component c) { (void)c; return fmi1OK; }
EXPORT void ID(FreeSlaveInstance)(fmi1Component c) { free(c); }
EXPORT fmi1Status ID(CancelStep)(fmi1Component c) { (void)c; return fmi1Error; }

EXPORT fmi1Status ID(SetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                              size_t n, const fmi1Integer order[], const fmi1Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi1Error;
}

EXPORT fmi1Status ID(GetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                               size_t n, const fmi1Integer order[], fmi1Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi1Error;
}

#define STATUS(fn, T)                                                          \
    EXPORT fmi1Status ID(fn)(fmi1Component c, const fmi1StatusKind k, T *v) { \
        (void)c; (void)k; (void)v;                                             \
        return fmi1Discard;                                                    \
    }
STATUS(GetStatus, fmi1Status)
STATUS(GetRealStatus, fmi1Real)
STATUS(GetIntegerStatus, fmi1Integer)
STATUS(GetBooleanStatus, fmi1Boolean)
STATUS(GetStringStatus, fmi1String)
