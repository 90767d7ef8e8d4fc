/* actuator_plant.h -- twostage.plant.TwoStagePlant in C: the DC motor of eq. (1)-(2)
 * integrated exactly over motor substeps, the gear and lead screw as a stick-slip friction
 * law, the return spring, the stack and the pad's contact law in series, and the stack's
 * force phase (piezo_stack.h). Included once by fmu_actuator.c after its data header
 * (ACT_* constants from twostage.export.fmu.actuator_data).
 *
 * Not modelled (refused at export): the thermal model, the I/O delay split of a sample, a
 * supply sag (the supply is ACT_SUPPLY throughout) and a seized screw.
 */
#ifndef TWOSTAGE_ACTUATOR_PLANT_H
#define TWOSTAGE_ACTUATOR_PLANT_H

#include <math.h>

#include "piezo_stack.h"

typedef struct {
    double current;  /* i [A] */
    double speed;    /* omega [rad/s] */
    double angle;    /* theta from home [rad] */
    int stuck;       /* the screw's static friction holds the rotor */
    double d;        /* the pad's compression [m] */
    double force;    /* the clamp force [N] */
    double applied;  /* the mean motor voltage applied over the last sample [V] */
    PiezoStack stack;
} ActuatorPlant;

/* The root x > 0 of c1 x + c3 x^3 = rhs (twostage.plant.stroke.solve_cubic). */
static double solve_cubic(double c1, double c3, double rhs, double guess, int has_guess)
{
    double x = rhs / c1;
    int k;
    if (c3 > 0.0) {
        const double y = pow(rhs / c3, 1.0 / 3.0);  /* as Python's ** (not cbrt) */
        if (y < x) x = y;
    }
    if (has_guess && 0.0 < guess && guess < x) x = guess;
    for (k = 0; k < 100; ++k) {
        double x_new = x - (c1 * x + c3 * x * x * x - rhs) / (c1 + 3.0 * c3 * x * x);
        if (x_new <= 0.0) x_new = 0.5 * x;
        if (fabs(x_new - x) <= 1e-15 + 1e-13 * x) return x_new;
        x = x_new;
    }
    return x;
}

static double pad_force_of_compression(double d)
{
    return d > 0.0 ? ACT_K1 * d + ACT_K3 * d * d * d : 0.0;
}

static double compression(double e, double guess)
{
    if (e <= 0.0) return 0.0;
    return solve_cubic(1.0 + ACT_K1 / ACT_KP, ACT_K3 / ACT_KP, e, guess, 1);
}

static double spring(double s) { return ACT_SPRING_FORCE + ACT_SPRING_RATE * s; }

/* Motor-side load torques (forward, backward) for the axial force f [N m]. */
static void motor_torques(double f, double *t_fwd, double *t_bwd)
{
    const double fwd = f * ACT_MEAN_DIAMETER / 2.0 * ACT_TAN_FWD;
    const double bwd = f * ACT_MEAN_DIAMETER / 2.0 * ACT_TAN_BWD;
    *t_fwd = fwd >= 0.0 ? fwd / (ACT_GEAR_RATIO * ACT_GEAR_EFFICIENCY)
                        : fwd * ACT_GEAR_EFFICIENCY / ACT_GEAR_RATIO;
    *t_bwd = bwd <= 0.0 ? bwd / (ACT_GEAR_RATIO * ACT_GEAR_EFFICIENCY)
                        : bwd * ACT_GEAR_EFFICIENCY / ACT_GEAR_RATIO;
}

static double plant_position(const ActuatorPlant *p) { return p->angle * ACT_TRAVEL_PER_RAD; }
static double plant_x_free(const ActuatorPlant *p) { return p->stack.x[0] * ACT_X_TO_FREE; }
static double plant_gap(const ActuatorPlant *p)
{
    return ACT_GAP - plant_position(p) - plant_x_free(p);
}

static void update_force(ActuatorPlant *p)
{
    const double e = plant_position(p) + plant_x_free(p) - ACT_GAP;
    p->d = compression(e, p->d);
    p->force = pad_force_of_compression(p->d);
}

static void plant_reset(ActuatorPlant *p)
{
    p->current = p->speed = p->angle = p->applied = 0.0;
    p->stuck = 1;
    p->d = 0.0;
    stack_reset(&p->stack);
    update_force(p);
}

static double within(double wanted, double supply)
{
    return wanted < -supply ? -supply : (wanted > supply ? supply : wanted);
}

/* One control sample with the motor command and the stack command held: the motor command
 * is a voltage [V], or with current_mode a current [A] that the driver's current loop
 * regulates (within each substep the voltage that brings i to the command at the substep's
 * end, within the supply). The driver's current limit regulates a voltage command's voltage
 * so that |i| stays at it (for the rest of the sample) and caps a current command. The mean
 * voltage applied over the sample is left in p->applied (TwoStagePlant.applied_voltage). */
static void plant_advance(ActuatorPlant *p, double motor_command, int current_mode,
                          double piezo_voltage)
{
    const double R = ACT_R, K = ACT_K, a = ACT_STUCK_A;
    const double limit = ACT_CURRENT_LIMIT, supply = ACT_SUPPLY;
    double command = motor_command, U, u_sum = 0.0;
    int j, idle;
    stack_advance(&p->stack, piezo_voltage, STACK_SUBSTEPS);
    if (current_mode && limit > 0.0) command = within(command, limit);
    U = current_mode ? command : within(command, supply);
    idle = p->stuck && command == 0.0 && fabs(p->current) < 1e-9;
    for (j = 0; j < (idle ? 0 : ACT_MOTOR_SUBSTEPS); ++j) {
        const double i0 = p->current, w0 = p->speed, th0 = p->angle;
        double f_ax, t_fwd, t_bwd, t_l, i_free, i1, w1, th1;
        int forward;
        if (!current_mode) U = within(U, supply);
        if (p->stuck && command == 0.0 && fabs(i0) < 1e-9) {
            p->current = 0.0; /* held and de-energised: nothing moves */
            if (current_mode) U = 0.0;
            continue;
        }
        f_ax = p->force + spring(th0 * ACT_TRAVEL_PER_RAD);
        motor_torques(f_ax, &t_fwd, &t_bwd);
        if (p->stuck) {
            if (current_mode) U = within((command - a * i0) * R / (1.0 - a), supply);
            i1 = a * i0 + (1.0 - a) * U / R;
            if (!current_mode && limit > 0.0 && fabs(i1) > limit) {
                U = within((copysign(limit, i1) - a * i0) * R / (1.0 - a), supply);
                i1 = a * i0 + (1.0 - a) * U / R;
            }
            if (t_bwd <= K * i0 && K * i0 <= t_fwd && t_bwd <= K * i1 && K * i1 <= t_fwd) {
                p->current = i1;
                u_sum += U;
                continue;
            }
            p->stuck = 0;
            forward = K * i1 > t_fwd;
        } else {
            forward = w0 > 0.0;
        }
        t_l = forward ? t_fwd : t_bwd;
        i_free = ACT_PHI[0][0] * i0 + ACT_PHI[0][1] * w0 + ACT_PHI[0][2] * th0
                 + ACT_GAM[0][1] * t_l;
        if (current_mode) U = within((command - i_free) / ACT_GAM[0][0], supply);
        i1 = i_free + ACT_GAM[0][0] * U;
        if (!current_mode && limit > 0.0 && fabs(i1) > limit) {
            U = within((copysign(limit, i1) - i_free) / ACT_GAM[0][0], supply);
            i1 = i_free + ACT_GAM[0][0] * U;
        }
        w1 = ACT_PHI[1][0] * i0 + ACT_PHI[1][1] * w0 + ACT_PHI[1][2] * th0 + ACT_GAM[1][0] * U
             + ACT_GAM[1][1] * t_l;
        th1 = ACT_PHI[2][0] * i0 + ACT_PHI[2][1] * w0 + ACT_PHI[2][2] * th0 + ACT_GAM[2][0] * U
              + ACT_GAM[2][1] * t_l;
        if (forward ? (w1 < 0.0) : (w1 > 0.0)) {
            /* the speed crossed zero: friction stops the rotor within the substep */
            const double frac = w0 != w1 ? w0 / (w0 - w1) : 0.0;
            th1 = frac > 0.0 ? th0 + (th1 - th0) * frac : th0;
            w1 = 0.0;
            p->stuck = 1;
        }
        u_sum += U;
        p->current = i1;
        p->speed = w1;
        p->angle = th1;
        update_force(p);
    }
    p->applied = u_sum / ACT_MOTOR_SUBSTEPS;
    if (idle) p->current = 0.0;
    update_force(p);
}

#endif
