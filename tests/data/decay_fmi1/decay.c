/* Test FMU, FMI 1.0 Model Exchange: x' = -k x from x0 (an exact solution to check CVODE),
 * "crossings" counts the state events where x falls through x_th (event indicator x - x_th),
 * "ticks" counts the time events every 0.25 s. Value references: 0 x, 1 der(x), 2 k, 3 x0,
 * 4 x_th, 5 crossings, 6 ticks. */
#include <math.h>
#include <stdlib.h>

#include "fmi1Functions.h"

#define ID(name) Decay_fmi##name
#define EXPORT __attribute__((visibility("default")))
#define TICK 0.25

typedef struct {
    double v[7], t, next_tick;
    int above; /* x above x_th at the last event */
    fmi1CallbackFunctions cb;
} Model;

EXPORT const char *ID(GetModelTypesPlatform)(void) { return "standard32"; }
EXPORT const char *ID(GetVersion)(void) { return "1.0"; }

EXPORT fmi1Component ID(InstantiateModel)(fmi1String name, fmi1String guid,
                                          fmi1CallbackFunctions cb, fmi1Boolean logging) {
    (void)name; (void)guid; (void)logging;
    Model *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = cb;
    m->v[2] = 1.0; m->v[3] = 1.0; m->v[4] = 0.5;
    return m;
}

EXPORT void ID(FreeModelInstance)(fmi1Component c) { free(c); }
EXPORT fmi1Status ID(SetDebugLogging)(fmi1Component c, fmi1Boolean on) { (void)c; (void)on; return fmi1OK; }
EXPORT fmi1Status ID(SetTime)(fmi1Component c, fmi1Real t) { ((Model *)c)->t = t; return fmi1OK; }

EXPORT fmi1Status ID(SetContinuousStates)(fmi1Component c, const fmi1Real x[], size_t nx) {
    if (nx != 1) return fmi1Error;
    ((Model *)c)->v[0] = x[0];
    return fmi1OK;
}

EXPORT fmi1Status ID(GetContinuousStates)(fmi1Component c, fmi1Real x[], size_t nx) {
    if (nx != 1) return fmi1Error;
    x[0] = ((Model *)c)->v[0];
    return fmi1OK;
}

EXPORT fmi1Status ID(GetNominalContinuousStates)(fmi1Component c, fmi1Real x[], size_t nx) {
    (void)c;
    if (nx != 1) return fmi1Error;
    x[0] = 1.0;
    return fmi1OK;
}

EXPORT fmi1Status ID(GetStateValueReferences)(fmi1Component c, fmi1ValueReference vr[], size_t nx) {
    (void)c;
    if (nx != 1) return fmi1Error;
    vr[0] = 0;
    return fmi1OK;
}

EXPORT fmi1Status ID(CompletedIntegratorStep)(fmi1Component c, fmi1Boolean *call) {
    (void)c;
    *call = fmi1False;
    return fmi1OK;
}

EXPORT fmi1Status ID(GetDerivatives)(fmi1Component c, fmi1Real dx[], size_t nx) {
    Model *m = c;
    if (nx != 1) return fmi1Error;
    dx[0] = -m->v[2] * m->v[0];
    return fmi1OK;
}

EXPORT fmi1Status ID(GetEventIndicators)(fmi1Component c, fmi1Real z[], size_t nz) {
    Model *m = c;
    if (nz != 1) return fmi1Error;
    z[0] = m->v[0] - m->v[4];
    return fmi1OK;
}

static void events(Model *m, fmi1EventInfo *info) {
    const int above = m->v[0] > m->v[4];
    if (m->above && !above) m->v[5] += 1.0;
    m->above = above;
    while (m->t >= m->next_tick - 1e-12) {
        m->v[6] += 1.0;
        m->next_tick += TICK;
    }
    info->iterationConverged = fmi1True;
    info->stateValueReferencesChanged = fmi1False;
    info->stateValuesChanged = fmi1False;
    info->terminateSimulation = fmi1False;
    info->upcomingTimeEvent = fmi1True;
    info->nextEventTime = m->next_tick;
}

EXPORT fmi1Status ID(Initialize)(fmi1Component c, fmi1Boolean tol_on, fmi1Real tol,
                                 fmi1EventInfo *info) {
    Model *m = c;
    (void)tol_on; (void)tol;
    m->v[0] = m->v[3];
    m->above = m->v[0] > m->v[4];
    m->next_tick = m->t + TICK;
    events(m, info);
    return fmi1OK;
}

EXPORT fmi1Status ID(EventUpdate)(fmi1Component c, fmi1Boolean intermediate, fmi1EventInfo *info) {
    (void)intermediate;
    events(c, info);
    return fmi1OK;
}

EXPORT fmi1Status ID(GetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Real v[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 6) return fmi1Error;
        v[i] = vr[i] == 1 ? -m->v[2] * m->v[0] : m->v[vr[i]];
    }
    return fmi1OK;
}

EXPORT fmi1Status ID(SetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Real v[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 2 || vr[i] > 4) return fmi1Error;
        m->v[vr[i]] = v[i];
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

EXPORT fmi1Status ID(Terminate)(fmi1Component c) { (void)c; return fmi1OK; }
