/* TypedFMI3: a test FMU (FMI 3.0 co-simulation) with a variable of every numeric type, an
 * array input and output, a String and an Enumeration parameter, a resources folder and a
 * termination request, written for cosim's tests:
 *   y[i] = gain * x[i] (Float64 arrays of 3);  f32_out = 2 f32_in (Float32)
 *   i8_out = i8_in (Int8);  u64_out = u64_in (UInt64);  flag_out = !flag_in (Boolean)
 *   mode_out = 10 mode (Enumeration parameter -> Int32);  label_len = strlen(label)
 *   resource_ok: resources/data.txt found through the resource path and starts with "ok"
 *   counter: doSteps taken; at t >= stop_after doStep sets terminateSimulation. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3PlatformTypes.h"
#include "fmi3FunctionTypes.h"

#define TOKEN "{5d0c1b1e-typed-fmi3-0001}"
#define EXPORT __attribute__((visibility("default")))

typedef struct {
    double gain, x[3], stop_after, t;
    float f32_in;
    int8_t i8_in;
    uint64_t u64_in;
    int flag_in, counter, resource_ok;
    int64_t mode;
    char label[256];
} Typed;

enum { VR_GAIN = 1, VR_X = 2, VR_Y = 3, VR_F32_IN = 4, VR_F32_OUT = 5, VR_I8_IN = 6,
       VR_I8_OUT = 7, VR_U64_IN = 8, VR_U64_OUT = 9, VR_FLAG_IN = 10, VR_FLAG_OUT = 11,
       VR_MODE = 12, VR_MODE_OUT = 13, VR_LABEL = 14, VR_LABEL_LEN = 15, VR_STOP = 16,
       VR_RES_OK = 17, VR_COUNTER = 18 };

#define BAD fmi3Error
#define LOOP for (size_t i = 0; i < nvr; i++)

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                                      const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi3OK;
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean earlyReturn,
    const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback upd) {
    (void)name; (void)visible; (void)logging; (void)eventMode; (void)earlyReturn; (void)req;
    (void)nreq; (void)env; (void)log; (void)upd;
    if (!token || strcmp(token, TOKEN) != 0) return NULL;
    Typed *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->gain = 2.0;
    m->x[0] = 1; m->x[1] = 2; m->x[2] = 3;
    m->stop_after = 1e30;
    m->mode = 2;
    strcpy(m->label, "none");
    if (resources) {
        char path[4096];
        snprintf(path, sizeof path, "%s%sdata.txt", resources,
                 resources[0] && resources[strlen(resources) - 1] == '/' ? "" : "/");
        FILE *f = fopen(path, "r");
        char buf[8] = {0};
        if (f) {
            m->resource_ok = fread(buf, 1, 2, f) == 2 && strncmp(buf, "ok", 2) == 0;
            fclose(f);
        }
    }
    return m;
}

EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol,
                                              fmi3Float64 t0, fmi3Boolean stopDef,
                                              fmi3Float64 stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Typed *)c)->t = t0;
    return fmi3OK;
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 fmi3Float64 v[], size_t nv) {
    Typed *m = c;
    size_t k = 0;
    LOOP {
        if (vr[i] == 0) v[k++] = m->t;
        else if (vr[i] == VR_GAIN) v[k++] = m->gain;
        else if (vr[i] == VR_STOP) v[k++] = m->stop_after;
        else if (vr[i] == VR_X || vr[i] == VR_Y) {
            for (int j = 0; j < 3; j++) v[k++] = (vr[i] == VR_Y ? m->gain : 1.0) * m->x[j];
        } else return BAD;
    }
    return k == nv ? fmi3OK : BAD;
}

EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 const fmi3Float64 v[], size_t nv) {
    Typed *m = c;
    size_t k = 0;
    LOOP {
        if (vr[i] == VR_GAIN) m->gain = v[k++];
        else if (vr[i] == VR_STOP) m->stop_after = v[k++];
        else if (vr[i] == VR_X) { for (int j = 0; j < 3; j++) m->x[j] = v[k++]; }
        else return BAD;
    }
    return k == nv ? fmi3OK : BAD;
}

EXPORT fmi3Status fmi3GetFloat32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 fmi3Float32 v[], size_t nv) {
    Typed *m = c;
    (void)nv;
    LOOP {
        if (vr[i] == VR_F32_IN) v[i] = m->f32_in;
        else if (vr[i] == VR_F32_OUT) v[i] = 2.0f * m->f32_in;
        else return BAD;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetFloat32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 const fmi3Float32 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_F32_IN) return BAD; ((Typed *)c)->f32_in = v[i]; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetInt8(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                              fmi3Int8 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_I8_IN && vr[i] != VR_I8_OUT) return BAD; v[i] = ((Typed *)c)->i8_in; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetInt8(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                              const fmi3Int8 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_I8_IN) return BAD; ((Typed *)c)->i8_in = v[i]; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_U64_IN && vr[i] != VR_U64_OUT) return BAD; v[i] = ((Typed *)c)->u64_in; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_U64_IN) return BAD; ((Typed *)c)->u64_in = v[i]; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 fmi3Boolean v[], size_t nv) {
    Typed *m = c;
    (void)nv;
    LOOP {
        if (vr[i] == VR_FLAG_IN) v[i] = m->flag_in;
        else if (vr[i] == VR_FLAG_OUT) v[i] = !m->flag_in;
        else if (vr[i] == VR_RES_OK) v[i] = m->resource_ok;
        else return BAD;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                 const fmi3Boolean v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_FLAG_IN) return BAD; ((Typed *)c)->flag_in = v[i]; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Int64 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_MODE) return BAD; v[i] = ((Typed *)c)->mode; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Int64 v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_MODE || v[i] < 1 || v[i] > 3) return BAD; ((Typed *)c)->mode = v[i]; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Int32 v[], size_t nv) {
    Typed *m = c;
    (void)nv;
    LOOP {
        if (vr[i] == VR_MODE_OUT) v[i] = (fmi3Int32)(10 * m->mode);
        else if (vr[i] == VR_LABEL_LEN) v[i] = (fmi3Int32)strlen(m->label);
        else if (vr[i] == VR_COUNTER) v[i] = m->counter;
        else return BAD;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3String v[], size_t nv) {
    (void)nv;
    LOOP { if (vr[i] != VR_LABEL) return BAD; v[i] = ((Typed *)c)->label; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3String v[], size_t nv) {
    (void)nv;
    LOOP {
        if (vr[i] != VR_LABEL) return BAD;
        strncpy(((Typed *)c)->label, v[i] ? v[i] : "", 255);
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noPrior,
                             fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                             fmi3Float64 *last) {
    Typed *m = c;
    (void)noPrior;
    m->t = t + h;
    m->counter++;
    *event = fmi3False;
    *early = fmi3False;
    *last = m->t;
    *terminate = m->t >= m->stop_after - 1e-12;
    return fmi3OK;
}

typedef struct { double t; int counter; } TypedState;

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    TypedState *st = *s ? *s : malloc(sizeof *st);
    if (!st) return BAD;
    st->t = ((Typed *)c)->t;
    st->counter = ((Typed *)c)->counter;
    *s = st;
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {
    const TypedState *st = s;
    ((Typed *)c)->t = st->t;
    ((Typed *)c)->counter = st->counter;
    return fmi3OK;
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi3OK;
}

/* the rest of the FMI 3 API, not used by this model: each returns fmi3Error */
#define STUB(name) EXPORT int name(void) { return fmi3Error; }
STUB(fmi3ActivateModelPartition) STUB(fmi3CompletedIntegratorStep)
STUB(fmi3DeserializeFMUState) STUB(fmi3EnterConfigurationMode)
STUB(fmi3EnterContinuousTimeMode) STUB(fmi3EnterEventMode) STUB(fmi3EvaluateDiscreteStates)
STUB(fmi3ExitConfigurationMode) STUB(fmi3GetAdjointDerivative) STUB(fmi3GetBinary)
STUB(fmi3GetClock) STUB(fmi3GetContinuousStateDerivatives) STUB(fmi3GetContinuousStates)
STUB(fmi3GetDirectionalDerivative) STUB(fmi3GetEventIndicators) STUB(fmi3GetInt16)
STUB(fmi3GetIntervalDecimal) STUB(fmi3GetIntervalFraction)
STUB(fmi3GetNominalsOfContinuousStates) STUB(fmi3GetNumberOfContinuousStates)
STUB(fmi3GetNumberOfEventIndicators) STUB(fmi3GetNumberOfVariableDependencies)
STUB(fmi3GetOutputDerivatives) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction)
STUB(fmi3GetUInt16) STUB(fmi3GetUInt32) STUB(fmi3GetUInt8) STUB(fmi3GetVariableDependencies)
STUB(fmi3InstantiateModelExchange) STUB(fmi3InstantiateScheduledExecution) STUB(fmi3Reset)
STUB(fmi3SerializeFMUState) STUB(fmi3SerializedFMUStateSize) STUB(fmi3SetBinary)
STUB(fmi3SetClock) STUB(fmi3SetContinuousStates) STUB(fmi3SetInt16) STUB(fmi3SetInt32)
STUB(fmi3SetIntervalDecimal) STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal)
STUB(fmi3SetShiftFraction) STUB(fmi3SetTime) STUB(fmi3SetUInt16) STUB(fmi3SetUInt32)
STUB(fmi3SetUInt8) STUB(fmi3UpdateDiscreteStates)
