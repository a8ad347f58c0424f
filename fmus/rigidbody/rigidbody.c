/* RigidBody: one rigid body in ZYX Euler coordinates, FMI 2.0 co-simulation, plain C (no Pinocchio).
 *
 * Stands in for another tool's airframe model. Coordinates q = [x, y, z, phi, theta, psi] with
 * R = Rz(psi) Ry(theta) Rx(phi), the centre of mass at the body origin. The equations are written
 * out by hand from Newton-Euler in the body frame instead of from a URDF:
 *
 *   translation:  m [x'', y'', z'']  = f_xyz - m g e_z
 *   rotation:     w = W(q) [phi', theta', psi']                 (body angular velocity)
 *                 I w' + w x I w = W^-T f_rot                    (generalized torque -> body torque)
 *                 [phi'', theta'', psi''] = W^-1 (w' - W'(q, q') [phi', theta', psi'])
 *
 *   f = u - drag(q') - d(t),   drag = d_lin q' + d_quad |q'| q',   d(t) = the paper's Section 5
 *   disturbance times disturbance_scale,
 *
 * which is the Lagrangian form M(q) q'' + C(q, q') q' + G = f with M = blockdiag(m I3, W^T I W).
 * doStep(t, h) takes one classic RK4 step (stages at t, t + h/2, t + h/2, t + h) under the force
 * held over the step; qdd after the step is the acceleration at t + h under that held force.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cosim_fmu.h"

#define GUID "{9d3f0c52-4b7e-4e0b-a7c1-2f7e6b9d1a11}"
#define SINGULARITY_MARGIN 0.05 /* rad, as the Pinocchio plant's singularity_margin */
#define HALF_PI 1.57079632679489661923

enum { VR_Q = 0, VR_QD = 6, VR_QDD = 12, VR_U = 18, VR_MASS = 24, VR_INERTIA = 25, VR_GRAVITY = 31,
       VR_DLIN = 32, VR_DQUAD = 38, VR_DSCALE = 44, VR_Q0 = 45, VR_QD0 = 51, N_REALS = 57 };

typedef struct {
    FmuBase base; /* first: the shared calls cast the instance to FmuBase */
    fmi2Real r[N_REALS];
} Body;

/* The paper's Section 5 disturbance (the operator lost in its text taken as a minus). */
static void disturbance(double t, double scale, double d[6]) {
    d[0] = sin(t) - cos(0.2 * t) + cos(5 * t);
    d[1] = cos(1.2 * t) + sin(t);
    d[2] = sin(0.9 * t) + cos(0.5 * t);
    d[3] = cos(0.3 * t) + sin(t);
    d[4] = sin(3 * t) + cos(6 * t);
    d[5] = cos(5 * t) + sin(0.9 * t);
    for (int i = 0; i < 6; i++) d[i] *= scale;
}

/* Inverse of the symmetric inertia [Ixx Ixy Ixz; Ixy Iyy Iyz; Ixz Iyz Izz] by cofactors. */
static int inverse3(const double I6[6], double inv[3][3]) {
    double a = I6[0], e = I6[1], k = I6[2], b = I6[3], c = I6[4], f = I6[5];
    double A[3][3] = {{a, b, c}, {b, e, f}, {c, f, k}};
    double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
                 + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(fabs(det) > 0.0)) return 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
            inv[i][j] = (A[r0][c0] * A[r1][c1] - A[r0][c1] * A[r1][c0]) / det;
        }
    return 1;
}

/* q'' at time t for state (q, qd) under the held force u. */
static void accel(const Body *b, double t, const double q[6], const double qd[6], double qdd[6]) {
    const double *u = b->r + VR_U, *dl = b->r + VR_DLIN, *dq = b->r + VR_DQUAD;
    double m = b->r[VR_MASS], g = b->r[VR_GRAVITY], d[6], f[6];
    disturbance(t, b->r[VR_DSCALE], d);
    for (int i = 0; i < 6; i++) f[i] = u[i] - (dl[i] * qd[i] + dq[i] * fabs(qd[i]) * qd[i]) - d[i];
    qdd[0] = f[0] / m;
    qdd[1] = f[1] / m;
    qdd[2] = f[2] / m - g;

    double sf = sin(q[3]), cf = cos(q[3]), st = sin(q[4]), ct = cos(q[4]);
    double dphi = qd[3], dth = qd[4], dpsi = qd[5];
    /* body rates w = W [phi', theta', psi'] */
    double w[3] = {dphi - st * dpsi, cf * dth + sf * ct * dpsi, -sf * dth + cf * ct * dpsi};
    /* W' [phi', theta', psi'] */
    double wd[3] = {-ct * dth * dpsi, -sf * dphi * dth + cf * ct * dphi * dpsi - sf * st * dth * dpsi,
                    -cf * dphi * dth - sf * ct * dphi * dpsi - cf * st * dth * dpsi};
    /* body torque W^-T f_rot, with W^-1 = [1, sf tt, cf tt; 0, cf, -sf; 0, sf/ct, cf/ct] */
    double tt = st / ct;
    double Wi[3][3] = {{1.0, sf * tt, cf * tt}, {0.0, cf, -sf}, {0.0, sf / ct, cf / ct}};
    double tb[3];
    for (int i = 0; i < 3; i++) tb[i] = Wi[0][i] * f[3] + Wi[1][i] * f[4] + Wi[2][i] * f[5];
    const double *I6 = b->r + VR_INERTIA;
    double I[3][3] = {{I6[0], I6[3], I6[4]}, {I6[3], I6[1], I6[5]}, {I6[4], I6[5], I6[2]}}, Iinv[3][3];
    inverse3(I6, Iinv);
    double Iw[3], rhs[3], wdot[3];
    for (int i = 0; i < 3; i++) Iw[i] = I[i][0] * w[0] + I[i][1] * w[1] + I[i][2] * w[2];
    rhs[0] = tb[0] - (w[1] * Iw[2] - w[2] * Iw[1]);
    rhs[1] = tb[1] - (w[2] * Iw[0] - w[0] * Iw[2]);
    rhs[2] = tb[2] - (w[0] * Iw[1] - w[1] * Iw[0]);
    for (int i = 0; i < 3; i++) wdot[i] = Iinv[i][0] * rhs[0] + Iinv[i][1] * rhs[1] + Iinv[i][2] * rhs[2];
    double e[3] = {wdot[0] - wd[0], wdot[1] - wd[1], wdot[2] - wd[2]};
    for (int i = 0; i < 3; i++) qdd[3 + i] = Wi[i][0] * e[0] + Wi[i][1] * e[1] + Wi[i][2] * e[2];
}

static fmi2Status check(Body *b) {
    char buf[200];
    double inv[3][3];
    if (!(b->r[VR_MASS] > 0.0)) {
        snprintf(buf, sizeof buf, "mass = %g: must be > 0 [kg]", b->r[VR_MASS]);
        fmu_log(&b->base, fmi2Error, buf);
        return fmi2Error;
    }
    if (!inverse3(b->r + VR_INERTIA, inv) || !(b->r[VR_INERTIA] > 0.0 && b->r[VR_INERTIA + 1] > 0.0
                                             && b->r[VR_INERTIA + 2] > 0.0)) {
        fmu_log(&b->base, fmi2Error, "inertia: must be positive definite [kg.m2]");
        return fmi2Error;
    }
    if (!(cos(b->r[VR_Q0 + 4]) > 1e-6)) {
        fmu_log(&b->base, fmi2Error, "q0[5] (pitch): within 1e-6 of +-pi/2, where ZYX Euler angles are singular");
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    Body *b = (Body *)calloc(1, sizeof(Body));
    if (!b) return NULL;
    fmu_base_init(&b->base, name, cb);
    static const double dl[6] = {1.0, 1.0, 1.0, 0.05, 0.05, 0.05}, dq[6] = {0.5, 0.5, 0.5, 0.02, 0.02, 0.02};
    b->r[VR_MASS] = 5.0;
    b->r[VR_INERTIA] = b->r[VR_INERTIA + 1] = b->r[VR_INERTIA + 2] = 0.1;
    b->r[VR_GRAVITY] = 9.81;
    for (int i = 0; i < 6; i++) { b->r[VR_DLIN + i] = dl[i]; b->r[VR_DQUAD + i] = dq[i]; }
    b->r[VR_DSCALE] = 0.0; /* the modelDescription's start: no disturbance unless asked */
    return b;
}

static void start_state(Body *b) {
    for (int i = 0; i < 6; i++) { b->r[VR_Q + i] = b->r[VR_Q0 + i]; b->r[VR_QD + i] = b->r[VR_QD0 + i]; }
    accel(b, b->base.time, b->r + VR_Q, b->r + VR_QD, b->r + VR_QDD);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Body *b = (Body *)c;
    fmi2Status s = check(b);
    if (s != fmi2OK) return s;
    start_state(b);
    b->base.initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Body *b = (Body *)c;
    if (!b->base.initialized && check(b) == fmi2OK) start_state(b); /* outputs in initialization mode */
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS) return fmi2Error;
        v[i] = b->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Body *b = (Body *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < VR_U || vr[i] >= N_REALS || (b->base.initialized && vr[i] >= VR_MASS)) {
            fmu_log(&b->base, fmi2Error, "fmi2SetReal: not an input (or a parameter after initialization)");
            return fmi2Error;
        }
        b->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Body *b = (Body *)c;
    (void)noSetPrior;
    double *q = b->r + VR_Q, *v = b->r + VR_QD;
    double a1[6], a2[6], a3[6], a4[6], q2[6], v2[6], q3[6], v3[6], q4[6], v4[6];
    double qn[6], vn[6];
    accel(b, t, q, v, a1);
    for (int i = 0; i < 6; i++) { q2[i] = q[i] + 0.5 * h * v[i]; v2[i] = v[i] + 0.5 * h * a1[i]; }
    accel(b, t + 0.5 * h, q2, v2, a2);
    for (int i = 0; i < 6; i++) { q3[i] = q[i] + 0.5 * h * v2[i]; v3[i] = v[i] + 0.5 * h * a2[i]; }
    accel(b, t + 0.5 * h, q3, v3, a3);
    for (int i = 0; i < 6; i++) { q4[i] = q[i] + h * v3[i]; v4[i] = v[i] + h * a3[i]; }
    accel(b, t + h, q4, v4, a4);
    int finite = 1;
    for (int i = 0; i < 6; i++) {
        qn[i] = q[i] + (h / 6.0) * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        vn[i] = v[i] + (h / 6.0) * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        finite = finite && isfinite(qn[i]) && isfinite(vn[i]);
    }
    /* the step that first leaves the coordinates' bounds (pitch within 0.05 rad of +-pi/2, where ZYX
       Euler angles are singular, or a non-finite state) is refused with the state before and after it;
       the state stays the one before */
    if (!finite || !(fabs(qn[4]) < HALF_PI - SINGULARITY_MARGIN)) {
        char buf[512];
        snprintf(buf, sizeof buf, "%s in the step from t = %.6f s to %.6f s: before it q = [%.6g, %.6g, %.6g, %.6g, "
                 "%.6g, %.6g], q' = [%.6g, %.6g, %.6g, %.6g, %.6g, %.6g]; after it q = [%.6g, %.6g, %.6g, %.6g, %.6g, "
                 "%.6g]", finite ? "pitch came within 0.05 rad of +-pi/2 (ZYX Euler singularity)" : "state went non-finite",
                 t, t + h, q[0], q[1], q[2], q[3], q[4], q[5], v[0], v[1], v[2], v[3], v[4], v[5],
                 qn[0], qn[1], qn[2], qn[3], qn[4], qn[5]);
        fmu_log(&b->base, fmi2Error, buf);
        return fmi2Error;
    }
    for (int i = 0; i < 6; i++) { q[i] = qn[i]; v[i] = vn[i]; }
    b->base.time = t + h;
    accel(b, b->base.time, q, v, b->r + VR_QDD);
    return fmi2OK;
}
