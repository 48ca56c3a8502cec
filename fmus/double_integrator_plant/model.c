/* Double-integrator plant alone: p'' = u, the acceleration command u an input. heading is the direction
 * of travel; at rest (speed <= HC_REST_SPEED) it holds its last value, heading0 before the agent has
 * ever moved. Driven by double_integrator_controller, it is the double_integrator agent. */
#include "fmi2_wrapper.h"

enum { X, Y, HEADING, VX, VY, AX_CMD, AY_CMD, X0, Y0, HEADING0, VX0, VY0, SOLVER_STEP, AX, AY, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "direction of travel (rad, (-pi, pi]); held while at rest, heading0 initially",
                     HC_DEP(VX) | HC_DEP(VY)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x (m/s)", HC_DEP(VX)},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y (m/s)", HC_DEP(VY)},
    [AX_CMD]      = {"ax_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "acceleration command x (m/s^2)", 0},
    [AY_CMD]      = {"ay_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "acceleration command y (m/s^2)", 0},
    [X0]          = {"x0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial x (m)", 0},
    [Y0]          = {"y0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial y (m)", 0},
    [HEADING0]    = {"heading0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0,
                     "heading reported while the agent has not moved yet (rad)", 0},
    [VX0]         = {"vx0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial velocity x (m/s)", 0},
    [VY0]         = {"vy0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial velocity y (m/s)", 0},
    [SOLVER_STEP] = {"solver_step", T_REAL, "parameter", "fixed", 0.01, 0, -1, 0, 0,
                     "internal fixed RK4 step for Co-Simulation (s)", 0},
    [AX]          = {"ax", T_REAL, "local", "continuous", 0, 1, VX, 0, 0, "acceleration x (m/s^2)", 0},
    [AY]          = {"ay", T_REAL, "local", "continuous", 0, 1, VY, 0, 0, "acceleration y (m/s^2)", 0},
};

static const int state_vr[] = {X, Y, VX, VY};
static const int deriv_vr[] = {VX, VY, AX, AY};

static void start(const double *v, double *x, double *mem) {
    x[0] = v[X0];
    x[1] = v[Y0];
    x[2] = v[VX0];
    x[3] = v[VY0];
    *mem = hc_travel_heading(x[2], x[3], hc_wrap_angle(v[HEADING0]));
}

static void derivatives(const double *v, const double *x, double *dx) {
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = v[AX_CMD];
    dx[3] = v[AY_CMD];
}

static void outputs(double *v, const double *x, const double *mem) {
    v[X] = x[0];
    v[Y] = x[1];
    v[VX] = x[2];
    v[VY] = x[3];
    v[AX] = v[AX_CMD];
    v[AY] = v[AY_CMD];
    v[HEADING] = hc_travel_heading(x[2], x[3], *mem);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    *mem = hc_travel_heading(x[2], x[3], *mem);
}

static const char *check(const double *v) {
    return hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "double_integrator_plant", "hetcov double-integrator plant: p'' = u",
    N_VARS, vars, 4, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
