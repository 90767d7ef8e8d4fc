/* actuator_supervisor.h -- twostage.control.supervisor.Supervisor in C: the engagement's
 * state machine (RELEASED -> STROKE -> FORCE -> HOLD -> RELEASE -> RELEASED, and FAULT),
 * its monitors (twostage.control.monitors) and the force phase's MPC (twostage_mpc.c),
 * handed the measured preload. Both stroke strategies: the force squeeze (SUP_FORCE_SQUEEZE
 * 1, the default: the winding measured with the rotor held, the driver's current loop
 * ramped, the preload tripped on the load cell, checked, squeezed again or backed off, the
 * force per ampere learned) and the paper's voltage squeeze (0, PAPER_STRATEGY). Each
 * function mirrors the Python method of the same name; the constants (SUP_*) come from the
 * nominal rig in the data header. Not here: relatch (an application's), the thermal model
 * and the I/O delay (refused at export), a controller other than the paper's MPC.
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
       F_UNREACHABLE = 5, F_OPEN_WINDING = 6, F_OVERTEMPERATURE = 7, F_SUPPLY = 8 };
enum { CMD_NONE = 0, CMD_ENGAGE = 1, CMD_RELEASE = 2 };
enum { TRIP_NONE = 0, TRIP_FORCE = 1, TRIP_SUPPLY = 2, TRIP_BACKSTOP = 3 };

#define SUP_T_EPS 1e-12
#define SUP_FT_WINDOW 5      /* ForceTrip's slope: readings in the least-squares line */
#define SUP_METER_DROP 2     /* ResistanceMeter: the current loop's transient samples */

/* StartBlanking: the current checks off after a motor start until its inrush settles. */
typedef struct {
    double start, last, peak;
    int settled, has_last, count;
} Blanking;

static void blank_start(Blanking *b, double t, int inrush)
{
    b->start = inrush ? t : -HUGE_VAL;
    b->settled = !inrush;
    b->has_last = 0;
    b->last = 0.0;
    b->peak = 0.0;
    b->count = 0;
}

static int blank_update(Blanking *b, double t, double current)
{
    double last;
    int had_last, flat;
    if (b->settled) return 0;
    if (t - b->start >= SUP_BLANKING - 1e-12) {
        b->settled = 1;
        return 0;
    }
    last = b->last;
    had_last = b->has_last;
    b->last = current;
    b->has_last = 1;
    if (fabs(current) > b->peak) b->peak = fabs(current);
    flat = had_last && fabs(current - last) < SUP_BLANKING_STEP && fabs(current) < 0.5 * b->peak;
    if (SUP_BLANKING_STEP > 0.0) {
        b->count = flat ? b->count + 1 : 0;
        if (b->count >= SUP_TRIP_SAMPLES + 1) {
            b->settled = 1;
            return 0;
        }
    }
    return 1;
}

typedef struct {
    int phase, step, fault, pending, has_target, has_preload;
    double t, target, preload, step_start, stroke_start, motor_start;
    double u_motor, u_piezo, back_off_to, unload_time, reference;
    int motor_mode;                                 /* 0: u_motor a voltage, 1: a current */
    double bus, applied;                            /* the driver's readings */
    double i_filt;                                  /* CurrentFilter */
    double travel, travel_speed, i_prev, travel_r;  /* TravelEstimator (its R measured) */
    int has_i_prev;
    int slow, has_baseline, contact_count;          /* ContactDetector */
    double baseline;
    int force_contact_count, has_floor;             /* the load cell's contact */
    double f_floor, f_smooth;
    Blanking blanking, settling;
    int blank_now, settling_now, has_start_peak;
    double start_peak;
    int trip_count, engaged_count;                  /* PreloadTrip, Consecutive */
    double stall_since, stall_level;                /* StallMonitor */
    int stalling;
    double preload_samples[SUP_PRELOAD_SAMPLES];
    int n_preload;
    /* the plan for the preload to latch (_plan) */
    double planned_preload, force_per_amp, trip_current, backstop_current;
    /* the load cell's zero, measured while released */
    double tare, tare_sum;
    long tare_n;
    /* the winding measured in the last squeeze */
    int has_winding;
    double winding_resistance, winding_temperature;
    /* the force squeeze */
    int squeezes, backed_off, false_contacts, contact_by_force, has_contact, trip_kind;
    double approach_voltage, supply_limited_time;
    int sq_measure, has_f_first;
    double sq_command, sq_ramp_from, sq_rate, sq_peak, sq_limited_since, sq_backstop_count,
        sq_force_rate, sq_f_first, sq_f_last;
    double ft_f[SUP_FT_WINDOW], ft_target, ft_slope;  /* ForceTrip */
    int ft_n, ft_count;
    double rm_u, rm_i;                              /* ResistanceMeter */
    int rm_samples, rm_seen;
    /* the learned approach (SUP_LEARNED): the kiss point and the wear drift */
    int has_kiss_point, has_next_kiss, kiss_learned, has_contact_travel, learn_pending;
    double kiss_point, next_kiss, wear_drift, kiss_spread, contact_travel, slow_point;
    tsmpc_state mpc;                                /* the force phase */
    double x_prev;
    int has_x_prev;
    /* the tunable parameters (the FMU's parameters, value references 300-304): start at the
     * exported rig's values (SUP_*), set between steps; read where the macros were */
    struct {
        double fast_travel, kiss_margin, approach_voltage, release_voltage, preload_tolerance;
    } tun;
} Supervisor;

static double sup_within(double wanted, double bound)
{
    return wanted < -bound ? -bound : (wanted > bound ? bound : wanted);
}

static void sup_go(Supervisor *s, int phase, int step)
{
    s->phase = phase;
    s->step = step;
    s->step_start = s->t;
    s->has_floor = 0;
    s->contact_count = 0;  /* every count of consecutive samples starts again */
    s->force_contact_count = 0;
    s->trip_count = 0;
    s->engaged_count = 0;
}

static void sup_trip_fault(Supervisor *s, int fault)
{
    s->fault = fault;
    sup_go(s, PH_FAULT, ST_NONE);
    s->u_motor = 0.0;
    s->motor_mode = 0;
    s->u_piezo = SUP_PIEZO_REST_V;
}

/* _plan: the trip current, backstop and stall level for the preload [N]. The voltage
 * squeeze plans once, from the nominal motor and screw (the data header's). */
static void sup_plan(Supervisor *s, double preload)
{
    if (SUP_FORCE_SQUEEZE) {
        double backstop;
        s->trip_current = (preload + SUP_SPRING_AT_GAP) / s->force_per_amp;
        backstop = SUP_BACKSTOP * s->trip_current;
        if (backstop > 0.95 * SUP_CURRENT_RANGE) backstop = 0.95 * SUP_CURRENT_RANGE;
        if (SUP_DRIVER_LIMIT > 0.0 && backstop > SUP_DRIVER_LIMIT) backstop = SUP_DRIVER_LIMIT;
        s->backstop_current = backstop;
        s->stall_level = SUP_STALL_FRACTION * s->trip_current;
    } else {
        s->trip_current = SUP_TRIP_CURRENT;
        s->backstop_current = 0.0;
        s->stall_level = SUP_STALL_LEVEL;
    }
    s->planned_preload = preload;
    s->trip_count = 0;
    s->stalling = 0;
}

static void sup_reset(Supervisor *s)
{
    memset(s, 0, sizeof(*s));
    s->tun.fast_travel = SUP_FAST_TRAVEL;
    s->tun.kiss_margin = SUP_KISS_MARGIN;
    s->tun.approach_voltage = SUP_APPROACH_VOLTAGE;
    s->tun.release_voltage = SUP_RELEASE_VOLTAGE;
    s->tun.preload_tolerance = SUP_PRELOAD_TOLERANCE;
    s->phase = PH_RELEASED;
    s->u_piezo = SUP_PIEZO_REST_V;
    s->travel_r = SUP_R;
    s->approach_voltage = s->tun.approach_voltage;
    s->force_per_amp = SUP_NOMINAL_FORCE_PER_AMP;
    blank_start(&s->blanking, -HUGE_VAL, 1);
    blank_start(&s->settling, -HUGE_VAL, 1);
    sup_plan(s, SUP_PLANNED_PRELOAD);
}

static void sup_start_motor(Supervisor *s, double voltage, int inrush)
{
    s->u_motor = voltage;
    s->motor_mode = 0;
    s->motor_start = s->t;
    blank_start(&s->blanking, s->t, inrush);
    s->blank_now = inrush;
    s->has_start_peak = inrush && voltage != 0.0;
    s->start_peak = 0.0;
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
    double applied;
    if (!(isfinite(i) && fabs(i) <= SUP_CURRENT_RANGE)) {
        sup_trip_fault(s, F_CURRENT_SENSOR);
        return 0;
    }
    s->i_filt += SUP_FILTER_ALPHA * (i - s->i_filt);
    if (SUP_FORCE_SQUEEZE) applied = s->applied;  /* the driver's report */
    else if (s->motor_mode) applied = s->travel_r * i;
    else applied = sup_within(s->u_motor, s->bus);
    if (s->has_i_prev) {  /* eq. (2) over one sample */
        const double i_mean = 0.5 * (i + s->i_prev);
        const double dtheta = (applied * SUP_DT - s->travel_r * i_mean * SUP_DT
                               - SUP_L * (i - s->i_prev)) / SUP_K;
        s->travel += dtheta * SUP_TRAVEL_PER_RAD;
        s->travel_speed = dtheta / SUP_DT;
    }
    s->i_prev = i;
    s->has_i_prev = 1;
    s->blank_now = blank_update(&s->blanking, s->t, s->i_filt);
    s->settling_now = blank_update(&s->settling, s->t, s->i_filt);
    if (s->has_start_peak) {  /* an open winding: no current after a motor start */
        if (fabs(s->i_filt) > s->start_peak) s->start_peak = fabs(s->i_filt);
        if (s->t - s->motor_start >= 5 * SUP_DT - SUP_T_EPS) {
            const double u = fabs(s->u_motor) < s->bus ? fabs(s->u_motor) : s->bus;
            const double expected = u / SUP_R;
            if (s->start_peak < SUP_OPEN_FRACTION * expected) {
                sup_trip_fault(s, F_OPEN_WINDING);
                return 0;
            }
            s->has_start_peak = 0;
        }
    }
    return 1;
}

static int sup_check_stall(Supervisor *s)
{
    int driven;
    if (s->step == ST_SQUEEZE && SUP_FORCE_SQUEEZE) return 0;  /* its backstop, its timeout */
    driven = (s->u_motor != 0.0 || s->step == ST_SQUEEZE) && !s->blank_now;
    if (!(driven && s->i_filt * copysign(1.0, s->u_motor) > s->stall_level)) {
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

/* the load cell's range check, on its raw reading (the tare added back) */
static int sup_check_force(Supervisor *s, double f)
{
    const double raw = f + s->tare;
    if (isfinite(raw) && SUP_FORCE_MIN <= raw && raw <= SUP_FORCE_MAX) return 1;
    sup_trip_fault(s, F_FORCE_SENSOR);
    return 0;
}

static void sup_contact_start(Supervisor *s, int slow)
{
    s->slow = slow;
    s->has_baseline = 0;
    s->contact_count = 0;
}

static int sup_contact_update(Supervisor *s, double i, int rise)
{
    int spike = i > SUP_CONTACT_CURRENT;
    if (s->slow && rise) {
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

/* _approach: the slow approach, contact detection from a fresh baseline; from standstill a
 * motor start (its inrush blanked), else the speed change (the backstop until it settles) */
static void sup_approach(Supervisor *s, int standstill)
{
    sup_go(s, PH_STROKE, ST_APPROACH);
    sup_contact_start(s, 1);
    if (standstill) {
        sup_start_motor(s, s->approach_voltage, 1);
    } else {
        s->approach_voltage = s->u_motor = s->tun.approach_voltage;
        blank_start(&s->settling, s->t, SUP_BLANKING_RATE > 0.0);
        s->settling_now = SUP_BLANKING_RATE > 0.0;
    }
}

static int sup_over_temperature(Supervisor *s)
{
    if (!s->has_winding || s->winding_temperature <= SUP_WINDING_LIMIT) return 0;
    sup_trip_fault(s, F_OVERTEMPERATURE);
    return 1;
}

/* ForceTrip: the force predicted SUP_FORCE_LATENCY ahead at or above the aim */
static void ft_reset(Supervisor *s, double target)
{
    s->ft_target = target;
    s->ft_n = 0;
    s->ft_count = 0;
    s->ft_slope = 0.0;
}

static int ft_update(Supervisor *s, double force)
{
    int n, j;
    if (s->ft_n < SUP_FT_WINDOW) {
        s->ft_f[s->ft_n++] = force;
    } else {
        for (j = 1; j < SUP_FT_WINDOW; ++j) s->ft_f[j - 1] = s->ft_f[j];
        s->ft_f[SUP_FT_WINDOW - 1] = force;
    }
    n = s->ft_n;
    if (n >= 2) {  /* least-squares slope through (j dt, f_j) */
        const double mean_j = (n - 1) / 2.0;
        double mean_f = 0.0, sxx = 0.0, sxy = 0.0, slope;
        for (j = 0; j < n; ++j) mean_f += s->ft_f[j];
        mean_f /= n;
        for (j = 0; j < n; ++j) sxx += (j - mean_j) * (j - mean_j);
        for (j = 0; j < n; ++j) sxy += (j - mean_j) * (s->ft_f[j] - mean_f);
        slope = sxy / sxx / SUP_DT;
        s->ft_slope = slope > 0.0 ? slope : 0.0;
    }
    s->ft_count = force + s->ft_slope * SUP_FORCE_LATENCY >= s->ft_target ? s->ft_count + 1 : 0;
    return s->ft_count >= SUP_TRIP_SAMPLES;
}

static void sup_stroke_back_off(Supervisor *s)
{
    s->backed_off = 1;
    s->back_off_to = s->travel - SUP_RELATCH_BACK_OFF;
    sup_go(s, PH_STROKE, ST_BACK_OFF);
    sup_start_motor(s, -s->tun.release_voltage, 1);
}

/* _begin_force_squeeze: the current loop from the breakaway, half of it first (first: the
 * rotor held, the winding measured), then a ramp through the planned trip current */
static void sup_begin_force_squeeze(Supervisor *s, double f, int first)
{
    const double over = (1.0 + s->tun.preload_tolerance) * s->planned_preload;
    double breakaway, left, ramp, rate, ratio;
    if (first && f > over && !s->backed_off) {
        sup_stroke_back_off(s);
        return;
    }
    breakaway = f + SUP_SPRING_AT_GAP;
    breakaway = (breakaway > 0.0 ? breakaway : 0.0) / s->force_per_amp;
    s->squeezes += 1;
    s->trip_kind = TRIP_NONE;
    ft_reset(s, (1.0 - SUP_SQUEEZE_AIM) * s->planned_preload);
    left = s->planned_preload - f;
    if (!(left > 0.0)) left = 0.0;
    ratio = left / (0.5 * s->planned_preload);
    ramp = SUP_SQUEEZE_RAMP * (ratio > 1.0 ? ratio : 1.0);
    rate = s->trip_current - 0.8 * breakaway;
    rate = (rate > 0.0 ? rate : 0.0) / ramp;
    s->sq_measure = first ? SUP_RESISTANCE_SAMPLES : 0;
    s->sq_command = first ? 0.5 * breakaway : 0.8 * breakaway;
    s->sq_ramp_from = 0.8 * breakaway;
    s->sq_rate = rate > 1e-9 ? rate : 1e-9;
    s->sq_peak = 0.0;
    s->sq_limited_since = -1.0;
    s->sq_backstop_count = 0.0;
    s->sq_force_rate = (left > 0.05 * s->planned_preload ? left : 0.05 * s->planned_preload)
                       / ramp;
    s->has_f_first = 0;
    s->sq_f_last = 0.0;
    s->rm_u = s->rm_i = 0.0;
    s->rm_samples = s->rm_seen = 0;
    sup_go(s, PH_STROKE, ST_SQUEEZE);
    sup_start_motor(s, 0.0, 0);
    s->motor_mode = 1;
    s->u_motor = s->sq_command;
}

/* _measured_winding: R and its temperature from the held samples; none when the load cell
 * saw the force move (the rotor was not held) */
static void sup_measured_winding(Supervisor *s)
{
    const double f_first = s->has_f_first ? s->sq_f_first : 0.0;
    double r, limit, temperature;
    if (!(s->rm_samples && s->rm_i > 0.0)) return;
    r = s->rm_u / s->rm_i;
    limit = 5.0 * SUP_NOISE_STD > 0.02 * fabs(f_first) ? 5.0 * SUP_NOISE_STD
                                                       : 0.02 * fabs(f_first);
    if (fabs(s->sq_f_last - f_first) > limit || f_first < SUP_CONTACT_FORCE) return;
    temperature = SUP_T_REF + (r / SUP_R_REF - 1.0) / SUP_R_TC;
    /* no copper reads this: the rotor crept during the measurement */
    if (temperature < -60.0 || temperature > SUP_WINDING_LIMIT + SUP_PLAUSIBLE_MARGIN) return;
    s->has_winding = 1;
    s->winding_resistance = r;
    s->winding_temperature = temperature;
    s->travel_r = r;
    sup_over_temperature(s);
}

static void sup_latch(Supervisor *s, int kind)
{
    s->trip_kind = kind;
    sup_go(s, PH_STROKE, ST_SETTLE);
    s->u_motor = 0.0;
    s->motor_mode = 0;
    s->n_preload = 0;
}

static void sup_force_squeeze(Supervisor *s, double i, double f)
{
    double i_filt, slope, planned, scale, command, speed, damp, u;
    if (!sup_check_force(s, f)) return;
    if (s->sq_measure > 0) {  /* the rotor held: U = R i */
        if (fabs(i - s->sq_command) <= 0.1 * s->sq_command + 3.0 * SUP_CURRENT_NOISE_STD) {
            s->rm_seen += 1;
            if (s->rm_seen > SUP_METER_DROP) {
                s->rm_u += s->applied;
                s->rm_i += i;
                s->rm_samples += 1;
            }
        }
        if (!s->has_f_first) {
            s->sq_f_first = f;
            s->has_f_first = 1;
        }
        s->sq_f_last = f;
        s->sq_measure -= 1;
        if (s->sq_measure <= 0) {
            sup_measured_winding(s);
            if (s->phase == PH_FAULT) return;
            s->sq_command = s->sq_ramp_from;
        }
        s->u_motor = s->sq_command;
        return;
    }
    i_filt = s->i_filt;
    if (i_filt > s->sq_peak) s->sq_peak = i_filt;
    if (ft_update(s, f)) {
        sup_latch(s, TRIP_FORCE);
        return;
    }
    /* the supply limit: the driver at its supply and the current below its command */
    if (fabs(s->applied) >= 0.98 * s->bus && i_filt < 0.95 * s->sq_command) {
        if (s->sq_limited_since < 0.0) s->sq_limited_since = s->t;
        s->supply_limited_time += SUP_DT;
        if (s->t - s->sq_limited_since >= SUP_SUPPLY_TIMEOUT - SUP_T_EPS)
            sup_latch(s, TRIP_SUPPLY);
        return;
    }
    s->sq_limited_since = -1.0;
    /* damping: the speed from eq. (2) with the measured R */
    speed = (s->applied - s->travel_r * i) / SUP_K;
    damp = SUP_SQUEEZE_DAMPING * SUP_K / s->travel_r * (speed > 0.0 ? speed : 0.0);
    if (s->sq_command >= s->backstop_current) {
        /* at the backstop until the rotor has stopped (the damping lowers the current
         * while the nut still moves) */
        u = s->backstop_current - damp;
        s->u_motor = u > 0.0 ? u : 0.0;
        s->sq_backstop_count = damp > 0.1 * s->backstop_current ? 0.0
                                                                 : s->sq_backstop_count + 1.0;
        if (s->sq_backstop_count >= SUP_TRIP_SAMPLES + 1) {
            if (f < 0.5 * s->planned_preload) {
                sup_trip_fault(s, F_STALL);
                return;
            }
            sup_latch(s, TRIP_BACKSTOP);
        }
        return;
    }
    /* the force rises at most 1.25 x its planned rate */
    slope = s->ft_slope;
    planned = s->sq_force_rate;
    if (slope <= 1.25 * planned) {
        scale = 1.0;
    } else {
        scale = 1.25 * planned / slope;
        if (scale < 0.3) scale = 0.3;
    }
    command = s->sq_command + scale * s->sq_rate * SUP_DT;
    s->sq_command = command < s->backstop_current ? command : s->backstop_current;
    u = s->sq_command - damp;
    s->u_motor = u > 0.0 ? u : 0.0;
}

/* the settle step's mean of the load cell's last readings [N] */
static double sup_preload_mean(const Supervisor *s)
{
    double sum = 0.0;
    int k;
    for (k = 0; k < s->n_preload; ++k) sum += s->preload_samples[k];
    return sum / s->n_preload;
}

/* _learn_kiss: this engagement's contact travel against its prediction */
static void sup_learn_kiss(Supervisor *s)
{
    if (!s->has_contact_travel) return;
    if (s->has_next_kiss) {
        const double error = s->contact_travel - s->next_kiss;
        s->wear_drift += SUP_KISS_GAIN * error;
        s->kiss_spread = s->kiss_learned <= 1 ? fabs(error)
                                              : 0.7 * s->kiss_spread + 0.3 * fabs(error);
    }
    s->kiss_point = s->contact_travel;
    s->has_kiss_point = 1;
    s->kiss_learned += 1;
    s->next_kiss = s->contact_travel + s->wear_drift;
    s->has_next_kiss = 1;
}

/* _slow_point: where the fast step ends */
static double sup_slow_point(const Supervisor *s)
{
    double margin, point;
    if (!SUP_LEARNED || !s->has_next_kiss) return s->tun.fast_travel;
    margin = s->tun.kiss_margin > 3.0 * s->kiss_spread ? s->tun.kiss_margin
                                                       : 3.0 * s->kiss_spread;
    point = s->next_kiss - margin;
    return point > 0.0 ? point : 0.0;
}

/* _fast_done: the fixed travel, or the stop predicted from eq. (2)'s speed estimate */
static int sup_fast_done(const Supervisor *s)
{
    double excess;
    if (!SUP_LEARNED || !s->has_next_kiss) return s->travel >= s->tun.fast_travel;
    excess = s->travel_speed - SUP_APPROACH_SPEED;
    if (excess < 0.0) excess = 0.0;
    return s->travel + excess * SUP_TAU_M * SUP_TRAVEL_PER_RAD >= s->slow_point;
}

static void sup_hand_over(Supervisor *s)
{
    const double preload = sup_preload_mean(s);
    s->preload = preload;
    s->has_preload = 1;
    if (!(preload > 0.0)) {
        sup_trip_fault(s, F_FORCE_SENSOR);
        return;
    }
    if (SUP_FORCE_SQUEEZE && s->has_target) {
        /* a target the planned preload reaches, missed within the preload's tolerance, is
         * clipped to the stack's edge rather than refused */
        const double slack = s->tun.preload_tolerance * s->planned_preload;
        double lo, hi;
        sup_force_range(preload, &lo, &hi);
        if (hi < s->target && s->target <= hi + slack) s->target = hi;
        else if (lo - slack <= s->target && s->target < lo) s->target = lo;
    }
    if (sup_unreachable(s, preload)) return;
    tsmpc_init(&s->mpc, SUP_PIEZO_REST_V);
    s->has_x_prev = 0;
    s->reference = preload;
    if (s->learn_pending) {
        s->learn_pending = 0;
        sup_learn_kiss(s);
    }
    sup_go(s, PH_FORCE, ST_NONE);
}

/* _settled_force_squeeze: learn the force per ampere; squeeze again if short, back off if
 * over; 1 when the stroke goes on */
static int sup_settled_force_squeeze(Supervisor *s)
{
    const double preload = sup_preload_mean(s);
    if (s->trip_kind == TRIP_FORCE && s->sq_peak > 0.0 && preload > 0.0) {
        double fpa = (preload + SUP_SPRING_AT_GAP) / s->sq_peak;
        if (fpa < SUP_NOMINAL_FORCE_PER_AMP / SUP_LEARN_BOUNDS)
            fpa = SUP_NOMINAL_FORCE_PER_AMP / SUP_LEARN_BOUNDS;
        if (fpa > SUP_NOMINAL_FORCE_PER_AMP * SUP_LEARN_BOUNDS)
            fpa = SUP_NOMINAL_FORCE_PER_AMP * SUP_LEARN_BOUNDS;
        s->force_per_amp = fpa;
        sup_plan(s, s->planned_preload);
    }
    if (preload < (1.0 - 0.8 * s->tun.preload_tolerance) * s->planned_preload
        && s->trip_kind == TRIP_FORCE && s->squeezes <= SUP_RESQUEEZES) {
        sup_begin_force_squeeze(s, preload, 0);
        return 1;
    }
    if (preload > (1.0 + s->tun.preload_tolerance) * s->planned_preload && !s->backed_off) {
        sup_stroke_back_off(s);
        return 1;
    }
    return 0;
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
    if (s->tare_n) {
        s->tare = s->tare_sum / s->tare_n;
        s->tare_sum = 0.0;
        s->tare_n = 0;
        if (fabs(s->tare) > SUP_TARE_LIMIT) {
            sup_trip_fault(s, F_FORCE_SENSOR);
            return;
        }
    }
    if (sup_over_temperature(s)) return;
    if (s->bus < 0.5 * SUP_SUPPLY) {
        sup_trip_fault(s, F_SUPPLY);
        return;
    }
    if (sup_unreachable(s, SUP_PLANNED_PRELOAD)) return;
    s->travel = 0.0;
    s->travel_speed = 0.0;
    s->has_i_prev = 0;
    s->i_filt = 0.0;
    s->false_contacts = 0;
    s->backed_off = 0;
    s->has_contact_travel = 0;
    s->learn_pending = 1;
    s->slow_point = sup_slow_point(s);
    if (!sup_update_current(s, i)) return;
    s->stroke_start = s->t;
    sup_go(s, PH_STROKE, ST_FAST);
    sup_contact_start(s, 0);
    sup_start_motor(s, SUP_FAST_VOLTAGE, 1);
}

static void sup_stroke(Supervisor *s, int pending, double i, double f)
{
    const double elapsed = s->t - s->step_start;
    if (pending == CMD_RELEASE && (s->step == ST_FAST || s->step == ST_APPROACH)) {
        sup_go(s, PH_RELEASE, ST_BACK_OFF);
        sup_start_motor(s, -s->tun.release_voltage, 1);
        s->back_off_to = 0.0;
        return;
    }
    if (sup_check_stall(s)) return;
    if (s->step == ST_FAST || s->step == ST_APPROACH) {
        const double stroke_time = s->t - s->stroke_start;
        const int by_current = !s->blank_now
                               && sup_contact_update(s, s->i_filt, !s->settling_now);
        int by_force = 0;
        /* the load cell sees the pad first: a rise of contact_force above the least
         * smoothed force since the step began */
        if (!s->has_floor) {
            s->f_floor = s->f_smooth = f;
            s->has_floor = 1;
        }
        s->f_smooth += 0.3 * (f - s->f_smooth);
        if (s->f_smooth < s->f_floor) s->f_floor = s->f_smooth;
        if (SUP_FORCE_SQUEEZE) {
            const int rising = f >= SUP_CONTACT_FORCE && f - s->f_floor >= SUP_CONTACT_FORCE;
            s->force_contact_count = rising ? s->force_contact_count + 1 : 0;
            by_force = s->force_contact_count >= SUP_TRIP_SAMPLES;
        }
        if (by_current || by_force) {
            s->contact_by_force = by_force && !by_current;
            if (!(s->backed_off && s->has_contact)) {
                s->contact_travel = s->travel;  /* (after a back-off: the first contact's) */
                s->has_contact_travel = 1;
            }
            s->has_contact = 1;
            s->back_off_to = s->travel - SUP_HOME_GAP;
            sup_go(s, PH_STROKE, ST_BRAKE);
            s->u_motor = 0.0;
            return;
        }
        if (s->travel > SUP_MAX_TRAVEL || stroke_time > SUP_STROKE_TIMEOUT) {
            sup_trip_fault(s, F_NO_CONTACT);
            return;
        }
        if (s->step == ST_FAST && sup_fast_done(s)) sup_approach(s, 0);
    } else if (s->step == ST_BRAKE) {
        /* the force squeeze measures the winding with the rotor held: the shorted motor's
         * current must have died out first (at most 5 brakes) */
        const int turning = SUP_FORCE_SQUEEZE && fabs(s->i_filt) > 2.0 * SUP_CONTACT_RISE
                            && elapsed < 5.0 * SUP_BRAKE_TIME - SUP_T_EPS;
        if (elapsed >= SUP_BRAKE_TIME - SUP_T_EPS && !turning) {
            if (SUP_FORCE_SQUEEZE) {
                if (f < SUP_CONTACT_FORCE && !s->contact_by_force) {
                    /* the current's contact, which the load cell does not see */
                    s->false_contacts += 1;
                    if (s->false_contacts >= 2) {
                        sup_trip_fault(s, s->travel < 0.1 * s->tun.fast_travel ? F_STALL
                                                                             : F_FORCE_SENSOR);
                        return;
                    }
                    s->has_contact = 0;
                    sup_approach(s, 1);
                    return;
                }
                sup_begin_force_squeeze(s, f, 1);
                return;
            }
            sup_go(s, PH_STROKE, ST_SQUEEZE);
            sup_start_motor(s, 0.0, 0);  /* a ramp from 0 V: no inrush */
        }
    } else if (s->step == ST_SQUEEZE && SUP_FORCE_SQUEEZE) {
        sup_force_squeeze(s, i, f);
    } else if (s->step == ST_BACK_OFF) {
        const double coast = s->travel_speed * SUP_TAU_M * SUP_TRAVEL_PER_RAD;
        if (s->travel + coast <= s->back_off_to) {
            s->u_motor = 0.0;
            s->approach_voltage = SUP_RELATCH_VOLTAGE;
            sup_approach(s, 1);
        }
    } else if (s->step == ST_SQUEEZE) {
        const double i_filt = s->i_filt;
        if (elapsed > SUP_FALSE_CONTACT_RAMPS * SUP_SQUEEZE_TIME && i_filt < s->stall_level) {
            s->has_contact = 0;
            sup_approach(s, 0);  /* the ramp is done but the current stays low: runs free */
            return;
        }
        s->trip_count = i_filt > s->trip_current ? s->trip_count + 1 : 0;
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
        if (elapsed >= SUP_SETTLE_TIME - SUP_T_EPS) {
            if (SUP_FORCE_SQUEEZE && sup_settled_force_squeeze(s)) return;
            sup_hand_over(s);
        }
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
            sup_start_motor(s, -s->tun.release_voltage, 1);
        }
        return;
    }
    if (sup_check_stall(s)) return;
    /* cut early by the coast of a shorted motor, omega tau_m, so the nut stops there */
    coast = s->travel_speed * SUP_TAU_M * SUP_TRAVEL_PER_RAD;
    if (s->travel + coast <= s->back_off_to) {
        s->u_motor = 0.0;
        if (s->has_kiss_point && s->has_contact_travel) {  /* _released_home */
            const double next = s->kiss_point - (s->travel + coast) + s->wear_drift;
            s->next_kiss = next > 0.0 ? next : 0.0;
        }
        sup_go(s, PH_RELEASED, ST_NONE);
    }
}

/* One sample at time t [s] with the readings of the motor current [A], the load cell [N],
 * the driver's supply [V] and the mean voltage it applied over the sample that ended [V];
 * the commands for the next sample in u_motor (a voltage, or a current while motor_mode is
 * 1) and u_piezo [V]. */
static void sup_step(Supervisor *s, double t, double i, double f, double bus, double applied)
{
    const int pending = s->pending;
    s->t = t;
    s->pending = CMD_NONE;
    s->bus = bus;
    s->applied = applied;
    if (s->phase == PH_FAULT) {
        s->u_motor = 0.0;
        s->u_piezo = SUP_PIEZO_REST_V;
        return;
    }
    if (s->phase == PH_RELEASED) {
        if (SUP_TARE && isfinite(f)) {  /* the zero of an unloaded cell */
            s->tare_sum += f;
            s->tare_n += 1;
        }
    } else {
        f -= s->tare;
        if (!sup_update_current(s, i)) return;
    }
    switch (s->phase) {
    case PH_RELEASED: sup_released(s, pending, i); break;
    case PH_STROKE: sup_stroke(s, pending, i, f); break;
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
    sup_force_range(s->has_preload ? s->preload : s->planned_preload, &lo, &hi);
    s->target = target < lo ? lo : (target > hi ? hi : target);
    return s->target;
}

#endif
