/* FMI-independent actuator instance: variable access, parameter checks, doStep, FMU states. */
#include "engine.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STATE_MAGIC 0x48594431u /* "HYD1" */
#define DEFAULT_RTOL 1e-6

int engine_error(Engine *e, int status, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (e->log) e->log(e->log_env, status, msg);
    if (status >= ENG_ERROR) e->st.mode = MODE_FAILED;
    return status;
}

void engine_init(Engine *e, const char *name, EngineLogger log, void *env) {
    memset(e, 0, sizeof *e);
    snprintf(e->name, sizeof e->name, "%s", name ? name : MODEL_IDENTIFIER);
    e->log = log;
    e->log_env = env;
    memcpy(e->st.v, VAR_START, sizeof e->st.v);
    e->st.rtol = DEFAULT_RTOL;
    e->st.mode = MODE_INSTANTIATED;
}

void engine_reset(Engine *e) {
    const Engine keep = *e;
    engine_init(e, keep.name, keep.log, keep.log_env);
}

static HydInputs inputs(const Engine *e) {
    const HydInputs in = {e->st.v[VR_u], e->st.v[VR_s], e->st.v[VR_s_dot]};
    return in;
}

/* Parameters shared by all actuators; geometry comes from model_geometry(). */
static int build_params(Engine *e, HydParams *p) {
    const double *v = e->st.v;
    char msg[400];
    for (int i = 0; i < N_VARS; i++) {
        if (VAR_KIND[i] != KIND_PARAMETER) continue;
        if (!(v[i] >= VAR_MIN[i] && v[i] <= VAR_MAX[i]))
            return engine_error(e, ENG_ERROR, "parameter %s = %g %s is outside its valid range "
                                "[%g, %g] %s", VAR_NAME[i], v[i], VAR_UNIT[i], VAR_MIN[i],
                                VAR_MAX[i], VAR_UNIT[i]);
    }
    memset(p, 0, sizeof *p);
    p->V_dead_A = v[VR_V_dead_A];
    p->V_dead_B = v[VR_V_dead_B];
    p->V_hose_A = v[VR_V_hose_A];
    p->V_hose_B = v[VR_V_hose_B];
    p->beta = v[VR_beta];
    p->beta_hose = v[VR_beta_hose];
    p->beta_cyl = v[VR_beta_cyl];
    p->p_S = v[VR_p_S];
    p->p_T = v[VR_p_T];
    p->p_relief = v[VR_p_relief];
    p->K_v = v[VR_Q_nom] / sqrt(v[VR_dp_nom]);
    p->dp_lam = v[VR_dp_lam];
    p->x_overlap = v[VR_x_overlap];
    p->omega_v = v[VR_omega_v];
    p->zeta_v = v[VR_zeta_v];
    p->C_int = v[VR_C_int];
    p->C_ext = v[VR_C_ext];
    /* relief valve: fully open (passing Q_nom) at 1.05 p_relief (OpenHydraulics, Hopsan) */
    p->G_relief = v[VR_Q_nom] / (0.05 * v[VR_p_relief]);
    p->G_makeup = v[VR_Q_nom] / v[VR_dp_makeup];
    p->F_C = v[VR_F_C];
    p->F_S = v[VR_F_S];
    p->v_S = v[VR_v_S];
    p->b_visc = v[VR_b_visc];
    p->v_eps = v[VR_v_eps];
    p->s_cushion = v[VR_s_cushion];
    p->d_cushion = v[VR_d_cushion];
    p->k_stop = v[VR_k_stop];
    p->rtol = e->st.rtol;
    if (!(p->p_S > p->p_T))
        return engine_error(e, ENG_ERROR, "parameter p_S = %g Pa must be above p_T = %g Pa",
                            p->p_S, p->p_T);
    if (!(p->p_relief > p->p_T))
        return engine_error(e, ENG_ERROR, "parameter p_relief = %g Pa must be above p_T = %g Pa",
                            p->p_relief, p->p_T);
    if (model_geometry(v, p, msg, sizeof msg) != 0) return engine_error(e, ENG_ERROR, "%s", msg);
    if (!(2.0 * p->s_cushion < p->s_max - p->s_min))
        return engine_error(e, ENG_ERROR, "parameter s_cushion = %g %s must be below half the "
                            "stroke (%g %s)", p->s_cushion, VAR_UNIT[VR_s_cushion],
                            0.5 * (p->s_max - p->s_min), VAR_UNIT[VR_s_cushion]);
    return ENG_OK;
}

int engine_setup(Engine *e, int tolerance_defined, double tolerance, double start_time) {
    if (e->st.mode != MODE_INSTANTIATED)
        return engine_error(e, ENG_ERROR, "setup experiment: not in instantiated state");
    if (tolerance_defined) {
        if (!(tolerance >= 1e-12 && tolerance <= 1e-2))
            return engine_error(e, ENG_ERROR, "tolerance = %g is outside its valid range "
                                "[1e-12, 0.01]", tolerance);
        e->st.rtol = tolerance;
    }
    e->st.v[VR_time] = start_time;
    return ENG_OK;
}

int engine_enter_init(Engine *e) {
    if (e->st.mode != MODE_INSTANTIATED)
        return engine_error(e, ENG_ERROR, "enter initialization mode: not in instantiated state");
    e->st.mode = MODE_INIT;
    return ENG_OK;
}

int engine_exit_init(Engine *e) {
    if (e->st.mode != MODE_INIT)
        return engine_error(e, ENG_ERROR, "exit initialization mode: not in initialization mode");
    const int status = build_params(e, &e->hp);
    if (status != ENG_OK) return status;
    e->st.y[HYD_PA] = e->st.v[VR_p_A0];
    e->st.y[HYD_PB] = e->st.v[VR_p_B0];
    hyd_spool_rest(e->st.v[VR_u], e->st.y);
    e->st.h_int = 0.0;
    e->outputs_valid = 0;
    e->st.mode = MODE_STEP;
    return ENG_OK;
}

int engine_terminate(Engine *e) {
    e->st.mode = MODE_TERMINATED;
    return ENG_OK;
}

static void write_outputs(double *v, const HydOutputs *o) {
    v[VR_F] = o->F;
    v[VR_p_A] = o->p_A;
    v[VR_p_B] = o->p_B;
    v[VR_Q_A] = o->Q_A;
    v[VR_Q_B] = o->Q_B;
    v[VR_P_hyd] = o->P_hyd;
    v[VR_k_h] = o->k_h;
    v[VR_x_v] = o->x_v;
}

/* Outputs are computed on demand from the state and the current inputs. Before initialization
 * is complete they use the start values of the state (p_A0, p_B0, spool at rest). */
static void update_outputs(Engine *e) {
    if (e->outputs_valid) return;
    HydParams p;
    const int ready = e->st.mode == MODE_STEP || e->st.mode == MODE_TERMINATED;
    if (!ready) {
        Engine probe = *e;
        probe.log = NULL;
        if (build_params(&probe, &p) != ENG_OK) return;
        e->st.y[HYD_PA] = e->st.v[VR_p_A0];
        e->st.y[HYD_PB] = e->st.v[VR_p_B0];
        hyd_spool_rest(e->st.v[VR_u], e->st.y);
    } else {
        p = e->hp;
    }
    const HydInputs in = inputs(e);
    HydOutputs o;
    hyd_outputs(&p, &in, e->st.y, &o);
    write_outputs(e->st.v, &o);
    e->outputs_valid = 1;
}

static int check_vr(Engine *e, unsigned int vr) {
    if (vr >= N_VARS) return engine_error(e, ENG_ERROR, "unknown value reference %u", vr);
    return ENG_OK;
}

int engine_get(Engine *e, const unsigned int vr[], size_t n, double value[]) {
    for (size_t i = 0; i < n; i++) {
        if (check_vr(e, vr[i]) != ENG_OK) return ENG_ERROR;
        if (VAR_KIND[vr[i]] == KIND_OUTPUT) update_outputs(e);
        value[i] = e->st.v[vr[i]];
    }
    return ENG_OK;
}

int engine_set(Engine *e, const unsigned int vr[], size_t n, const double value[]) {
    for (size_t i = 0; i < n; i++) {
        if (check_vr(e, vr[i]) != ENG_OK) return ENG_ERROR;
        const int kind = VAR_KIND[vr[i]];
        if (kind == KIND_PARAMETER && e->st.mode != MODE_INSTANTIATED && e->st.mode != MODE_INIT)
            return engine_error(e, ENG_ERROR, "parameter %s can only be set before initialization "
                                "is complete", VAR_NAME[vr[i]]);
        if (kind != KIND_PARAMETER && kind != KIND_INPUT)
            return engine_error(e, ENG_ERROR, "variable %s cannot be set (it is an %s)",
                                VAR_NAME[vr[i]], kind == KIND_OUTPUT ? "output" : "independent");
        if (kind == KIND_INPUT && !isfinite(value[i]))
            return engine_error(e, ENG_ERROR, "input %s = %g is not finite", VAR_NAME[vr[i]],
                                value[i]);
        e->st.v[vr[i]] = value[i];
    }
    e->outputs_valid = 0;
    return ENG_OK;
}

static double *rate_of(Engine *e, unsigned int vr) {
    switch (vr) {
    case VR_u: return &e->st.rate.u;
    case VR_s: return &e->st.rate.s;
    case VR_s_dot: return &e->st.rate.s_dot;
    default: return NULL;
    }
}

int engine_set_input_derivatives(Engine *e, const unsigned int vr[], size_t n, const int order[],
                                 const double value[]) {
    for (size_t i = 0; i < n; i++) {
        double *r = vr[i] < N_VARS ? rate_of(e, vr[i]) : NULL;
        if (!r) return engine_error(e, ENG_ERROR, "value reference %u is not an input", vr[i]);
        if (order[i] != 1)
            return engine_error(e, ENG_ERROR, "input derivatives of order %d are not supported "
                                "(only order 1)", order[i]);
        if (!isfinite(value[i]))
            return engine_error(e, ENG_ERROR, "derivative of input %s is not finite",
                                VAR_NAME[vr[i]]);
        *r = value[i];
    }
    return ENG_OK;
}

/* Outputs for the state and inputs displaced by dt along the trajectory (y' = f, in' = rate). */
static void outputs_shifted(const Engine *e, double dt, HydOutputs *o) {
    HydInputs in = inputs(e);
    double dy[HYD_NY], y[HYD_NY];
    hyd_rhs(&e->hp, &in, e->st.y, dy);
    for (int i = 0; i < HYD_NY; i++) y[i] = e->st.y[i] + dt * dy[i];
    in.u += dt * e->st.rate.u;
    in.s += dt * e->st.rate.s;
    in.s_dot += dt * e->st.rate.s_dot;
    hyd_outputs(&e->hp, &in, y, o);
}

int engine_get_output_derivatives(Engine *e, const unsigned int vr[], size_t n, const int order[],
                                  double value[]) {
    if (e->st.mode != MODE_STEP)
        return engine_error(e, ENG_ERROR, "output derivatives are available in step mode only");
    const double dt = 1e-7; /* s; central difference along the trajectory */
    double plus[N_VARS], minus[N_VARS];
    HydOutputs o;
    outputs_shifted(e, dt, &o);
    write_outputs(plus, &o);
    outputs_shifted(e, -dt, &o);
    write_outputs(minus, &o);
    for (size_t i = 0; i < n; i++) {
        if (check_vr(e, vr[i]) != ENG_OK) return ENG_ERROR;
        if (VAR_KIND[vr[i]] != KIND_OUTPUT || order[i] != 1)
            return engine_error(e, ENG_ERROR, "only first derivatives of outputs are available "
                                "(%s, order %d)", VAR_NAME[vr[i]], order[i]);
        value[i] = (plus[vr[i]] - minus[vr[i]]) / (2.0 * dt);
    }
    return ENG_OK;
}

/* Partial derivatives of outputs with respect to inputs at fixed state (direct feedthrough),
 * by a central difference along the seed direction. */
int engine_directional_derivative(Engine *e, const unsigned int unknown[], size_t nu,
                                  const unsigned int known[], size_t nk, const double seed[],
                                  double sensitivity[]) {
    if (e->st.mode != MODE_STEP)
        return engine_error(e, ENG_ERROR, "directional derivatives are available in step mode only");
    double norm = 0.0;
    for (size_t j = 0; j < nk; j++) {
        if (known[j] >= N_VARS || !rate_of(e, known[j]))
            return engine_error(e, ENG_ERROR, "directional derivative: value reference %u is not "
                                "an input", known[j]);
        norm = fmax(norm, fabs(seed[j]));
    }
    double plus[N_VARS], minus[N_VARS];
    memset(plus, 0, sizeof plus);
    memset(minus, 0, sizeof minus);
    if (norm > 0.0) {
        const double h = 1e-7 / norm; /* inputs are O(1) in their SI units */
        Engine ep = *e, em = *e;
        for (size_t j = 0; j < nk; j++) {
            ep.st.v[known[j]] += h * seed[j];
            em.st.v[known[j]] -= h * seed[j];
        }
        HydOutputs o;
        const HydInputs ip = inputs(&ep), im = inputs(&em);
        hyd_outputs(&e->hp, &ip, e->st.y, &o);
        write_outputs(plus, &o);
        hyd_outputs(&e->hp, &im, e->st.y, &o);
        write_outputs(minus, &o);
        for (size_t i = 0; i < nu; i++) {
            if (check_vr(e, unknown[i]) != ENG_OK || VAR_KIND[unknown[i]] != KIND_OUTPUT)
                return engine_error(e, ENG_ERROR, "directional derivative: value reference %u "
                                    "is not an output", unknown[i]);
            sensitivity[i] = (plus[unknown[i]] - minus[unknown[i]]) / (2.0 * h);
        }
    } else {
        for (size_t i = 0; i < nu; i++) sensitivity[i] = 0.0;
    }
    return ENG_OK;
}

int engine_do_step(Engine *e, double step_size) {
    if (e->st.mode != MODE_STEP)
        return engine_error(e, ENG_ERROR, "doStep: the FMU is not in step mode");
    if (!(step_size > 0.0) || !isfinite(step_size))
        return engine_error(e, ENG_ERROR, "doStep: communication step size %g s must be > 0",
                            step_size);
    const HydInputs in = inputs(e);
    char msg[300];
    double y[HYD_NY], h_int = e->st.h_int;
    memcpy(y, e->st.y, sizeof y);
    if (hyd_integrate(&e->hp, &in, &e->st.rate, y, step_size, &h_int, msg, sizeof msg) != 0) {
        engine_error(e, ENG_DISCARD, "doStep at t = %g s, h = %g s failed: %s (state kept at the "
                     "start of the step; retry with a smaller step or roll back)",
                     e->st.v[VR_time], step_size, msg);
        return ENG_DISCARD;
    }
    memcpy(e->st.y, y, sizeof y);
    e->st.h_int = h_int;
    e->st.v[VR_time] += step_size;
    e->st.v[VR_u] += step_size * e->st.rate.u;
    e->st.v[VR_s] += step_size * e->st.rate.s;
    e->st.v[VR_s_dot] += step_size * e->st.rate.s_dot;
    e->outputs_valid = 0;
    return ENG_OK;
}

int engine_store_state(Engine *e, void **slot, const EngineState *src) {
    if (!*slot) *slot = malloc(sizeof(EngineState));
    if (!*slot) return engine_error(e, ENG_ERROR, "FMU state: out of memory");
    memcpy(*slot, src, sizeof(EngineState));
    return ENG_OK;
}

int engine_restore(Engine *e, const EngineState *s) {
    e->st = *s;
    e->outputs_valid = 0;
    if (s->mode == MODE_STEP || s->mode == MODE_TERMINATED) {
        Engine probe = *e;
        probe.log = NULL;
        if (build_params(&probe, &e->hp) != ENG_OK)
            return engine_error(e, ENG_ERROR, "restored FMU state has invalid parameters");
    }
    return ENG_OK;
}

size_t engine_serialized_size(void) { return 3 * sizeof(unsigned int) + sizeof(EngineState); }

int engine_serialize(Engine *e, const EngineState *s, unsigned char *buf, size_t size) {
    const unsigned int head[3] = {STATE_MAGIC, N_VARS, (unsigned int)sizeof(EngineState)};
    if (size < engine_serialized_size())
        return engine_error(e, ENG_ERROR, "serialize FMU state: buffer of %zu bytes is too small",
                            size);
    memcpy(buf, head, sizeof head);
    memcpy(buf + sizeof head, s, sizeof *s);
    return ENG_OK;
}

int engine_deserialize(Engine *e, const unsigned char *buf, size_t size, EngineState *s) {
    unsigned int head[3];
    if (size != engine_serialized_size())
        return engine_error(e, ENG_ERROR, "serialized FMU state has %zu bytes, expected %zu",
                            size, engine_serialized_size());
    memcpy(head, buf, sizeof head);
    if (head[0] != STATE_MAGIC || head[1] != N_VARS || head[2] != sizeof(EngineState))
        return engine_error(e, ENG_ERROR, "serialized FMU state is from another model or version");
    memcpy(s, buf + sizeof head, sizeof *s);
    return ENG_OK;
}
