/* fmu_actuator.c -- the whole two-stage actuator as an FMI 2.0 co-simulation FMU: the
 * supervisor (actuator_supervisor.h, with the paper's MPC in the force phase) driving the
 * actuator's plant (actuator_plant.h: DC motor, self-locking screw, return spring, stack and
 * pad), both from the rig the FMU was exported for; ideal sensors (the plant's current and
 * force, no noise).
 *
 * Value references (modelDescription.xml lists them with units and descriptions):
 *   Real 0  force_reference_kN  input   the clamp force to engage to [kN]; while engaged, a
 *                                  new value moves the target (clipped to the force range)
 *   Boolean 1  engage          input   a rise (false to true) commands the engagement
 *   Boolean 2  release         input   a rise (false to true) commands the release
 *   Real 300 fast_travel_m     tunable parameter  the first engagement's fast travel [m]
 *   Real 301 kiss_margin_m     tunable parameter  the slow point before the kiss point [m]
 *   Real 302 approach_voltage_V tunable parameter the approach voltage [V]
 *   Real 303 release_voltage_V tunable parameter  the back-off voltage [V]
 *   Real 304 preload_tolerance tunable parameter  the preload's tolerance [1]
 *                                  (each starts at the exported rig's supervisor value and
 *                                  accepts its parameter's range, TUNABLE_RANGE; set
 *                                  between steps, it acts from the next step)
 *   100 force_kN           output  the clamp force at the step's end [kN]
 *   101 motor_current_A    output  the motor current at the step's end [A]
 *   102 motor_voltage_V    output  the motor voltage applied over the step [V] (in the
 *                                  force squeeze's current mode, the current loop's mean)
 *   103 voltage_V          output  the stack voltage command applied over the step [V]
 *   104 position_m         output  the nut's position from home at the step's end [m]
 *   105 preload_kN         output  the measured preload (0 before the hand-over) [kN]
 *   200 phase              output  0 RELEASED 1 STROKE 2 FORCE 3 HOLD 4 RELEASE 5 FAULT
 *   201 step               output  0 none 1 fast 2 approach 3 brake 4 squeeze 5 settle
 *                                  6 unload 7 back_off
 *   202 fault              output  0 none 1 no_contact 2 stall 3 current_sensor
 *                                  4 force_sensor 5 unreachable_reference
 *                                  6 open_winding 7 overtemperature 8 supply
 * fmi2DoStep(t_k, T): the commands, the supervisor's sample at t_k on the plant's readings
 * (current, force, the driver's supply and the mean voltage it applied over the last step),
 * then the plant over [t_k, t_k + T] with its commands. The step must be T.
 */
#include <math.h>
#include <stdio.h>

#include "fmi2TypesPlatform.h"

#define MODEL_NOT_FINITE (-2)  /* as fmi2_glue.h: model_set_real's answer for NaN */
#define MODEL_OUT_OF_RANGE (-3)  /* as fmi2_glue.h: a parameter outside its range */
#include "fmu_actuator_data.h"
#include "actuator_plant.h"
#include "actuator_supervisor.h"

typedef struct {
    ActuatorPlant plant;
    Supervisor sup;
    double reference_kN;
    int engage, release, last_engage, last_release;  /* the Boolean commands */
    char message[200];
} Model;

static void model_reset(Model *m)
{
    plant_reset(&m->plant);
    sup_reset(&m->sup);
    m->reference_kN = 0.0;
    m->engage = m->release = m->last_engage = m->last_release = 0;
}

/* the tunable parameters: value reference 300 + i */
static double *model_tunable(Model *m, fmi2ValueReference vr)
{
    switch (vr) {
    case 300: return &m->sup.tun.fast_travel;
    case 301: return &m->sup.tun.kiss_margin;
    case 302: return &m->sup.tun.approach_voltage;
    case 303: return &m->sup.tun.release_voltage;
    case 304: return &m->sup.tun.preload_tolerance;
    default: return NULL;
    }
}

#define MODEL_HAS_BOOLEAN 1
static int model_set_boolean(Model *m, fmi2ValueReference vr, int v)
{
    switch (vr) {
    case 1: m->engage = v != 0; return 0;
    case 2: m->release = v != 0; return 0;
    default: return -1;
    }
}

static int model_get_boolean(const Model *m, fmi2ValueReference vr, int *v)
{
    switch (vr) {
    case 1: *v = m->engage; return 0;
    case 2: *v = m->release; return 0;
    default: return -1;
    }
}

static int model_set_real(Model *m, fmi2ValueReference vr, double v)
{
    double *tunable = model_tunable(m, vr);
    if ((vr == 0 || tunable != NULL) && !isfinite(v)) return MODEL_NOT_FINITE;  /* kept */
    if (vr == 0) {
        m->reference_kN = v;
        return 0;
    }
    if (tunable == NULL) return -1;
    if (v < TUNABLE_RANGE[vr - 300][0] || v > TUNABLE_RANGE[vr - 300][1])
        return MODEL_OUT_OF_RANGE;  /* the parameter's own range (modelDescription min/max) */
    *tunable = v;
    return 0;
}

static int model_get_real(const Model *m, fmi2ValueReference vr, double *v)
{
    switch (vr) {
    case 0: *v = m->reference_kN; return 0;
    case 300: case 301: case 302: case 303: case 304:
        *v = *model_tunable((Model *)m, vr);
        return 0;
    case 100: *v = m->plant.force / 1000.0; return 0;
    case 101: *v = m->plant.current; return 0;
    case 102: *v = m->sup.motor_mode ? m->plant.applied : m->sup.u_motor; return 0;
    case 103: *v = m->sup.u_piezo; return 0;
    case 104: *v = plant_position(&m->plant); return 0;
    case 105: *v = m->sup.has_preload ? m->sup.preload / 1000.0 : 0.0; return 0;
    default: return -1;
    }
}

static int model_get_integer(const Model *m, fmi2ValueReference vr, int *v)
{
    switch (vr) {
    case 200: *v = m->sup.phase; return 0;
    case 201: *v = m->sup.step; return 0;
    case 202: *v = m->sup.fault; return 0;
    default: return -1;
    }
}

static const char *model_do_step(Model *m, double t, double h)
{
    const double target = m->reference_kN * 1000.0;
    double t_k;
    if (!(fabs(h - SUP_DT) <= 1e-9 * SUP_DT)) {
        snprintf(m->message, sizeof(m->message),
                 "communication step %.17g s: the supervisor samples at T = %.17g s, so "
                 "every step must be T", h, (double)SUP_DT);
        return m->message;
    }
    if (m->engage && !m->last_engage) {
        if (!(isfinite(target) && target > 0.0)) {
            snprintf(m->message, sizeof(m->message),
                     "engage with force_reference_kN = %.6g: accepted a force > 0 kN",
                     m->reference_kN);
            return m->message;
        }
        m->sup.target = target;
        m->sup.has_target = 1;
        m->sup.pending = CMD_ENGAGE;
    } else if (m->sup.has_target && isfinite(target) && target != m->sup.target) {
        sup_track(&m->sup, target);
    }
    if (m->release && !m->last_release) m->sup.pending = CMD_RELEASE;
    m->last_engage = m->engage;
    m->last_release = m->release;
    t_k = nearbyint(t * 1e12) / 1e12;  /* the sample's time, as the Python loop rounds it */
    sup_step(&m->sup, t_k, m->plant.current, m->plant.force, ACT_SUPPLY, m->plant.applied);
    plant_advance(&m->plant, m->sup.u_motor, m->sup.motor_mode, m->sup.u_piezo);
    return NULL;
}

/* the longest communication step: 2e6 samples (docs/limits.md, MAX_SAMPLES) */
#define FMU_MAX_STEP_S (2e6 * SUP_DT)
#include "fmi2_glue.h"
