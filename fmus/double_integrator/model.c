/* Double integrator: p'' = u, u = -k1 M (p - C) - k2 p' (thesis eq. 3.4; the law is common/laws.c);
 * M is the `mass` input. heading is the direction of travel; at rest (speed <= HC_REST_SPEED) it holds
 * its last value, heading0 before the agent has ever moved. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { X, Y, HEADING, VX, VY, X_REF, Y_REF, MASS, K1, K2, X0, Y0, HEADING0, VX0, VY0, SOLVER_STEP,
       AX, AY, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "direction of travel (rad, (-pi, pi]); held while at rest, heading0 initially",
                     HC_DEP(VX) | HC_DEP(VY)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x (m/s)", HC_DEP(VX)},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y (m/s)", HC_DEP(VY)},
    [X_REF]       = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]       = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]        = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0, "cell mass M (scales k1)", 0},
    [K1]          = {"k1", T_REAL, "parameter", "fixed", 3, 0, -1, 0, 0, "proportional gain (1/s^2)", 0},
    [K2]          = {"k2", T_REAL, "parameter", "fixed", 2, 0, -1, 0, 0, "derivative gain (1/s)", 0},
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
    hc_double_integrator_law(v[K1], v[K2], v[MASS], x[0], x[1], x[2], x[3], v[X_REF], v[Y_REF], &dx[2], &dx[3]);
}

static void outputs(double *v, const double *x, const double *mem) {
    double dx[4];
    derivatives(v, x, dx);
    v[X] = x[0];
    v[Y] = x[1];
    v[VX] = x[2];
    v[VY] = x[3];
    v[AX] = dx[2];
    v[AY] = dx[3];
    v[HEADING] = hc_travel_heading(x[2], x[3], *mem);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    *mem = hc_travel_heading(x[2], x[3], *mem);
}

static const char *check(const double *v) {
    const char *problem = hc_check_double_integrator(v[K1], v[K2]);
    return problem ? problem : hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "double_integrator", "hetcov double-integrator agent: p'' = -k1 M (p - C) - k2 p'",
    N_VARS, vars, 4, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
