/* fmu_controller.c -- the exported MPC (twostage_mpc.c) as an FMI 2.0 co-simulation FMU.
 *
 * Value references (modelDescription.xml lists them with units and descriptions):
 *   0                  force_measured_kN  input   the load cell's reading at t_k [kN]
 *   1 .. N             r_0_kN .. r_{N-1}_kN  input  the reference for samples k+1 .. k+N [kN]
 *   1000               u_V                output  U_k, to hold over [t_k, t_k + T] [V]
 *   1001               status             output  0 ok, 1 non-finite input (U held),
 *                                                  2 QP not converged (a clipped move)
 * fmi2DoStep(t_k, T) takes the inputs set for t_k, forms the state estimate X_k of
 * twostage's simulator (x = (F - preload) / K_F, x' its backward difference over one
 * sample, 0 at the first step) and computes U_k with tsmpc_step: set the inputs, step, read
 * u_V, and apply it over the step (the controller first, then the plant). The sample time
 * is the design's; a communication step of another size is refused (fmi2Error).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2TypesPlatform.h"
#include "twostage_mpc.h"
#include "fmu_controller_data.h"

typedef struct {
    tsmpc_state mpc;
    double force_kN;
    double r_kN[TSMPC_HORIZON];
    double u_V;
    int status;
    double x_prev;
    int has_prev;
    char message[200];
} Model;

static void model_reset(Model *m)
{
    int i;
    tsmpc_init(&m->mpc, 0.0);
    m->force_kN = TSMPC_PRELOAD_N / 1000.0;
    for (i = 0; i < TSMPC_HORIZON; ++i) m->r_kN[i] = TSMPC_PRELOAD_N / 1000.0;
    m->u_V = 0.0;
    m->status = 0;
    m->x_prev = 0.0;
    m->has_prev = 0;
}

static int model_set_real(Model *m, fmi2ValueReference vr, double v)
{
    if (vr == 0) { m->force_kN = v; return 0; }
    if (vr >= 1 && vr <= TSMPC_HORIZON) { m->r_kN[vr - 1] = v; return 0; }
    return -1;
}

static int model_get_real(const Model *m, fmi2ValueReference vr, double *v)
{
    if (vr == 0) { *v = m->force_kN; return 0; }
    if (vr >= 1 && vr <= TSMPC_HORIZON) { *v = m->r_kN[vr - 1]; return 0; }
    if (vr == 1000) { *v = m->u_V; return 0; }
    return -1;
}

static int model_get_integer(const Model *m, fmi2ValueReference vr, int *v)
{
    if (vr == 1001) { *v = m->status; return 0; }
    return -1;
}

static const char *model_do_step(Model *m, double t, double h)
{
    double y[2], x, u;
    (void)t;
    if (!(fabs(h - TSMPC_SAMPLE_TIME_S) <= 1e-9 * TSMPC_SAMPLE_TIME_S)) {
        snprintf(m->message, sizeof(m->message),
                 "communication step %.17g s: this controller samples at T = %.17g s, so "
                 "every step must be T", h, (double)TSMPC_SAMPLE_TIME_S);
        return m->message;
    }
    x = (m->force_kN * 1000.0 - TSMPC_PRELOAD_N) / TSMPC_FORCE_PER_DISPLACEMENT;
    y[0] = x;
    y[1] = m->has_prev ? (x - m->x_prev) / TSMPC_SAMPLE_TIME_S : 0.0;
    m->status = tsmpc_step(&m->mpc, y, m->r_kN, &u);
    if (m->status != TSMPC_ERR_NONFINITE) {  /* a bad reading does not become the memory */
        m->x_prev = x;
        m->has_prev = 1;
    }
    m->u_V = u;
    return NULL;
}

/* the longest communication step: 2e6 samples (docs/limits.md, MAX_SAMPLES) */
#define FMU_MAX_STEP_S (2e6 * TSMPC_SAMPLE_TIME_S)
#include "fmi2_glue.h"
