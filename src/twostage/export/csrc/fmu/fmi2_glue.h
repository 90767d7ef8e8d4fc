/* fmi2_glue.h -- the FMI 2.0 co-simulation interface around one model of twostage.
 *
 * Included once by the FMU's own C file (fmu_controller.c, fmu_plant.c), which first
 * defines the model:
 *   typedef struct { ... } Model;                     its memory
 *   static void model_reset(Model *m);                to the initial state
 *   static int model_set_real(Model *m, fmi2ValueReference vr, double v);
 *   static int model_get_real(const Model *m, fmi2ValueReference vr, double *v);
 *   static int model_get_integer(const Model *m, fmi2ValueReference vr, int *v);
 *                                                     0, or -1 for a reference it has not
 *   static int model_set_boolean / model_get_boolean   (only with MODEL_HAS_BOOLEAN)
 *   static const char *model_do_step(Model *m, double t, double h);
 *                                                     NULL, or why the step is refused
 *   MODEL_GUID                                        the modelDescription's guid
 * and this file supplies every function of the FMI 2.0 standard (fmi2Functions.h); the
 * ones a co-simulation FMU without FMU-state or derivatives need not support return
 * fmi2Error with a logged reason. Written for twostage; no code from elsewhere.
 */
#ifndef TWOSTAGE_FMI2_GLUE_H
#define TWOSTAGE_FMI2_GLUE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* model_set_real's answer for a value that is NaN or infinite (it is not stored) */
#ifndef MODEL_NOT_FINITE
#define MODEL_NOT_FINITE (-2)
#endif
/* model_set_real's answer for a parameter outside its accepted range (not stored) */
#ifndef MODEL_OUT_OF_RANGE
#define MODEL_OUT_OF_RANGE (-3)
#endif

#include "fmi2Functions.h"

typedef struct {
    Model model;
    fmi2CallbackFunctions callbacks;
    char name[128];
    int logging;
    double time;
} Instance;

static void log_error(Instance *inst, const char *message)
{
    if (inst != NULL && inst->callbacks.logger != NULL)
        inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, fmi2Error,
                               "logStatusError", "%s", message);
}

static fmi2Status unsupported(fmi2Component c, const char *what)
{
    char text[160];
    strcpy(text, what);
    strcat(text, " is not supported by this FMU");
    log_error((Instance *)c, text);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s",
                              fmuType != fmi2CoSimulation
                                  ? "this FMU is for co-simulation only"
                                  : "the GUID does not match this FMU's modelDescription.xml");
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    if (functions != NULL) inst->callbacks = *functions;
    strncpy(inst->name, instanceName != NULL ? instanceName : "twostage", sizeof(inst->name) - 1);
    inst->logging = loggingOn;
    model_reset(&inst->model);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime)) {
        log_error((Instance *)c, "fmi2SetupExperiment: startTime is not a finite number");
        return fmi2Error;
    }
    ((Instance *)c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    model_reset(&inst->model);
    inst->time = 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    for (i = 0; i < nvr; ++i)
        if (model_get_real(&((Instance *)c)->model, vr[i], &value[i]) != 0) {
            log_error((Instance *)c, "fmi2GetReal: no Real variable with that value reference");
            return fmi2Error;
        }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    size_t i;
    for (i = 0; i < nvr; ++i) {
        int v;
        if (model_get_integer(&((Instance *)c)->model, vr[i], &v) != 0) {
            log_error((Instance *)c, "fmi2GetInteger: no Integer variable with that value "
                                     "reference");
            return fmi2Error;
        }
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
#ifdef MODEL_HAS_BOOLEAN
    size_t i;
    for (i = 0; i < nvr; ++i) {
        int v;
        if (model_get_boolean(&((Instance *)c)->model, vr[i], &v) != 0) {
            log_error((Instance *)c, "fmi2GetBoolean: no Boolean variable with that value "
                                     "reference");
            return fmi2Error;
        }
        value[i] = v ? fmi2True : fmi2False;
    }
    return fmi2OK;
#else
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2GetBoolean (no Boolean variables)");
#endif
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2GetString (no String variables)");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    char text[200];
    for (i = 0; i < nvr; ++i) {
        int refused = model_set_real(&((Instance *)c)->model, vr[i], value[i]);
        if (refused == MODEL_NOT_FINITE) {  /* the input is left as it was */
            snprintf(text, sizeof(text), "fmi2SetReal: value reference %u = %g is not a "
                     "finite number; the input keeps its last value", (unsigned)vr[i],
                     value[i]);
            log_error((Instance *)c, text);
            return fmi2Error;
        }
        if (refused == MODEL_OUT_OF_RANGE) {
            snprintf(text, sizeof(text), "fmi2SetReal: value reference %u = %g is outside "
                     "the parameter's accepted range (modelDescription.xml gives it); it "
                     "keeps its last value", (unsigned)vr[i], value[i]);
            log_error((Instance *)c, text);
            return fmi2Error;
        }
        if (refused != 0) {
            log_error((Instance *)c, "fmi2SetReal: not an input of this FMU");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetInteger (no Integer inputs)");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
#ifdef MODEL_HAS_BOOLEAN
    size_t i;
    for (i = 0; i < nvr; ++i)
        if (model_set_boolean(&((Instance *)c)->model, vr[i], value[i] != fmi2False) != 0) {
            log_error((Instance *)c, "fmi2SetBoolean: not a Boolean input of this FMU");
            return fmi2Error;
        }
    return fmi2OK;
#else
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetBoolean (no Boolean inputs)");
#endif
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetString (no String inputs)");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    (void)s;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)s;
    (void)b;
    (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    (void)b;
    (void)n;
    (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* Model-exchange functions: not this FMU's type (it declares co-simulation only). */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "model exchange"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    (void)e;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return unsupported(c, "model exchange");
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *e,
                                       fmi2Boolean *t)
{
    (void)noSet; (void)e; (void)t;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    (void)t;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t nx)
{
    (void)d; (void)nx;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t ni)
{
    (void)e; (void)ni;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    return unsupported(c, "model exchange");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    return unsupported(c, "model exchange");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = (Instance *)c;
    const char *refused;
    char text[240];
    const double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(isfinite(t) && isfinite(h) && h > 0.0)) {
        snprintf(text, sizeof(text), "fmi2DoStep: currentCommunicationPoint = %.17g s, "
                 "communicationStepSize = %.17g s: both must be finite and the step > 0", t, h);
        log_error(inst, text);
        return fmi2Error;
    }
    if (!(fabs(t - inst->time) <= 1e-9 * fmax(1.0, fabs(t)))) {
        snprintf(text, sizeof(text), "fmi2DoStep: currentCommunicationPoint = %.17g s, but "
                 "the last step ended at %.17g s: each step starts where the last one ended "
                 "(canGetAndSetFMUstate is false: no rollback, no repeated time)", t,
                 inst->time);
        log_error(inst, text);
        return fmi2Error;
    }
    if (!(h <= FMU_MAX_STEP_S)) {
        snprintf(text, sizeof(text), "fmi2DoStep: communicationStepSize = %.17g s: accepted "
                 "up to %.17g s (2e6 samples, docs/limits.md)", h, (double)FMU_MAX_STEP_S);
        log_error(inst, text);
        return fmi2Error;
    }
    refused = model_do_step(&inst->model, t, h);
    if (refused != NULL) {
        log_error(inst, refused);
        return fmi2Error;
    }
    inst->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus (every step completes synchronously)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s == fmi2LastSuccessfulTime) {
        *value = ((Instance *)c)->time;
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus of that kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}

#endif
