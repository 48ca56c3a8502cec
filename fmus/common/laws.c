/* The inner-controller laws (see laws.h). */
#include "laws.h"

#include "fmi2_wrapper.h"

void hc_single_integrator_law(double k, double x, double y, double x_ref, double y_ref,
                              double *ux, double *uy) {
    *ux = -k * (x - x_ref);
    *uy = -k * (y - y_ref);
}

const char *hc_check_single_integrator(double k) {
    return k >= 0.0 ? NULL : "k must be >= 0";
}

void hc_double_integrator_law(double k1, double k2, double mass, double x, double y, double vx, double vy,
                              double x_ref, double y_ref, double *ax, double *ay) {
    double gain = k1 * mass;
    *ax = -gain * (x - x_ref) - k2 * vx;
    *ay = -gain * (y - y_ref) - k2 * vy;
}

const char *hc_check_double_integrator(double k1, double k2) {
    if (!(k1 >= 0.0)) return "k1 must be >= 0";
    if (!(k2 >= 0.0)) return "k2 must be >= 0";
    return NULL;
}

static double sinc(double a) {
    return a == 0.0 ? 1.0 : sin(a) / a;
}

void hc_unicycle_law(const HcUnicycleGains *g, double x, double y, double phi, double x_ref, double y_ref,
                     double *v, double *omega) {
    double fx = x_ref - x, fy = y_ref - y;
    double rho = hypot(fx, fy);
    double u, w;
    if (g->law == 2) {
        double theta = rho > HC_REST_RADIUS ? atan2(fy, fx) : 0.0;   /* also catches NaN */
        double alpha = theta - phi;
        double ca = cos(alpha);
        u = rho > HC_REST_RADIUS ? g->gamma * ca * rho : 0.0;
        w = 2.0 * g->k3 * alpha + g->gamma * ca * sinc(alpha) * (alpha + g->h * theta);
    } else if (!(rho > HC_REST_RADIUS)) {  /* also catches NaN */
        u = 0.0;
        w = 0.0;
    } else if (g->law == 1) {
        double c = cos(phi), s = sin(phi);
        u = c * fx + s * fy;
        w = -s * fx + c * fy;
    } else {
        double theta = atan2(fy, fx);
        double alpha = hc_wrap_angle(theta - phi);
        double ca = cos(alpha);
        u = g->gamma * ca * rho;
        w = g->k3 * alpha + g->gamma * ca * sinc(alpha) * (alpha + g->h * theta);
    }
    *v = hc_clamp(u, g->v_max);
    *omega = hc_clamp(w, g->omega_max);
}

const char *hc_check_unicycle(double law, double k3, double gamma, double h, double v_max) {
    if (law != 0.0 && law != 1.0 && law != 2.0)
        return "controller must be 0 (polar), 1 (projection) or 2 (simulink)";
    if (!(v_max >= 0.0)) return "v_max must be >= 0 (0: unlimited)";
    if (!(k3 >= 0.0 && gamma >= 0.0 && h >= 0.0)) return "k3, gamma and h must be >= 0";
    return NULL;
}
