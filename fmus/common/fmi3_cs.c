/* FMI 3.0 co-simulation interface onto the FMI-independent engine (engine.c); with
 * COSIM_MODEL_EXCHANGE defined the common part of the Model Exchange interface (fmi3_me.c
 * adds the rest and the states and derivatives as variables beyond N_VARS). */
#include <stdlib.h>
#include <string.h>

#include "engine.h"
#include "fmi3Functions.h"

typedef struct {
    Engine eng; /* first: fmi3_me.c takes the instance as its Engine */
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
    int logging_on;
} Instance;

static void log_message(void *env, int status, const char *message) {
    Instance *c = env;
    if (c->log && (c->logging_on || status != ENG_OK))
        c->log(c->env, (fmi3Status)status, engine_log_category(status), message);
}

#define ENG(c) (&((Instance *)(c))->eng)

static fmi3Status unsupported(fmi3Instance c, const char *fn) {
    return (fmi3Status)engine_error(ENG(c), ENG_ERROR, "%s is not supported by this FMU", fn);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    const char *why = eventModeUsed ? "event mode is not supported (hasEventMode = false)"
                      : (!instantiationToken || strcmp(instantiationToken, MODEL_TOKEN) != 0)
                          ? "instantiationToken does not match this binary (rebuild the FMU)"
                          : NULL;
    if (why) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", why);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->log = logMessage;
    c->env = instanceEnvironment;
    c->logging_on = loggingOn;
    engine_init(&c->eng, instanceName, log_message, c);
    return c;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)stopTimeDefined;
    (void)stopTime;
    const int status = engine_setup(ENG(c), toleranceDefined, tolerance, startTime);
    return (fmi3Status)(status != ENG_OK ? status : engine_enter_init(ENG(c)));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return (fmi3Status)engine_exit_init(ENG(c));
}

fmi3Status fmi3Terminate(fmi3Instance c) { return (fmi3Status)engine_terminate(ENG(c)); }

fmi3Status fmi3Reset(fmi3Instance c) {
    engine_reset(ENG(c));
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    if (nValues != nvr) return unsupported(c, "fmi3GetFloat64 of arrays");
#ifdef COSIM_MODEL_EXCHANGE
    return (fmi3Status)engine_get_me(ENG(c), vr, nvr, values);
#else
    return (fmi3Status)engine_get(ENG(c), vr, nvr, values);
#endif
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    if (nValues != nvr) return unsupported(c, "fmi3SetFloat64 of arrays");
    return (fmi3Status)engine_set(ENG(c), vr, nvr, values);
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    return (fmi3Status)engine_store_state(ENG(c), state, &ENG(c)->st);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    return (fmi3Status)engine_restore(ENG(c), state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    (void)c;
    (void)state;
    *size = engine_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte buf[],
                                 size_t size) {
    return (fmi3Status)engine_serialize(ENG(c), state, buf, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte buf[], size_t size,
                                   fmi3FMUState *state) {
    EngineState s;
    if (engine_deserialize(ENG(c), buf, size, &s) != ENG_OK) return fmi3Error;
    return (fmi3Status)engine_store_state(ENG(c), state, &s);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    if (nSeed != nKnowns || nSensitivity != nUnknowns)
        return unsupported(c, "fmi3GetDirectionalDerivative of arrays");
    return (fmi3Status)engine_directional_derivative(ENG(c), unknowns, nUnknowns, knowns, nKnowns,
                                                     seed, sensitivity);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    if (nValues != nvr) return unsupported(c, "fmi3GetOutputDerivatives of arrays");
    return (fmi3Status)engine_get_output_derivatives(ENG(c), vr, nvr, orders, values);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentPoint;
    const int status = engine_do_step(ENG(c), communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = ENG(c)->st.v[VR_time];
    return (fmi3Status)status;
}

/* ---- functions of interfaces and features this FMU does not offer -------------------- */

#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
#ifdef COSIM_MODEL_EXCHANGE /* the instance as for co-simulation */
    return fmi3InstantiateCoSimulation(instanceName, instantiationToken, resourcePath, visible,
                                       loggingOn, fmi3False, fmi3False, NULL, 0,
                                       instanceEnvironment, logMessage, NULL);
#else
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "only co-simulation is supported");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "scheduled execution is not supported");
    return NULL;
}

/* Typed access to variable types the model does not have. */
#define NO_VARIABLES(fn, T)                                                                     \
    fmi3Status fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, T values[],        \
                  size_t nValues) {                                                             \
        return nvr ? unsupported(c, #fn " (the model has Float64 variables only)") : fmi3OK;   \
    }
NO_VARIABLES(fmi3GetFloat32, fmi3Float32)
NO_VARIABLES(fmi3GetInt8, fmi3Int8)
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8)
NO_VARIABLES(fmi3GetInt16, fmi3Int16)
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16)
NO_VARIABLES(fmi3GetInt32, fmi3Int32)
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32)
NO_VARIABLES(fmi3GetInt64, fmi3Int64)
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64)
NO_VARIABLES(fmi3GetBoolean, fmi3Boolean)
NO_VARIABLES(fmi3GetString, fmi3String)
NO_VARIABLES(fmi3SetFloat32, const fmi3Float32)
NO_VARIABLES(fmi3SetInt8, const fmi3Int8)
NO_VARIABLES(fmi3SetUInt8, const fmi3UInt8)
NO_VARIABLES(fmi3SetInt16, const fmi3Int16)
NO_VARIABLES(fmi3SetUInt16, const fmi3UInt16)
NO_VARIABLES(fmi3SetInt32, const fmi3Int32)
NO_VARIABLES(fmi3SetUInt32, const fmi3UInt32)
NO_VARIABLES(fmi3SetInt64, const fmi3Int64)
NO_VARIABLES(fmi3SetUInt64, const fmi3UInt64)
NO_VARIABLES(fmi3SetBoolean, const fmi3Boolean)
NO_VARIABLES(fmi3SetString, const fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    return nvr ? unsupported(c, "fmi3GetBinary") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    return nvr ? unsupported(c, "fmi3SetBinary") : fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    return nvr ? unsupported(c, "fmi3GetClock") : fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    return nvr ? unsupported(c, "fmi3SetClock") : fmi3OK;
}

/* Functions with an instance as their only needed argument, reported as unsupported. */
#define UNSUPPORTED(fn, ...)                                                                    \
    fmi3Status fn(fmi3Instance c, __VA_ARGS__) { return unsupported(c, #fn); }
#define UNSUPPORTED0(fn)                                                                        \
    fmi3Status fn(fmi3Instance c) { return unsupported(c, #fn); }

#ifndef COSIM_MODEL_EXCHANGE
UNSUPPORTED0(fmi3EnterEventMode)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3UpdateDiscreteStates, fmi3Boolean *discreteStatesNeedUpdate,
            fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
            fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
            fmi3Float64 *nextEventTime)
UNSUPPORTED(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
            fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
UNSUPPORTED(fmi3SetTime, fmi3Float64 time)
UNSUPPORTED(fmi3SetContinuousStates, const fmi3Float64 continuousStates[],
            size_t nContinuousStates)
UNSUPPORTED(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[],
            size_t nContinuousStates)
UNSUPPORTED(fmi3GetEventIndicators, fmi3Float64 eventIndicators[], size_t nEventIndicators)
UNSUPPORTED(fmi3GetContinuousStates, fmi3Float64 continuousStates[], size_t nContinuousStates)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[],
            size_t nContinuousStates)
UNSUPPORTED(fmi3GetNumberOfEventIndicators, size_t *nEventIndicators)
UNSUPPORTED(fmi3GetNumberOfContinuousStates, size_t *nContinuousStates)
#endif
UNSUPPORTED0(fmi3EnterStepMode)
UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference valueReference,
            size_t *nDependencies)
UNSUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference dependent,
            size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
            size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
            size_t nDependencies)
UNSUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
            const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
            size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
UNSUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr,
            fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t nvr,
            fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t nvr,
            fmi3Float64 shifts[])
UNSUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t nvr,
            fmi3UInt64 counters[], fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr,
            const fmi3Float64 intervals[])
UNSUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t nvr,
            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t nvr,
            const fmi3Float64 shifts[])
UNSUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t nvr,
            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference clockReference,
            fmi3Float64 activationTime)
