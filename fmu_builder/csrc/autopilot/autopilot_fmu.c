/* autopilot_fmu.c: the shipid heading autopilot (discrete PID) as an FMI 2.0 co-simulation FMU.
 *
 * The same arithmetic, in the same order, as shipid.autopilot.HeadingAutopilot.update:
 *
 *   e         = remainder(psi_ref - psi, 2 pi)
 *   unlimited = Kp e + Ki integral - Kd r
 *   limited   = clamp(unlimited, -rudder_limit, rudder_limit)
 *   integral += e dt      unless limited != unlimited and e * unlimited > 0 (conditional integration)
 *   delta     = clamp(limited, delta - rudder_rate dt, delta + rudder_rate dt)
 *
 * One update per fmi2DoStep, from the inputs present at the start of the step; the output `delta`
 * is the new order at the end of the step (a Jacobi master applies it over the next interval).
 * The communication step must equal the parameter `dt` (the design step).
 *
 * Every entry point checks its arguments and the call order and logs what it expected; nothing an
 * importer does crashes it. Compiled with -ffp-contract=off so that no multiply-add is fused.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* 2 math.pi as Python rounds it */
#define TWO_PI 6.283185307179586

#ifndef AP_GUID
#define AP_GUID "{shipid-autopilot}"
#endif

enum { VR_PSI_REF, VR_PSI, VR_R, VR_DELTA, VR_INTEGRAL, VR_KP, VR_KI, VR_KD, VR_DT, VR_LIMIT,
       VR_RATE, VR_DELTA0, N_VR };
enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };

typedef struct {
    double v[N_VR];
    double time;
} ApState;

typedef struct {
    ApState s;
    int mode;
    char name[128];
    fmi2CallbackFunctions cb;
    int logging_on;
} ApInstance;

/* Start values: inputs, outputs, then the parameters Kp Ki Kd dt rudder_limit rudder_rate delta0
 * (the builder defines AP_PARAMETERS with the design's numbers, as in the model description). */
#ifndef AP_PARAMETERS
#define AP_PARAMETERS 1.0, 0.0, 0.0, 0.1, 0.6108652381980153, 0.2492330171847902, 0.0
#endif
static const double START[N_VR] = {0.0, 0.0, 0.0, 0.0, 0.0, AP_PARAMETERS};

static void logf_(ApInstance *a, fmi2Status status, const char *fmt, ...)
{
    char msg[512];
    va_list args;
    if (a == NULL || a->cb.logger == NULL) return;
    if (status == fmi2OK && !a->logging_on) return;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    /* the FMI 2 logger reads the message as a printf format: escape '%' */
    for (char *p = msg; *p; ++p)
        if (*p == '%') *p = ' ';
    a->cb.logger(a->cb.componentEnvironment, a->name, status, "logStatusError", msg);
}

#define CHECK_INSTANCE(c, fn) \
    ApInstance *a = (ApInstance *)(c); \
    if (a == NULL) return fmi2Error;

static fmi2Status fail(ApInstance *a, const char *fn, const char *what)
{
    logf_(a, fmi2Error, "%s: %s", fn, what);
    return fmi2Error;
}

static int is_parameter(fmi2ValueReference vr) { return vr >= VR_KP && vr < N_VR; }
static int is_input(fmi2ValueReference vr) { return vr <= VR_R; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    CHECK_INSTANCE(c, "fmi2SetDebugLogging");
    (void)nCategories; (void)categories;
    a->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    ApInstance *a;
    (void)fmuResourceLocation; (void)visible;
    if (functions == NULL) return NULL;
    a = (ApInstance *)calloc(1, sizeof(ApInstance));
    if (a == NULL) return NULL;
    a->cb = *functions;
    a->logging_on = loggingOn ? 1 : 0;
    snprintf(a->name, sizeof a->name, "%s", instanceName ? instanceName : "autopilot");
    if (fmuType != fmi2CoSimulation) {
        fail(a, "fmi2Instantiate", "fmuType: expected fmi2CoSimulation (this FMU has no model exchange)");
        free(a);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, AP_GUID) != 0) {
        logf_(a, fmi2Error, "fmi2Instantiate: wrong GUID %s, expected %s", fmuGUID ? fmuGUID : "(null)", AP_GUID);
        free(a);
        return NULL;
    }
    memcpy(a->s.v, START, sizeof START);
    a->mode = MODE_INSTANTIATED;
    return a;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    CHECK_INSTANCE(c, "fmi2SetupExperiment");
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (a->mode != MODE_INSTANTIATED) return fail(a, "fmi2SetupExperiment", "expected the instantiated state");
    if (!isfinite(startTime)) return fail(a, "fmi2SetupExperiment", "startTime: expected a finite time");
    a->s.time = startTime;
    return fmi2OK;
}

static fmi2Status check_parameters(ApInstance *a, const char *fn)
{
    const double *v = a->s.v;
    if (!(v[VR_DT] > 0 && isfinite(v[VR_DT]))) return fail(a, fn, "dt: expected a positive step in s");
    if (!(v[VR_LIMIT] > 0 && v[VR_LIMIT] <= 1.5707963267948966))
        return fail(a, fn, "rudder_limit: expected a rudder angle in (0, pi/2] rad");
    if (!(v[VR_RATE] > 0 && isfinite(v[VR_RATE]))) return fail(a, fn, "rudder_rate: expected a positive rate in rad/s");
    if (!(fabs(v[VR_DELTA0]) <= v[VR_LIMIT])) return fail(a, fn, "delta0: expected |delta0| <= rudder_limit");
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK_INSTANCE(c, "fmi2EnterInitializationMode");
    if (a->mode != MODE_INSTANTIATED) return fail(a, "fmi2EnterInitializationMode", "expected the instantiated state");
    a->mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK_INSTANCE(c, "fmi2ExitInitializationMode");
    if (a->mode != MODE_INIT) return fail(a, "fmi2ExitInitializationMode", "expected initialization mode");
    if (check_parameters(a, "fmi2ExitInitializationMode") != fmi2OK) {
        a->mode = MODE_ERROR;
        return fmi2Error;
    }
    a->s.v[VR_DELTA] = a->s.v[VR_DELTA0];
    a->s.v[VR_INTEGRAL] = 0.0;
    a->mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK_INSTANCE(c, "fmi2Terminate");
    if (a->mode != MODE_STEP && a->mode != MODE_ERROR) return fail(a, "fmi2Terminate", "expected step mode");
    a->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK_INSTANCE(c, "fmi2Reset");
    memcpy(a->s.v, START, sizeof START);
    a->s.time = 0.0;
    a->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

static fmi2Status check_refs(ApInstance *a, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                             const void *values)
{
    if (nvr > 0 && (vr == NULL || values == NULL)) return fail(a, fn, "NULL value reference or value array");
    for (size_t i = 0; i < nvr; ++i)
        if (vr[i] >= N_VR) {
            logf_(a, fmi2Error, "%s: unknown value reference %u, expected 0 .. %d", fn, (unsigned)vr[i], N_VR - 1);
            return fmi2Error;
        }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    CHECK_INSTANCE(c, "fmi2GetReal");
    if (check_refs(a, "fmi2GetReal", vr, nvr, value) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) value[i] = a->s.v[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    CHECK_INSTANCE(c, "fmi2SetReal");
    if (check_refs(a, "fmi2SetReal", vr, nvr, value) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] == VR_DELTA || vr[i] == VR_INTEGRAL)
            return fail(a, "fmi2SetReal", "delta and integral are outputs: they cannot be set");
        if (is_parameter(vr[i]) && a->mode != MODE_INSTANTIATED && a->mode != MODE_INIT)
            return fail(a, "fmi2SetReal", "parameters are fixed after initialization");
        if (!isfinite(value[i])) {
            logf_(a, fmi2Error, "fmi2SetReal: %s value reference %u is NaN or infinite; expected a finite value",
                  is_input(vr[i]) ? "input" : "parameter", (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; ++i) a->s.v[vr[i]] = value[i];
    return fmi2OK;
}

static fmi2Status no_such(ApInstance *a, const char *fn, size_t nvr)
{
    if (nvr == 0) return fmi2OK;
    return fail(a, fn, "this FMU has no variable of this type");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2GetInteger", nvr); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2GetBoolean", nvr); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2GetString", nvr); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2SetInteger", nvr); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2SetBoolean", nvr); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ CHECK_INSTANCE(c, ""); (void)vr; (void)value; return no_such(a, "fmi2SetString", nvr); }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK_INSTANCE(c, "fmi2GetFMUstate");
    if (state == NULL) return fail(a, "fmi2GetFMUstate", "NULL state pointer");
    if (*state == NULL) *state = calloc(1, sizeof(ApState));
    if (*state == NULL) return fail(a, "fmi2GetFMUstate", "out of memory");
    memcpy(*state, &a->s, sizeof(ApState));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    CHECK_INSTANCE(c, "fmi2SetFMUstate");
    if (state == NULL) return fail(a, "fmi2SetFMUstate", "NULL state");
    memcpy(&a->s, state, sizeof(ApState));
    if (a->mode == MODE_ERROR) a->mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK_INSTANCE(c, "fmi2FreeFMUstate");
    if (state != NULL && *state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    CHECK_INSTANCE(c, "fmi2SerializedFMUstateSize");
    (void)state;
    if (size == NULL) return fail(a, "fmi2SerializedFMUstateSize", "NULL size pointer");
    *size = sizeof(ApState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    CHECK_INSTANCE(c, "fmi2SerializeFMUstate");
    if (state == NULL || bytes == NULL || size < sizeof(ApState))
        return fail(a, "fmi2SerializeFMUstate", "expected a state and a buffer of fmi2SerializedFMUstateSize bytes");
    memcpy(bytes, state, sizeof(ApState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    CHECK_INSTANCE(c, "fmi2DeSerializeFMUstate");
    if (bytes == NULL || state == NULL || size != sizeof(ApState))
        return fail(a, "fmi2DeSerializeFMUstate", "expected a buffer of fmi2SerializedFMUstateSize bytes");
    if (*state == NULL) *state = calloc(1, sizeof(ApState));
    if (*state == NULL) return fail(a, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(*state, bytes, sizeof(ApState));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    CHECK_INSTANCE(c, "");
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fail(a, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    CHECK_INSTANCE(c, "");
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(a, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    CHECK_INSTANCE(c, "");
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(a, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder=0)");
}

static double clamp(double x, double lo, double hi)
{
    /* Python's min(max(x, lo), hi) */
    double y = x < lo ? lo : x;
    return y > hi ? hi : y;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    CHECK_INSTANCE(c, "fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    double *v = a->s.v;
    if (a->mode != MODE_STEP) return fail(a, "fmi2DoStep", "expected step mode (after fmi2ExitInitializationMode)");
    if (!(communicationStepSize > 0 && isfinite(communicationStepSize)))
        return fail(a, "fmi2DoStep", "communicationStepSize: expected a positive finite step");
    if (fabs(communicationStepSize - v[VR_DT]) > 1e-9 * v[VR_DT]) {
        logf_(a, fmi2Error, "fmi2DoStep: step %.17g s, expected the design step dt = %.17g s",
              communicationStepSize, v[VR_DT]);
        return fmi2Error;
    }
    if (!isfinite(currentCommunicationPoint)) return fail(a, "fmi2DoStep", "currentCommunicationPoint: expected a finite time");
    {
        const double dt = v[VR_DT];
        const double error = remainder(v[VR_PSI_REF] - v[VR_PSI], TWO_PI);
        const double unlimited = v[VR_KP] * error + v[VR_KI] * v[VR_INTEGRAL] - v[VR_KD] * v[VR_R];
        const double limited = clamp(unlimited, -v[VR_LIMIT], v[VR_LIMIT]);
        const int saturated = limited != unlimited;
        const double step = v[VR_RATE] * dt;
        if (!(saturated && error * unlimited > 0)) v[VR_INTEGRAL] += error * dt;
        v[VR_DELTA] = clamp(limited, v[VR_DELTA] - step, v[VR_DELTA] + step);
    }
    a->s.time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    CHECK_INSTANCE(c, "");
    return fail(a, "fmi2CancelStep", "doStep is synchronous: nothing to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{ CHECK_INSTANCE(c, ""); (void)s; (void)value; return fail(a, "fmi2GetStatus", "doStep is synchronous: no status"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK_INSTANCE(c, "");
    if (s == fmi2LastSuccessfulTime && value != NULL) { *value = a->s.time; return fmi2OK; }
    return fail(a, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{ CHECK_INSTANCE(c, ""); (void)s; (void)value; return fail(a, "fmi2GetIntegerStatus", "no integer status"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK_INSTANCE(c, "");
    if (s == fmi2Terminated && value != NULL) { *value = fmi2False; return fmi2OK; }
    return fail(a, "fmi2GetBooleanStatus", "only fmi2Terminated");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{ CHECK_INSTANCE(c, ""); (void)s; (void)value; return fail(a, "fmi2GetStringStatus", "no string status"); }
