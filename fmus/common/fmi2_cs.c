/* FMI 2.0 co-simulation interface onto the FMI-independent engine (engine.c); with
 * COSIM_MODEL_EXCHANGE defined the common part of the Model Exchange interface (fmi2_me.c
 * adds the rest and the states and derivatives as variables beyond N_VARS). */
#include <stdlib.h>
#include <string.h>

#include "engine.h"
#include "fmi2Functions.h"

#ifdef COSIM_MODEL_EXCHANGE
#define FMI2_KIND fmi2ModelExchange
#define FMI2_KIND_NAME "Model Exchange"
fmi2Status me_get_real(Engine *e, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]);
#else
#define FMI2_KIND fmi2CoSimulation
#define FMI2_KIND_NAME "co-simulation"
#endif

typedef struct {
    Engine eng; /* first: fmi2_me.c takes the component as its Engine */
    fmi2CallbackFunctions cb;
    int logging_on;
} Component;

/* The FMI 2 logger takes a printf format: pass the message with '%' escaped, which reads
 * right with importers that format and with those that print the format string as is. */
static void log_message(void *env, int status, const char *message) {
    Component *c = env;
    char fmt[1024];
    size_t j = 0;
    if (!c->cb.logger || (!c->logging_on && status == ENG_OK)) return;
    for (size_t i = 0; message[i] && j + 2 < sizeof fmt; i++) {
        if (message[i] == '%') fmt[j++] = '%';
        fmt[j++] = message[i];
    }
    fmt[j] = '\0';
    c->cb.logger(c->cb.componentEnvironment, c->eng.name, (fmi2Status)status,
                 engine_log_category(status), fmt);
}

#define ENG(c) (&((Component *)(c))->eng)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Component *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    const char *name = instanceName ? instanceName : MODEL_IDENTIFIER;
    const char *why = fmuType != FMI2_KIND ? "only " FMI2_KIND_NAME " is supported"
                      : (!fmuGUID || strcmp(fmuGUID, MODEL_TOKEN) != 0)
                          ? "GUID does not match this binary (rebuild the FMU)" : NULL;
    if (why) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "%s", why);
        return NULL;
    }
    Component *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    c->logging_on = loggingOn;
    engine_init(&c->eng, name, log_message, c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)stopTimeDefined;
    (void)stopTime;
    return engine_setup(ENG(c), toleranceDefined, tolerance, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return engine_enter_init(ENG(c));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return engine_exit_init(ENG(c)); }

fmi2Status fmi2Terminate(fmi2Component c) { return engine_terminate(ENG(c)); }

fmi2Status fmi2Reset(fmi2Component c) {
    engine_reset(ENG(c));
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
#ifdef COSIM_MODEL_EXCHANGE
    return me_get_real(ENG(c), vr, nvr, value);
#else
    return engine_get(ENG(c), vr, nvr, value);
#endif
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    return engine_set(ENG(c), vr, nvr, value);
}

/* The model has Real variables only. */
#define NO_VARIABLES(fn, T)                                                                     \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) {      \
        (void)vr;                                                                               \
        (void)value;                                                                            \
        return nvr ? engine_error(ENG(c), ENG_ERROR, #fn ": the model has no such variables")  \
                   : fmi2OK;                                                                    \
    }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return engine_store_state(ENG(c), state, &ENG(c)->st);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    return engine_restore(ENG(c), state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c;
    (void)state;
    *size = engine_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte buf[],
                                 size_t size) {
    return engine_serialize(ENG(c), state, (unsigned char *)buf, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte buf[], size_t size,
                                   fmi2FMUstate *state) {
    EngineState s;
    if (engine_deserialize(ENG(c), (const unsigned char *)buf, size, &s) != ENG_OK)
        return fmi2Error;
    return engine_store_state(ENG(c), state, &s);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    return engine_directional_derivative(ENG(c), vUnknown, nUnknown, vKnown, nKnown, dvKnown,
                                         dvUnknown);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    return engine_set_input_derivatives(ENG(c), vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    return engine_get_output_derivatives(ENG(c), vr, nvr, order, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentPoint;
    return engine_do_step(ENG(c), communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return engine_error(ENG(c), ENG_ERROR, "fmi2CancelStep: doStep is synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    *value = ENG(c)->st.mode == MODE_FAILED ? fmi2Error : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime)
        return engine_error(ENG(c), ENG_DISCARD, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = ENG(c)->st.v[VR_time];
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return engine_error(ENG(c), ENG_DISCARD, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated)
        return engine_error(ENG(c), ENG_DISCARD, "fmi2GetBooleanStatus: only fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return engine_error(ENG(c), ENG_DISCARD, "fmi2GetStringStatus: no string status");
}
