/* FMI 2.0 co-simulation interface of the reference plant (lf_plant_model.c holds the equations).
 *
 * States: instantiated → (fmi2SetupExperiment, parameters) → initialisation mode → step mode
 * (fmi2DoStep) → terminated; fmi2Reset returns to instantiated with the start values of
 * modelDescription.xml. Fixed parameters are set before fmi2ExitInitializationMode, inputs
 * at any time. A failed step leaves the instance in error: only fmi2Reset and fmi2FreeInstance work.
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "lf_plant_model.h"

typedef enum { INSTANTIATED, INITIALISATION, STEPPING, TERMINATED, FAILED } Mode;

typedef struct {
    Plant model;
    fmi2CallbackFunctions cb;
    char name[64];
    Mode mode;
    char message[256];
} Instance;

static fmi2Status fail(Instance *in, const char *message) {
    if (in->cb.logger) in->cb.logger(in->cb.componentEnvironment, in->name, fmi2Error, "logStatusError", "%s", message);
    return fmi2Error;
}

static void load_start_values(Instance *in) {
    memcpy(in->model.r, REAL_START, sizeof REAL_START);
    memcpy(in->model.b, BOOLEAN_START, sizeof BOOLEAN_START);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    (void)c; (void)loggingOn; (void)n; (void)categories;
    return fmi2OK; /* errors are always logged; there is nothing else to log */
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources; (void)visible; (void)loggingOn;
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    const char *why = type != fmi2CoSimulation ? "lf_plant is a co-simulation FMU (no model exchange)"
                      : (!guid || strcmp(guid, LF_PLANT_GUID) != 0) ? "the guid does not match modelDescription.xml"
                      : NULL;
    if (why) {
        if (cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", "%s", why);
        return NULL;
    }
    Instance *in = cb->allocateMemory(1, sizeof(Instance));
    if (!in) return NULL;
    in->cb = *cb;
    snprintf(in->name, sizeof in->name, "%s", name ? name : "lf_plant");
    in->mode = INSTANTIATED;
    load_start_values(in);
    return in;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *in = c;
    if (in) in->cb.freeMemory(in);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)startTime; (void)stopTimeDefined; (void)stopTime;
    Instance *in = c;
    return in->mode == INSTANTIATED ? fmi2OK : fail(in, "fmi2SetupExperiment: not in the instantiated state");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *in = c;
    if (in->mode != INSTANTIATED) return fail(in, "fmi2EnterInitializationMode: not in the instantiated state");
    in->mode = INITIALISATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *in = c;
    if (in->mode != INITIALISATION) return fail(in, "fmi2ExitInitializationMode: not in initialisation mode");
    int bad = plant_init(&in->model);
    if (bad >= 0) {
        snprintf(in->message, sizeof in->message, "parameter %s = %g is out of range", REAL_NAME[bad],
                 in->model.r[bad]);
        in->mode = FAILED;
        return fail(in, in->message);
    }
    in->mode = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *in = c;
    in->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *in = c;
    in->mode = INSTANTIATED;
    load_start_values(in);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *in = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL) return fail(in, "fmi2GetReal: unknown value reference");
        value[k] = in->model.r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Instance *in = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_BOOLEAN) return fail(in, "fmi2GetBoolean: unknown value reference");
        value[k] = in->model.b[vr[k]];
    }
    return fmi2OK;
}

/* Whether a variable of this causality may be set now: parameters (fixed) before the end of
 * the initialisation, inputs until the instance terminates. */
static int settable(const Instance *in, char causality) {
    if (causality == 'p') return in->mode == INSTANTIATED || in->mode == INITIALISATION;
    return causality == 'i' && in->mode != TERMINATED && in->mode != FAILED;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *in = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL || !settable(in, REAL_CAUSALITY[vr[k]]))
            return fail(in, "fmi2SetReal: the variable cannot be set now (or does not exist)");
        in->model.r[vr[k]] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Instance *in = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_BOOLEAN || !settable(in, BOOLEAN_CAUSALITY[vr[k]]))
            return fail(in, "fmi2SetBoolean: the variable cannot be set now (or does not exist)");
        in->model.b[vr[k]] = value[k] != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *in = c;
    if (in->mode != STEPPING) return fail(in, "fmi2DoStep: not in step mode");
    if (!(h > 0.0)) return fail(in, "fmi2DoStep: the step size must be positive");
    (void)t; /* the model is autonomous: the step depends on the state and the inputs, not on the time */
    if (plant_step(&in->model, h, in->message, sizeof in->message)) {
        in->mode = FAILED;
        return fail(in, in->message);
    }
    return fmi2OK;
}

/* ---- not supported: no Integer or String variables, no FMU state, no derivatives, no asynchronous steps */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    (void)vr; (void)value;
    return n ? fail(c, "fmi2GetInteger: lf_plant has no Integer variables") : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    (void)vr; (void)value;
    return n ? fail(c, "fmi2SetInteger: lf_plant has no Integer variables") : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr; (void)value;
    return n ? fail(c, "fmi2GetString: lf_plant has no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)vr; (void)value;
    return n ? fail(c, "fmi2SetString: lf_plant has no String variables") : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail(c, "fmi2GetFMUstate: not supported");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return fail(c, "fmi2SetFMUstate: not supported");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail(c, "fmi2FreeFMUstate: not supported");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s; (void)size;
    return fail(c, "fmi2SerializedFMUstateSize: not supported");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    (void)s; (void)bytes; (void)size;
    return fail(c, "fmi2SerializeFMUstate: not supported");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    (void)bytes; (void)size; (void)s;
    return fail(c, "fmi2DeSerializeFMUstate: not supported");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fail(c, "fmi2GetDirectionalDerivative: not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return fail(c, "fmi2SetRealInputDerivatives: not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return fail(c, "fmi2GetRealOutputDerivatives: not supported");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return fail(c, "fmi2CancelStep: steps are synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard; /* steps are synchronous: no status to inquire */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
