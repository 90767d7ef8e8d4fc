/* actuator_supervisor.h -- twostage.control.supervisor.Supervisor in C: the engagement's
 * state machine (RELEASED -> STROKE -> FORCE -> HOLD -> RELEASE -> RELEASED, and FAULT),
 * its monitors (twostage.control.monitors) and the force phase's MPC (twostage_mpc.c),
 * handed the measured preload. Each function mirrors the Python method of the same name;
 * the constants (SUP_*) come from the nominal rig in the data header. Not here: relatch
 * (an application's), a controller other than the paper's MPC.
 */
#ifndef TWOSTAGE_ACTUATOR_SUPERVISOR_H
#define TWOSTAGE_ACTUATOR_SUPERVISOR_H

#include <math.h>
#include <string.h>

#include "twostage_mpc.h"

enum { PH_RELEASED = 0, PH_STROKE = 1, PH_FORCE = 2, PH_HOLD = 3, PH_RELEASE = 4, PH_FAULT = 5 };
enum { ST_NONE = 0, ST_FAST = 1, ST_APPROACH = 2, ST_BRAKE = 3, ST_SQUEEZE = 4, ST_SETTLE = 5,
       ST_UNLOAD = 6, ST_BACK_OFF = 7 };
enum { F_NONE = 0, F_NO_CONTACT = 1, F_STALL = 2, F_CURRENT_SENSOR = 3, F_FORCE_SENSOR = 4,
       F_UNREACHABLE = 5 };
enum { CMD_NONE = 0, CMD_ENGAGE = 1, CMD_RELEASE = 2 };

#define SUP_T_EPS 1e-12

typedef struct {
    int phase, step, fault, pending, has_target, has_preload;
    double t, target, preload, step_start, stroke_start, motor_start;
    double u_motor, u_piezo, back_off_to, unload_time, reference;
    double i_filt;                                  /* CurrentFilter */
    double travel, travel_speed, i_prev;            /* TravelEstimator */
    int has_i_prev;
    int slow, has_baseline, contact_count;          /* ContactDetector */
    double baseline;
    int trip_count, engaged_count;                  /* PreloadTrip, Consecutive */
    double stall_since;                             /* StallMonitor */
    int stalling;
    double preload_samples[SUP_PRELOAD_SAMPLES];
    int n_preload;
    tsmpc_state mpc;                                /* the force phase */
    double x_prev;
    int has_x_prev;
} Supervisor;

static void sup_go(Supervisor *s, int phase, int step)
{
    s->phase = phase;
    s->step = step;
    s->step_start = s->t;
    s->contact_count = 0;  /* every count of consecutive samples starts again */
    s->trip_count = 0;
    s->engaged_count = 0;
}

static void sup_trip_fault(Supervisor *s, int fault)
{
    s->fault = fault;
    sup_go(s, PH_FAULT, ST_NONE);
    s->u_motor = 0.0;
    s->u_piezo = SUP_PIEZO_REST_V;
}

static void sup_reset(Supervisor *s)
{
    memset(s, 0, sizeof(*s));
    s->phase = PH_RELEASED;
    s->u_piezo = SUP_PIEZO_REST_V;
}

static void sup_start_motor(Supervisor *s, double voltage, int inrush)
{
    s->u_motor = voltage;
    s->motor_start = inrush ? s->t : s->t - SUP_BLANKING;
    s->stalling = 0;
}

static void sup_force_range(double preload, double *lo, double *hi)
{
    *lo = preload + SUP_FORCE_PER_VOLT * (SUP_U_MIN - SUP_PIEZO_REST_V);
    *hi = preload + SUP_FORCE_PER_VOLT * (SUP_U_MAX - SUP_PIEZO_REST_V);
}

static int sup_unreachable(Supervisor *s, double preload)
{
    double lo, hi;
    sup_force_range(preload, &lo, &hi);
    if (lo <= s->target && s->target <= hi) return 0;
    sup_trip_fault(s, F_UNREACHABLE);
    return 1;
}

static int sup_update_current(Supervisor *s, double i)
{
    if (!(isfinite(i) && fabs(i) <= SUP_CURRENT_RANGE)) {
        sup_trip_fault(s, F_CURRENT_SENSOR);
        return 0;
    }
    s->i_filt += SUP_FILTER_ALPHA * (i - s->i_filt);
    if (s->has_i_prev) {  /* eq. (2) over one sample, nominal motor */
        const double i_mean = 0.5 * (i + s->i_prev);
        const double dtheta = (s->u_motor * SUP_DT - SUP_R * i_mean * SUP_DT
                               - SUP_L * (i - s->i_prev)) / SUP_K;
        s->travel += dtheta * SUP_TRAVEL_PER_RAD;
        s->travel_speed = dtheta / SUP_DT;
    }
    s->i_prev = i;
    s->has_i_prev = 1;
    return 1;
}

static int sup_blanked(const Supervisor *s) { return s->t - s->motor_start < SUP_BLANKING; }

static int sup_check_stall(Supervisor *s)
{
    const int driven = (s->u_motor != 0.0 || s->step == ST_SQUEEZE) && !sup_blanked(s);
    if (!(driven && s->i_filt * copysign(1.0, s->u_motor) > SUP_STALL_LEVEL)) {
        s->stalling = 0;
        return 0;
    }
    if (!s->stalling) {
        s->stalling = 1;
        s->stall_since = s->t;
    }
    if (s->t - s->stall_since >= SUP_STALL_TIME) {
        sup_trip_fault(s, F_STALL);
        return 1;
    }
    return 0;
}

static int sup_check_force(Supervisor *s, double f)
{
    if (isfinite(f) && SUP_FORCE_MIN <= f && f <= SUP_FORCE_MAX) return 1;
    sup_trip_fault(s, F_FORCE_SENSOR);
    return 0;
}

static void sup_contact_start(Supervisor *s, int slow)
{
    s->slow = slow;
    s->has_baseline = 0;
    s->contact_count = 0;
}

static int sup_contact_update(Supervisor *s, double i)
{
    int spike = i > SUP_CONTACT_CURRENT;
    if (s->slow) {
        double level;
        if (!s->has_baseline) {
            s->baseline = i;
            s->has_baseline = 1;
        }
        level = SUP_RUNNING_CURRENT > s->baseline ? SUP_RUNNING_CURRENT : s->baseline;
        spike = spike || i - level > SUP_CONTACT_RISE;
        if (i - s->baseline < SUP_BASELINE_FREEZE * SUP_CONTACT_RISE)
            s->baseline += SUP_BASELINE_RATE * (i - s->baseline);
    }
    s->contact_count = spike ? s->contact_count + 1 : 0;
    return s->contact_count >= SUP_TRIP_SAMPLES;
}

static void sup_approach(Supervisor *s)
{
    sup_go(s, PH_STROKE, ST_APPROACH);
    s->u_motor = SUP_APPROACH_VOLTAGE;
    sup_contact_start(s, 1);
}

static void sup_hand_over(Supervisor *s)
{
    double sum = 0.0, preload;
    int k;
    for (k = 0; k < s->n_preload; ++k) sum += s->preload_samples[k];
    preload = sum / s->n_preload;
    s->preload = preload;
    s->has_preload = 1;
    if (!(preload > 0.0)) {
        sup_trip_fault(s, F_FORCE_SENSOR);
        return;
    }
    if (sup_unreachable(s, preload)) return;
    tsmpc_init(&s->mpc, SUP_PIEZO_REST_V);
    s->has_x_prev = 0;
    s->reference = preload;
    sup_go(s, PH_FORCE, ST_NONE);
}

/* One force-phase sample: the MPC designed at the nominal preload, told the measured one
 * through its reference (the law is linear in R - y_offset: eq. 21). */
static void sup_force_step(Supervisor *s, double f)
{
    const double x = (f - s->preload) / TSMPC_FORCE_PER_DISPLACEMENT;
    const double shift_kN = (s->preload - TSMPC_PRELOAD_N) / 1000.0;
    const double rate = SUP_FORCE_RATE * SUP_DT;
    double y[2], r[TSMPC_HORIZON], u;
    int j;
    y[0] = x;
    y[1] = s->has_x_prev ? (x - s->x_prev) / SUP_DT : 0.0;
    s->x_prev = x;
    s->has_x_prev = 1;
    for (j = 1; j <= TSMPC_HORIZON; ++j) {
        double move = s->target - s->reference;
        if (move > rate * j) move = rate * j;
        if (move < -rate * j) move = -rate * j;
        r[j - 1] = (s->reference + move) / 1000.0 - shift_kN;
    }
    tsmpc_step(&s->mpc, y, r, &u);
    s->u_piezo = u;
    {
        double move = s->target - s->reference;
        if (move > rate) move = rate;
        if (move < -rate) move = -rate;
        s->reference = s->reference + move;
    }
}

static void sup_begin_release(Supervisor *s)
{
    sup_go(s, PH_RELEASE, ST_UNLOAD);
    s->unload_time = fabs(s->u_piezo - SUP_PIEZO_REST_V) / SUP_SLEW_RATE + SUP_UNLOAD_MARGIN;
    s->u_piezo = SUP_PIEZO_REST_V;
}

static int sup_new_target(Supervisor *s, int pending)
{
    if (pending != CMD_ENGAGE) return 0;
    if (sup_unreachable(s, s->preload)) return 1;
    sup_go(s, PH_FORCE, ST_NONE);
    return 0;
}

static void sup_released(Supervisor *s, int pending, double i)
{
    if (pending != CMD_ENGAGE) return;
    if (sup_unreachable(s, SUP_PLANNED_PRELOAD)) return;
    s->travel = 0.0;
    s->travel_speed = 0.0;
    s->has_i_prev = 0;
    s->i_filt = 0.0;
    if (!sup_update_current(s, i)) return;
    s->stroke_start = s->t;
    sup_go(s, PH_STROKE, ST_FAST);
    sup_contact_start(s, 0);
    sup_start_motor(s, SUP_FAST_VOLTAGE, 1);
}

static void sup_stroke(Supervisor *s, int pending, double f)
{
    const double elapsed = s->t - s->step_start;
    if (pending == CMD_RELEASE && (s->step == ST_FAST || s->step == ST_APPROACH)) {
        sup_go(s, PH_RELEASE, ST_BACK_OFF);
        sup_start_motor(s, -SUP_RELEASE_VOLTAGE, 1);
        s->back_off_to = 0.0;
        return;
    }
    if (sup_check_stall(s)) return;
    if (s->step == ST_FAST || s->step == ST_APPROACH) {
        const double stroke_time = s->t - s->stroke_start;
        if (!sup_blanked(s) && sup_contact_update(s, s->i_filt)) {
            s->back_off_to = s->travel - SUP_HOME_GAP;
            sup_go(s, PH_STROKE, ST_BRAKE);
            s->u_motor = 0.0;
            return;
        }
        if (s->travel > SUP_MAX_TRAVEL || stroke_time > SUP_STROKE_TIMEOUT) {
            sup_trip_fault(s, F_NO_CONTACT);
            return;
        }
        if (s->step == ST_FAST && s->travel >= SUP_FAST_TRAVEL) sup_approach(s);
    } else if (s->step == ST_BRAKE) {
        if (elapsed >= SUP_BRAKE_TIME - SUP_T_EPS) {
            sup_go(s, PH_STROKE, ST_SQUEEZE);
            sup_start_motor(s, 0.0, 0);  /* a ramp from 0 V: no inrush */
        }
    } else if (s->step == ST_SQUEEZE) {
        const double i_filt = s->i_filt;
        if (elapsed > SUP_FALSE_CONTACT_RAMPS * SUP_SQUEEZE_TIME && i_filt < SUP_STALL_LEVEL) {
            sup_approach(s);  /* the ramp is done but the current stays low: runs free */
            return;
        }
        s->trip_count = i_filt > SUP_TRIP_CURRENT ? s->trip_count + 1 : 0;
        if (s->trip_count >= SUP_TRIP_SAMPLES) {
            sup_go(s, PH_STROKE, ST_SETTLE);
            s->u_motor = 0.0;
            s->n_preload = 0;
            return;
        }
        s->u_motor = SUP_SQUEEZE_VOLTAGE * (1.0 - exp(-elapsed / SUP_SQUEEZE_TIME));
    } else if (s->step == ST_SETTLE) {
        if (!sup_check_force(s, f)) return;
        if (s->n_preload < SUP_PRELOAD_SAMPLES) {
            s->preload_samples[s->n_preload++] = f;
        } else {  /* the last SUP_PRELOAD_SAMPLES readings */
            int k;
            for (k = 1; k < SUP_PRELOAD_SAMPLES; ++k)
                s->preload_samples[k - 1] = s->preload_samples[k];
            s->preload_samples[SUP_PRELOAD_SAMPLES - 1] = f;
        }
        if (elapsed >= SUP_SETTLE_TIME - SUP_T_EPS) sup_hand_over(s);
    }
}

static void sup_force(Supervisor *s, int pending, double f)
{
    if (pending == CMD_RELEASE) {
        sup_begin_release(s);
        return;
    }
    if (sup_new_target(s, pending)) return;
    if (!sup_check_force(s, f)) return;
    sup_force_step(s, f);
    s->engaged_count = fabs(f - s->target) <= SUP_ENGAGED_BAND * s->target
                           ? s->engaged_count + 1 : 0;
    if (s->engaged_count >= SUP_ENGAGED_SAMPLES) sup_go(s, PH_HOLD, ST_NONE);
}

static void sup_hold(Supervisor *s, int pending, double f)
{
    if (pending == CMD_RELEASE) {
        sup_begin_release(s);
        return;
    }
    if (sup_new_target(s, pending)) return;
    if (s->phase == PH_FORCE) {  /* a new target was set: track it in FORCE */
        sup_force(s, CMD_NONE, f);
        return;
    }
    if (!sup_check_force(s, f)) return;
    sup_force_step(s, f);
}

static void sup_release(Supervisor *s)
{
    const double elapsed = s->t - s->step_start;
    double coast;
    if (s->step == ST_UNLOAD) {
        if (elapsed >= s->unload_time - SUP_T_EPS) {
            sup_go(s, PH_RELEASE, ST_BACK_OFF);
            sup_start_motor(s, -SUP_RELEASE_VOLTAGE, 1);
        }
        return;
    }
    if (sup_check_stall(s)) return;
    /* cut early by the coast of a shorted motor, omega tau_m, so the nut stops there */
    coast = s->travel_speed * SUP_TAU_M * SUP_TRAVEL_PER_RAD;
    if (s->travel + coast <= s->back_off_to) {
        s->u_motor = 0.0;
        sup_go(s, PH_RELEASED, ST_NONE);
    }
}

/* One sample at time t [s] with the readings of the motor current [A] and the load cell
 * [N]; the voltages for the next sample in u_motor and u_piezo. */
static void sup_step(Supervisor *s, double t, double i, double f)
{
    const int pending = s->pending;
    s->t = t;
    s->pending = CMD_NONE;
    if (s->phase == PH_FAULT) {
        s->u_motor = 0.0;
        s->u_piezo = SUP_PIEZO_REST_V;
        return;
    }
    if (s->phase != PH_RELEASED && !sup_update_current(s, i)) return;
    switch (s->phase) {
    case PH_RELEASED: sup_released(s, pending, i); break;
    case PH_STROKE: sup_stroke(s, pending, f); break;
    case PH_FORCE: sup_force(s, pending, f); break;
    case PH_HOLD: sup_hold(s, pending, f); break;
    case PH_RELEASE: sup_release(s); break;
    default: break;
    }
}

/* Supervisor.track: move the target of an engaged actuator, clipped to the force range. */
static double sup_track(Supervisor *s, double target)
{
    double lo, hi;
    if (!(s->phase == PH_STROKE || s->phase == PH_FORCE || s->phase == PH_HOLD)) return target;
    sup_force_range(s->has_preload ? s->preload : SUP_PLANNED_PRELOAD, &lo, &hi);
    s->target = target < lo ? lo : (target > hi ? hi : target);
    return s->target;
}

#endif
