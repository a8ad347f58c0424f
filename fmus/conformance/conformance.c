/* Conformance: a test FMU for importers, FMI 2.0 co-simulation, plain C.
 *
 * - Every FMI 2.0 type: one input, one output and one parameter of Real, Integer, Boolean, String
 *   and Enumeration; the outputs are the inputs passed through, with the parameters applied
 *   (real_out = real_in + offset, int_out = int_in + int_step, bool_out = bool_in xor invert,
 *   enum_out = enum_in, str_out = prefix + str_in), valid in initialization mode as in step mode.
 * - The call sequence of the FMI 2.0 state machine (section 4.2.4), checked as the Reference FMUs
 *   check it: an illegal call returns fmi2Error and logs "Illegal call sequence". With the String
 *   parameter trace set to a file name, every call appends its name there (one per line).
 * - A terminate: with stop_at >= 0, the step that would pass it returns fmi2Discard and
 *   fmi2GetBooleanStatus(fmi2Terminated) says true; fmi2LastSuccessfulTime is the time reached.
 * - An event: with warn_at >= 0, the first step from that time on logs one Warning.
 * - steps (Integer output): the number of steps taken.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#define COSIM_FMU_TYPED
#define COSIM_FMU_STATUS
#define COSIM_FMU_LIFECYCLE
#include "cosim_fmu.h"

enum { VR_REAL_IN, VR_REAL_OUT, VR_OFFSET, VR_STOP_AT, VR_WARN_AT, N_REAL };
enum { VR_INT_IN, VR_INT_OUT, VR_INT_STEP, VR_ENUM_IN, VR_ENUM_OUT, VR_MODE, VR_STEPS, N_INT };
enum { VR_BOOL_IN, VR_BOOL_OUT, VR_INVERT, N_BOOL };
enum { VR_STR_IN, VR_STR_OUT, VR_PREFIX, VR_TRACE, N_STR };
enum { INSTANTIATED = 1, INITIALIZATION = 2, STEPPING = 4, TERMINATED = 8 };

typedef struct {
    FmuBase base; /* first: the shared calls cast the instance to FmuBase */
    int state;
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INT];
    fmi2Boolean b[N_BOOL];
    char *s[N_STR];
    int terminated, warned;
} Conformance;

static void trace(Conformance *m, const char *call) {
    if (m->s[VR_TRACE] && m->s[VR_TRACE][0]) {
        FILE *f = fopen(m->s[VR_TRACE], "a");
        if (f) { fprintf(f, "%s\n", call); fclose(f); }
    }
}

/* the call is allowed in the states of mask: else log and fmi2Error */
static int allowed(Conformance *m, const char *call, int mask) {
    if (!m) return 0;
    trace(m, call);
    if (m->state & mask) return 1;
    char buf[160];
    snprintf(buf, sizeof buf, "Illegal call sequence: %s is not allowed in state %d", call, m->state);
    fmu_log(&m->base, fmi2Error, buf);
    return 0;
}

static void set_str(char **dst, const char *v) {
    free(*dst);
    *dst = NULL;
    if (v) { *dst = (char *)malloc(strlen(v) + 1); if (*dst) strcpy(*dst, v); }
}

static void compute(Conformance *m) {
    m->r[VR_REAL_OUT] = m->r[VR_REAL_IN] + m->r[VR_OFFSET];
    m->i[VR_INT_OUT] = m->i[VR_INT_IN] + m->i[VR_INT_STEP];
    m->i[VR_ENUM_OUT] = m->i[VR_ENUM_IN];
    m->b[VR_BOOL_OUT] = (m->b[VR_BOOL_IN] != 0) != (m->b[VR_INVERT] != 0);
    const char *p = m->s[VR_PREFIX] ? m->s[VR_PREFIX] : "", *x = m->s[VR_STR_IN] ? m->s[VR_STR_IN] : "";
    char *out = (char *)malloc(strlen(p) + strlen(x) + 1);
    if (out) { strcpy(out, p); strcat(out, x); }
    free(m->s[VR_STR_OUT]);
    m->s[VR_STR_OUT] = out;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    if (!guid || strcmp(guid, "{7c2e4d1f-0b3a-4c66-8d2f-7b2e1e7bab02}") != 0) return NULL;
    Conformance *m = (Conformance *)calloc(1, sizeof(Conformance));
    if (!m) return NULL;
    fmu_base_init(&m->base, name, cb);
    m->state = INSTANTIATED;
    m->r[VR_OFFSET] = 0.5;
    m->r[VR_STOP_AT] = -1.0;
    m->r[VR_WARN_AT] = -1.0;
    m->i[VR_INT_STEP] = 1;
    m->i[VR_ENUM_IN] = 1;
    m->i[VR_MODE] = 1;
    set_str(&m->s[VR_STR_IN], "world");
    set_str(&m->s[VR_PREFIX], "hello ");
    set_str(&m->s[VR_TRACE], "");
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Conformance *m = (Conformance *)c;
    if (!m) return;
    trace(m, "fmi2FreeInstance");
    for (int k = 0; k < N_STR; k++) free(m->s[k]);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    Conformance *m = (Conformance *)c;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    if (!allowed(m, "fmi2SetupExperiment", INSTANTIATED)) return fmi2Error;
    m->base.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2EnterInitializationMode", INSTANTIATED)) return fmi2Error;
    m->state = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2ExitInitializationMode", INITIALIZATION)) return fmi2Error;
    compute(m);
    m->state = STEPPING;
    m->base.initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2Terminate", STEPPING)) return fmi2Error;
    m->state = TERMINATED;
    return fmi2OK;
}

#define GET_MASK (INITIALIZATION | STEPPING | TERMINATED)
/* parameters before initialization (fixed) and inputs also in initialization and step mode */
static int settable(Conformance *m, const char *call, int is_input) {
    return allowed(m, call, is_input ? (INSTANTIATED | INITIALIZATION | STEPPING) : (INSTANTIATED | INITIALIZATION));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2GetReal", GET_MASK)) return fmi2Error;
    compute(m);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_REAL) return fmi2Error; v[k] = m->r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2GetInteger", GET_MASK)) return fmi2Error;
    compute(m);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_INT) return fmi2Error; v[k] = m->i[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2GetBoolean", GET_MASK)) return fmi2Error;
    compute(m);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_BOOL) return fmi2Error; v[k] = m->b[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Conformance *m = (Conformance *)c;
    if (!allowed(m, "fmi2GetString", GET_MASK)) return fmi2Error;
    compute(m);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_STR) return fmi2Error; v[k] = m->s[vr[k]] ? m->s[vr[k]] : ""; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Conformance *m = (Conformance *)c;
    int inputs = 1;
    for (size_t k = 0; k < n; k++) inputs &= vr[k] == VR_REAL_IN;
    if (!settable(m, "fmi2SetReal", inputs)) return fmi2Error;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_REAL || vr[k] == VR_REAL_OUT) return fmi2Error; m->r[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Conformance *m = (Conformance *)c;
    int inputs = 1;
    for (size_t k = 0; k < n; k++) inputs &= vr[k] == VR_INT_IN || vr[k] == VR_ENUM_IN;
    if (!settable(m, "fmi2SetInteger", inputs)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_INT || vr[k] == VR_INT_OUT || vr[k] == VR_ENUM_OUT || vr[k] == VR_STEPS) return fmi2Error;
        m->i[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Conformance *m = (Conformance *)c;
    int inputs = 1;
    for (size_t k = 0; k < n; k++) inputs &= vr[k] == VR_BOOL_IN;
    if (!settable(m, "fmi2SetBoolean", inputs)) return fmi2Error;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_BOOL || vr[k] == VR_BOOL_OUT) return fmi2Error; m->b[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Conformance *m = (Conformance *)c;
    int inputs = 1;
    for (size_t k = 0; k < n; k++) inputs &= vr[k] == VR_STR_IN;
    if (!settable(m, "fmi2SetString", inputs)) return fmi2Error;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_STR || vr[k] == VR_STR_OUT) return fmi2Error; set_str(&m->s[vr[k]], v[k]); }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Conformance *m = (Conformance *)c;
    (void)noSetPrior;
    if (!allowed(m, "fmi2DoStep", STEPPING)) return fmi2Error;
    if (m->terminated) return fmi2Error;
    if (m->r[VR_STOP_AT] >= 0.0 && t + h > m->r[VR_STOP_AT] + 1e-12) {
        m->terminated = 1;
        fmu_log(&m->base, fmi2OK, "stop_at reached: the simulation ends here");
        return fmi2Discard;
    }
    if (m->r[VR_WARN_AT] >= 0.0 && t >= m->r[VR_WARN_AT] - 1e-12 && !m->warned) {
        m->warned = 1;
        m->base.cb.logger(m->base.cb.componentEnvironment, m->base.name, fmi2Warning, "logStatusWarning",
                          "warn_at reached: this is the event");
    }
    m->base.time = t + h;
    m->i[VR_STEPS] += 1;
    compute(m);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    Conformance *m = (Conformance *)c;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = m->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
