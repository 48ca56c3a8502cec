/* Unicycle: x' = v cos(phi), y' = v sin(phi), phi' = omega, with (v, omega) from one of the three inner
 * controllers of common/laws.h (`controller`: 0 polar, 1 projection, 2 simulink) and its limits
 * |omega| <= omega_max, |v| <= v_max. The state phi is the unwrapped heading; the output heading is
 * phi wrapped to (-pi, pi]. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { X, Y, HEADING, VX, VY, X_REF, Y_REF, MASS, K3, GAMMA, H, OMEGA_MAX, V_MAX, CONTROLLER,
       X0, Y0, HEADING0, SOLVER_STEP, PHI, OMEGA, V, N_VARS };

#define FEEDBACK (HC_DEP(X) | HC_DEP(Y) | HC_DEP(PHI) | HC_DEP(X_REF) | HC_DEP(Y_REF))

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)", HC_DEP(X)},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)", HC_DEP(Y)},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "heading phi wrapped to (-pi, pi] (rad)", HC_DEP(PHI)},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x = v cos(phi) (m/s)",
                     FEEDBACK},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y = v sin(phi) (m/s)",
                     FEEDBACK},
    [X_REF]       = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]       = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]        = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0,
                     "cell mass (unused by this model; part of the common contract)", 0},
    [K3]          = {"k3", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: heading gain (1/s)", 0},
    [GAMMA]       = {"gamma", T_REAL, "parameter", "fixed", 3, 0, -1, 0, 0, "polar law: speed gain (1/s)", 0},
    [H]           = {"h", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: bearing weight", 0},
    [OMEGA_MAX]   = {"omega_max", T_REAL, "parameter", "fixed", HC_PI, 0, -1, 0, 0,
                     "turn-rate limit (rad/s); <= 0: unlimited", 0},
    [V_MAX]       = {"v_max", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "speed limit (m/s); 0: unlimited", 0},
    [CONTROLLER]  = {"controller", T_INTEGER, "parameter", "fixed", 0, 0, -1, 0, 2,
                     "inner controller: 0 polar, 1 projection, 2 simulink (the thesis' Simulink chart)", 0},
    [X0]          = {"x0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial x (m)", 0},
    [Y0]          = {"y0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial y (m)", 0},
    [HEADING0]    = {"heading0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial heading (rad)", 0},
    [SOLVER_STEP] = {"solver_step", T_REAL, "parameter", "fixed", 0.01, 0, -1, 0, 0,
                     "internal fixed RK4 step for Co-Simulation (s)", 0},
    [PHI]         = {"phi", T_REAL, "local", "continuous", 0, 1, -1, 0, 0, "heading, unwrapped (rad)", 0},
    [OMEGA]       = {"omega", T_REAL, "local", "continuous", 0, 1, PHI, 0, 0, "turn rate (rad/s)", 0},
    [V]           = {"v", T_REAL, "local", "continuous", 0, 1, -1, 0, 0, "forward speed (m/s)", 0},
};

static const int state_vr[] = {X, Y, PHI};
static const int deriv_vr[] = {VX, VY, OMEGA};

static void start(const double *v, double *x, double *mem) {
    x[0] = v[X0];
    x[1] = v[Y0];
    x[2] = v[HEADING0];
    *mem = 0.0;
}

static void control(const double *v, const double *x, double *speed, double *omega) {
    HcUnicycleGains g = {(int)v[CONTROLLER], v[K3], v[GAMMA], v[H], v[OMEGA_MAX], v[V_MAX]};
    hc_unicycle_law(&g, x[0], x[1], x[2], v[X_REF], v[Y_REF], speed, omega);
}

static void derivatives(const double *v, const double *x, double *dx) {
    double speed, omega;
    control(v, x, &speed, &omega);
    dx[0] = speed * cos(x[2]);
    dx[1] = speed * sin(x[2]);
    dx[2] = omega;
}

static void outputs(double *v, const double *x, const double *mem) {
    double speed, omega;
    (void)mem;
    control(v, x, &speed, &omega);
    v[X] = x[0];
    v[Y] = x[1];
    v[PHI] = x[2];
    v[HEADING] = hc_wrap_angle(x[2]);
    v[V] = speed;
    v[OMEGA] = omega;
    v[VX] = speed * cos(x[2]);
    v[VY] = speed * sin(x[2]);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    (void)x;
    (void)mem;
}

static const char *check(const double *v) {
    const char *problem = hc_check_unicycle(v[CONTROLLER], v[K3], v[GAMMA], v[H], v[V_MAX]);
    return problem ? problem : hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "unicycle", "hetcov unicycle agent with polar (Aicardi), projection or Simulink-chart inner controller",
    N_VARS, vars, 3, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
