/*
 * The physics steps of rfp_sim.sim.batch.BatchLoop._segment, compiled: the same calls to
 * MuJoCo's C API in the same order, and the computed-torque law of
 * rfp_sim.controllers.computed_torque.ComputedTorqueArms with the plant's own inverse
 * dynamics, with the same floating-point operations in the same order (no contraction into
 * fused multiply-adds: setup.py compiles with -ffp-contract=off). rfp_sim/sim/kernel.py binds
 * it through ctypes; the Python loop stays the reference the tests compare it with.
 *
 * It needs no MuJoCo header: MuJoCo's functions come as pointers taken from the library the
 * mujoco package loaded, and every array of mjData it touches as a pointer to the memory the
 * package's NumPy views show, so it follows the installed MuJoCo without being rebuilt.
 *
 * One arm's step j (row r = arm.row + j): at a control step (r % control_every == 0) the law
 *   e = q_ref - q, de = v_ctrl - v, S += e (with an integral term),
 *   a_cmd = ((Kp e + Kd de) + Ki dt S) + a_ref,  tau = M(q) a_cmd + h(q, v) (+ extra),
 * the clip min(max(tau, lo), hi) into ctrl; the row stored; the push J^T f into
 * qfrc_applied (or its reset); mj_step2; every check_every steps and at its last step the
 * speed bound over the block of rows since the last check and MuJoCo's instability counters;
 * then step 1 of the next row: mj_step1, [t, q, v], the EE point and, with margins, J,
 * M a_ref and h. A check that finds anything ends the segment after that step for every arm
 * (the caller runs the full check in Python).
 */
#include "../_compiled.h"

#include <math.h>
#include <string.h>

typedef void (*step_fn)(const void *model, void *data);
typedef void (*state_fn)(const void *model, const void *data, double *state, int spec);
typedef void (*jac_fn)(const void *model, const void *data, double *jacp, double *jacr,
                       int site);
typedef void (*mul_m_fn)(const void *model, const void *data, double *res, const double *vec);
typedef void (*mul_mat_t_vec_fn)(double *res, const double *mat, const double *vec, int nr,
                                 int nc);

typedef struct {
    step_fn step1;
    step_fn step2;
    state_fn get_state;
    jac_fn jac_site;
    mul_m_fn mul_m;
    mul_mat_t_vec_fn mul_mat_t_vec;
    int state_spec;
} Api;

typedef struct {
    int n;             /* joints (= nv) */
    int width;         /* columns of a stored row */
    int inp_width;     /* columns of an input row: 3n + 3 */
    int ee, m_a, bias, jac, tau; /* column offsets in a stored row */
    int margins;       /* store J, M a_ref and h at every row */
    int control_every;
    int check_every;
    int warn_qpos, warn_qvel, warn_qacc; /* indices of MuJoCo's instability counters */
    int warn_stride;   /* ints from one counter to the next (they sit in structs) */
} Layout;

typedef struct {
    const void *model;
    void *data;
    double *now;              /* (width,) the current row */
    double *inp_now;          /* (inp_width,) [q_ref, v_ctrl, a_ref, f_ext] of the current row */
    double *out;              /* (rows, width) */
    const double *inp;        /* (rows, inp_width) */
    const double *site_xpos;  /* (3,) */
    const double *qfrc_bias;  /* (n,) */
    double *qfrc_applied;     /* (n,) */
    double *ctrl;
    const long long *act;     /* (n,) actuator of each joint */
    const double *gear;       /* (n,) */
    double *push_jac;         /* (3n,) the row's J (with margins) or scratch */
    const unsigned char *push_rows; /* (rows,) a non-zero push at the row */
    unsigned char *pushed_last;
    const double *gains;      /* (3, n) [Kp, Kd, Ki dt] */
    double *error_sum;        /* (n,) */
    int integrates;
    const double *extra;      /* (n,) extra torque or NULL */
    const double *lo;         /* (n,) */
    const double *hi;         /* (n,) */
    const double *speed_bound;/* (n,) */
    const int *warnings;      /* MuJoCo's first warning counter (number), warn_stride apart */
    int warn_base[3];
    int site;
    int row;                  /* the row of the segment's first step */
    int last;                 /* the row of the arm's last planned step */
} Arm;

#define MAX_ARMS 4096

static void observe(const Api *api, const Layout *lay, Arm *a, int r) {
    const int n = lay->n;
    double *now = a->now;
    memcpy(a->inp_now, a->inp + (size_t)r * lay->inp_width, sizeof(double) * lay->inp_width);
    api->step1(a->model, a->data);
    api->get_state(a->model, a->data, now, api->state_spec);
    memcpy(now + lay->ee, a->site_xpos, sizeof(double) * 3);
    if (lay->margins) {
        api->jac_site(a->model, a->data, now + lay->jac, NULL, a->site);
        api->mul_m(a->model, a->data, now + lay->m_a, a->inp_now + 2 * n);
        memcpy(now + lay->bias, a->qfrc_bias, sizeof(double) * n);
    }
}

static void control(const Api *api, const Layout *lay, Arm *a) {
    const int n = lay->n;
    const double *q = a->now + 1, *v = a->now + 1 + n;
    const double *q_ref = a->inp_now, *v_ctrl = a->inp_now + n, *a_ref = a->inp_now + 2 * n;
    const double *kp = a->gains, *kd = a->gains + n, *ki_dt = a->gains + 2 * n;
    double a_cmd[RFP_MAX_JOINTS];
    double *tau = a->now + lay->tau;
    for (int c = 0; c < n; ++c) {
        const double e = q_ref[c] - q[c];
        const double de = v_ctrl[c] - v[c];
        if (a->integrates) a->error_sum[c] += e;
        double acc = kp[c] * e + kd[c] * de;
        acc += ki_dt[c] * a->error_sum[c];
        acc += a_ref[c];
        a_cmd[c] = acc;
    }
    api->mul_m(a->model, a->data, tau, a_cmd);
    for (int c = 0; c < n; ++c) tau[c] += a->qfrc_bias[c];
    if (a->extra) {
        for (int c = 0; c < n; ++c) tau[c] += a->extra[c];
    }
    for (int c = 0; c < n; ++c) {
        double x = tau[c];
        if (x < a->lo[c]) x = a->lo[c];   /* NaN stays NaN, as np.maximum / np.minimum */
        if (x > a->hi[c]) x = a->hi[c];
        a->ctrl[a->act[c]] = x / a->gear[c];
    }
}

/* 1 if the block of rows since the last check breaks the speed bound or MuJoCo counted an
 * instability: the caller's full check decides. */
static int flagged(const Layout *lay, const Arm *a, int r) {
    const int n = lay->n, width = lay->width;
    const int start = r - r % lay->check_every;
    for (int k = start; k <= r; ++k) {
        const double *v = a->out + (size_t)k * width + 1 + n;
        for (int c = 0; c < n; ++c) {
            if (!(fabs(v[c]) <= a->speed_bound[c])) return 1;
        }
    }
    const int s = lay->warn_stride;
    return a->warnings[s * lay->warn_qpos] != a->warn_base[0] ||
           a->warnings[s * lay->warn_qvel] != a->warn_base[1] ||
           a->warnings[s * lay->warn_qacc] != a->warn_base[2];
}

/* `count` steps of the `num_arms` arms all_arms[which[i]] from their rows first_rows[i]
 * (step 1 of those rows first if `observe_first`); `extra` (arms, n) extra torques or NULL.
 * Returns the steps done, or -1 for a layout beyond the limits; *stopped_for_check is 1 if
 * a check flagged an arm after the last of them (then the rows after it are not observed). */
RFP_EXPORT int rfp_segment(const Api *api, const Layout *lay, Arm *all_arms,
                           const int *which, const int *first_rows, int num_arms, int count,
                           int observe_first, const double *extra, int *stopped_for_check) {
    const int n = lay->n, width = lay->width;
    Arm *arms[MAX_ARMS];
    *stopped_for_check = 0;
    if (n > RFP_MAX_JOINTS || num_arms > MAX_ARMS) return -1;
    for (int i = 0; i < num_arms; ++i) {
        Arm *a = arms[i] = &all_arms[which[i]];
        a->row = first_rows[i];
        a->extra = extra ? extra + (size_t)which[i] * n : NULL;
    }
    for (int j = 0; j <= count; ++j) {
        if (j || observe_first) {
            for (int i = 0; i < num_arms; ++i) observe(api, lay, arms[i], arms[i]->row + j);
        }
        if (j == count) break;
        int stop = 0;
        for (int i = 0; i < num_arms; ++i) {
            Arm *a = arms[i];
            const int r = a->row + j;
            if (r % lay->control_every == 0) control(api, lay, a);
            memcpy(a->out + (size_t)r * width, a->now, sizeof(double) * width);
            if (a->push_rows[r]) {
                if (!lay->margins) api->jac_site(a->model, a->data, a->push_jac, NULL, a->site);
                api->mul_mat_t_vec(a->qfrc_applied, a->push_jac, a->inp_now + 3 * n, 3, n);
                *a->pushed_last = 1;
            } else if (*a->pushed_last) {
                memset(a->qfrc_applied, 0, sizeof(double) * n);
                *a->pushed_last = 0;
            }
            api->step2(a->model, a->data);
            if (((r + 1) % lay->check_every == 0 || r == a->last) && flagged(lay, a, r)) stop = 1;
        }
        if (stop) {
            *stopped_for_check = 1;
            return j + 1;
        }
    }
    for (int i = 0; i < num_arms; ++i) {
        memcpy(arms[i]->out + (size_t)(arms[i]->row + count) * width, arms[i]->now,
               sizeof(double) * width);
    }
    return count;
}

/* The sizes of the structs the binding builds, checked before the first call. */
RFP_ABI(rfp_segment, (int)sizeof(Api), (int)sizeof(Layout), (int)sizeof(Arm))

RFP_PYTHON_MODULE(_kernel, "The compiled physics steps of rfp_sim.sim.batch (called through "
                           "ctypes: see kernel.py).")
