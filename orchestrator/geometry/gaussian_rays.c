/* The radial integrals of a Gaussian mixture along rays, in one pass (density/gaussian.py:
 * gaussian_ray_moments, whose numpy path computes the same terms):
 *
 *   out[3 i + j - 1] = sum_k w_k / (2 pi l00 l11) int_0^R_i rho^j exp(-|z_ik + rho v_ik|^2 / 2) d rho,
 *
 * j = 1, 2, 3, with z_ik = L_k^-1 (o_i - mu_k) and v_ik = L_k^-1 u_i the whitened origin and direction
 * (L_k = [[l00, 0], [l10, l11]]). Rays at least `short_len` standard deviations long (R sqrt(a)) by
 * the closed forms (erfc on either tail), shorter ones by the n-point Gauss-Legendre rule (x, wt) on
 * [0, R]. */
#include <math.h>
#include <stddef.h>

#define SQRT_PI 1.7724538509055160
#define TWO_PI 6.283185307179586

void hc_gaussian_rays(size_t m, size_t K, const double *o, const double *cs, const double *sn,
                      const double *R, const double *w, const double *mean, const double *chol,
                      double short_len, size_t n, const double *x, const double *wt, double *out) {
    size_t i, k, q;
    for (i = 0; i < m; i++) {
        double ox = o[2 * i], oy = o[2 * i + 1], c = cs[i], s = sn[i], Ri = R[i];
        double s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (k = 0; k < K; k++) {
            double l00 = chol[3 * k], l10 = chol[3 * k + 1], l11 = chol[3 * k + 2];
            double z0 = (ox - mean[2 * k]) / l00;
            double z1 = (oy - mean[2 * k + 1] - l10 * z0) / l11;
            double v0 = c / l00;
            double v1 = (s - l10 * v0) / l11;
            double a = v0 * v0 + v1 * v1, b = z0 * v0 + z1 * v1;
            double cross = z0 * v1 - z1 * v0, e = cross * cross / a;
            double scale = w[k] / (TWO_PI * l00 * l11), j1 = 0.0, j2 = 0.0, j3 = 0.0;
            if (Ri * sqrt(a) < short_len) {
                for (q = 0; q < n; q++) {
                    double rho = 0.5 * Ri * (1.0 + x[q]);
                    double q0 = z0 + rho * v0, q1 = z1 + rho * v1;
                    double f = exp(-0.5 * (q0 * q0 + q1 * q1)) * (0.5 * Ri * wt[q]);
                    j1 += f * rho;
                    j2 += f * rho * rho;
                    j3 += f * rho * rho * rho;
                }
            } else {
                double rho0 = -b / a, kk = sqrt(0.5 * a);
                double x0 = -rho0, x1 = Ri - rho0, y0 = kk * x0, y1 = kk * x1;
                double E0 = erfc(fabs(y0)), E1 = erfc(fabs(y1));
                double g0 = (y0 >= 0 ? E0 - E1 : (y1 <= 0 ? E1 - E0 : 2.0 - E0 - E1)) * (SQRT_PI / 2 / kk);
                double e0 = exp(-y0 * y0), e1 = exp(-y1 * y1);
                double g1 = (e0 - e1) / a;
                double g2 = (x0 * e0 - x1 * e1 + g0) / a;
                double g3 = (x0 * x0 * e0 - x1 * x1 * e1 + 2.0 * g1) / a;
                double r = rho0, ee = exp(-0.5 * e);
                j1 = (g1 + r * g0) * ee;
                j2 = (g2 + 2 * r * g1 + r * r * g0) * ee;
                j3 = (g3 + 3 * r * g2 + 3 * r * r * g1 + r * r * r * g0) * ee;
            }
            s1 += scale * j1;
            s2 += scale * j2;
            s3 += scale * j3;
        }
        out[3 * i] = s1;
        out[3 * i + 1] = s2;
        out[3 * i + 2] = s3;
    }
}
