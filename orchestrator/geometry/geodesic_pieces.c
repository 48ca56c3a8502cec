/* The angular pieces of every source's geodesic subcell in one C pass: the same steps as
 * geometry/geodesic_cells.py's numpy path (_all_pieces), source by source.
 *
 * Sources t = 0..T-1 at pos[t] with weight w[t]; active[t] says whether t has a subcell, whose
 * directions are the arc [lo[t], lo[t] + size[t]] (a full turn for an agent, a shadow wedge for a
 * reflex vertex). Edges a -> b with the interior on the left, unit normals n into Q.
 * allowed[s * T + t]: t may tie s (the caller's candidate ties). Every constraint is
 * rho = L / (A + B cos th + C sin th). Output rows (source, th0, th1, L, A, B, C, the other source
 * of a tie or -1 for an edge); returns their number, or -1 when `cap` rows do not suffice. */
#include <math.h>
#include <stdlib.h>

#define TWO_PI 6.283185307179586
#define PI 3.141592653589793
#define TANGENT 1e-8

static double wrap(double th, double lo)
{
    double d = fmod(th - lo, TWO_PI);
    if (d < 0) d += TWO_PI;
    return d;
}

/* theta with a + b cos theta + c sin theta = 0 (near-double roots count, at the double root), and
 * their cosines and sines; returns their number (0 or 2) */
static int roots_cs(double a, double b, double c, double *th, double *cs, double *sn)
{
    double r = sqrt(b * b + c * c), q, s;
    if (!(r > 0)) return 0;
    if (fabs(1.0 - fabs(a) / r) < TANGENT) { q = a < 0 ? 1.0 : -1.0; s = 0.0; }
    else if (r > fabs(a)) { q = -a / r; s = sqrt(1.0 - q * q); }
    else return 0;
    double cp = b / r, sp = c / r;
    cs[0] = cp * q - sp * s; sn[0] = sp * q + cp * s;
    cs[1] = cp * q + sp * s; sn[1] = sp * q - cp * s;
    if (th) {
        th[0] = atan2(sn[0], cs[0]);
        th[1] = atan2(sn[1], cs[1]);
    }
    return 2;
}

static int roots(double a, double b, double c, double *out)
{
    double cs[2], sn[2];
    return roots_cs(a, b, c, out, cs, sn);
}

static void sort(double *a, int n)            /* quicksort, insertion sort below 16 */
{
    while (n > 16) {
        double p = a[n / 2], t;
        int i = 0, j = n - 1;
        while (i <= j) {
            while (a[i] < p) i++;
            while (a[j] > p) j--;
            if (i <= j) { t = a[i]; a[i] = a[j]; a[j] = t; i++; j--; }
        }
        if (j + 1 < n - i) { sort(a, j + 1); a += i; n -= i; }
        else { sort(a + i, n - i); n = j + 1; }
    }
    for (int i = 1; i < n; i++) {
        double v = a[i];
        int j = i - 1;
        while (j >= 0 && a[j] > v) { a[j + 1] = a[j]; j--; }
        a[j + 1] = v;
    }
}

static double orient(double ax, double ay, double bx, double by, double cx, double cy)
{
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

static int sees(const double *p, double x, double y, int nE, const double *ea, const double *eb)
{
    for (int e = 0; e < nE; e++) {
        double ax = ea[2 * e], ay = ea[2 * e + 1], bx = eb[2 * e], by = eb[2 * e + 1];
        double o1 = orient(p[0], p[1], x, y, ax, ay), o2 = orient(p[0], p[1], x, y, bx, by);
        double o3 = orient(ax, ay, bx, by, p[0], p[1]), o4 = orient(ax, ay, bx, by, x, y);
        if (o1 * o2 < 0 && o3 * o4 < 0) return 0;
    }
    return 1;
}

/* sorted breakpoints in [0, size] (relative to lo), both ends included; returns the count */
static int arrange(double *c, int n, double lo, double size)
{
    int k = 0;
    for (int i = 0; i < n; i++) {
        double d = wrap(c[i], lo);
        if (d < size) c[k++] = d;
    }
    c[k++] = 0.0;
    c[k++] = size;
    sort(c, k);
    return k;
}

long hc_geodesic_pieces(long T, const double *pos, const double *w, const long *active,
                        const unsigned char *allowed, const double *lo_, const double *size_, long nE,
                        const double *ea, const double *eb, const double *en, double edge_eps,
                        double eps, double *out, long cap)
{
    double *eL = malloc(sizeof(double) * nE * 5), *eB = eL + nE, *eC = eB + nE, *elo = eC + nE,
           *esz = elo + nE;
    int *ekeep = malloc(sizeof(int) * (nE + 2 * T + 8));
    int *reach = ekeep + nE;
    int *tid = reach + T;
    double *tL = malloc(sizeof(double) * T * 4), *tA = tL + T, *tB = tA + T, *tC = tB + T;
    /* stage 1 has at most nE (nE - 1) + 2 nE breakpoints, so as many runs; stage 2 adds 2 per tie
     * pair and 2 per (run, tie) */
    const long NV = nE * (nE + 1) + 4, MAXC = NV + 2 * T * T + 2 * NV * T + 8;
    double *cuts = malloc(sizeof(double) * MAXC);
    double *v0 = malloc(sizeof(double) * NV * 6), *v1 = v0 + NV, *vc0 = v1 + NV, *vs0 = vc0 + NV,
           *vc1 = vs0 + NV, *vs1 = vc1 + NV;
    int *vlab = malloc(sizeof(int) * NV);
    unsigned char *dead = malloc(T + 1);                /* ties found invalid at one midpoint */
    long count = 0;
    if (!eL || !ekeep || !tL || !cuts || !v0 || !vlab || !dead) { count = -1; goto done; }
    for (long s = 0; s < T; s++) {
        if (!active[s]) continue;
        const double sx = pos[2 * s], sy = pos[2 * s + 1], lo = lo_[s], size = size_[s];
        /* 1. the visibility polygon */
        int nc = 0;
        for (int e = 0; e < nE; e++) {
            double l = en[2 * e] * (ea[2 * e] - sx) + en[2 * e + 1] * (ea[2 * e + 1] - sy);
            ekeep[e] = l < -edge_eps;
            eL[e] = -l; eB[e] = -en[2 * e]; eC[e] = -en[2 * e + 1];
            elo[e] = atan2(ea[2 * e + 1] - sy, ea[2 * e] - sx);
            esz[e] = wrap(atan2(eb[2 * e + 1] - sy, eb[2 * e] - sx), elo[e]);
            if (ekeep[e]) { cuts[nc++] = elo[e]; cuts[nc++] = elo[e] + esz[e]; }
        }
        for (int i = 0; i < nE; i++) {
            if (!ekeep[i]) continue;
            for (int j = i + 1; j < nE; j++) {
                if (!ekeep[j]) continue;
                if (nc + 2 > MAXC - 2) { count = -1; goto done; }
                nc += roots(0.0, eL[i] * eB[j] - eL[j] * eB[i], eL[i] * eC[j] - eL[j] * eC[i], cuts + nc);
            }
        }
        nc = arrange(cuts, nc, lo, size);
        int nv = 0;                          /* runs of the same lowest edge (-1: the ray leaves Q) */
        for (int i = 0; i + 1 < nc; i++) {
            double t0 = cuts[i], t1 = cuts[i + 1];
            if (!(t1 > t0)) continue;
            double mid = lo + 0.5 * (t0 + t1), cs = cos(mid), sn = sin(mid), best = INFINITY;
            int lab = -1;
            for (int e = 0; e < nE; e++) {
                if (!ekeep[e] || wrap(mid, elo[e]) > esz[e]) continue;
                double den = eB[e] * cs + eC[e] * sn;
                if (den > 0 && eL[e] / den < best) { best = eL[e] / den; lab = e; }
            }
            if (nv && vlab[nv - 1] == lab && v1[nv - 1] == t0) v1[nv - 1] = t1;
            else { v0[nv] = t0; v1[nv] = t1; vlab[nv] = lab; nv++; }
        }
        for (int v = 0; v < nv; v++) {
            vc0[v] = cos(lo + v0[v]); vs0[v] = sin(lo + v0[v]);
            vc1[v] = cos(lo + v1[v]); vs1[v] = sin(lo + v1[v]);
        }
        /* 2. ties whose hyperbola enters the visibility polygon */
        int m = 0;
        for (long t = 0; t < T; t++) {
            if (t == s || !active[t] || !allowed[s * T + t]) continue;
            double dx = pos[2 * t] - sx, dy = pos[2 * t + 1] - sy, D = sqrt(dx * dx + dy * dy), dl = w[s] - w[t];
            if (!(D - fabs(dl) > eps)) continue;
            double L = 0.5 * (D - dl) * (D + dl);
            int in = 0;
            for (int v = 0; v < nv && !in; v++) {
                if (vlab[v] < 0) continue;
                int e = vlab[v];
                double ga = eL[e] * dl, gb = eL[e] * dx - L * eB[e], gc = eL[e] * dy - L * eC[e];
                double c0 = vc0[v], s0 = vs0[v], c1 = vc1[v], s1 = vs1[v];
                double g = fmax(ga + gb * c0 + gc * s0, ga + gb * c1 + gc * s1);
                /* the maximum of gb cos + gc sin, at the direction (gb, gc), inside the run (< pi) */
                if (c0 * gc - s0 * gb >= 0 && gb * s1 - gc * c1 >= 0) g = ga + hypot(gb, gc);
                in = g > 0;
            }
            if (!in) continue;
            tid[m] = (int)t; tL[m] = L; tA[m] = dl; tB[m] = dx; tC[m] = dy; m++;
        }
        /* 3. the subcell: R = min(R_vis, the valid ties) */
        nc = 0;
        for (int v = 0; v < nv; v++) cuts[nc++] = lo + v0[v];
        for (int v = 0; v < nv; v++) {
            if (vlab[v] < 0) continue;
            int e = vlab[v];
            for (int k = 0; k < m; k++) {
                double r2[2];
                int nr = roots(eL[e] * tA[k], eL[e] * tB[k] - tL[k] * eB[e], eL[e] * tC[k] - tL[k] * eC[e], r2);
                for (int q = 0; q < nr; q++)
                    if (wrap(r2[q], lo + v0[v]) < v1[v] - v0[v]) {
                        if (nc >= MAXC - 2) { count = -1; goto done; }
                        cuts[nc++] = r2[q];
                    }
            }
        }
        double r_far = 0.0;                     /* the visibility polygon's largest radius */
        for (int v = 0; v < nv; v++) {
            if (vlab[v] < 0) continue;
            int e = vlab[v];
            double d0 = eB[e] * vc0[v] + eC[e] * vs0[v], d1 = eB[e] * vc1[v] + eC[e] * vs1[v];
            if (d0 > 0) r_far = fmax(r_far, eL[e] / d0);
            if (d1 > 0) r_far = fmax(r_far, eL[e] / d1);
        }
        for (int i = 0; i < m; i++)
            for (int j = i + 1; j < m; j++) {
                double r2[2], c2[2], s2[2];
                int nr = roots_cs(tL[i] * tA[j] - tL[j] * tA[i], tL[i] * tB[j] - tL[j] * tB[i],
                                  tL[i] * tC[j] - tL[j] * tC[i], NULL, c2, s2);
                for (int q = 0; q < nr; q++) {
                    double cs = c2[q], sn = s2[q], low = INFINITY, vis = 0;
                    for (int k = 0; k < m; k++) {
                        double den = tA[k] + tB[k] * cs + tC[k] * sn;
                        if (den > 0 && tL[k] / den < low) low = tL[k] / den;
                    }
                    if (!(low <= r_far * (1 + 1e-9))) continue;
                    r2[q] = atan2(s2[q], c2[q]);
                    double th = lo + wrap(r2[q], lo);
                    for (int v = nv - 1; v >= 0; v--)
                        if (v0[v] <= th - lo) {
                            if (vlab[v] >= 0) {
                                int e = vlab[v];
                                vis = eL[e] / (eB[e] * cs + eC[e] * sn);
                            }
                            break;
                        }
                    if (low <= vis * (1 + 1e-9)) {
                        if (nc >= MAXC - 2) { count = -1; goto done; }
                        cuts[nc++] = r2[q];
                    }
                }
            }
        nc = arrange(cuts, nc, lo, size);
        long first = count;
        for (int i = 0; i + 1 < nc; i++) {
            double t0 = cuts[i], t1 = cuts[i + 1];
            if (!(t1 > t0)) continue;
            double mid = lo + 0.5 * (t0 + t1), cs = cos(mid), sn = sin(mid);
            int v = nv - 1;
            while (v > 0 && v0[v] > 0.5 * (t0 + t1)) v--;
            if (vlab[v] < 0) continue;
            int e = vlab[v], lab = -1 - e;
            double rv = eL[e] / (eB[e] * cs + eC[e] * sn), rho = rv;
            for (int k = 0; k < m; k++) dead[k] = 0;
            for (;;) {
                double best = INFINITY;
                int kb = -1;
                for (int k = 0; k < m; k++) {
                    if (dead[k]) continue;
                    double den = tA[k] + tB[k] * cs + tC[k] * sn;
                    if (den > 0 && tL[k] / den < best) { best = tL[k] / den; kb = k; }
                }
                if (kb < 0 || !(best < rv)) break;
                int t = tid[kb];
                double x = sx + best * cs, y = sy + best * sn;
                if (sees(pos + 2 * t, x, y, (int)nE, ea, eb) && (size_[t] >= TWO_PI ||
                    wrap(atan2(y - pos[2 * t + 1], x - pos[2 * t]), lo_[t]) <= size_[t])) {
                    rho = best; lab = kb;
                    break;
                }
                dead[kb] = 1;
            }
            (void)rho;
            if (count > first && (long)out[8 * (count - 1) + 7] == lab + 1000000 &&
                out[8 * (count - 1) + 2] == lo + t0) {
                out[8 * (count - 1) + 2] = lo + t1;
                continue;
            }
            if (count >= cap) { count = -1; goto done; }
            double *row = out + 8 * count;
            row[0] = (double)s; row[1] = lo + t0; row[2] = lo + t1;
            if (lab >= 0) { row[3] = tL[lab]; row[4] = tA[lab]; row[5] = tB[lab]; row[6] = tC[lab]; }
            else { row[3] = eL[e]; row[4] = 0.0; row[5] = eB[e]; row[6] = eC[e]; }
            row[7] = (double)(lab + 1000000);
            count++;
        }
        for (long r = first; r < count; r++) {
            long lab = (long)out[8 * r + 7];
            out[8 * r + 7] = lab >= 1000000 ? (double)tid[lab - 1000000] : -1.0;
        }
    }
done:
    free(eL); free(ekeep); free(tL); free(cuts); free(v0); free(vlab); free(dead);
    return count;
}
