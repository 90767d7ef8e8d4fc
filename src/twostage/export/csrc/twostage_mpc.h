/* twostage_mpc.h -- the model predictive controller of a two-stage (DC motor + piezo stack)
 * actuator, exported by `twostage export-c`.
 *
 * This file is the same for every export; the design's numbers (sizes, gains, the rig it
 * was designed for) are in twostage_mpc_data.h, generated beside it.
 *
 * The controller of Neelakantan, Washington & Bucknor (MPC of a two-stage actuator):
 *   discrete model X_{k+1} = A X_k + B U_k + d (eq. 9-10), X = [x, x'] (stack
 *   displacement-equivalent [m] and its rate [m/s]), force Y = C X + y0 [kN];
 *   disturbance estimate d_{k-1} = X_k - A X_{k-1} - B U_{k-1}, held (eq. 23);
 *   move dU minimising ||R - Y||^2 + lam ||dU||^2 over the horizon (eq. 19-21);
 *   U_k = U_{k-1} + dU_k (eq. 22), saturated to [TSMPC_U_MIN_V, TSMPC_U_MAX_V].
 * With TSMPC_CONSTRAINED = 1 the moves are also subject to u_min <= U <= u_max and
 * |dU| <= TSMPC_SLEW_STEP_V over the whole horizon: a dense QP, solved by a primal
 * active-set method (Nocedal & Wright, Alg. 16.3) only when the unconstrained optimum
 * violates a bound, warm-started from the previous plan shifted by one sample.
 *
 * Units and data layout:
 *   y_meas[TSMPC_NY]               measured state X_k: y_meas[0] = x [m], y_meas[1] = x'
 *                                  [m/s], as the Python controller takes it:
 *                                  x = (F - TSMPC_PRELOAD_N) / TSMPC_FORCE_PER_DISPLACEMENT,
 *                                  F the load cell [N]; x' its backward difference over
 *                                  one sample;
 *   r_preview_kN[TSMPC_HORIZON]    reference force for samples k+1 .. k+N [kN] (the total
 *                                  force, preload included);
 *   *u_out                         voltage to apply over the next sample [V].
 * Arithmetic is in tsmpc_real (double, or float for a --float32 export); the interface
 * is double.
 *
 * Use (1 kHz, one call per sample, from the control interrupt or task):
 *   static tsmpc_state mpc;  tsmpc_init(&mpc, 0.0);   once, with the stack at 0 V
 *   ...each sample: read the load cell, form y_meas, fill r_preview_kN, then
 *   int err = tsmpc_step(&mpc, y_meas, r_preview_kN, &u);  write u to the amplifier.
 * Keep the state in static storage (or allocate TSMPC_STATE_SIZE bytes): in the
 * constrained module it holds the QP's workspace, which never lives on the stack.
 * tsmpc_step takes constant time except in the constrained module's QP (bounded by
 * TSMPC_QP_MAX_ITER iterations); it allocates nothing and is reentrant per state.
 */
#ifndef TWOSTAGE_MPC_H
#define TWOSTAGE_MPC_H

#include "twostage_mpc_data.h"

#define TSMPC_OK 0             /* step done */
#define TSMPC_ERR_NONFINITE 1  /* a NaN or infinite input, or inputs beyond TSMPC_INPUT_MAX:
                                  *u_out = last voltage, state kept */
/* The most the inputs' magnitudes may add up to, |x| [m] + |x'| [m/s] + the references
 * [N] (1000 x r_preview_kN): far beyond any stack or force, far below where the law's sums
 * overflow. twostage.control.inputs.INPUT_MAX, the Python controllers' bound. */
#define TSMPC_INPUT_MAX 1e12
#define TSMPC_ERR_QP 2         /* QP did not converge: a clipped, feasible move was applied */

#if TSMPC_CONSTRAINED
#define TSMPC_NC (4 * TSMPC_HORIZON)  /* constraints: dU <= s, -dU <= s, T dU <= hi, -T dU <= -lo */
#define TSMPC_NK (2 * TSMPC_HORIZON)  /* largest KKT system: N moves + N active constraints */

/* The QP's scratch memory: part of the state, so that nothing of size N lives on the stack. */
typedef struct {
    tsmpc_real kkt[TSMPC_NK][TSMPC_NK + 1];  /* KKT matrix of the working set, with its rhs */
    tsmpc_real sol[TSMPC_NK];                /* its solution: the step, then the multipliers */
    tsmpc_real bound[TSMPC_NC];              /* right-hand sides of the 4N constraint rows */
    tsmpc_real row[TSMPC_HORIZON];           /* one constraint row */
    tsmpc_real v[TSMPC_HORIZON + 6];         /* [r_1..r_N (kN), x, x', U_{k-1}, d0, d1, 1] */
    tsmpc_real du[TSMPC_HORIZON];            /* the N moves [V] */
    tsmpc_real lin[TSMPC_HORIZON];           /* the QP's linear term */
    tsmpc_real x[TSMPC_HORIZON];             /* the QP's iterate [V] */
    int work[TSMPC_HORIZON];                 /* the working set: constraint indices */
} tsmpc_workspace;
#endif

/* Controller memory. Initialise with tsmpc_init before the first step. */
typedef struct {
    tsmpc_real u_prev;     /* U_{k-1}, the last applied voltage [V] */
    tsmpc_real x_prev[2];  /* X_{k-1} [m, m/s] */
    int has_prev;          /* 0 before the first step: the first estimate d is zero */
#if TSMPC_CONSTRAINED
    tsmpc_real plan[TSMPC_HORIZON];  /* the last N moves [V]: the QP's warm start */
    tsmpc_workspace ws;              /* scratch memory of the QP */
#endif
} tsmpc_state;

/* Bytes of a tsmpc_state, for code that allocates one without this header's types. */
#define TSMPC_STATE_SIZE (sizeof(tsmpc_state))

/* sizeof(tsmpc_state), for callers outside C (ctypes, a MEX file, an FMU wrapper). */
unsigned long tsmpc_state_size(void);

/* Reset: U_{-1} = u_initial_V [V] (the voltage the stack holds), no previous state. */
void tsmpc_init(tsmpc_state *s, double u_initial_V);

/* One control step (eq. 21-23): estimate d from y_meas and the memory, choose the move,
 * saturate (within the bounds, in the constrained module), write the voltage to *u_out [V]
 * and update the memory. Returns TSMPC_OK, TSMPC_ERR_NONFINITE (a non-finite input, or
 * inputs beyond TSMPC_INPUT_MAX: *u_out holds the last safe voltage and the memory is
 * unchanged) or, in the constrained module, TSMPC_ERR_QP (the QP did not converge; a
 * clipped feasible move was applied). The voltage never leaves [TSMPC_U_MIN_V, TSMPC_U_MAX_V]. */
int tsmpc_step(tsmpc_state *s, const double *y_meas, const double *r_preview_kN,
               double *u_out);

#endif /* TWOSTAGE_MPC_H */
