/* Unicycle controller alone: the speed and turn-rate commands (v, omega) of one of the three inner
 * controllers of common/laws.h (`controller`: 0 polar, 1 projection, 2 simulink) with their limits
 * |omega| <= omega_max and |v| <= v_max, from the setpoint and the measured pose (x, y, phi). The
 * simulink law uses phi unwrapped (connect the plant's `phi`, not its wrapped `heading`). No states
 * (direct feedthrough). Connect it to unicycle_plant. */
#include "fmi2_wrapper.h"
#include "laws.h"

enum { V_CMD, OMEGA_CMD, X_REF, Y_REF, MASS, X, Y, PHI, K3, GAMMA, H, OMEGA_MAX, V_MAX, CONTROLLER, N_VARS };

#define FEEDBACK (HC_DEP(X_REF) | HC_DEP(Y_REF) | HC_DEP(X) | HC_DEP(Y) | HC_DEP(PHI))

static const VarInfo vars[N_VARS] = {
    [V_CMD]      = {"v_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "speed command (m/s)", FEEDBACK},
    [OMEGA_CMD]  = {"omega_cmd", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "turn-rate command (rad/s)",
                    FEEDBACK},
    [X_REF]      = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)", 0},
    [Y_REF]      = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)", 0},
    [MASS]       = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0,
                    "cell mass (unused by these laws; part of the common contract)", 0},
    [X]          = {"x", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position x (m)", 0},
    [Y]          = {"y", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "measured position y (m)", 0},
    [PHI]        = {"phi", T_REAL, "input", "continuous", 0, 0, -1, 0, 0,
                    "measured heading (rad); unwrapped for the simulink law", 0},
    [K3]         = {"k3", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: heading gain (1/s)", 0},
    [GAMMA]      = {"gamma", T_REAL, "parameter", "fixed", 3, 0, -1, 0, 0, "polar law: speed gain (1/s)", 0},
    [H]          = {"h", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: bearing weight", 0},
    [OMEGA_MAX]  = {"omega_max", T_REAL, "parameter", "fixed", HC_PI, 0, -1, 0, 0,
                    "turn-rate limit (rad/s); <= 0: unlimited", 0},
    [V_MAX]      = {"v_max", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "speed limit (m/s); 0: unlimited", 0},
    [CONTROLLER] = {"controller", T_INTEGER, "parameter", "fixed", 0, 0, -1, 0, 2,
                    "inner controller: 0 polar, 1 projection, 2 simulink (the thesis' Simulink chart)", 0},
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
    HcUnicycleGains g = {(int)v[CONTROLLER], v[K3], v[GAMMA], v[H], v[OMEGA_MAX], v[V_MAX]};
    (void)x;
    (void)mem;
    hc_unicycle_law(&g, v[X], v[Y], v[PHI], v[X_REF], v[Y_REF], &v[V_CMD], &v[OMEGA_CMD]);
}

static void update_memory(const double *v, const double *x, double *mem) {
    (void)v;
    (void)x;
    (void)mem;
}

static const char *check(const double *v) {
    return hc_check_unicycle(v[CONTROLLER], v[K3], v[GAMMA], v[H], v[V_MAX]);
}

const Model MODEL = {
    "unicycle_controller",
    "hetcov unicycle controller: polar (Aicardi), projection or Simulink-chart law, (v, omega) out",
    N_VARS, vars, 0, NULL, NULL, start, derivatives, outputs, update_memory, check,
};
