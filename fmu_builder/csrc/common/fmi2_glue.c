/* fmi2_glue.c: the FMI 2.0 co-simulation interface of every shipid FMU.
 *
 * Shared by every generated model (the model's numbers come from model_data.c). Each entry point
 * checks its arguments and the call order, logs what it expected and what it got, and returns
 * fmi2Error instead of crashing. After an fmi2Error the instance is in the FMI error state: it
 * can still be read, rolled back with fmi2SetFMUstate, reset or freed.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "shipmodel.h"

typedef struct {
    sm_instance sm;                 /* first member: the engine instance */
    char *name;
    fmi2CallbackFunctions cb;
    int use_callbacks_memory;
    int logging_on;
} Fmi2Instance;

static void *alloc_mem(const fmi2CallbackFunctions *cb, int use_cb, size_t n, size_t size)
{
    if (use_cb) return cb->allocateMemory(n, size);
    return calloc(n, size);
}

static void free_mem(const fmi2CallbackFunctions *cb, int use_cb, void *p)
{
    if (p == NULL) return;
    if (use_cb) cb->freeMemory(p);
    else free(p);
}

/* The FMI 2 logger reads `message` as a printf format: escape '%'. */
static void send_log(const fmi2CallbackFunctions *cb, const char *name, int status,
                     const char *category, const char *message)
{
    char escaped[1100];
    size_t i, j = 0;
    if (cb == NULL || cb->logger == NULL) return;
    for (i = 0; message[i] != '\0' && j + 2 < sizeof(escaped); i++) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    cb->logger(cb->componentEnvironment, name ? name : "", (fmi2Status)status, category, escaped);
}

static void log2_cb(sm_instance *inst, int status, const char *category, const char *message)
{
    Fmi2Instance *c = (Fmi2Instance *)inst->owner;
    send_log(&c->cb, c->name, status, category, message);
}

#define GET_INSTANCE(c_, fname_)                                                               \
    Fmi2Instance *inst_ = (Fmi2Instance *)(c_);                                                \
    sm_instance *sm_;                                                                          \
    if (inst_ == NULL) return fmi2Error;                                                       \
    sm_ = &inst_->sm;                                                                          \
    (void)sm_;                                                                                 \
    (void)(fname_)

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusError", "logAll"};

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    size_t i, k;
    GET_INSTANCE(c, "fmi2SetDebugLogging");
    if (nCategories > 0 && categories == NULL) {
        sm_logf(sm_, SM_ERROR, "logStatusError",
                "fmi2SetDebugLogging: categories is NULL, expected %lu category names",
                (unsigned long)nCategories);
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    for (i = 0; i < nCategories; i++) {
        int known = 0;
        for (k = 0; k < sizeof(CATEGORIES) / sizeof(CATEGORIES[0]); k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0) known = 1;
        if (!known) {
            sm_logf(sm_, SM_ERROR, "logStatusError",
                    "fmi2SetDebugLogging: unknown log category '%s', expected logStatusWarning, logStatusError or logAll",
                    categories[i] ? categories[i] : "(null)");
            return (fmi2Status)sm_fail(sm_, SM_ERROR);
        }
    }
    inst_->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    const sm_model *m = &sm_model_data;
    Fmi2Instance *c;
    int use_cb;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        send_log(functions, "", SM_ERROR, "logStatusError",
                 "fmi2Instantiate: instanceName is NULL or empty, expected a non-empty name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        send_log(functions, instanceName, SM_ERROR, "logStatusError",
                 "fmi2Instantiate: fmuType is not fmi2CoSimulation; this FMU implements co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, m->token) != 0) {
        char msg[300];
        strcpy(msg, "fmi2Instantiate: wrong GUID '");
        strncat(msg, fmuGUID ? fmuGUID : "(null)", 100);
        strcat(msg, "', expected '");
        strncat(msg, m->token, 100);
        strcat(msg, "' (the modelDescription.xml does not belong to this binary)");
        send_log(functions, instanceName, SM_ERROR, "logStatusError", msg);
        return NULL;
    }
    use_cb = functions->allocateMemory != NULL && functions->freeMemory != NULL;
    c = (Fmi2Instance *)alloc_mem(functions, use_cb, 1, sizeof(Fmi2Instance));
    if (c == NULL) {
        send_log(functions, instanceName, SM_ERROR, "logStatusError",
                 "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(c, 0, sizeof(*c));
    c->cb = *functions;
    c->use_callbacks_memory = use_cb;
    len = strlen(instanceName);
    c->name = (char *)alloc_mem(functions, use_cb, len + 1, 1);
    {
        double *work = (double *)alloc_mem(functions, use_cb, (size_t)m->max_vectors + 1,
                                           sizeof(double));
        if (c->name == NULL || work == NULL) {
            free_mem(functions, use_cb, c->name);
            free_mem(functions, use_cb, work);
            free_mem(functions, use_cb, c);
            send_log(functions, instanceName, SM_ERROR, "logStatusError",
                     "fmi2Instantiate: out of memory");
            return NULL;
        }
        memcpy(c->name, instanceName, len + 1);
        sm_instance_init(&c->sm, m, work);
    }
    c->sm.owner = c;
    c->sm.log = log2_cb;
    c->sm.has_time_variable = 0;
    c->logging_on = loggingOn ? 1 : 0;
    return (fmi2Component)c;
}

void fmi2FreeInstance(fmi2Component c)
{
    Fmi2Instance *inst = (Fmi2Instance *)c;
    fmi2CallbackFunctions cb;
    int use_cb;
    if (inst == NULL) return;
    cb = inst->cb;
    use_cb = inst->use_callbacks_memory;
    free_mem(&cb, use_cb, inst->sm.work);
    free_mem(&cb, use_cb, inst->name);
    free_mem(&cb, use_cb, inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    int status;
    GET_INSTANCE(c, "fmi2SetupExperiment");
    (void)toleranceDefined;
    (void)tolerance;
    status = sm_require_mode(sm_, SM_MODE_INSTANTIATED, "fmi2SetupExperiment");
    if (status != SM_OK) return (fmi2Status)status;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        sm_logf(sm_, SM_ERROR, "logStatusError",
                "fmi2SetupExperiment: startTime = %g, stopTime = %g; expected a finite startTime <= stopTime",
                startTime, stopTime);
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    sm_->s.start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    GET_INSTANCE(c, "fmi2EnterInitializationMode");
    return (fmi2Status)sm_enter_init(sm_, sm_->s.start_time, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    GET_INSTANCE(c, "fmi2ExitInitializationMode");
    return (fmi2Status)sm_exit_init(sm_, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    int status;
    GET_INSTANCE(c, "fmi2Terminate");
    status = sm_require_mode(sm_, SM_MODE_STEP, "fmi2Terminate");
    if (status != SM_OK) return (fmi2Status)status;
    sm_->s.mode = SM_MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    GET_INSTANCE(c, "fmi2Reset");
    sm_reset(sm_);
    return fmi2OK;
}

/* ------------------------------------------------------------------ values */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    GET_INSTANCE(c, "fmi2GetReal");
    return (fmi2Status)sm_get_real(sm_, vr, nvr, value, "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    GET_INSTANCE(c, "fmi2GetInteger");
    return (fmi2Status)sm_get_int(sm_, vr, nvr, value, "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    GET_INSTANCE(c, "fmi2GetBoolean");
    return (fmi2Status)sm_get_bool(sm_, vr, nvr, value, "fmi2GetBoolean");
}

static fmi2Status no_strings(sm_instance *sm, const fmi2ValueReference vr[], size_t nvr,
                             const void *value, int getter, const char *fname)
{
    int status = sm_require_mode(sm, getter ? (SM_MODE_INIT | SM_MODE_STEP | SM_MODE_TERMINATED | SM_MODE_ERROR)
                                            : (SM_MODE_INSTANTIATED | SM_MODE_INIT | SM_MODE_STEP),
                                 fname);
    if (status != SM_OK) return (fmi2Status)status;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) {
        sm_logf(sm, SM_ERROR, "logStatusError", "%s: vr or value is NULL, expected arrays of %lu",
                fname, (unsigned long)nvr);
    } else {
        sm_logf(sm, SM_ERROR, "logStatusError",
                "%s: unknown value reference %u, expected none: this FMU has no String variables",
                fname, vr[0]);
    }
    return (fmi2Status)sm_fail(sm, SM_ERROR);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    GET_INSTANCE(c, "fmi2GetString");
    return no_strings(sm_, vr, nvr, value, 1, "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    GET_INSTANCE(c, "fmi2SetReal");
    return (fmi2Status)sm_set_real(sm_, vr, nvr, value, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    GET_INSTANCE(c, "fmi2SetInteger");
    return (fmi2Status)sm_set_int(sm_, vr, nvr, value, "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    GET_INSTANCE(c, "fmi2SetBoolean");
    return (fmi2Status)sm_set_bool(sm_, vr, nvr, value, "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    GET_INSTANCE(c, "fmi2SetString");
    return no_strings(sm_, vr, nvr, value, 0, "fmi2SetString");
}

/* ------------------------------------------------------------------ FMU state */
static sm_snapshot *check_state(sm_instance *sm, fmi2FMUstate FMUstate, const char *fname)
{
    sm_snapshot *snap = (sm_snapshot *)FMUstate;
    if (snap == NULL) {
        sm_logf(sm, SM_ERROR, "logStatusError", "%s: FMUstate is NULL, expected a state from fmi2GetFMUstate",
                fname);
        return NULL;
    }
    if (strncmp(snap->magic, SM_MAGIC, sizeof(snap->magic)) != 0 ||
        strncmp(snap->token, sm->model->token, sizeof(snap->token)) != 0) {
        sm_logf(sm, SM_ERROR, "logStatusError", "%s: FMUstate was not made by this model's fmi2GetFMUstate",
                fname);
        return NULL;
    }
    return snap;
}

static sm_snapshot *new_snapshot(Fmi2Instance *c)
{
    sm_snapshot *snap = (sm_snapshot *)alloc_mem(&c->cb, c->use_callbacks_memory, 1, sizeof(sm_snapshot));
    if (snap == NULL) return NULL;
    memset(snap, 0, sizeof(*snap));
    strncpy(snap->magic, SM_MAGIC, sizeof(snap->magic) - 1);
    strncpy(snap->token, c->sm.model->token, sizeof(snap->token) - 1);
    return snap;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    sm_snapshot *snap;
    GET_INSTANCE(c, "fmi2GetFMUstate");
    if (FMUstate == NULL) {
        sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2GetFMUstate: FMUstate is NULL, expected a pointer");
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    if (*FMUstate == NULL) {
        snap = new_snapshot(inst_);
        if (snap == NULL) {
            sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2GetFMUstate: out of memory");
            return (fmi2Status)sm_fail(sm_, SM_ERROR);
        }
        *FMUstate = (fmi2FMUstate)snap;
    } else {
        snap = check_state(sm_, *FMUstate, "fmi2GetFMUstate");
        if (snap == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    snap->s = sm_->s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    sm_snapshot *snap;
    GET_INSTANCE(c, "fmi2SetFMUstate");
    snap = check_state(sm_, FMUstate, "fmi2SetFMUstate");
    if (snap == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    sm_->s = snap->s;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    GET_INSTANCE(c, "fmi2FreeFMUstate");
    if (FMUstate == NULL) {
        sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2FreeFMUstate: FMUstate is NULL, expected a pointer");
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    if (*FMUstate == NULL) return fmi2OK;
    if (check_state(sm_, *FMUstate, "fmi2FreeFMUstate") == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    memset(*FMUstate, 0, sizeof(sm_snapshot));
    free_mem(&inst_->cb, inst_->use_callbacks_memory, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    GET_INSTANCE(c, "fmi2SerializedFMUstateSize");
    if (check_state(sm_, FMUstate, "fmi2SerializedFMUstateSize") == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    if (size == NULL) {
        sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2SerializedFMUstateSize: size is NULL, expected a pointer");
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    *size = sizeof(sm_snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    sm_snapshot *snap;
    GET_INSTANCE(c, "fmi2SerializeFMUstate");
    snap = check_state(sm_, FMUstate, "fmi2SerializeFMUstate");
    if (snap == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    return (fmi2Status)sm_serialize(sm_, &snap->s, (unsigned char *)serializedState, size,
                                    "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    sm_state st;
    sm_snapshot *snap;
    int status;
    GET_INSTANCE(c, "fmi2DeSerializeFMUstate");
    if (FMUstate == NULL) {
        sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2DeSerializeFMUstate: FMUstate is NULL, expected a pointer");
        return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    status = sm_deserialize(sm_, (const unsigned char *)serializedState, size, &st,
                            "fmi2DeSerializeFMUstate");
    if (status != SM_OK) return (fmi2Status)status;
    if (*FMUstate == NULL) {
        snap = new_snapshot(inst_);
        if (snap == NULL) {
            sm_logf(sm_, SM_ERROR, "logStatusError", "fmi2DeSerializeFMUstate: out of memory");
            return (fmi2Status)sm_fail(sm_, SM_ERROR);
        }
        *FMUstate = (fmi2FMUstate)snap;
    } else {
        snap = check_state(sm_, *FMUstate, "fmi2DeSerializeFMUstate");
        if (snap == NULL) return (fmi2Status)sm_fail(sm_, SM_ERROR);
    }
    snap->s = st;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    GET_INSTANCE(c, "fmi2GetDirectionalDerivative");
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    sm_logf(sm_, SM_ERROR, "logStatusError",
            "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)");
    return (fmi2Status)sm_fail(sm_, SM_ERROR);
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    GET_INSTANCE(c, "fmi2SetRealInputDerivatives");
    (void)vr; (void)nvr; (void)order; (void)value;
    sm_logf(sm_, SM_ERROR, "logStatusError",
            "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false)");
    return (fmi2Status)sm_fail(sm_, SM_ERROR);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    GET_INSTANCE(c, "fmi2GetRealOutputDerivatives");
    (void)vr; (void)nvr; (void)order; (void)value;
    sm_logf(sm_, SM_ERROR, "logStatusError",
            "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
    return (fmi2Status)sm_fail(sm_, SM_ERROR);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    GET_INSTANCE(c, "fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)sm_do_step(sm_, currentCommunicationPoint, communicationStepSize, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    GET_INSTANCE(c, "fmi2CancelStep");
    sm_logf(sm_, SM_ERROR, "logStatusError",
            "fmi2CancelStep: fmi2DoStep is synchronous and never returns fmi2Pending; nothing to cancel");
    return (fmi2Status)sm_fail(sm_, SM_ERROR);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    GET_INSTANCE(c, "fmi2GetStatus");
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    GET_INSTANCE(c, "fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = sm_->s.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    GET_INSTANCE(c, "fmi2GetIntegerStatus");
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    GET_INSTANCE(c, "fmi2GetBooleanStatus");
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    GET_INSTANCE(c, "fmi2GetStringStatus");
    (void)s; (void)value;
    return fmi2Discard;
}
