/*
 * Environment steps' summaries of their loops' rows, compiled (bound by
 * rfp_sim/env/step_summary.py, which holds the NumPy reference of the same values):
 *
 *   - over the block of physics rows k0 .. k1 - 1: the EE error of each row
 *     e_k = ||p_planned,k - p_k|| [m], whether any joint's command left [tau_lo, tau_hi] at
 *     each row and at each joint, the count of saturated (row, joint) cells, the sum of the
 *     errors (NumPy's pairwise order, so it rounds as np.add.reduce does), their maximum
 *     (NaN if one is) and the first row whose error is not <= the failure bound;
 *   - at the observed row: the flat observation [q, v, q_ref, v_ref, phase, p_planned - p,
 *     r_exact, r_pinv, f_last] (rfp_sim/env/observation.py's table), and as float32 with NaN
 *     replaced by 0 and clipped into the space's bounds; the norms of its EE error and of
 *     q_ref - q.
 *
 * rfp_step_summary does this for one environment's step, rfp_group_summary for a group of a
 * vector environment's sub-environments that each ran a whole action period.
 *
 * Every operation is the NumPy code's in its order (built without contraction), so the values
 * are the same up to the two norms, whose dot products NumPy leaves to BLAS.
 */
#include <math.h>
#include <stdint.h>

#include "../_compiled.h"

/* The summary's numbers per step: sum, max, first row over, saturated cells, two norms. */
#define RFP_SUMMARY_WIDTH 6

typedef struct {
    const double *ee_planned; /* (rows, 3) C-contiguous [m] */
    const double *ee;         /* rows of 3 [m], ee_stride doubles apart */
    const double *tau;        /* rows of n [N m] commanded */
    const double *q, *v, *q_ref, *v_ref; /* rows of n */
    const double *f_ext;      /* rows of 3 [N] */
    const double *tau_lo, *tau_hi; /* (n,) [N m] */
    const double *low, *high; /* (dim,) the flat observation's bounds */
    double *err;              /* (rows,) the block's EE errors, from index 0 */
    uint8_t *sat_row;         /* (rows,) any joint saturated at each row of the block */
    uint8_t *sat_joint;       /* (n,) a joint saturated at some row of the block */
    double *flat;             /* (dim,) */
    float *values;            /* (dim,) */
    double *out;              /* (RFP_SUMMARY_WIDTH,) */
    long long ee_stride, tau_stride, q_stride, v_stride, q_ref_stride, v_ref_stride,
        f_ext_stride;
    int rows;                 /* rows of each run array and of err, sat_row */
    int n;
    int dim;
    double bound_m;
} RfpStepRows;

/* np.add.reduce of a contiguous float64 array: NumPy's pairwise summation. */
static double pairwise_sum(const double *a, long long count) {
    if (count < 8) {
        double res = 0.;
        for (long long i = 0; i < count; ++i) res += a[i];
        return res;
    }
    if (count <= 128) {
        double r[8];
        long long i;
        for (int j = 0; j < 8; ++j) r[j] = a[j];
        for (i = 8; i < count - (count % 8); i += 8)
            for (int j = 0; j < 8; ++j) r[j] += a[i + j];
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < count; ++i) res += a[i];
        return res;
    }
    long long half = count / 2;
    half -= half % 8;
    return pairwise_sum(a, half) + pairwise_sum(a + half, count - half);
}

static void summarise_block(const RfpStepRows *r, int k0, int k1, double *err,
                            uint8_t *sat_row, uint8_t *sat_joint, double *out) {
    const int n = r->n;
    const long long count = k1 - k0;
    long long first = -1, cells = 0;
    double top = 0.;
    for (int i = 0; i < n; ++i) sat_joint[i] = 0;
    for (long long j = 0; j < count; ++j) {
        const long long k = k0 + j;
        const double *planned = r->ee_planned + 3 * k, *at = r->ee + k * r->ee_stride;
        const double dx = planned[0] - at[0], dy = planned[1] - at[1], dz = planned[2] - at[2];
        const double e = sqrt((dx * dx + dy * dy) + dz * dz);
        err[j] = e;
        if (first < 0 && !(e <= r->bound_m)) first = j;
        /* np.maximum.reduce: NaN once one is */
        top = j == 0 ? e : (isnan(top) || isnan(e) ? NAN : (e > top ? e : top));
        const double *tau = r->tau + k * r->tau_stride;
        uint8_t any = 0;
        for (int i = 0; i < n; ++i) {
            const uint8_t s = (uint8_t)((tau[i] < r->tau_lo[i]) | (tau[i] > r->tau_hi[i]));
            any |= s;
            sat_joint[i] |= s;
            cells += s;
        }
        sat_row[j] = any;
    }
    out[0] = pairwise_sum(err, count);
    out[1] = top;
    out[2] = (double)first;
    out[3] = (double)cells;
}

static double clipped(double x, double lo, double hi) {
    if (isnan(x)) x = 0.;
    if (x < lo) x = lo; /* np.maximum, then np.minimum: x is not NaN here */
    if (x > hi) x = hi;
    return x;
}

static void observe_row(const RfpStepRows *r, int row, int f_row, double phase, double exact,
                    double pinv, double *flat, float *values, double *out) {
    const int n = r->n;
    const double *parts[4] = {r->q + row * r->q_stride, r->v + row * r->v_stride,
                              r->q_ref + row * r->q_ref_stride,
                              r->v_ref + row * r->v_ref_stride};
    for (int p = 0; p < 4; ++p)
        for (int i = 0; i < n; ++i) flat[p * n + i] = parts[p][i];
    double *tail = flat + 4 * n;
    tail[0] = phase;
    const double *planned = r->ee_planned + 3 * (long long)row, *at = r->ee + row * r->ee_stride;
    for (int i = 0; i < 3; ++i) tail[1 + i] = planned[i] - at[i];
    tail[4] = exact;
    tail[5] = pinv;
    const double *f = f_row >= 0 ? r->f_ext + f_row * r->f_ext_stride : 0;
    for (int i = 0; i < 3; ++i) tail[6 + i] = f ? f[i] : 0.;
    for (int i = 0; i < r->dim; ++i)
        values[i] = (float)clipped(flat[i], r->low[i], r->high[i]);
    const double ex = tail[1], ey = tail[2], ez = tail[3];
    out[4] = sqrt((ex * ex + ey * ey) + ez * ez);
    double joints = 0.;
    for (int i = 0; i < n; ++i) {
        const double d = parts[2][i] - parts[0][i];
        joints += d * d;
    }
    out[5] = sqrt(joints);
}

static int refused(const RfpStepRows *r) {
    return r->n < 1 || r->n > RFP_MAX_JOINTS || r->dim != 4 * r->n + 9;
}

/* The block k0 .. k1 - 1 (none when k1 <= k0) and the observation at `row` under the force
 * of row `f_row` (-1: zero), into r's own buffers; 0, -1 for a layout it does not take, -2
 * for rows outside the run's. */
RFP_EXPORT int rfp_step_summary(const RfpStepRows *r, int k0, int k1, int row, int f_row,
                                double phase, double exact, double pinv) {
    if (refused(r)) return -1;
    if (k0 < 0 || k1 > r->rows || row < 0 || row >= r->rows || f_row < -1 ||
        f_row >= r->rows)
        return -2;
    if (k1 > k0) {
        summarise_block(r, k0, k1, r->err, r->sat_row, r->sat_joint, r->out);
    } else {
        for (int i = 0; i < r->n; ++i) r->sat_joint[i] = 0;
        r->out[0] = r->out[1] = r->out[3] = 0.;
        r->out[2] = -1.;
    }
    observe_row(r, row, f_row, phase, exact, pinv, r->flat, r->values, r->out);
    return 0;
}

/* rfp_step_summary of G sub-environments `rows[which[g]]` (one layout: n, dim; which[g] <
 * envs) that each ran the `steps` >= 1 rows from k0[g], observed at k0[g] + steps under the
 * force of the last row, into row g of err (G, steps), sat_row (G, steps), sat_joint (G, n),
 * out (G, RFP_SUMMARY_WIDTH) and values (G, dim); 0, -1 for a layout it does not take, -2
 * for rows or sub-environments out of range (nothing is written then). */
RFP_EXPORT int rfp_group_summary(const RfpStepRows *const *rows, int envs, const int *which,
                                 const int *k0, int count, int steps, const double *phase,
                                 const double *exact, const double *pinv, double *err,
                                 uint8_t *sat_row, uint8_t *sat_joint, double *out,
                                 float *values) {
    double flat[4 * RFP_MAX_JOINTS + 9];
    if (count < 1 || steps < 1) return -2;
    for (int g = 0; g < count; ++g)
        if (which[g] < 0 || which[g] >= envs) return -2;
    const int n = rows[which[0]]->n, dim = rows[which[0]]->dim;
    for (int g = 0; g < count; ++g) {
        const RfpStepRows *r = rows[which[g]];
        if (refused(r) || r->n != n || r->dim != dim) return -1;
        if (k0[g] < 0 || (long long)k0[g] + steps >= r->rows) return -2;
    }
    for (int g = 0; g < count; ++g) {
        const RfpStepRows *r = rows[which[g]];
        const int k1 = k0[g] + steps;
        summarise_block(r, k0[g], k1, err + (long long)g * steps,
                        sat_row + (long long)g * steps, sat_joint + (long long)g * n,
                        out + (long long)RFP_SUMMARY_WIDTH * g);
        observe_row(r, k1, k1 - 1, phase[g], exact[g], pinv[g], flat,
                    values + (long long)g * dim, out + (long long)RFP_SUMMARY_WIDTH * g);
    }
    return 0;
}

RFP_ABI(rfp_step_summary, (int)sizeof(RfpStepRows))
RFP_ABI(rfp_group_summary, (int)sizeof(RfpStepRows))

RFP_PYTHON_MODULE(_step_summary, "The compiled summary of an environment step's rows.")
