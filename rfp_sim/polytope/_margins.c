/*
 * The margins of logged states (rfp_sim.polytope.residual_margins) on their generic path,
 * compiled: per state J (3, n), tau (n,), f (3,) the closed forms the NumPy routines evaluate
 * (rfp_sim/polytope/compiled_margins.py binds it through ctypes; the NumPy routines stay the
 * reference the tests compare it with):
 *
 *   exact ball      r = min_i min(tau_i - lo_i, hi_i - tau_i) / |J_i|
 *   pinv ball       r = min_p (sum_k r_k |w_p . J_k| - |w_p . J delta|) / |J J^T w_p|,
 *                   w_p = J_i x J_j over the pairs i < j that are facets
 *   admissible      lo - tol <= tau - J^T f <= hi + tol
 *   directional     the exit of the ray along f / |f| from the exact rows and the pinv
 *                   facet rows (NaN where f = 0, or when not asked for)
 *
 * with r_k = (hi_k - lo_k) / 2 and delta = tau - (hi + lo) / 2. A state off the generic path
 * is flagged for the NumPy routines, which hold the rules for it: a non-finite input,
 * J = 0, a near-singular J J^T, or a pinv radius that is not finite. A negligible column of J
 * (|J_i| <= ZERO_ROW_RTOL max_j |J_j|: a joint axis through the EE point) follows the NumPy
 * routines' zero-row rule. Compiled without fused multiply-adds (setup.py).
 */
#include "../_compiled.h"

#include <math.h>


typedef struct {
    double zero_row_rtol;  /* halfspaces.ZERO_ROW_RTOL */
    double parallel_rtol;  /* zonotope.PARALLEL_RTOL */
    double gram_rtol;      /* pinv_ball.GRAM_RTOL */
    double tol;            /* admissibility slack [N m] */
} Tolerances;

static double norm3(const double *x) { return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]); }

static double dot3(const double *x, const double *y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
}

/* 1 if the state is on the generic path (outputs written), 0 if it is left to NumPy. */
static int one_state(int n, const double *J, const double *tau, const double *lo,
                     const double *hi, const double *f, int directional, const Tolerances *t,
                     double *exact, double *pinv, unsigned char *inside, double *along_exact,
                     double *along_pinv) {
    double col[RFP_MAX_JOINTS][3], norms[RFP_MAX_JOINTS], half[RFP_MAX_JOINTS];
    int used[RFP_MAX_JOINTS];
    double largest = 0.0, jd[3] = {0.0, 0.0, 0.0}, gram[3][3];
    for (int k = 0; k < n; ++k) {
        col[k][0] = J[k];
        col[k][1] = J[n + k];
        col[k][2] = J[2 * n + k];
        norms[k] = norm3(col[k]);
        if (!isfinite(norms[k]) || !isfinite(tau[k])) return 0;
        if (norms[k] > largest) largest = norms[k];
        half[k] = 0.5 * (hi[k] - lo[k]);
    }
    if (!(isfinite(f[0]) && isfinite(f[1]) && isfinite(f[2])) || largest == 0.0) return 0;
    /* exact ball and admissibility; a negligible column's two rows count as zero rows: void,
     * or -inf when their b is below -ZERO_ROW_RTOL max_j |b_j| (halfspaces.row_distances) */
    double r_exact = INFINITY, b_scale = 0.0;
    int ok_inside = 1;
    for (int k = 0; k < n; ++k) {
        used[k] = norms[k] > t->zero_row_rtol * largest;
        if (fabs(tau[k] - lo[k]) > b_scale) b_scale = fabs(tau[k] - lo[k]);
        if (fabs(hi[k] - tau[k]) > b_scale) b_scale = fabs(hi[k] - tau[k]);
    }
    for (int k = 0; k < n; ++k) {
        const double b_below = tau[k] - lo[k], b_above = hi[k] - tau[k];
        double below, above;
        if (used[k]) {
            below = b_below / norms[k];
            above = b_above / norms[k];
        } else {
            below = b_below < -t->zero_row_rtol * b_scale ? -INFINITY : INFINITY;
            above = b_above < -t->zero_row_rtol * b_scale ? -INFINITY : INFINITY;
        }
        if (below < r_exact) r_exact = below;
        if (above < r_exact) r_exact = above;
        const double need = tau[k] - dot3(col[k], f);
        if (!(need >= lo[k] - t->tol && need <= hi[k] + t->tol)) ok_inside = 0;
    }
    /* J J^T and J delta */
    for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
            double s = 0.0;
            for (int k = 0; k < n; ++k) s += J[a * n + k] * J[b * n + k];
            gram[a][b] = s;
        }
    }
    for (int k = 0; k < n; ++k) {
        const double delta = tau[k] - 0.5 * (hi[k] + lo[k]);
        for (int a = 0; a < 3; ++a) jd[a] += J[a * n + k] * delta;
    }
    const double det = gram[0][0] * (gram[1][1] * gram[2][2] - gram[1][2] * gram[2][1]) -
                       gram[0][1] * (gram[1][0] * gram[2][2] - gram[1][2] * gram[2][0]) +
                       gram[0][2] * (gram[1][0] * gram[2][1] - gram[1][1] * gram[2][0]);
    const double trace = (gram[0][0] + gram[1][1] + gram[2][2]) / 3.0;
    if (!(det > t->gram_rtol * trace * trace * trace)) return 0;  /* the spectral path */
    /* the direction of f */
    int pushed = directional && (f[0] != 0.0 || f[1] != 0.0 || f[2] != 0.0);
    double u[3] = {0.0, 0.0, 0.0};
    if (pushed) {
        double peak = fabs(f[0]);
        if (fabs(f[1]) > peak) peak = fabs(f[1]);
        if (fabs(f[2]) > peak) peak = fabs(f[2]);
        double s[3] = {f[0] / peak, f[1] / peak, f[2] / peak};
        const double len = norm3(s);
        for (int a = 0; a < 3; ++a) u[a] = s[a] / len;
    }
    /* pinv facets */
    double r_pinv = INFINITY, exit_pinv = INFINITY;
    for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) {
            const double *ci = col[i], *cj = col[j];
            const double w[3] = {ci[1] * cj[2] - ci[2] * cj[1], ci[2] * cj[0] - ci[0] * cj[2],
                                 ci[0] * cj[1] - ci[1] * cj[0]};
            if (!(norm3(w) > t->parallel_rtol * (norms[i] * norms[j]))) continue;
            double spread = 0.0;
            for (int k = 0; k < n; ++k) spread += fabs(dot3(w, col[k])) * half[k];
            const double shift = dot3(w, jd);
            double normal[3];
            for (int a = 0; a < 3; ++a) normal[a] = dot3(gram[a], w);
            const double normal_len = norm3(normal);
            const double value = (spread - fabs(shift)) / normal_len;
            if (value < r_pinv) r_pinv = value;
            if (pushed) {
                const double d = dot3(normal, u);
                double exit_p;
                if (fabs(d) > t->zero_row_rtol * normal_len) {
                    const double sign = d > 0.0 ? 1.0 : -1.0;
                    exit_p = spread - sign * shift < 0.0 ? -INFINITY
                                                         : (spread + sign * shift) / fabs(d);
                } else {
                    exit_p = spread - fabs(shift) < 0.0 ? -INFINITY : INFINITY;
                }
                if (exit_p < exit_pinv) exit_pinv = exit_p;
            }
        }
    }
    if (!isfinite(r_pinv)) return 0;
    *exact = r_exact;
    *pinv = r_pinv;
    *inside = (unsigned char)ok_inside;
    if (pushed) {
        double exit_exact = INFINITY;
        for (int k = 0; k < n; ++k) {
            const double s = dot3(col[k], u), bound = t->zero_row_rtol * norms[k];
            const double below = tau[k] - lo[k], above = hi[k] - tau[k];
            double value;
            /* row +J_k (b = tau - lo) bounds the ray when s > bound, row -J_k when -s > bound;
             * a negligible row never does (directional.ray_exit) */
            value = used[k] && s > bound ? below / s : (below < 0.0 ? -INFINITY : INFINITY);
            if (value < exit_exact) exit_exact = value;
            value = used[k] && -s > bound ? above / -s : (above < 0.0 ? -INFINITY : INFINITY);
            if (value < exit_exact) exit_exact = value;
        }
        *along_exact = exit_exact;
        *along_pinv = exit_pinv;
    } else {
        *along_exact = NAN;
        *along_pinv = NAN;
    }
    return 1;
}

/* The margins of `rows` states; fallback[r] = 1 marks a state left to the NumPy routines
 * (its outputs are not written). Returns the number of such states, or -1 if n is too big. */
RFP_EXPORT int rfp_state_margins(int rows, int n, const double *J, const double *tau,
                                 const double *lo, const double *hi, const double *f,
                                 int directional, const Tolerances *t, double *exact,
                                 double *pinv, unsigned char *inside, double *along_exact,
                                 double *along_pinv, unsigned char *fallback) {
    if (n > RFP_MAX_JOINTS) return -1;
    int left = 0;
    for (int r = 0; r < rows; ++r) {
        const int done = one_state(n, J + (size_t)r * 3 * n, tau + (size_t)r * n, lo, hi,
                                   f + (size_t)r * 3, directional, t, exact + r, pinv + r,
                                   inside + r, along_exact + r, along_pinv + r);
        fallback[r] = (unsigned char)!done;
        left += !done;
    }
    return left;
}

/* The sizes of the structs the binding builds, checked before the first call. */
RFP_ABI(rfp_state_margins, (int)sizeof(Tolerances))

RFP_PYTHON_MODULE(_margins, "The compiled margins of rfp_sim.polytope.residual_margins "
                            "(through ctypes: see compiled_margins.py).")
