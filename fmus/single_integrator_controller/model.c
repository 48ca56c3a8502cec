/* Single-integrator controller alone: the velocity command u = -k (p - C) (thesis eq. 3.3, the law of
 * common/laws.c) from the setpoint and the measured position. No states: the command follows its
 * inputs at once (direct feedthrough). Connect it to single_integrator_plant. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { VX_CMD, VY_CMD, X_REF, Y_REF, MASS, X, Y, K, N_VARS };

static const VarInfo vars[N_VARS] = {
    [VX_CMD] = {"vx_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "velocity command x (m/s)",
                HC_DEP(X_REF) | HC_DEP(X)},
    [VY_CMD] = {"vy_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "velocity command y (m/s)",
                HC_DEP(Y_REF) | HC_DEP(Y)},
    [X_REF]  = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]  = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]   = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0,
                "cell mass (unused by this law; part of the common contract)", 0},
    [X]      = {"x", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position x (m)", 0},
    [Y]      = {"y", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position y (m)", 0},
    [K]      = {"k", T_REAL, "parameter", "fixed", 6, 0, -1, 0, 0, "proportional gain (1/s)", 0},
};

static void start(const double *v, double *x, double *mem) {
    (void)v;
    (void)x;
    *mem = 0.0;
}

static void derivatives(const double *v, const double *x, double *dx) {
    (void)v;
    (void)x;
    (void)dx;
}

static void outputs(double *v, const double *x, const double *mem) {
    (void)x;
    (void)mem;
    hc_single_integrator_law(v[K], v[X], v[Y], v[X_REF], v[Y_REF], &v[VX_CMD], &v[VY_CMD]);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    (void)x;
    (void)mem;
}

static const char *check(const double *v) {
    return hc_check_single_integrator(v[K]);
}

const Model MODEL = {
    "single_integrator_controller", "hetcov single-integrator controller: u = -k (p - C)",
    N_VARS, vars, 0, NULL, NULL, start, derivatives, outputs, update_memory, check,
};
