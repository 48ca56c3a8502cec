/* Double-integrator controller alone: the acceleration command u = -k1 M (p - C) - k2 p' (thesis
 * eq. 3.4, the law of common/laws.c) from the setpoint, the cell mass M and the measured position and
 * velocity. No states (direct feedthrough). Connect it to double_integrator_plant. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { AX_CMD, AY_CMD, X_REF, Y_REF, MASS, X, Y, VX, VY, K1, K2, N_VARS };

static const VarInfo vars[N_VARS] = {
    [AX_CMD] = {"ax_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "acceleration command x (m/s^2)",
                HC_DEP(X_REF) | HC_DEP(MASS) | HC_DEP(X) | HC_DEP(VX)},
    [AY_CMD] = {"ay_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "acceleration command y (m/s^2)",
                HC_DEP(Y_REF) | HC_DEP(MASS) | HC_DEP(Y) | HC_DEP(VY)},
    [X_REF]  = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]  = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]   = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0, "cell mass M (scales k1)", 0},
    [X]      = {"x", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position x (m)", 0},
    [Y]      = {"y", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position y (m)", 0},
    [VX]     = {"vx", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured velocity x (m/s)", 0},
    [VY]     = {"vy", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured velocity y (m/s)", 0},
    [K1]     = {"k1", T_REAL, "parameter", "fixed", 3, 0, -1, 0, 0, "proportional gain (1/s^2)", 0},
    [K2]     = {"k2", T_REAL, "parameter", "fixed", 2, 0, -1, 0, 0, "derivative gain (1/s)", 0},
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
    hc_double_integrator_law(v[K1], v[K2], v[MASS], v[X], v[Y], v[VX], v[VY], v[X_REF], v[Y_REF],
                             &v[AX_CMD], &v[AY_CMD]);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    (void)x;
    (void)mem;
}

static const char *check(const double *v) {
    return hc_check_double_integrator(v[K1], v[K2]);
}

const Model MODEL = {
    "double_integrator_controller", "hetcov double-integrator controller: u = -k1 M (p - C) - k2 p'",
    N_VARS, vars, 0, NULL, NULL, start, derivatives, outputs, update_memory, check,
};
