/* piezo_stack.h -- the force phase's stack (twostage.plant.HystereticPlant) in C: the
 * amplifier's rails and slew limit, the input-side hysteresis (Bouc-Wen, Prandtl-Ishlinskii
 * or none), eq. (8) integrated exactly for an input linear between substep points. Shared by
 * the plant FMU and the actuator FMU; their data headers give the STACK_* constants.
 */
#ifndef TWOSTAGE_PIEZO_STACK_H
#define TWOSTAGE_PIEZO_STACK_H

#include <math.h>

typedef struct {
    double x[2];     /* the state of eq. (8) [m, m/s] */
    double v;        /* the amplifier's output [V] */
    double hv;       /* the hysteresis' last input [V] */
    double z;        /* Bouc-Wen's internal variable [V] */
    double play[STACK_PI_PLAYS > 0 ? STACK_PI_PLAYS : 1];  /* the plays' outputs [V] */
} PiezoStack;

static void stack_reset(PiezoStack *s)
{
    int i;
    s->x[0] = s->x[1] = 0.0;
    s->v = s->hv = s->z = 0.0;
    for (i = 0; i < (STACK_PI_PLAYS > 0 ? STACK_PI_PLAYS : 1); ++i) s->play[i] = 0.0;
}

#if STACK_HYSTERESIS == 1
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

/* u_eff at input v on the monotone piece from the memory at the step's start; `commit`
 * moves the memory to v. */
static double hysteresis(PiezoStack *s, double v, int rising, int commit)
{
#if STACK_HYSTERESIS == 1
    const double w = v - s->hv;
    const double z = rising ? branch_up(s->z, w) : -branch_up(-s->z, -w);
    if (commit) { s->hv = v; s->z = z; }
    return BW_GAIN * (v - z);
#elif STACK_HYSTERESIS == 2
    double sum = 0.0;
    int i;
    for (i = 0; i < STACK_PI_PLAYS; ++i) {
        double y = rising ? v - PI_R[i] : v + PI_R[i];
        if (rising ? (s->play[i] > y) : (s->play[i] < y)) y = s->play[i];
        sum += PI_W[i] * y;
        if (commit) s->play[i] = y;
    }
    if (commit) s->hv = v;
    return PI_GAIN * sum;
#else
    if (commit) s->hv = v;
    (void)rising;
    return v;
#endif
}

/* `steps` substeps with the command u [V] held. */
static void stack_advance(PiezoStack *s, double u, long steps)
{
    const double target = u < STACK_U_MIN_V ? STACK_U_MIN_V : (u > STACK_U_MAX_V ? STACK_U_MAX_V : u);
    const double v0 = s->v, delta = target - v0;
    const int rising = delta >= 0.0;
    /* the first point: the output now, or (an ideal amplifier) already the command */
    double u_prev = hysteresis(s, STACK_IDEAL_AMPLIFIER ? target : v0, rising, 0);
    long j;
    for (j = 1; j <= steps; ++j) {
        double v, u_eff, x0, x1;
        if (STACK_IDEAL_AMPLIFIER) {
            v = target;
        } else {
            const double reach = STACK_SLEW_V_PER_S * ((double)j * STACK_SUBSTEP_S);
            v = rising ? v0 + (reach < delta ? reach : delta)
                       : v0 - (reach < -delta ? reach : -delta);
        }
        u_eff = hysteresis(s, v, rising, j == steps);
        x0 = s->x[0];
        x1 = s->x[1];
        s->x[0] = STACK_PHI[0][0] * x0 + STACK_PHI[0][1] * x1 + STACK_G0[0] * u_prev
                  + STACK_G1[0] * u_eff;
        s->x[1] = STACK_PHI[1][0] * x0 + STACK_PHI[1][1] * x1 + STACK_G0[1] * u_prev
                  + STACK_G1[1] * u_eff;
        u_prev = u_eff;
        if (j == steps) s->v = v;
    }
}

#endif
