/* PdController: a PD law on the spacing to the predecessor with gravity compensation, FMI 2.0
 * co-simulation, plain C. Stands in for a controller exported by another tool: its own variable
 * names (x, v, xp, vp -> u), no funnel, no disturbance observer, no neural network.
 *
 *   u = m g e_z - kp (x - xp - offset) - kd (v - vp)        (element-wise, eta order)
 *
 * doStep(t, h) computes u from the inputs set at t (a sampled controller: the command is held over
 * the step that follows); in initialization mode u is computed from the inputs as they are.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cosim_fmu.h"

#define GUID "{3c8a1e7d-92b4-4f6a-8d05-6e1b7c2a4f33}"
enum { VR_X = 0, VR_V = 6, VR_XP = 12, VR_VP = 18, VR_U = 24, VR_KP = 30, VR_KD = 36, VR_OFFSET = 42,
       VR_MASS = 48, VR_GRAVITY = 49, N_REALS = 50 };

typedef struct {
    FmuBase base; /* first: the shared calls cast the instance to FmuBase */
    fmi2Real r[N_REALS];
} Pd;

static void compute(Pd *p) {
    const double *r = p->r;
    for (int i = 0; i < 6; i++)
        p->r[VR_U + i] = -r[VR_KP + i] * (r[VR_X + i] - r[VR_XP + i] - r[VR_OFFSET + i])
                         - r[VR_KD + i] * (r[VR_V + i] - r[VR_VP + i]);
    p->r[VR_U + 2] += r[VR_MASS] * r[VR_GRAVITY];
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    Pd *p = (Pd *)calloc(1, sizeof(Pd));
    if (!p) return NULL;
    fmu_base_init(&p->base, name, cb);
    static const double kp[6] = {40.0, 40.0, 40.0, 40.0, 40.0, 40.0}, kd[6] = {20.0, 20.0, 20.0, 4.0, 4.0, 4.0};
    for (int i = 0; i < 6; i++) { p->r[VR_KP + i] = kp[i]; p->r[VR_KD + i] = kd[i]; }
    p->r[VR_MASS] = 5.0;
    p->r[VR_GRAVITY] = 9.81;
    return p;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Pd *p = (Pd *)c;
    compute(p);
    p->base.initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Pd *p = (Pd *)c;
    if (!p->base.initialized) compute(p);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS) return fmi2Error;
        v[i] = p->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Pd *p = (Pd *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS || (vr[i] >= VR_U && vr[i] < VR_KP) || (p->base.initialized && vr[i] >= VR_KP)) {
            fmu_log(&p->base, fmi2Error, "fmi2SetReal: not an input (or a parameter after initialization)");
            return fmi2Error;
        }
        p->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Pd *p = (Pd *)c;
    (void)noSetPrior;
    compute(p);
    p->base.time = t + h;
    return fmi2OK;
}
