/* The inner-controller laws of the hetcov agents, one copy of each. The combined agent models
 * (fmus/<kind>/model.c: kinematics and controller in one FMU) and the standalone controller models
 * (fmus/<kind>_controller/model.c) both call these, so the two cannot drift apart. */
#ifndef HETCOV_LAWS_H
#define HETCOV_LAWS_H

/* Single integrator (thesis eq. 3.3): the velocity command u = -k (p - C). */
void hc_single_integrator_law(double k, double x, double y, double x_ref, double y_ref,
                              double *ux, double *uy);
const char *hc_check_single_integrator(double k);

/* Double integrator (thesis eq. 3.4): the acceleration command u = -k1 M (p - C) - k2 p'. */
void hc_double_integrator_law(double k1, double k2, double mass, double x, double y, double vx, double vy,
                              double x_ref, double y_ref, double *ax, double *ay);
const char *hc_check_double_integrator(double k1, double k2);

/* Unicycle: the speed and turn-rate commands (v, omega) of one of three laws, then the limits
 *   law 0, polar (thesis eq. 3.7, after Aicardi et al.):
 *     rho = |C - p|, theta = atan2(C_y - y, C_x - x), alpha = wrap(theta - phi),
 *     v = gamma cos(alpha) rho, omega = k3 alpha + gamma cos(alpha) (sin(alpha)/alpha) (alpha + h theta)
 *   law 1, projection (thesis eq. 3.5-3.6): f = C - p, v = (cos phi, sin phi) . f,
 *     omega = (-sin phi, cos phi) . f
 *   law 2, simulink: the polar law as the thesis' Simulink chart computes it, alpha = theta - phi NOT
 *     wrapped (phi is the unwrapped heading) and omega = 2 k3 alpha + gamma cos(alpha) (sin(alpha)/alpha)
 *     (alpha + h theta); within HC_REST_RADIUS theta = atan2(0, 0) = 0, so the agent turns on the spot
 *     towards heading 0 as the chart does. sin(alpha)/alpha -> 1 at alpha = 0 (the chart divides by
 *     alpha).
 * then |omega| <= omega_max and |v| <= v_max (a limit <= 0 means unlimited). Within HC_REST_RADIUS of
 * the setpoint v = omega = 0 (polar, projection). */
#define HC_REST_RADIUS 1e-9

typedef struct {
    int law;                          /* 0 polar, 1 projection, 2 simulink */
    double k3, gamma, h, omega_max, v_max;
} HcUnicycleGains;

void hc_unicycle_law(const HcUnicycleGains *g, double x, double y, double phi, double x_ref, double y_ref,
                     double *v, double *omega);
/* the gains as parameters: `law` is the FMU parameter `controller` (a double) */
const char *hc_check_unicycle(double law, double k3, double gamma, double h, double v_max);

#endif
