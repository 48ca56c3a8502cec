/* The Gaussian boundary terms of every (segment, component) pair in one pass (geometry/moments.py).
 *
 * Pair p = s K + k: segment s from A to B, component k with mean mu_k and Cholesky factor
 * L_k = [[l00, 0], [l10, l11]]. In the component's whitened frame z = L^-1 (x - mu) the segment runs
 * from a to b at distance h from the origin, positions sa < sb along its line. The six basis terms
 * (moments.py: BASIS) are written to rows[j * P + p] (P = S K), exactly as moments._segment_basis
 * computes them: the T part difference and I0 by the first Gauss-Legendre rule whose limits
 * (tau = ell / h, alpha = ell max(|sa|, |sb|) / 2) hold, in the same operations and order. A pair
 * farther than sqrt(cutoff2) from the mean gets zeros; a pair no rule takes is left zero and listed in
 * todo (the caller computes it with Owen's T). Returns the number of pairs listed. */
#include <math.h>
#include <stddef.h>

#define TWO_PI 6.283185307179586          /* 2 pi in double, as numpy's 2.0 * np.pi */

size_t hc_segment_basis(size_t S, size_t K, const double *seg, const double *mean, const double *chol,
                        double cutoff2, size_t n_rules, const long *rule_start, const long *rule_nodes,
                        const double *nodes, const double *weights, const double *tau_max,
                        const double *alpha_max, double *rows, long *todo) {
    size_t P = S * K, n_todo = 0, s, k, r;
    for (s = 0; s < S; s++) {
        const double *g = seg + 4 * s;
        for (k = 0; k < K; k++) {
            size_t p = s * K + k;
            double mx = mean[2 * k], my = mean[2 * k + 1];
            double l00 = chol[3 * k], l10 = chol[3 * k + 1], l11 = chol[3 * k + 2];
            double i00 = 1.0 / l00, i11 = 1.0 / l11;
            double ax = (g[0] - mx) * i00;
            double ay = (g[1] - my - l10 * ax) * i11;
            double bx = (g[2] - mx) * i00;
            double by = (g[3] - my - l10 * bx) * i11;
            double dx = bx - ax, dy = by - ay;
            double ell = sqrt(dx * dx + dy * dy);
            double ux = dx / ell, uy = dy / ell;
            double sa = ax * ux + ay * uy;
            double sb = sa + ell;
            double c = ux * ay - uy * ax;
            double h = fabs(c);
            double a2 = ax * ax + ay * ay, b2 = bx * bx + by * by;
            double rmin2 = sa > 0 ? a2 : (sb < 0 ? b2 : h * h);
            double tau, alpha, tdiff = 0.0, i0 = 0.0;
            int done = 0;
            for (r = 0; r < 6; r++) rows[r * P + p] = 0.0;
            if (!(rmin2 < cutoff2)) continue;          /* far, or a zero-length segment (NaN) */
            tau = (sb - sa) / h;                  /* the length as moments._line_integrals has it */
            alpha = 0.5 * (sb - sa) * (fabs(sa) > fabs(sb) ? fabs(sa) : fabs(sb));
            for (r = 0; r < n_rules && !done; r++) {
                const double *x = nodes + rule_start[r], *w = weights + rule_start[r];
                double half, mid, line = 0.0, pole = 0.0, hh, eh;
                long j;
                if (!(tau <= tau_max[r] && alpha <= alpha_max[r])) continue;
                half = 0.5 * (sb - sa);
                mid = 0.5 * (sa + sb);
                hh = h * h;
                for (j = 0; j < rule_nodes[r]; j++) {
                    double v = x[j] * half;
                    double e;
                    v += mid;
                    v *= v;
                    e = exp(-0.5 * v);
                    line += w[j] * e;
                    pole += w[j] * (e / (v + hh));
                }
                eh = exp(-0.5 * h * h) * (half / TWO_PI);
                tdiff = h * eh * pole;
                i0 = eh * line;
                done = 1;
            }
            if (!done) {
                todo[n_todo++] = (long)p;
                continue;
            }
            {
                double i1 = (exp(-0.5 * a2) - exp(-0.5 * b2)) * (1.0 / TWO_PI);
                double lx = (ax - sa * ux) * i0 + ux * i1;
                double ly = (ay - sa * uy) * i0 + uy * i1;
                double sign = c > 0 ? 1.0 : (c < 0 ? -1.0 : 0.0);
                rows[p] = sign * tdiff;
                rows[P + p] = -uy * i0;
                rows[2 * P + p] = ux * i0;
                rows[3 * P + p] = -uy * lx;
                rows[4 * P + p] = 0.5 * (ux * lx - uy * ly);
                rows[5 * P + p] = ux * ly;
            }
        }
    }
    return n_todo;
}
