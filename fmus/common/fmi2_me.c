/* FMI 2.0 Model Exchange interface onto the engine (engine.c): the functions of fmi2_cs.c
 * (compiled with COSIM_MODEL_EXCHANGE) and the continuous states: the engine's y (per
 * actuator p_A, p_B in Pa, spool position (1) and velocity (1/s); the pump line pressure in
 * Pa), value references N_VARS + i, their derivatives N_VARS + N_Y + i. No event
 * indicators, no time events: the model is smooth. */
#include <string.h>

#include "engine.h"
#include "fmi2Functions.h"

/* fmi2_cs.c's component holds the Engine as its first member */
#define ME(c) ((Engine *)(c))

fmi2Status me_get_real(Engine *e, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return (fmi2Status)engine_get_me(e, vr, nvr, value);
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
    return (fmi2Status)engine_set_time(ME(c), time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    return (fmi2Status)engine_set_states(ME(c), x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    if (nx != N_Y) return (fmi2Status)engine_error(ME(c), ENG_ERROR, "%zu derivatives", nx);
    return (fmi2Status)engine_derivatives(ME(c), derivatives);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    return ni ? (fmi2Status)engine_error(ME(c), ENG_ERROR, "no event indicators") : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return (fmi2Status)engine_get_states(ME(c), x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    return (fmi2Status)engine_state_nominals(ME(c), x_nominal, nx);
}
