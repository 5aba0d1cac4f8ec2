/* FMI 2.0 Model Exchange interface onto the engine (engine.c): the functions of fmi2_cs.c
 * (compiled with COSIM_MODEL_EXCHANGE) and the continuous states. The states are the
 * engine's y (per actuator p_A, p_B in Pa, spool position (1) and velocity (1/s); the pump
 * line pressure in Pa), value references N_VARS + i, their derivatives N_VARS + N_Y + i.
 * No event indicators, no time events: the model is smooth. */
#include <string.h>

#include "engine.h"
#include "fmi2Functions.h"

/* fmi2_cs.c's component holds the Engine as its first member */
#define ME(c) ((Engine *)(c))

static int check_n(Engine *e, const char *fn, size_t n, size_t expected) {
    if (n != expected)
        return engine_error(e, ENG_ERROR, "%s: %zu values for %zu", fn, n, expected);
    return ENG_OK;
}

fmi2Status me_get_real(Engine *e, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    double dy[N_Y];
    int have_dy = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] < N_VARS) {
            const int status = engine_get(e, &vr[i], 1, &value[i]);
            if (status != ENG_OK) return status;
        } else if (vr[i] < N_VARS + N_Y) {
            value[i] = e->st.y[vr[i] - N_VARS];
        } else if (vr[i] < N_VARS + 2 * N_Y) {
            if (!have_dy && engine_derivatives(e, dy) != ENG_OK) return fmi2Error;
            have_dy = 1;
            value[i] = dy[vr[i] - N_VARS - N_Y];
        } else {
            return engine_error(e, ENG_ERROR, "unknown value reference %u", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    memset(info, 0, sizeof *info);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ME(c)->st.v[VR_time] = time;
    ME(c)->outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (check_n(ME(c), "fmi2SetContinuousStates", nx, N_Y) != ENG_OK) return fmi2Error;
    memcpy(ME(c)->st.y, x, sizeof(double) * N_Y);
    ME(c)->outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    if (check_n(ME(c), "fmi2GetDerivatives", nx, N_Y) != ENG_OK) return fmi2Error;
    return engine_derivatives(ME(c), derivatives);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    return check_n(ME(c), "fmi2GetEventIndicators", ni, 0);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (check_n(ME(c), "fmi2GetContinuousStates", nx, N_Y) != ENG_OK) return fmi2Error;
    memcpy(x, ME(c)->st.y, sizeof(double) * N_Y);
    return fmi2OK;
}

/* Scales of the states: pressures 10 MPa, spool position 1, spool velocity 100 1/s. */
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    static const double per_actuator[HYD_NY] = {1e7, 1e7, 1.0, 100.0};
    if (check_n(ME(c), "fmi2GetNominalsOfContinuousStates", nx, N_Y) != ENG_OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++)
        x_nominal[i] = i < (size_t)HYD_NY * N_ACT ? per_actuator[i % HYD_NY] : 1e7;
    return fmi2OK;
}
