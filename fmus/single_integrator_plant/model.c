/* Single-integrator plant alone: p' = u, the velocity command u an input. heading is the direction of
 * travel; at rest (speed <= HC_REST_SPEED) it holds its last value, heading0 before the agent has ever
 * moved. Driven by single_integrator_controller, it is the single_integrator agent. */
#include "fmi2_wrapper.h"

enum { X, Y, HEADING, VX, VY, VX_CMD, VY_CMD, X0, Y0, HEADING0, SOLVER_STEP, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "direction of travel (rad, (-pi, pi]); held while at rest, heading0 initially",
                     HC_DEP(VX_CMD) | HC_DEP(VY_CMD)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x (m/s)", HC_DEP(VX_CMD)},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y (m/s)", HC_DEP(VY_CMD)},
    [VX_CMD]      = {"vx_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "velocity command x (m/s)", 0},
    [VY_CMD]      = {"vy_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "velocity command y (m/s)", 0},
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
    (void)x;
    dx[0] = v[VX_CMD];
    dx[1] = v[VY_CMD];
}

static void outputs(double *v, const double *x, const double *mem) {
    v[X] = x[0];
    v[Y] = x[1];
    v[VX] = v[VX_CMD];
    v[VY] = v[VY_CMD];
    v[HEADING] = hc_travel_heading(v[VX_CMD], v[VY_CMD], *mem);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)x;
    *mem = hc_travel_heading(v[VX_CMD], v[VY_CMD], *mem);
}

static const char *check(const double *v) {
    return hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "single_integrator_plant", "hetcov single-integrator plant: p' = u",
    N_VARS, vars, 2, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
