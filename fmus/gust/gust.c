/* Gust: a 1-cosine gust force, FMI 2.0 co-simulation, plain C (no Python).
 *
 *   F(t) = amplitude * (1 - cos(2 pi (t - t_s) / duration)) / 2 * direction / |direction|
 *   for t_s <= t < t_s + duration, t_s = start + k * period (period > 0 repeats), else 0.
 *
 * Outputs after fmi2DoStep(t, h) are F(t + h). A test hook: with fail_at >= 0, fmi2DoStep
 * returns fmi2Error (and logs why) once t >= fail_at.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cosim_fmu.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define N_REALS 10
enum { VR_F1 = 0, VR_F2 = 1, VR_F3 = 2, VR_AMPLITUDE = 3, VR_START = 4, VR_DURATION = 5, VR_PERIOD = 6,
       VR_DIR1 = 7, VR_DIR2 = 8, VR_DIR3 = 9 };
#define VR_FAIL_AT 10

typedef struct {
    FmuBase base; /* first: the shared calls cast the instance to FmuBase */
    fmi2Real r[N_REALS];
    fmi2Real fail_at;
} Gust;

static void compute(Gust *g) {
    double a = g->r[VR_AMPLITUDE], t0 = g->r[VR_START], L = g->r[VR_DURATION], P = g->r[VR_PERIOD];
    double d[3] = {g->r[VR_DIR1], g->r[VR_DIR2], g->r[VR_DIR3]};
    double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    double tau = g->base.time - t0, f = 0.0;
    if (tau >= 0.0 && P > 0.0) tau = fmod(tau, P);
    if (tau >= 0.0 && tau < L) f = a * 0.5 * (1.0 - cos(2.0 * M_PI * tau / L));
    for (int i = 0; i < 3; i++) g->r[VR_F1 + i] = n > 0.0 ? f * d[i] / n : 0.0;
}

static fmi2Status check(Gust *g) {
    char buf[256];
    if (!(g->r[VR_DURATION] > 0.0)) {
        snprintf(buf, sizeof buf, "duration = %g: must be > 0 [s]", g->r[VR_DURATION]);
        fmu_log(&g->base, fmi2Error, buf);
        return fmi2Error;
    }
    if (g->r[VR_PERIOD] < 0.0 || (g->r[VR_PERIOD] > 0.0 && g->r[VR_PERIOD] < g->r[VR_DURATION])) {
        snprintf(buf, sizeof buf, "period = %g: must be 0 (no repeat) or >= duration", g->r[VR_PERIOD]);
        fmu_log(&g->base, fmi2Error, buf);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    if (!guid || strcmp(guid, "{5b1d3c1e-6f2a-4a55-9c1e-6a1f0d6a9a01}") != 0) return NULL;
    Gust *g = (Gust *)calloc(1, sizeof(Gust));
    if (!g) return NULL;
    fmu_base_init(&g->base, name, cb);
    g->r[VR_AMPLITUDE] = 4.0; g->r[VR_START] = 5.0; g->r[VR_DURATION] = 2.0; g->r[VR_PERIOD] = 0.0;
    g->r[VR_DIR1] = 0.0; g->r[VR_DIR2] = 1.0; g->r[VR_DIR3] = 0.0;
    g->fail_at = -1.0;
    return g;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Gust *g = (Gust *)c;
    fmi2Status s = check(g);
    if (s != fmi2OK) return s;
    compute(g);
    g->base.initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Gust *g = (Gust *)c;
    if (!g->base.initialized) compute(g); /* outputs are valid in initialization mode too */
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < N_REALS) v[i] = g->r[vr[i]];
        else if (vr[i] == VR_FAIL_AT) v[i] = g->fail_at;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Gust *g = (Gust *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= VR_AMPLITUDE && vr[i] < N_REALS) g->r[vr[i]] = v[i];
        else if (vr[i] == VR_FAIL_AT) g->fail_at = v[i];
        else {
            fmu_log(&g->base, fmi2Error, "fmi2SetReal: not a parameter");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Gust *g = (Gust *)c;
    (void)noSetPrior;
    if (g->fail_at >= 0.0 && t >= g->fail_at) {
        char buf[160];
        snprintf(buf, sizeof buf, "simulated gust sensor failure at t = %.6f s (fail_at = %g)", t, g->fail_at);
        fmu_log(&g->base, fmi2Error, buf);
        return fmi2Error;
    }
    g->base.time = t + h;
    compute(g);
    return fmi2OK;
}
