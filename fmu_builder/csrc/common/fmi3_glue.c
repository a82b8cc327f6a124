/* fmi3_glue.c: the FMI 3.0 co-simulation interface of every shipid FMU.
 *
 * Shared by every generated model (the model's numbers come from model_data.c). Each entry point
 * checks its arguments and the call order, logs what it expected and what it got, and returns
 * fmi3Error instead of crashing. After an fmi3Error the instance is in the FMI error state: it
 * can still be read, rolled back with fmi3SetFMUState, reset or freed. Model Exchange, Scheduled
 * Execution, event mode, clocks and variable types the model does not have answer fmi3Error.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "shipmodel.h"

typedef struct {
    sm_instance sm;
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log_message;
    int logging_on;
} Fmi3Instance;

static void log3_cb(sm_instance *inst, int status, const char *category, const char *message)
{
    Fmi3Instance *c = (Fmi3Instance *)inst->owner;
    if (c->log_message) c->log_message(c->env, (fmi3Status)status, category, message);
}

#define GET_INSTANCE(c_)                                                                       \
    Fmi3Instance *inst_ = (Fmi3Instance *)(c_);                                                \
    sm_instance *sm_;                                                                          \
    if (inst_ == NULL) return fmi3Error;                                                       \
    sm_ = &inst_->sm;                                                                          \
    (void)sm_

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusError", "logAll"};
static const int GET_MODES = SM_MODE_INIT | SM_MODE_STEP | SM_MODE_TERMINATED | SM_MODE_ERROR;
static const int SET_MODES = SM_MODE_INSTANTIATED | SM_MODE_INIT | SM_MODE_STEP;

static fmi3Status fail(sm_instance *sm, const char *fname, const char *what)
{
    sm_logf(sm, SM_ERROR, "logStatusError", "%s: %s", fname, what);
    return (fmi3Status)sm_fail(sm, SM_ERROR);
}

static int check_counts(sm_instance *sm, size_t nvr, size_t nvalues, const char *fname)
{
    if (nvr != nvalues) {
        sm_logf(sm, SM_ERROR, "logStatusError",
                "%s: nValues = %lu, expected nValueReferences = %lu (scalar variables only)", fname,
                (unsigned long)nvalues, (unsigned long)nvr);
        sm_fail(sm, SM_ERROR);
        return SM_ERROR;
    }
    return SM_OK;
}

/* ------------------------------------------------------------------ common functions */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    size_t i, k;
    GET_INSTANCE(instance);
    if (nCategories > 0 && categories == NULL)
        return fail(sm_, "fmi3SetDebugLogging", "categories is NULL, expected category names");
    for (i = 0; i < nCategories; i++) {
        int known = 0;
        for (k = 0; k < sizeof(CATEGORIES) / sizeof(CATEGORIES[0]); k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0) known = 1;
        if (!known) {
            sm_logf(sm_, SM_ERROR, "logStatusError",
                    "fmi3SetDebugLogging: unknown log category '%s', expected logStatusWarning, logStatusError or logAll",
                    categories[i] ? categories[i] : "(null)");
            return (fmi3Status)sm_fail(sm_, SM_ERROR);
        }
    }
    inst_->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

static void early_log(fmi3LogMessageCallback log_message, fmi3InstanceEnvironment env,
                      const char *message)
{
    if (log_message) log_message(env, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    early_log(logMessage, instanceEnvironment,
              "fmi3InstantiateModelExchange: this FMU implements co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const sm_model *m = &sm_model_data;
    Fmi3Instance *c;
    double *work;
    size_t len;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (instanceName == NULL || instanceName[0] == '\0') {
        early_log(logMessage, instanceEnvironment,
                  "fmi3InstantiateCoSimulation: instanceName is NULL or empty, expected a non-empty name");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, m->token) != 0) {
        char msg[300];
        strcpy(msg, "fmi3InstantiateCoSimulation: wrong instantiationToken '");
        strncat(msg, instantiationToken ? instantiationToken : "(null)", 100);
        strcat(msg, "', expected '");
        strncat(msg, m->token, 100);
        strcat(msg, "' (the modelDescription.xml does not belong to this binary)");
        early_log(logMessage, instanceEnvironment, msg);
        return NULL;
    }
    if (eventModeUsed) {
        early_log(logMessage, instanceEnvironment,
                  "fmi3InstantiateCoSimulation: eventModeUsed = true, expected false (hasEventMode = false)");
        return NULL;
    }
    c = (Fmi3Instance *)calloc(1, sizeof(Fmi3Instance));
    len = strlen(instanceName);
    work = (double *)calloc((size_t)m->max_vectors + 1, sizeof(double));
    if (c == NULL || work == NULL || (c->name = (char *)malloc(len + 1)) == NULL) {
        free(work);
        free(c);
        early_log(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    memcpy(c->name, instanceName, len + 1);
    sm_instance_init(&c->sm, m, work);
    c->env = instanceEnvironment;
    c->log_message = logMessage;
    c->logging_on = loggingOn ? 1 : 0;
    c->sm.owner = c;
    c->sm.log = log3_cb;
    c->sm.has_time_variable = 1;
    return (fmi3Instance)c;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    early_log(logMessage, instanceEnvironment,
              "fmi3InstantiateScheduledExecution: this FMU implements co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Fmi3Instance *c = (Fmi3Instance *)instance;
    if (c == NULL) return;
    free(c->sm.work);
    free(c->name);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    GET_INSTANCE(instance);
    (void)toleranceDefined; (void)tolerance;
    if (sm_->s.mode == SM_MODE_INSTANTIATED && stopTimeDefined && !(stopTime >= startTime)) {
        sm_logf(sm_, SM_ERROR, "logStatusError",
                "fmi3EnterInitializationMode: stopTime = %g, expected >= startTime = %g", stopTime,
                startTime);
        return (fmi3Status)sm_fail(sm_, SM_ERROR);
    }
    return (fmi3Status)sm_enter_init(sm_, startTime, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    GET_INSTANCE(instance);
    return (fmi3Status)sm_exit_init(sm_, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    GET_INSTANCE(instance);
    return fail(sm_, "fmi3EnterEventMode", "not supported (hasEventMode = false)");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    int status;
    GET_INSTANCE(instance);
    status = sm_require_mode(sm_, SM_MODE_STEP, "fmi3Terminate");
    if (status != SM_OK) return (fmi3Status)status;
    sm_->s.mode = SM_MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    GET_INSTANCE(instance);
    sm_reset(sm_);
    return fmi3OK;
}

/* ------------------------------------------------------------------ values */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, GET_MODES, "fmi3GetFloat64") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3GetFloat64") != SM_OK) return fmi3Error;
    return (fmi3Status)sm_get_real(sm_, (const unsigned int *)valueReferences, nValueReferences,
                                   values, "fmi3GetFloat64");
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, SET_MODES, "fmi3SetFloat64") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3SetFloat64") != SM_OK) return fmi3Error;
    return (fmi3Status)sm_set_real(sm_, (const unsigned int *)valueReferences, nValueReferences,
                                   values, "fmi3SetFloat64");
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, GET_MODES, "fmi3GetInt32") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3GetInt32") != SM_OK) return fmi3Error;
    return (fmi3Status)sm_get_int(sm_, (const unsigned int *)valueReferences, nValueReferences,
                                  (int *)values, "fmi3GetInt32");
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, SET_MODES, "fmi3SetInt32") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3SetInt32") != SM_OK) return fmi3Error;
    return (fmi3Status)sm_set_int(sm_, (const unsigned int *)valueReferences, nValueReferences,
                                  (const int *)values, "fmi3SetInt32");
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    size_t i;
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, GET_MODES, "fmi3GetBoolean") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3GetBoolean") != SM_OK) return fmi3Error;
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL))
        return fail(sm_, "fmi3GetBoolean", "valueReferences or values is NULL, expected arrays");
    for (i = 0; i < nValueReferences; i++) {
        unsigned int vr = valueReferences[i];
        int v = 0, status = sm_get_bool(sm_, &vr, 1, &v, "fmi3GetBoolean");
        if (status != SM_OK) return (fmi3Status)status;
        values[i] = v ? true : false;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    size_t i;
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, SET_MODES, "fmi3SetBoolean") != SM_OK) return fmi3Error;
    if (check_counts(sm_, nValueReferences, nValues, "fmi3SetBoolean") != SM_OK) return fmi3Error;
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL))
        return fail(sm_, "fmi3SetBoolean", "valueReferences or values is NULL, expected arrays");
    for (i = 0; i < nValueReferences; i++) {
        unsigned int vr = valueReferences[i];
        int v = values[i] ? 1 : 0, status = sm_set_bool(sm_, &vr, 1, &v, "fmi3SetBoolean");
        if (status != SM_OK) return (fmi3Status)status;
    }
    return fmi3OK;
}

/* Variable types this model does not have: nothing to get or set. */
static fmi3Status no_variables(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               int getter, const char *fname, const char *type)
{
    GET_INSTANCE(instance);
    if (sm_require_mode(sm_, getter ? GET_MODES : SET_MODES, fname) != SM_OK) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    if (vr == NULL) return fail(sm_, fname, "valueReferences is NULL, expected an array");
    sm_logf(sm_, SM_ERROR, "logStatusError",
            "%s: unknown value reference %u, expected none: this FMU has no %s variables", fname,
            (unsigned int)vr[0], type);
    return (fmi3Status)sm_fail(sm_, SM_ERROR);
}

#define NO_VARIABLES(TYPE, CTYPE)                                                              \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, CTYPE values[], size_t nValues)          \
    {                                                                                          \
        (void)values; (void)nValues;                                                           \
        return no_variables(instance, valueReferences, nValueReferences, 1, "fmi3Get" #TYPE,   \
                            #TYPE);                                                            \
    }                                                                                          \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const CTYPE values[], size_t nValues)    \
    {                                                                                          \
        (void)values; (void)nValues;                                                           \
        return no_variables(instance, valueReferences, nValueReferences, 0, "fmi3Set" #TYPE,   \
                            #TYPE);                                                            \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, valueReferences, nValueReferences, 1, "fmi3GetBinary", "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, valueReferences, nValueReferences, 0, "fmi3SetBinary", "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, valueReferences, nValueReferences, 1, "fmi3GetClock", "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, valueReferences, nValueReferences, 0, "fmi3SetClock", "Clock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    GET_INSTANCE(instance);
    (void)valueReference; (void)nDependencies;
    return fail(sm_, "fmi3GetNumberOfVariableDependencies", "not provided by this FMU");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    GET_INSTANCE(instance);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return fail(sm_, "fmi3GetVariableDependencies", "not provided by this FMU");
}

/* ------------------------------------------------------------------ FMU state */
static sm_snapshot *check_state(sm_instance *sm, fmi3FMUState FMUState, const char *fname)
{
    sm_snapshot *snap = (sm_snapshot *)FMUState;
    if (snap == NULL) {
        sm_logf(sm, SM_ERROR, "logStatusError", "%s: FMUState is NULL, expected a state from fmi3GetFMUState",
                fname);
        return NULL;
    }
    if (strncmp(snap->magic, SM_MAGIC, sizeof(snap->magic)) != 0 ||
        strncmp(snap->token, sm->model->token, sizeof(snap->token)) != 0) {
        sm_logf(sm, SM_ERROR, "logStatusError", "%s: FMUState was not made by this model's fmi3GetFMUState",
                fname);
        return NULL;
    }
    return snap;
}

static sm_snapshot *new_snapshot(const sm_model *m)
{
    sm_snapshot *snap = (sm_snapshot *)calloc(1, sizeof(sm_snapshot));
    if (snap == NULL) return NULL;
    strncpy(snap->magic, SM_MAGIC, sizeof(snap->magic) - 1);
    strncpy(snap->token, m->token, sizeof(snap->token) - 1);
    return snap;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    sm_snapshot *snap;
    GET_INSTANCE(instance);
    if (FMUState == NULL) return fail(sm_, "fmi3GetFMUState", "FMUState is NULL, expected a pointer");
    if (*FMUState == NULL) {
        snap = new_snapshot(sm_->model);
        if (snap == NULL) return fail(sm_, "fmi3GetFMUState", "out of memory");
        *FMUState = (fmi3FMUState)snap;
    } else {
        snap = check_state(sm_, *FMUState, "fmi3GetFMUState");
        if (snap == NULL) return (fmi3Status)sm_fail(sm_, SM_ERROR);
    }
    snap->s = sm_->s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    sm_snapshot *snap;
    GET_INSTANCE(instance);
    snap = check_state(sm_, FMUState, "fmi3SetFMUState");
    if (snap == NULL) return (fmi3Status)sm_fail(sm_, SM_ERROR);
    sm_->s = snap->s;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    GET_INSTANCE(instance);
    if (FMUState == NULL) return fail(sm_, "fmi3FreeFMUState", "FMUState is NULL, expected a pointer");
    if (*FMUState == NULL) return fmi3OK;
    if (check_state(sm_, *FMUState, "fmi3FreeFMUState") == NULL) return (fmi3Status)sm_fail(sm_, SM_ERROR);
    memset(*FMUState, 0, sizeof(sm_snapshot));
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    GET_INSTANCE(instance);
    if (check_state(sm_, FMUState, "fmi3SerializedFMUStateSize") == NULL)
        return (fmi3Status)sm_fail(sm_, SM_ERROR);
    if (size == NULL) return fail(sm_, "fmi3SerializedFMUStateSize", "size is NULL, expected a pointer");
    *size = sizeof(sm_snapshot);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    sm_snapshot *snap;
    GET_INSTANCE(instance);
    snap = check_state(sm_, FMUState, "fmi3SerializeFMUState");
    if (snap == NULL) return (fmi3Status)sm_fail(sm_, SM_ERROR);
    return (fmi3Status)sm_serialize(sm_, &snap->s, (unsigned char *)serializedState, size,
                                    "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    sm_state st;
    sm_snapshot *snap;
    int status;
    GET_INSTANCE(instance);
    if (FMUState == NULL) return fail(sm_, "fmi3DeserializeFMUState", "FMUState is NULL, expected a pointer");
    status = sm_deserialize(sm_, (const unsigned char *)serializedState, size, &st,
                            "fmi3DeserializeFMUState");
    if (status != SM_OK) return (fmi3Status)status;
    if (*FMUState == NULL) {
        snap = new_snapshot(sm_->model);
        if (snap == NULL) return fail(sm_, "fmi3DeserializeFMUState", "out of memory");
        *FMUState = (fmi3FMUState)snap;
    } else {
        snap = check_state(sm_, *FMUState, "fmi3DeserializeFMUState");
        if (snap == NULL) return (fmi3Status)sm_fail(sm_, SM_ERROR);
    }
    snap->s = st;
    return fmi3OK;
}

/* ------------------------------------------------------------------ not provided */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    GET_INSTANCE(instance);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return fail(sm_, "fmi3GetDirectionalDerivative", "not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    GET_INSTANCE(instance);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return fail(sm_, "fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives = false)");
}

#define NOT_SUPPORTED0(NAME, WHY)                                                              \
    fmi3Status NAME(fmi3Instance instance)                                                     \
    {                                                                                          \
        GET_INSTANCE(instance);                                                                \
        return fail(sm_, #NAME, WHY);                                                          \
    }

NOT_SUPPORTED0(fmi3EnterConfigurationMode, "not supported: the FMU has no structural parameters")
NOT_SUPPORTED0(fmi3ExitConfigurationMode, "not supported: the FMU has no structural parameters")
NOT_SUPPORTED0(fmi3EvaluateDiscreteStates, "not supported: the FMU has no clocks")
NOT_SUPPORTED0(fmi3EnterContinuousTimeMode, "not supported: co-simulation only")
NOT_SUPPORTED0(fmi3EnterStepMode, "not supported: there is no event mode (hasEventMode = false)")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return fail(sm_, "fmi3GetIntervalDecimal", "not supported: the FMU has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return fail(sm_, "fmi3GetIntervalFraction", "not supported: the FMU has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return fail(sm_, "fmi3GetShiftDecimal", "not supported: the FMU has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return fail(sm_, "fmi3GetShiftFraction", "not supported: the FMU has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return fail(sm_, "fmi3SetIntervalDecimal", "not supported: the FMU has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return fail(sm_, "fmi3SetIntervalFraction", "not supported: the FMU has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return fail(sm_, "fmi3SetShiftDecimal", "not supported: the FMU has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return fail(sm_, "fmi3SetShiftFraction", "not supported: the FMU has no clocks");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    GET_INSTANCE(instance);
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return fail(sm_, "fmi3UpdateDiscreteStates", "not supported: there is no event mode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    GET_INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return fail(sm_, "fmi3CompletedIntegratorStep", "not supported: co-simulation only");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    GET_INSTANCE(instance);
    (void)time;
    return fail(sm_, "fmi3SetTime", "not supported: co-simulation only");
}

#define ME_ARRAY(NAME, CONSTNESS)                                                              \
    fmi3Status NAME(fmi3Instance instance, CONSTNESS fmi3Float64 values[], size_t n)           \
    {                                                                                          \
        GET_INSTANCE(instance);                                                                \
        (void)values; (void)n;                                                                 \
        return fail(sm_, #NAME, "not supported: co-simulation only");                          \
    }

ME_ARRAY(fmi3SetContinuousStates, const)
ME_ARRAY(fmi3GetContinuousStateDerivatives, )
ME_ARRAY(fmi3GetEventIndicators, )
ME_ARRAY(fmi3GetContinuousStates, )
ME_ARRAY(fmi3GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    GET_INSTANCE(instance);
    if (nEventIndicators == NULL)
        return fail(sm_, "fmi3GetNumberOfEventIndicators", "nEventIndicators is NULL, expected a pointer");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    GET_INSTANCE(instance);
    if (nContinuousStates == NULL)
        return fail(sm_, "fmi3GetNumberOfContinuousStates", "nContinuousStates is NULL, expected a pointer");
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ co-simulation */
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    GET_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return fail(sm_, "fmi3GetOutputDerivatives", "not supported (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    int status;
    GET_INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL)
        return fail(sm_, "fmi3DoStep",
                    "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL, expected pointers");
    status = sm_do_step(sm_, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = sm_->s.time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    GET_INSTANCE(instance);
    (void)clockReference; (void)activationTime;
    return fail(sm_, "fmi3ActivateModelPartition", "not supported: co-simulation only");
}
