/* Unicycle: x' = v cos(phi), y' = v sin(phi), phi' = omega, with one of three inner controllers:
 *   controller 0, polar (thesis eq. 3.7, after Aicardi et al.):
 *     rho = |C - p|, theta = atan2(C_y - y, C_x - x), alpha = wrap(theta - phi),
 *     v = gamma cos(alpha) rho, omega = k3 alpha + gamma cos(alpha) (sin(alpha)/alpha) (alpha + h theta)
 *   controller 1, projection (thesis eq. 3.5-3.6): f = C - p, v = (cos phi, sin phi) . f,
 *     omega = (-sin phi, cos phi) . f
 *   controller 2, simulink: the polar law as the thesis' Simulink chart computes it, alpha = theta - phi
 *     NOT wrapped (phi is the unwrapped heading) and omega = 2 k3 alpha + gamma cos(alpha)
 *     (sin(alpha)/alpha) (alpha + h theta); within REST_RADIUS theta = atan2(0, 0) = 0, so the agent
 *     turns on the spot towards heading 0 as the chart does. sin(alpha)/alpha -> 1 at alpha = 0 (the
 *     chart divides by alpha).
 * then |omega| <= omega_max and |v| <= v_max (a limit <= 0 means unlimited). Within REST_RADIUS of the
 * setpoint v = omega = 0 (polar, projection). The state phi is the unwrapped heading; the output
 * heading is phi wrapped to (-pi, pi]. */
#include "fmi2_wrapper.h"

#define REST_RADIUS 1e-9

enum { X, Y, HEADING, VX, VY, X_REF, Y_REF, MASS, K3, GAMMA, H, OMEGA_MAX, V_MAX, CONTROLLER,
       X0, Y0, HEADING0, SOLVER_STEP, PHI, OMEGA, V, N_VARS };

static const VarInfo vars[N_VARS] = {
    [X]           = {"x", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position x (m)"},
    [Y]           = {"y", T_REAL, "output", "continuous", 0, 1, -1, 0, 0, "position y (m)"},
    [HEADING]     = {"heading", T_REAL, "output", "continuous", 0, 1, -1, 0, 0,
                     "heading phi wrapped to (-pi, pi] (rad)"},
    [VX]          = {"vx", T_REAL, "output", "continuous", 0, 1, X, 0, 0, "velocity x = v cos(phi) (m/s)"},
    [VY]          = {"vy", T_REAL, "output", "continuous", 0, 1, Y, 0, 0, "velocity y = v sin(phi) (m/s)"},
    [X_REF]       = {"x_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint x (m)"},
    [Y_REF]       = {"y_ref", T_REAL, "input", "continuous", 0, 0, -1, 0, 0, "setpoint y (m)"},
    [MASS]        = {"mass", T_REAL, "input", "continuous", 1, 0, -1, 0, 0,
                     "cell mass (unused by this model; part of the common contract)"},
    [K3]          = {"k3", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: heading gain (1/s)"},
    [GAMMA]       = {"gamma", T_REAL, "parameter", "fixed", 3, 0, -1, 0, 0, "polar law: speed gain (1/s)"},
    [H]           = {"h", T_REAL, "parameter", "fixed", 1, 0, -1, 0, 0, "polar law: bearing weight"},
    [OMEGA_MAX]   = {"omega_max", T_REAL, "parameter", "fixed", HC_PI, 0, -1, 0, 0,
                     "turn-rate limit (rad/s); <= 0: unlimited"},
    [V_MAX]       = {"v_max", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "speed limit (m/s); 0: unlimited"},
    [CONTROLLER]  = {"controller", T_INTEGER, "parameter", "fixed", 0, 0, -1, 0, 2,
                     "inner controller: 0 polar, 1 projection, 2 simulink (the thesis' Simulink chart)"},
    [X0]          = {"x0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial x (m)"},
    [Y0]          = {"y0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial y (m)"},
    [HEADING0]    = {"heading0", T_REAL, "parameter", "fixed", 0, 0, -1, 0, 0, "initial heading (rad)"},
    [SOLVER_STEP] = {"solver_step", T_REAL, "parameter", "fixed", 0.01, 0, -1, 0, 0,
                     "internal fixed RK4 step for Co-Simulation (s)"},
    [PHI]         = {"phi", T_REAL, "local", "continuous", 0, 1, -1, 0, 0, "heading, unwrapped (rad)"},
    [OMEGA]       = {"omega", T_REAL, "local", "continuous", 0, 1, PHI, 0, 0, "turn rate (rad/s)"},
    [V]           = {"v", T_REAL, "local", "continuous", 0, 1, -1, 0, 0, "forward speed (m/s)"},
};

static const int state_vr[] = {X, Y, PHI};
static const int deriv_vr[] = {VX, VY, OMEGA};

static void start(const double *v, double *x, double *mem) {
    x[0] = v[X0];
    x[1] = v[Y0];
    x[2] = v[HEADING0];
    *mem = 0.0;
}

static double sinc(double a) {
    return a == 0.0 ? 1.0 : sin(a) / a;
}

static void control(const double *v, const double *x, double *speed, double *omega) {
    double fx = v[X_REF] - x[0], fy = v[Y_REF] - x[1], phi = x[2];
    double rho = hypot(fx, fy);
    int law = (int)v[CONTROLLER];
    double u, w;
    if (law == 2) {
        double theta = rho > REST_RADIUS ? atan2(fy, fx) : 0.0;   /* also catches NaN */
        double alpha = theta - phi;
        double ca = cos(alpha);
        u = rho > REST_RADIUS ? v[GAMMA] * ca * rho : 0.0;
        w = 2.0 * v[K3] * alpha + v[GAMMA] * ca * sinc(alpha) * (alpha + v[H] * theta);
    } else if (!(rho > REST_RADIUS)) {  /* also catches NaN */
        u = 0.0;
        w = 0.0;
    } else if (law == 1) {
        double c = cos(phi), s = sin(phi);
        u = c * fx + s * fy;
        w = -s * fx + c * fy;
    } else {
        double theta = atan2(fy, fx);
        double alpha = hc_wrap_angle(theta - phi);
        double ca = cos(alpha);
        u = v[GAMMA] * ca * rho;
        w = v[K3] * alpha + v[GAMMA] * ca * sinc(alpha) * (alpha + v[H] * theta);
    }
    *speed = hc_clamp(u, v[V_MAX]);
    *omega = hc_clamp(w, v[OMEGA_MAX]);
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
    if (v[CONTROLLER] != 0.0 && v[CONTROLLER] != 1.0 && v[CONTROLLER] != 2.0)
        return "controller must be 0 (polar), 1 (projection) or 2 (simulink)";
    if (!(v[V_MAX] >= 0.0)) return "v_max must be >= 0 (0: unlimited)";
    if (!(v[K3] >= 0.0 && v[GAMMA] >= 0.0 && v[H] >= 0.0)) return "k3, gamma and h must be >= 0";
    return hc_check_solver_step(v[SOLVER_STEP]);
}

const Model MODEL = {
    "unicycle", "hetcov unicycle agent with polar (Aicardi), projection or Simulink-chart inner controller",
    N_VARS, vars, 3, state_vr, deriv_vr, start, derivatives, outputs, update_memory, check,
};
