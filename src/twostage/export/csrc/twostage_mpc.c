/* twostage_mpc.c -- the exported MPC's step; the same for every export (see
 * twostage_mpc.h for the interface, units and layout, twostage_mpc_data.h for the design).
 *
 * TSMPC_CONSTRAINED = 0: the paper's MPC, eq. (21)-(23) with saturation, with eq. (23)
 * substituted into the first row of eq. (21) (the coefficients of twostage.control.law):
 *   dU_k = GAIN . R - OFFSET - K_X . X_k - K_U U_{k-1} + K_PREV . X_{k-1}
 *   (K_Z . [X_k, U_{k-1}] at the first step, which has no X_{k-1}: d = 0).
 * TSMPC_CONSTRAINED = 1: the constrained MPC: all N unconstrained moves (MOVES), checked
 * against the voltage and slew bounds; when one is violated, the dense QP
 *   min 1/2 dU' HESSIAN dU + lin' dU  s.t.  |dU_j| <= SLEW, lo <= sum_{i<=j} dU_i <= hi
 * whose unconstrained minimiser is those moves.
 */
#include <math.h>

#define TSMPC_DATA_TABLES  /* this file alone defines the design's tables */
#include "twostage_mpc.h"

unsigned long tsmpc_state_size(void)
{
    return (unsigned long)sizeof(tsmpc_state);
}

void tsmpc_init(tsmpc_state *s, double u_initial_V)
{
    s->u_prev = (tsmpc_real)u_initial_V;
    s->x_prev[0] = 0;
    s->x_prev[1] = 0;
    s->has_prev = 0;
#if TSMPC_CONSTRAINED
    {
        int i;
        for (i = 0; i < TSMPC_HORIZON; ++i) s->plan[i] = 0;
    }
#endif
}

/* The inputs' magnitudes, the reference in N, add up to at most TSMPC_INPUT_MAX (false
 * for a NaN or an infinity): the same test as the Python controllers' step. */
static int inputs_in_range(const double *y_meas, const double *r_preview_kN)
{
    double size = fabs(y_meas[0]) + fabs(y_meas[1]);
    int i;
    for (i = 0; i < TSMPC_HORIZON; ++i) size += 1000.0 * fabs(r_preview_kN[i]);
    return size <= TSMPC_INPUT_MAX;
}

#if !TSMPC_CONSTRAINED

int tsmpc_step(tsmpc_state *s, const double *y_meas, const double *r_preview_kN,
               double *u_out)
{
    const tsmpc_real x0 = (tsmpc_real)y_meas[0];
    const tsmpc_real x1 = (tsmpc_real)y_meas[1];
    tsmpc_real du = 0;
    tsmpc_real v;
    int i;
    if (!inputs_in_range(y_meas, r_preview_kN)) {
        *u_out = (double)s->u_prev;
        return TSMPC_ERR_NONFINITE;
    }
    for (i = 0; i < TSMPC_HORIZON; ++i) {
        du += TSMPC_GAIN[i] * (tsmpc_real)r_preview_kN[i];
    }
    du -= TSMPC_OFFSET;
    if (!s->has_prev) {  /* no X_{k-1}: d = 0 */
        du -= TSMPC_K_Z[0] * x0 + TSMPC_K_Z[1] * x1 + TSMPC_K_Z[2] * s->u_prev;
    } else {             /* eq. (23) substituted into eq. (21) */
        du -= TSMPC_K_X[0] * x0 + TSMPC_K_X[1] * x1 + TSMPC_K_U * s->u_prev;
        du += TSMPC_K_PREV[0] * s->x_prev[0] + TSMPC_K_PREV[1] * s->x_prev[1];
    }
    if (!isfinite(du)) {
        *u_out = (double)s->u_prev;
        return TSMPC_ERR_NONFINITE;
    }
    v = s->u_prev + du;  /* eq. (22), then saturation */
    if (v > TSMPC_U_MAX) {
        v = TSMPC_U_MAX;
    } else if (v < TSMPC_U_MIN) {
        v = TSMPC_U_MIN;
    }
    s->u_prev = v;
    s->x_prev[0] = x0;
    s->x_prev[1] = x1;
    s->has_prev = 1;
    *u_out = (double)v;
    return TSMPC_OK;
}

#else /* TSMPC_CONSTRAINED */

/* a_i . p for constraint i (rows: e_j, -e_j, cumulative sum to j, minus it). */
static tsmpc_real row_dot(int i, const tsmpc_real *p)
{
    const int kind = i / TSMPC_HORIZON;
    const int j = i % TSMPC_HORIZON;
    tsmpc_real acc = 0;
    int m;
    if (kind < 2) {
        return kind == 0 ? p[j] : -p[j];
    }
    for (m = 0; m <= j; ++m) {
        acc += p[m];
    }
    return kind == 2 ? acc : -acc;
}

static void row_of(int i, tsmpc_real *a)
{
    const int kind = i / TSMPC_HORIZON;
    const int j = i % TSMPC_HORIZON;
    int m;
    for (m = 0; m < TSMPC_HORIZON; ++m) {
        a[m] = 0;
        if (kind == 0 && m == j) a[m] = 1;
        if (kind == 1 && m == j) a[m] = -1;
        if (kind == 2 && m <= j) a[m] = 1;
        if (kind == 3 && m <= j) a[m] = -1;
    }
}

/* Solve K z = rhs (n x n, the rhs in column n) by Gaussian elimination with partial
 * pivoting, in place; 0 if singular. */
static int solve_dense(int n, tsmpc_real (*K)[TSMPC_NK + 1], tsmpc_real *z)
{
    int c, r, best, k;
    for (c = 0; c < n; ++c) {
        best = c;
        for (r = c + 1; r < n; ++r) {
            if (fabs((double)K[r][c]) > fabs((double)K[best][c])) best = r;
        }
        if (fabs((double)K[best][c]) < 1e-13) return 0;
        if (best != c) {
            for (k = 0; k <= n; ++k) {
                tsmpc_real t = K[c][k];
                K[c][k] = K[best][k];
                K[best][k] = t;
            }
        }
        for (r = c + 1; r < n; ++r) {
            const tsmpc_real f = K[r][c] / K[c][c];
            for (k = c; k <= n; ++k) K[r][k] -= f * K[c][k];
        }
    }
    for (r = n - 1; r >= 0; --r) {
        tsmpc_real acc = K[r][n];
        for (k = r + 1; k < n; ++k) acc -= K[r][k] * z[k];
        z[r] = acc / K[r][r];
    }
    return 1;
}

/* min 1/2 x'Hx + lin'x  s.t.  -s <= x_j <= s,  lo <= sum_{i<=j} x_i <= hi, starting from
 * the feasible w->x given (the last plan shifted by one sample, which always satisfies the
 * new bounds) with the constraints active there as the working set (a warm start). Primal
 * active set, Nocedal & Wright Alg. 16.3. Returns 1 on convergence, w->x the minimiser. */
static int qp_solve(tsmpc_workspace *w, tsmpc_real lo, tsmpc_real hi)
{
    tsmpc_real *x = w->x;
    tsmpc_real *z = w->sol;
    int nw = 0, iter, i, j, m;
    for (j = 0; j < TSMPC_HORIZON; ++j) {
        w->bound[j] = TSMPC_SLEW_STEP;
        w->bound[TSMPC_HORIZON + j] = TSMPC_SLEW_STEP;
        w->bound[2 * TSMPC_HORIZON + j] = hi;
        w->bound[3 * TSMPC_HORIZON + j] = -lo;
    }
    for (i = 0; i < TSMPC_NC && nw < TSMPC_HORIZON; ++i) {
        const tsmpc_real gap = w->bound[i] - row_dot(i, x);
        if (gap < -1e-9 * (1 + TSMPC_SLEW_STEP)) {  /* infeasible start: fall back to dU = 0 */
            for (j = 0; j < TSMPC_HORIZON; ++j) x[j] = 0;
            nw = 0;
            break;
        }
        if (gap <= 1e-12 * (1 + TSMPC_SLEW_STEP)) w->work[nw++] = i;
    }
    for (iter = 0; iter < TSMPC_QP_MAX_ITER; ++iter) {
        const int n = TSMPC_HORIZON + nw;
        for (i = 0; i < n; ++i) for (j = 0; j <= n; ++j) w->kkt[i][j] = 0;
        for (i = 0; i < TSMPC_HORIZON; ++i) {
            tsmpc_real g = w->lin[i];
            for (j = 0; j < TSMPC_HORIZON; ++j) {
                w->kkt[i][j] = TSMPC_HESSIAN[i][j];
                g += TSMPC_HESSIAN[i][j] * x[j];
            }
            w->kkt[i][n] = -g;
        }
        for (m = 0; m < nw; ++m) {
            row_of(w->work[m], w->row);
            for (j = 0; j < TSMPC_HORIZON; ++j) {
                w->kkt[TSMPC_HORIZON + m][j] = w->row[j];
                w->kkt[j][TSMPC_HORIZON + m] = w->row[j];
            }
        }
        if (!solve_dense(n, w->kkt, z)) {
            if (nw == 0) return 0;  /* the Hessian itself is singular: cannot happen */
            --nw;  /* the last constraint added depends on the others: drop it */
            continue;
        }
        {
            /* The step p = z[0..N-1] to the minimiser on the working set, unless a
             * constraint outside it blocks the way first. */
            tsmpc_real alpha = 1;
            int block = -1;
            for (i = 0; i < TSMPC_NC; ++i) {
                int active = 0;
                tsmpc_real ap;
                for (m = 0; m < nw; ++m) if (w->work[m] == i) active = 1;
                if (active) continue;
                ap = row_dot(i, z);
                if (ap > 1e-15) {
                    const tsmpc_real t = (w->bound[i] - row_dot(i, x)) / ap;
                    if (t < alpha) {
                        alpha = t < 0 ? 0 : t;
                        block = i;
                    }
                }
            }
            for (j = 0; j < TSMPC_HORIZON; ++j) x[j] += alpha * z[j];
            if (block >= 0) {
                if (nw < TSMPC_HORIZON) w->work[nw++] = block;
            } else {
                /* x is the minimiser on the working set, and z[N..] are its multipliers
                 * (H x + lin + A_W' z = 0): optimal if every one is >= 0, else drop the
                 * most negative. */
                int worst = -1;
                tsmpc_real most = -1e-12;
                for (m = 0; m < nw; ++m) {
                    if (z[TSMPC_HORIZON + m] < most) {
                        most = z[TSMPC_HORIZON + m];
                        worst = m;
                    }
                }
                if (worst < 0) return 1;
                for (m = worst; m < nw - 1; ++m) w->work[m] = w->work[m + 1];
                --nw;
            }
        }
    }
    return 0;
}

int tsmpc_step(tsmpc_state *s, const double *y_meas, const double *r_preview_kN,
               double *u_out)
{
    tsmpc_workspace *w = &s->ws;
    const tsmpc_real x0 = (tsmpc_real)y_meas[0];
    const tsmpc_real x1 = (tsmpc_real)y_meas[1];
    const tsmpc_real u = s->u_prev;
    tsmpc_real *v = w->v;
    tsmpc_real *du = w->du;
    tsmpc_real d0 = 0, d1 = 0;
    tsmpc_real acc, move;
    int i, j, feasible = 1, status = TSMPC_OK;
    if (!inputs_in_range(y_meas, r_preview_kN)) {
        *u_out = (double)s->u_prev;
        return TSMPC_ERR_NONFINITE;
    }
    if (s->has_prev) {  /* eq. (23) */
        d0 = x0 - (TSMPC_A[0][0] * s->x_prev[0] + TSMPC_A[0][1] * s->x_prev[1]
                   + TSMPC_B[0] * u);
        d1 = x1 - (TSMPC_A[1][0] * s->x_prev[0] + TSMPC_A[1][1] * s->x_prev[1]
                   + TSMPC_B[1] * u);
    }
    for (i = 0; i < TSMPC_HORIZON; ++i) v[i] = (tsmpc_real)r_preview_kN[i];
    v[TSMPC_HORIZON + 0] = x0;
    v[TSMPC_HORIZON + 1] = x1;
    v[TSMPC_HORIZON + 2] = u;
    v[TSMPC_HORIZON + 3] = d0;
    v[TSMPC_HORIZON + 4] = d1;
    v[TSMPC_HORIZON + 5] = 1;
    acc = u;
    for (i = 0; i < TSMPC_HORIZON; ++i) {  /* all N unconstrained moves, eq. (21) */
        tsmpc_real m = 0;
        for (j = 0; j < TSMPC_HORIZON + 6; ++j) m += TSMPC_MOVES[i][j] * v[j];
        du[i] = m;
        acc += m;
        if (m > TSMPC_SLEW_STEP || m < -TSMPC_SLEW_STEP || acc > TSMPC_U_MAX
            || acc < TSMPC_U_MIN) {
            feasible = 0;
        }
    }
    if (!isfinite(du[0])) {
        *u_out = (double)s->u_prev;
        return TSMPC_ERR_NONFINITE;
    }
    move = du[0];
    if (!feasible) {  /* a bound is active: the QP, whose linear term makes du its free optimum */
        for (i = 0; i < TSMPC_HORIZON; ++i) {
            w->lin[i] = 0;
            for (j = 0; j < TSMPC_HORIZON; ++j) w->lin[i] -= TSMPC_HESSIAN[i][j] * du[j];
            w->x[i] = i + 1 < TSMPC_HORIZON ? s->plan[i + 1] : 0;  /* warm start */
        }
        if (qp_solve(w, TSMPC_U_MIN - u, TSMPC_U_MAX - u)) {
            move = w->x[0];
            for (i = 0; i < TSMPC_HORIZON; ++i) du[i] = w->x[i];
        } else {      /* fallback: the clipped first move, always feasible */
            move = du[0] > TSMPC_SLEW_STEP ? TSMPC_SLEW_STEP
                 : (du[0] < -TSMPC_SLEW_STEP ? -TSMPC_SLEW_STEP : du[0]);
            if (u + move > TSMPC_U_MAX) move = TSMPC_U_MAX - u;
            if (u + move < TSMPC_U_MIN) move = TSMPC_U_MIN - u;
            status = TSMPC_ERR_QP;
            for (i = 0; i < TSMPC_HORIZON; ++i) du[i] = 0;
            du[0] = move;
        }
    }
    for (i = 0; i < TSMPC_HORIZON; ++i) s->plan[i] = du[i];  /* the N moves: the warm start */
    s->u_prev = u + move;
    /* the QP meets its bounds to rounding: the voltage itself never leaves the rails */
    if (s->u_prev > TSMPC_U_MAX) s->u_prev = TSMPC_U_MAX;
    if (s->u_prev < TSMPC_U_MIN) s->u_prev = TSMPC_U_MIN;
    s->x_prev[0] = x0;
    s->x_prev[1] = x1;
    s->has_prev = 1;
    *u_out = (double)s->u_prev;
    return status;
}

#endif /* TSMPC_CONSTRAINED */
