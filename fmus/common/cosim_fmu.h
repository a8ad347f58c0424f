/* What our hand-written C FMUs share, included once by each FMU's single source file (each FMU
 * is its own shared library):
 *
 * - FmuBase, the first member of every FMU's instance struct: time, the master's callbacks, the
 *   instance name, whether initialization is over; fmu_base_init and fmu_log use it;
 * - the lifecycle calls that touch only FmuBase (free, setup experiment, enter initialization,
 *   terminate, reset, last successful time);
 * - the FMI 2.0 co-simulation functions they do not support: Integer, Boolean and String
 *   variables (a call with n > 0 is an error; COSIM_FMU_TYPED: the FMU defines them), FMU state,
 *   derivatives, asynchronous steps, the status queries (COSIM_FMU_STATUS: it answers
 *   fmi2GetBooleanStatus itself). COSIM_FMU_LIFECYCLE: it defines fmi2EnterInitializationMode
 *   fmi2Terminate, fmi2FreeInstance and fmi2SetupExperiment (to check the call sequence).
 *
 * Each FMU defines fmi2Instantiate, fmi2ExitInitializationMode, fmi2GetReal, fmi2SetReal and
 * fmi2DoStep. */
#ifndef COSIM_FMU_H
#define COSIM_FMU_H

#include <stdlib.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2Real time;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int initialized;
} FmuBase;

static void fmu_base_init(FmuBase *b, fmi2String name, const fmi2CallbackFunctions *cb) {
    if (cb) b->cb = *cb;
    b->name = name;
}

/* The message is passed as the format string itself, with any '%' replaced: masters written in
   languages without C varargs (FMPy's Python callback) print the format as it is. */
static void fmu_log(FmuBase *b, fmi2Status s, const char *msg) {
    char safe[256];
    size_t i = 0;
    for (; msg[i] && i + 1 < sizeof safe; i++) safe[i] = msg[i] == '%' ? '?' : msg[i];
    safe[i] = '\0';
    if (b->cb.logger) b->cb.logger(b->cb.componentEnvironment, b->name, s, "logStatusError", safe);
}

#ifndef COSIM_FMU_LIFECYCLE /* an FMU that checks the call sequence defines these itself */
void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((FmuBase *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
#endif
fmi2Status fmi2Reset(fmi2Component c) { ((FmuBase *)c)->initialized = 0; return fmi2OK; }

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k == fmi2LastSuccessfulTime) { *v = ((FmuBase *)c)->time; return fmi2OK; }
    return fmi2Discard;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

#ifndef COSIM_FMU_TYPED /* an FMU that has Integer, Boolean and String variables defines these itself */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}

#endif

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)order; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)order; (void)v; return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
#ifndef COSIM_FMU_STATUS /* an FMU that can terminate answers fmi2Terminated itself */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
#endif
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}

#endif
