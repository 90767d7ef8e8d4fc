/* fmu_plant.c -- twostage's force-phase plant (twostage.plant.HystereticPlant) as an FMI 2.0
 * co-simulation FMU: the stack of piezo_stack.h (amplifier rails and slew limit, Bouc-Wen,
 * Prandtl-Ishlinskii or no hysteresis, eq. (8) with its exact first-order hold) and the
 * output map F = preload + K_F x.
 *
 * Value references (modelDescription.xml lists them with units and descriptions):
 *   0  u_V                 input   the voltage command, held over the step [V]
 *   1  force_kN            output  the clamp force [kN]
 *   2  x_m                 output  the state x of eq. (8) [m]
 *   3  xdot_m_per_s        output  its rate [m/s]
 *   4  voltage_applied_V   output  the amplifier's output, the voltage on the stack [V]
 * A communication step must be a whole number of integration substeps
 * (STACK_SUBSTEP_S = T / substeps); within it the command is held, so the amplifier's
 * output moves monotonically and the hysteresis is exact along it (as in Python).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2TypesPlatform.h"

#define MODEL_NOT_FINITE (-2)  /* as fmi2_glue.h: model_set_real's answer for NaN */
#include "fmu_plant_data.h"
#include "piezo_stack.h"

typedef struct {
    double u;  /* the command [V] */
    PiezoStack stack;
    char message[200];
} Model;

static void model_reset(Model *m)
{
    m->u = 0.0;
    stack_reset(&m->stack);
}

static int model_set_real(Model *m, fmi2ValueReference vr, double v)
{
    if (vr != 0) return -1;
    if (!isfinite(v)) return MODEL_NOT_FINITE;  /* a NaN command would stay in the state */
    m->u = v;
    return 0;
}

static int model_get_real(const Model *m, fmi2ValueReference vr, double *v)
{
    switch (vr) {
    case 0: *v = m->u; return 0;
    case 1: *v = (PLANT_PRELOAD_N + PLANT_KF * m->stack.x[0]) / 1000.0; return 0;
    case 2: *v = m->stack.x[0]; return 0;
    case 3: *v = m->stack.x[1]; return 0;
    case 4: *v = m->stack.v; return 0;
    default: return -1;
    }
}

static int model_get_integer(const Model *m, fmi2ValueReference vr, int *v)
{
    (void)m;
    (void)vr;
    (void)v;
    return -1;
}

static const char *model_do_step(Model *m, double t, double h)
{
    const double ratio = h / STACK_SUBSTEP_S;
    const long steps = lround(ratio);
    (void)t;
    if (!(steps >= 1 && fabs(ratio - (double)steps) <= 1e-6 * ratio)) {
        snprintf(m->message, sizeof(m->message),
                 "communication step %.17g s: it must be a whole number of integration "
                 "substeps of %.17g s (the sample time %.17g s / %d)", h,
                 (double)STACK_SUBSTEP_S, (double)STACK_SAMPLE_TIME_S, STACK_SUBSTEPS);
        return m->message;
    }
    stack_advance(&m->stack, m->u, steps);
    return NULL;
}

/* the longest communication step: 2e6 samples (docs/limits.md, MAX_SAMPLES) */
#define FMU_MAX_STEP_S (2e6 * STACK_SAMPLE_TIME_S)
#include "fmi2_glue.h"
