/* Single integrator: p' = u, u = -k (p - C) (thesis eq. 3.3; the law is common/laws.c).
 * heading is the direction of travel; at rest (speed <= HC_REST_SPEED) it holds its last value,
 * heading0 before the agent has ever moved. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { X, Y, HEADING, VX, VY, X_REF, Y_REF, MASS, K, X0, Y0, HEADING0, SOLVER_STEP, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "direction of travel (rad, (-pi, pi]); held while at rest, heading0 initially",
                     HC_DEP(X) | HC_DEP(Y) | HC_DEP(X_REF) | HC_DEP(Y_REF)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x (m/s)",
                     HC_DEP(X) | HC_DEP(X_REF)},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y (m/s)",
                     HC_DEP(Y) | HC_DEP(Y_REF)},
    [X_REF]       = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]       = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]        = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0,
                     "cell mass (unused by this model; part of the common contract)", 0},
    [K]           = {"k", T_REAL, "parameter", "fixed", 6, 0, -1, 0, 0, "proportional gain (1/s)", 0},
    [X0]          = {"x0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial x (m)", 0},
    [Y0]          = {"y0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial y (m)", 0},
    [HEADING0]    = {"heading0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial heading (rad)", 0},
    [SOLVER_STEP] = {"solver_step", T_REAL, "parameter", "fixed", 0.01, 0, -1, 0, 0,
                     "internal fixed RK4 step for Co-Simulation (s)", 0},
};

static const int state_vr[] = {X, Y};
static const int deriv_vr[] = {VX, VY};

static void start(const double *v, double *x, double *mem) {
    x[0] = v[X0];
    x[1] = v[Y0];
    *mem = hc_wrap_angle(v[HEADING0]);
}

static void derivatives(const double *v, const double *x, double *dx) {
    hc_single_integrator_law(v[K], x[0], x[1], v[X_REF], v[Y_REF], &dx[0], &dx[1]);
}

static void outputs(double *v, const double *x, const double *mem) {
    double dx[2];
    derivatives(v, x, dx);
    v[X] = x[0];
    v[Y] = x[1];
    v[VX] = dx[0];
    v[VY] = dx[1];
    v[HEADING] = hc_travel_heading(dx[0], dx[1], *mem);
}

static void update_memory(const double *v, const double *x, double *mem) {
    double dx[2];
    derivatives(v, x, dx);
    *mem = hc_travel_heading(dx[0], dx[1], *mem);
}

static const char *check(const double *v) {
    const char *problem = hc_check_single_integrator(v[K]);
    return problem ? problem : hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "single_integrator", "hetcov single-integrator agent: p' = -k (p - C)",
    N_VARS, vars, 2, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
