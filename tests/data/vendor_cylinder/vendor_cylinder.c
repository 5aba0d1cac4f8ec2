/* "Acme Fluidtechnik" VendorCylinder: a test FMU (FMI 2.0 co-simulation) with a third
 * party's conventions, written for cosim's tests independently of fmus/ (its own model,
 * its own integrator, its own names and units):
 *   valveCommand  input  %    -100..100, positive opens P->cap side (extends the rod)
 *   rodPosition   input  mm   retraction from full extension: 0 = fully extended,
 *                             strokeLength = fully retracted (falls as the rod extends)
 *   rodVelocity   input  mm/s d(rodPosition)/dt
 *   rodForce      output kN   force of the rod on the load, positive PULLING (retracting)
 *   pressureCap, pressureRod  output bar (gauge)
 *   spoolPosition output %
 *   atEndStop     output Boolean, the rod within 1 mm of an end
 *   stepCount     output Integer, doSteps taken
 * No stiffness, no damping output, no output derivatives. Parameters in bar, mm, l/min, l.
 * Model: critical-centre 4/3 valve (2nd order spool) with turbulent orifices (laminar below
 * 1 bar), two chambers with one bulk modulus, relief and make-up valves per port, Coulomb
 * (tanh) + viscous friction, penalty end stops. Fixed sub-steps of at most 0.1 ms:
 * pressures linearly implicit (own flow slope), spool semi-implicit Euler.
 * faultMode (Integer parameter) makes the FMU misbehave from t >= faultTime, for the
 * isolation tests: 1 segfault, 2 hang (endless loop), 3 doStep returns fmi2Error,
 * 4 the force becomes NaN, 5 abort(). */
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{8c4e810f-3df3-4a00-8ba2-acme00000001}"

enum {
    VR_CMD = 1, VR_POS = 2, VR_VEL = 3,
    VR_FORCE = 10, VR_PCAP = 11, VR_PROD = 12, VR_SPOOL = 13,
    VR_P0 = 20, /* first Real parameter */
    N_REAL = 40,
    VR_FAULT = 40, VR_COUNT = 41,
    VR_END = 50
};

/* Real parameters, value references 20..37, in their declared units */
enum {
    P_BORE, P_ROD, P_STROKE, P_SUPPLY, P_TANK, P_QRATED, P_DPRATED, P_BULK, P_RELIEF,
    P_OMEGA, P_ZETA, P_VCAP, P_VROD, P_FC, P_BVISC, P_PCAP0, P_PROD0, P_FAULT_T, N_PAR
};

static const double DEFAULTS[N_PAR] = {
    125.0, 70.0, 800.0, 210.0, 3.0, 120.0, 35.0, 16000.0, 230.0,
    200.0, 0.8, 0.8, 0.8, 300.0, 2000.0, 20.0, 20.0, 1e30};

typedef struct {
    double r[N_REAL];          /* Real variables by value reference (declared units) */
    int fault_mode, steps;
    double t;
    double pA, pB, xv, vv;     /* state, SI: Pa, Pa, spool -1..1, spool rate 1/s */
    fmi2CallbackFunctions cb;
    char name[64];
} Acme;

typedef struct { double pA, pB, xv, vv, t; int steps; } AcmeState;

static double orifice(double dp) { /* sqrt law with a laminar region below 1 bar */
    const double lam = 1e5;
    return fabs(dp) > lam ? copysign(sqrt(fabs(dp)), dp) : dp / sqrt(lam);
}

static double orifice_slope(double dp) {
    const double lam = 1e5;
    return fabs(dp) > lam ? 0.5 / sqrt(fabs(dp)) : 1.0 / sqrt(lam);
}

typedef struct {
    double A_cap, A_rod, stroke, pS, pT, K, beta, p_relief, omega, zeta, Vcap, Vrod, Fc, b;
} Si;

static Si si_params(const Acme *a) {
    const double *p = a->r + VR_P0;
    Si s;
    const double D = p[P_BORE] * 1e-3, d = p[P_ROD] * 1e-3;
    s.A_cap = M_PI / 4 * D * D;
    s.A_rod = s.A_cap - M_PI / 4 * d * d;
    s.stroke = p[P_STROKE] * 1e-3;
    s.pS = p[P_SUPPLY] * 1e5;
    s.pT = p[P_TANK] * 1e5;
    s.K = p[P_QRATED] / 60e3 / sqrt(p[P_DPRATED] * 1e5);
    s.beta = p[P_BULK] * 1e5;
    s.p_relief = p[P_RELIEF] * 1e5;
    s.omega = p[P_OMEGA];
    s.zeta = p[P_ZETA];
    s.Vcap = p[P_VCAP] * 1e-3;
    s.Vrod = p[P_VROD] * 1e-3;
    s.Fc = p[P_FC];
    s.b = p[P_BVISC];
    return s;
}

/* flow into a chamber at pressure pr through its port valves (relief out, make-up in) */
static double port_valves(const Si *s, double pr, double *slope) {
    const double G = s->K * 20.0 / sqrt(1e5); /* fully open over 1 bar */
    double q = 0.0, g = 0.0;
    if (pr > s->p_relief) { q -= G * (pr - s->p_relief) / 1e1; g -= G / 1e1; }
    if (pr < 0.0) { q -= G * pr; g -= G; }
    *slope = g;
    return q;
}

/* extension x (m, 0 = retracted) and rate (m/s) from the vendor's rod position input */
static double extension(const Acme *a, const Si *s, double tau) {
    return s->stroke - 1e-3 * (a->r[VR_POS] + a->r[VR_VEL] * tau);
}

static double rod_force(const Acme *a, const Si *s) { /* N, positive extends */
    const double x = extension(a, s, 0.0), v = -1e-3 * a->r[VR_VEL];
    double F = a->pA * s->A_cap - a->pB * s->A_rod - s->Fc * tanh(v / 1e-3) - s->b * v;
    const double k_stop = 1e8;
    if (x < 0.0) F -= k_stop * x;
    if (x > s->stroke) F -= k_stop * (x - s->stroke);
    return F;
}

static void outputs(Acme *a) {
    const Si s = si_params(a);
    const double x = extension(a, &s, 0.0);
    a->r[VR_FORCE] = a->fault_mode == 4 && a->t >= a->r[VR_P0 + P_FAULT_T]
                         ? NAN : -rod_force(a, &s) / 1e3;
    a->r[VR_PCAP] = a->pA / 1e5;
    a->r[VR_PROD] = a->pB / 1e5;
    a->r[VR_SPOOL] = 100.0 * a->xv;
    (void)x;
}

static void advance(Acme *a, double h) {
    const Si s = si_params(a);
    const int n = (int)ceil(h / 1e-4 - 1e-9);
    const double dt = h / (n > 0 ? n : 1);
    const double u = fmax(-1.0, fmin(1.0, a->r[VR_CMD] / 100.0));
    const double v = -1e-3 * a->r[VR_VEL];
    for (int i = 0; i < n; i++) {
        const double tau = i * dt;
        if (s.omega > 0) { /* spool: x'' = w^2 (u - x) - 2 z w x' */
            a->vv += dt * (s.omega * s.omega * (u - a->xv) - 2 * s.zeta * s.omega * a->vv);
            a->vv /= 1.0 + dt * 2 * s.zeta * s.omega;
            a->xv += dt * a->vv;
            if (a->xv > 1) { a->xv = 1; a->vv = 0; }
            if (a->xv < -1) { a->xv = -1; a->vv = 0; }
        } else {
            a->xv = u;
        }
        const double x = fmax(0.0, fmin(s.stroke, extension(a, &s, tau)));
        const double VA = s.Vcap + s.A_cap * x, VB = s.Vrod + s.A_rod * (s.stroke - x);
        const double xv = a->xv;
        double QA, QB, gA, gB, gpa, gpb;
        if (xv >= 0) {
            QA = s.K * xv * orifice(s.pS - a->pA);
            gA = -s.K * xv * orifice_slope(s.pS - a->pA);
            QB = -s.K * xv * orifice(a->pB - s.pT);
            gB = -s.K * xv * orifice_slope(a->pB - s.pT);
        } else {
            QA = s.K * xv * orifice(a->pA - s.pT);
            gA = s.K * xv * orifice_slope(a->pA - s.pT);
            QB = -s.K * xv * orifice(s.pS - a->pB);
            gB = s.K * xv * orifice_slope(s.pS - a->pB);
        }
        QA += port_valves(&s, a->pA, &gpa);
        QB += port_valves(&s, a->pB, &gpb);
        const double fA = s.beta / VA * (QA - s.A_cap * v);
        const double fB = s.beta / VB * (QB + s.A_rod * v);
        a->pA += dt * fA / (1.0 - dt * s.beta / VA * (gA + gpa));
        a->pB += dt * fB / (1.0 - dt * s.beta / VB * (gB + gpb));
    }
}

static void logf_(Acme *a, fmi2Status st, const char *msg) {
    if (a->cb.logger) a->cb.logger(a->cb.componentEnvironment, a->name, st, "log", "%s", msg);
}

/* FMI 2.0 ------------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    Acme *a = calloc(1, sizeof *a);
    if (!a) return NULL;
    if (cb) a->cb = *cb;
    strncpy(a->name, name ? name : "VendorCylinder", sizeof a->name - 1);
    memcpy(a->r + VR_P0, DEFAULTS, sizeof DEFAULTS);
    a->r[VR_POS] = 400.0;
    a->fault_mode = 0;
    return a;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Acme *)c)->t = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Acme *a = c;
    const double *p = a->r + VR_P0;
    if (p[P_BORE] <= p[P_ROD] || p[P_STROKE] <= 0 || p[P_BULK] <= 0 || p[P_QRATED] <= 0) {
        logf_(a, fmi2Error, "boreDiameter must exceed rodDiameter; stroke, bulk, flow > 0");
        return fmi2Error;
    }
    a->pA = p[P_PCAP0] * 1e5;
    a->pB = p[P_PROD0] * 1e5;
    a->xv = a->vv = 0.0;
    outputs(a);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Acme *a = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) return fmi2Error;
        v[i] = a->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Acme *a = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL || (vr[i] >= VR_FORCE && vr[i] < VR_P0)) return fmi2Error;
        a->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Acme *a = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_FAULT) v[i] = a->fault_mode;
        else if (vr[i] == VR_COUNT) v[i] = a->steps;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Acme *a = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_FAULT) return fmi2Error;
        a->fault_mode = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Acme *a = c;
    const Si s = si_params(a);
    const double x = extension(a, &s, 0.0);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_END) return fmi2Error;
        v[i] = x < 1e-3 || x > s.stroke - 1e-3;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Acme *a = c;
    AcmeState *s = *state ? *state : malloc(sizeof *s);
    if (!s) return fmi2Error;
    s->pA = a->pA; s->pB = a->pB; s->xv = a->xv; s->vv = a->vv; s->t = a->t;
    s->steps = a->steps;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Acme *a = c;
    const AcmeState *s = state;
    if (!s) return fmi2Error;
    a->pA = s->pA; a->pB = s->pB; a->xv = s->xv; a->vv = s->vv; a->t = s->t;
    a->steps = s->steps;
    outputs(a);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n;
    return fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Acme *a = c;
    if (a->fault_mode && t + h > a->r[VR_P0 + P_FAULT_T]) {
        if (a->fault_mode == 1) {
            volatile int *nowhere = NULL;
            *nowhere = 1; /* segmentation fault */
        } else if (a->fault_mode == 2) {
            for (volatile unsigned long i = 0;; i++) {} /* hang */
        } else if (a->fault_mode == 3) {
            logf_(a, fmi2Error, "internal solver failure (fault injection)");
            return fmi2Error;
        } else if (a->fault_mode == 5) {
            abort();
        }
    }
    advance(a, h);
    a->t = t + h;
    a->steps++;
    outputs(a);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
