/* fmu_plant.c -- twostage's force-phase plant (twostage.plant.HystereticPlant) as an FMI 2.0
 * co-simulation FMU: the amplifier's rails and slew limit, the input-side hysteresis
 * (Bouc-Wen, Prandtl-Ishlinskii or none), eq. (8) integrated exactly for an input linear
 * between substep points (first-order hold), and the output map F = preload + K_F x.
 *
 * Value references (modelDescription.xml lists them with units and descriptions):
 *   0  u_V                 input   the voltage command, held over the step [V]
 *   1  force_kN            output  the clamp force [kN]
 *   2  x_m                 output  the state x of eq. (8) [m]
 *   3  xdot_m_per_s        output  its rate [m/s]
 *   4  voltage_applied_V   output  the amplifier's output, the voltage on the stack [V]
 * A communication step must be a whole number of integration substeps
 * (PLANT_SUBSTEP_S = T / substeps); within it the command is held, so the amplifier's
 * output moves monotonically and the hysteresis is exact along it (as in Python).
 */
#include <math.h>
#include <stdio.h>

#include "fmi2TypesPlatform.h"
#include "fmu_plant_data.h"

typedef struct {
    double u;        /* the command [V] */
    double x[2];     /* the state of eq. (8) [m, m/s] */
    double v;        /* the amplifier's output [V] */
    double hv;       /* the hysteresis' last input [V] */
    double z;        /* Bouc-Wen's internal variable [V] */
    double play[PLANT_PI_PLAYS > 0 ? PLANT_PI_PLAYS : 1];  /* the plays' outputs [V] */
    char message[200];
} Model;

static void model_reset(Model *m)
{
    int i;
    m->u = 0.0;
    m->x[0] = m->x[1] = 0.0;
    m->v = m->hv = m->z = 0.0;
    for (i = 0; i < (PLANT_PI_PLAYS > 0 ? PLANT_PI_PLAYS : 1); ++i) m->play[i] = 0.0;
}

static double force_N(const Model *m) { return PLANT_PRELOAD_N + PLANT_KF * m->x[0]; }

static int model_set_real(Model *m, fmi2ValueReference vr, double v)
{
    if (vr == 0) { m->u = v; return 0; }
    return -1;
}

static int model_get_real(const Model *m, fmi2ValueReference vr, double *v)
{
    switch (vr) {
    case 0: *v = m->u; return 0;
    case 1: *v = force_N(m) / 1000.0; return 0;
    case 2: *v = m->x[0]; return 0;
    case 3: *v = m->x[1]; return 0;
    case 4: *v = m->v; return 0;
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

#if PLANT_HYSTERESIS == 1
/* Bouc-Wen along a monotone piece (twostage.hysteresis.bouc_wen): dz/dw = alpha - c z. */
static double relax(double z0, double w, double c)
{
    if (c > 0.0) {
        const double z_inf = BW_ALPHA / c;
        return z_inf + (z0 - z_inf) * exp(-c * w);
    }
    return z0 + BW_ALPHA * w;
}

static double branch_up(double z0, double w)
{
    double c, w_zero;
    if (z0 >= 0.0) return relax(z0, w, BW_B + BW_G);
    c = BW_B - BW_G;  /* while z < 0 */
    if (BW_ALPHA <= 0.0) return relax(z0, w, c);
    if (c > 0.0) {
        const double z_inf = BW_ALPHA / c;
        w_zero = log((z_inf - z0) / z_inf) / c;
    } else {
        w_zero = -z0 / BW_ALPHA;
    }
    if (w <= w_zero) return relax(z0, w, c);
    return relax(0.0, w - w_zero, BW_B + BW_G);
}
#endif

/* u_eff at input v on the monotone piece from (hv, z, play) -- the memory at the step's
 * start; `commit` moves the memory to v. */
static double hysteresis(Model *m, double v, int rising, int commit)
{
#if PLANT_HYSTERESIS == 1
    const double w = v - m->hv;
    const double z = rising ? branch_up(m->z, w) : -branch_up(-m->z, -w);
    if (commit) { m->hv = v; m->z = z; }
    return BW_GAIN * (v - z);
#elif PLANT_HYSTERESIS == 2
    double sum = 0.0;
    int i;
    for (i = 0; i < PLANT_PI_PLAYS; ++i) {
        double y = rising ? v - PI_R[i] : v + PI_R[i];
        if (rising ? (m->play[i] > y) : (m->play[i] < y)) y = m->play[i];
        sum += PI_W[i] * y;
        if (commit) m->play[i] = y;
    }
    if (commit) m->hv = v;
    return PI_GAIN * sum;
#else
    if (commit) m->hv = v;
    (void)rising;
    return v;
#endif
}

static const char *model_do_step(Model *m, double t, double h)
{
    const double ratio = h / PLANT_SUBSTEP_S;
    const long steps = lround(ratio);
    double target, delta, v0, u_prev, reach;
    int rising;
    long j;
    (void)t;
    if (!(steps >= 1 && fabs(ratio - (double)steps) <= 1e-6 * ratio)) {
        snprintf(m->message, sizeof(m->message),
                 "communication step %.17g s: it must be a whole number of integration "
                 "substeps of %.17g s (the sample time %.17g s / %d)", h,
                 (double)PLANT_SUBSTEP_S, (double)PLANT_SAMPLE_TIME_S, PLANT_SUBSTEPS);
        return m->message;
    }
    target = m->u < PLANT_U_MIN_V ? PLANT_U_MIN_V : (m->u > PLANT_U_MAX_V ? PLANT_U_MAX_V : m->u);
    v0 = m->v;
    delta = target - v0;
    rising = delta >= 0.0;
    /* the first point: the output now, or (an ideal amplifier) already the command */
    u_prev = hysteresis(m, PLANT_IDEAL_AMPLIFIER ? target : v0, rising, 0);
    for (j = 1; j <= steps; ++j) {
        double v, u_eff, x0, x1;
        if (PLANT_IDEAL_AMPLIFIER) {
            v = target;
        } else {
            reach = PLANT_SLEW_V_PER_S * ((double)j * PLANT_SUBSTEP_S);
            v = rising ? v0 + (reach < delta ? reach : delta)
                       : v0 - (reach < -delta ? reach : -delta);
        }
        u_eff = hysteresis(m, v, rising, j == steps);
        x0 = m->x[0];
        x1 = m->x[1];
        m->x[0] = PLANT_PHI[0][0] * x0 + PLANT_PHI[0][1] * x1 + PLANT_G0[0] * u_prev
                  + PLANT_G1[0] * u_eff;
        m->x[1] = PLANT_PHI[1][0] * x0 + PLANT_PHI[1][1] * x1 + PLANT_G0[1] * u_prev
                  + PLANT_G1[1] * u_eff;
        u_prev = u_eff;
        if (j == steps) m->v = v;
    }
    return NULL;
}

#include "fmi2_glue.h"
