/* Unicycle plant alone: x' = v cos(phi), y' = v sin(phi), phi' = omega, the speed and turn-rate
 * commands (v, omega) inputs, unlimited (the limits are the controller's). The state phi is the
 * unwrapped heading, an output for the controller; the output heading is phi wrapped to (-pi, pi].
 * Driven by unicycle_controller, it is the unicycle agent. */
#include "fmi2_wrapper.h"

enum { X, Y, HEADING, VX, VY, PHI, V_CMD, OMEGA_CMD, X0, Y0, HEADING0, SOLVER_STEP, OMEGA, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "heading phi wrapped to (-pi, pi] (rad)", HC_DEP(PHI)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x = v cos(phi) (m/s)",
                     HC_DEP(PHI) | HC_DEP(V_CMD)},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y = v sin(phi) (m/s)",
                     HC_DEP(PHI) | HC_DEP(V_CMD)},
    [PHI]         = {"phi", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "heading, unwrapped (rad)",
                     HC_DEP(PHI)},
    [V_CMD]       = {"v_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "speed command (m/s)", 0},
    [OMEGA_CMD]   = {"omega_cmd", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "turn-rate command (rad/s)", 0},
    [X0]          = {"x0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial x (m)", 0},
    [Y0]          = {"y0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial y (m)", 0},
    [HEADING0]    = {"heading0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial heading (rad)", 0},
    [SOLVER_STEP] = {"solver_step", T_REAL, "parameter", "fixed", 0.01, 0, -1, 0, 0,
                     "internal fixed RK4 step for Co-Simulation (s)", 0},
    [OMEGA]       = {"omega", T_REAL, "local", "continuous", 0, 1, PHI, 0, 0, "turn rate (rad/s)", 0},
};

static const int state_vr[] = {X, Y, PHI};
static const int deriv_vr[] = {VX, VY, OMEGA};

static void start(const double *v, double *x, double *mem) {
    x[0] = v[X0];
    x[1] = v[Y0];
    x[2] = v[HEADING0];
    *mem = 0.0;
}

static void derivatives(const double *v, const double *x, double *dx) {
    dx[0] = v[V_CMD] * cos(x[2]);
    dx[1] = v[V_CMD] * sin(x[2]);
    dx[2] = v[OMEGA_CMD];
}

static void outputs(double *v, const double *x, const double *mem) {
    (void)mem;
    v[X] = x[0];
    v[Y] = x[1];
    v[PHI] = x[2];
    v[HEADING] = hc_wrap_angle(x[2]);
    v[OMEGA] = v[OMEGA_CMD];
    v[VX] = v[V_CMD] * cos(x[2]);
    v[VY] = v[V_CMD] * sin(x[2]);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    (void)x;
    (void)mem;
}

static const char *check(const double *v) {
    return hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "unicycle_plant", "hetcov unicycle plant: x' = v cos(phi), y' = v sin(phi), phi' = omega",
    N_VARS, vars, 3, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
