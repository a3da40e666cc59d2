/*
 * fmi2_cosim.c - hand-written FMI 2.0 Co-Simulation function layer of the native EME FMU.
 *
 * Generic over the model: everything model-specific (variables, equations, integration)
 * is in the generated eme_model.c behind eme_model.h. This file implements the instance
 * life cycle and state machine, argument checks, logging through the importer's callback,
 * FMU state copies and their serialisation. No global mutable data: every instance owns its
 * Component and EmeModel blocks, so any number of instances can run at once.
 *
 * Error policy: a call that cannot be carried out logs a message naming the function and
 * the problem (always, whatever the debug-logging setting) and returns fmi2Error; the
 * instance then accepts only fmi2Get*, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance,
 * as the FMI 2.0 standard prescribes.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "eme_model.h"

#define MESSAGE_CAPACITY 1024
#define MESSAGE_PREFIX "eme-cosim FMU"

/* Tag and layout version of FMU states and serialised FMU states. */
#define FMU_STATE_MAGIC 0x454D4553u /* "EMES" */
#define FMU_STATE_VERSION 2u /* 2: checksum trailer */

typedef struct {
    fmi2CallbackFunctions functions; /* copy of the importer's callbacks */
    char *instance_name;
    fmi2Boolean logging_on;
    EmePhase phase;
    fmi2Real time;
    fmi2Real stop_time;
    fmi2Boolean stop_time_defined;
    fmi2Status last_step_status;
    EmeModel *model;
} Component;

/* Header of an FMU state as handed out by fmi2GetFMUstate, which is also the serialised
 * form: header, the raw EmeModel block, a checksum (see "FMU state" below). */
typedef struct {
    unsigned int magic;
    unsigned int version;
    char guid[64];
    size_t model_size;
    EmePhase phase;
    fmi2Real time;
    fmi2Real stop_time;
    fmi2Boolean stop_time_defined;
    fmi2Status last_step_status;
} StateHeader;

/* ------------------------------------------------------------------------------------- */
/* Logging                                                                                 */

static void log_message(const Component *comp, fmi2Status status, const char *category,
                        const char *format, va_list args)
{
    char message[MESSAGE_CAPACITY];
    int prefix;
    if (comp == NULL || comp->functions.logger == NULL) {
        return;
    }
    if (status == fmi2OK && !comp->logging_on) {
        return;
    }
    /* the prefix the eme-cosim tools recognise (fmu_src/fmu_runtime.py MESSAGE_PREFIX) */
    prefix = snprintf(message, sizeof message, "%s %s: ", MESSAGE_PREFIX, comp->instance_name);
    if (prefix < 0 || (size_t)prefix >= sizeof message) {
        prefix = 0;
    }
    vsnprintf(message + prefix, sizeof message - (size_t)prefix, format, args);
    /* the logger treats its message as a format string: pass it through "%s" */
    comp->functions.logger(comp->functions.componentEnvironment, comp->instance_name,
                           status, category, "%s", message);
}

void eme_log(void *env, fmi2Status status, const char *category, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    log_message((const Component *)env, status, category, format, args);
    va_end(args);
}

/* The shared FMI error policy (life-cycle check, fail, unsupported types and derivatives,
 * step arguments, status inquiry) in fmi2_guard.h, over this layer's Component. */
typedef Component GuardInstance;
typedef EmePhase GuardPhase;
#define GUARD_INSTANTIATED EME_PHASE_INSTANTIATED
#define GUARD_INITIALIZATION EME_PHASE_INITIALIZATION
#define GUARD_STEPPING EME_PHASE_STEPPING
#define GUARD_TERMINATED EME_PHASE_TERMINATED
#define GUARD_ERROR EME_PHASE_ERROR
#define GUARD_LOG_ERROR EME_LOG_ERROR
#define GUARD_LOG_WARNING EME_LOG_WARNING
#define GUARD_ACCEPTED(g) ((void)(g))
/* the LogCategories of the native builders' modelDescription
 * (eme_cosim.fmu.native_build.NATIVE_LOG_CATEGORIES; tests/fmu/test_conformance.py) */
static const char *const GUARD_LOG_CATEGORIES[] = {EME_LOG_WARNING, EME_LOG_ERROR, EME_LOG_ALL,
                                                   NULL};
#include "fmi2_guard.h"

/* ------------------------------------------------------------------------------------- */
/* Instantiation, debug logging                                                            */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Component *comp;
    const char *name = (instanceName != NULL) ? instanceName : "";
    size_t name_length = strlen(name);
    (void)fmuResourceLocation; /* the model is compiled in; resources are documentation */
    (void)visible;

    if (!callbacks_usable(functions, name)) {
        return NULL;
    }
    comp = (Component *)functions->allocateMemory(1, sizeof(Component));
    if (comp == NULL) {
        return NULL;
    }
    memset(comp, 0, sizeof *comp);
    comp->functions = *functions;
    comp->logging_on = loggingOn;
    comp->instance_name = (char *)functions->allocateMemory(name_length + 1, 1);
    if (comp->instance_name == NULL) {
        functions->freeMemory(comp);
        return NULL;
    }
    memcpy(comp->instance_name, name, name_length + 1);

    if (!instantiation_matches(comp, fmuType, fmuGUID, EME_GUID)) {
        fmi2FreeInstance(comp);
        return NULL;
    }
    comp->model = (EmeModel *)functions->allocateMemory(1, eme_model_size());
    if (comp->model == NULL) {
        eme_log(comp, fmi2Error, EME_LOG_ERROR, "fmi2Instantiate: out of memory");
        fmi2FreeInstance(comp);
        return NULL;
    }
    eme_model_reset(comp->model);
    comp->phase = EME_PHASE_INSTANTIATED;
    eme_log(comp, fmi2OK, EME_LOG_ALL, "fmi2Instantiate: model %s, GUID %s",
            EME_MODEL_IDENTIFIER, EME_GUID);
    return comp;
}

void fmi2FreeInstance(fmi2Component c)
{
    Component *comp = (Component *)c;
    fmi2CallbackFreeMemory free_memory;
    if (comp == NULL) {
        return;
    }
    free_memory = comp->functions.freeMemory;
    if (comp->model != NULL) {
        free_memory(comp->model);
    }
    if (comp->instance_name != NULL) {
        free_memory(comp->instance_name);
    }
    free_memory(comp);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2SetDebugLogging", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!log_categories_known(comp, nCategories, categories)) {
        return fmi2Error;
    }
    /* warnings and errors are always logged; the switch controls the debug messages */
    comp->logging_on = loggingOn;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------- */
/* Initialisation, termination, reset                                                      */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Component *comp = (Component *)c;
    (void)toleranceDefined; /* fixed-step RK4: no tolerance to honour */
    (void)tolerance;
    if (!check_call(comp, "fmi2SetupExperiment", PHASE(EME_PHASE_INSTANTIATED))) {
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        return fail(comp, "fmi2SetupExperiment: startTime is %g; expected a finite number",
                    startTime);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        return fail(comp, "fmi2SetupExperiment: stopTime %g is before startTime %g", stopTime,
                    startTime);
    }
    comp->time = startTime;
    comp->stop_time_defined = stopTimeDefined;
    comp->stop_time = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2EnterInitializationMode", PHASE(EME_PHASE_INSTANTIATED))) {
        return fmi2Error;
    }
    comp->phase = EME_PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Component *comp = (Component *)c;
    fmi2Status status;
    if (!check_call(comp, "fmi2ExitInitializationMode", PHASE(EME_PHASE_INITIALIZATION))) {
        return fmi2Error;
    }
    status = eme_model_initialize(comp->model, comp);
    if (status == fmi2Error || status == fmi2Fatal) {
        comp->phase = EME_PHASE_ERROR;
        return status;
    }
    comp->phase = EME_PHASE_STEPPING;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2Terminate", PHASE(EME_PHASE_STEPPING))) {
        return fmi2Error;
    }
    comp->phase = EME_PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2Reset", ANY_PHASE)) {
        return fmi2Error;
    }
    eme_model_reset(comp->model);
    comp->phase = EME_PHASE_INSTANTIATED;
    comp->time = 0.0;
    comp->stop_time = 0.0;
    comp->stop_time_defined = fmi2False;
    comp->last_step_status = fmi2OK;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------- */
/* Getting and setting variables                                                           */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Component *comp = (Component *)c;
    fmi2Status worst = fmi2OK;
    size_t i;
    if (!check_call(comp, "fmi2GetReal", ANY_PHASE)) {
        return fmi2Error;
    }
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        return fail(comp, "fmi2GetReal: NULL array with nvr = %lu", (unsigned long)nvr);
    }
    for (i = 0; i < nvr; i++) {
        fmi2Status status = eme_model_get_real(comp->model, vr[i], &value[i], comp->phase,
                                               comp);
        if (status > worst) {
            worst = status;
        }
    }
    if (worst == fmi2Error) {
        comp->phase = EME_PHASE_ERROR;
    }
    return worst;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Component *comp = (Component *)c;
    fmi2Status worst = fmi2OK;
    size_t i;
    if (!check_call(comp, "fmi2SetReal", SETTABLE)) {
        return fmi2Error;
    }
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        return fail(comp, "fmi2SetReal: NULL array with nvr = %lu", (unsigned long)nvr);
    }
    for (i = 0; i < nvr; i++) {
        fmi2Status status = eme_model_set_real(comp->model, vr[i], value[i], comp->phase,
                                               comp);
        if (status > worst) {
            worst = status;
        }
    }
    if (worst == fmi2Error) {
        comp->phase = EME_PHASE_ERROR;
    }
    return worst;
}

/* The model has Real variables only: other types accept empty requests and refuse any
 * value reference, naming it. */
/* ------------------------------------------------------------------------------------- */
/* FMU state: copies, serialisation                                                        */

/* Layout of an FMU state (fmi2GetFMUstate) and of its serialised form (the same bytes):
 *
 *     StateHeader | EmeModel block | 8-byte FNV-1a 64 checksum (little-endian)
 *
 * The checksum covers every byte before it; with it, the size, tag, version, block size
 * and GUID of the header, and the ranges of the restored values (state_problem), a
 * corrupted or foreign state is refused with a message before anything is restored. It
 * detects every corruption of one byte (each FNV-1a step is a bijection of the running
 * hash) and random damage with probability 1 - 2^-64; it is an integrity check, not an
 * authentication: a state is trusted data of the importer, like the FMU itself. */
#define STATE_CHECKSUM_SIZE 8u

static size_t state_size(void)
{
    return sizeof(StateHeader) + eme_model_size() + STATE_CHECKSUM_SIZE;
}

static unsigned long long state_checksum(const unsigned char *bytes, size_t n)
{
    unsigned long long hash = 14695981039346656037ULL; /* FNV-1a 64 offset basis */
    size_t i;
    for (i = 0; i < n; i++) {
        hash ^= (unsigned long long)bytes[i];
        hash *= 1099511628211ULL; /* FNV 64 prime */
    }
    return hash;
}

static unsigned long long stored_checksum(const unsigned char *buffer)
{
    const unsigned char *p = buffer + state_size() - STATE_CHECKSUM_SIZE;
    unsigned long long value = 0;
    unsigned int i;
    for (i = 0; i < STATE_CHECKSUM_SIZE; i++) {
        value |= (unsigned long long)p[i] << (8u * i);
    }
    return value;
}

static void write_state(const Component *comp, unsigned char *buffer)
{
    StateHeader header;
    unsigned long long checksum;
    unsigned int i;
    size_t body = state_size() - STATE_CHECKSUM_SIZE;
    memset(&header, 0, sizeof header);
    header.magic = FMU_STATE_MAGIC;
    header.version = FMU_STATE_VERSION;
    strncpy(header.guid, EME_GUID, sizeof header.guid - 1);
    header.model_size = eme_model_size();
    header.phase = comp->phase;
    header.time = comp->time;
    header.stop_time = comp->stop_time;
    header.stop_time_defined = comp->stop_time_defined;
    header.last_step_status = comp->last_step_status;
    memcpy(buffer, &header, sizeof header);
    memcpy(buffer + sizeof header, comp->model, eme_model_size());
    checksum = state_checksum(buffer, body);
    for (i = 0; i < STATE_CHECKSUM_SIZE; i++) {
        buffer[body + i] = (unsigned char)((checksum >> (8u * i)) & 0xFFu);
    }
}

/* Refuse a state: log why, return fmi2Error, leave the instance as it was (its own data
 * and phase are untouched, so it stays usable: a bad state is a bad argument). */
static fmi2Status refuse_state(Component *comp, const char *function, const char *problem)
{
    eme_log(comp, fmi2Error, EME_LOG_ERROR, "%s: FMU state refused: %s; instance unchanged",
            function, problem);
    return fmi2Error;
}

/* What is wrong with the state in `buffer` (of `size` bytes, aligned for an EmeModel), or
 * NULL. `text` receives the message. */
static const char *state_problem(const unsigned char *buffer, size_t size, char *text,
                                 size_t text_size)
{
    StateHeader header;
    unsigned long long stored, computed;
    char detail[MESSAGE_CAPACITY / 4];
    if (size != state_size()) {
        snprintf(text, text_size, "it has %lu bytes; expected %lu", (unsigned long)size,
                 (unsigned long)state_size());
        return text;
    }
    stored = stored_checksum(buffer);
    computed = state_checksum(buffer, size - STATE_CHECKSUM_SIZE);
    if (stored != computed) {
        snprintf(text, text_size, "checksum mismatch (stored %016llx, computed %016llx): "
                 "corrupted or not written by this FMU", stored, computed);
        return text;
    }
    memcpy(&header, buffer, sizeof header);
    if (header.magic != FMU_STATE_MAGIC || header.version != FMU_STATE_VERSION ||
        header.model_size != eme_model_size()) {
        snprintf(text, text_size, "not a state of this FMU (tag %08x, version %u, model "
                 "block of %lu bytes; expected %08x, %u, %lu)", header.magic, header.version,
                 (unsigned long)header.model_size, FMU_STATE_MAGIC, FMU_STATE_VERSION,
                 (unsigned long)eme_model_size());
        return text;
    }
    if (memchr(header.guid, '\0', sizeof header.guid) == NULL ||
        strcmp(header.guid, EME_GUID) != 0) {
        snprintf(text, text_size, "it belongs to GUID '%.63s'; this FMU is '%s'",
                 header.guid, EME_GUID);
        return text;
    }
    if (header.phase != EME_PHASE_INSTANTIATED && header.phase != EME_PHASE_INITIALIZATION &&
        header.phase != EME_PHASE_STEPPING && header.phase != EME_PHASE_TERMINATED) {
        snprintf(text, text_size, "phase %d; expected one a state can be taken in",
                 (int)header.phase);
        return text;
    }
    if (!isfinite(header.time) || (header.stop_time_defined && isnan(header.stop_time)) ||
        (header.stop_time_defined != fmi2True && header.stop_time_defined != fmi2False)) {
        snprintf(text, text_size, "time %g, stop time %g (defined: %d); expected finite "
                 "times and a boolean", header.time, header.stop_time,
                 (int)header.stop_time_defined);
        return text;
    }
    if ((unsigned int)header.last_step_status > (unsigned int)fmi2Pending) {
        snprintf(text, text_size, "last step status %d; expected an fmi2Status",
                 (int)header.last_step_status);
        return text;
    }
    if (eme_model_state_problem((const EmeModel *)(const void *)(buffer + sizeof header),
                                header.phase == EME_PHASE_STEPPING ||
                                    header.phase == EME_PHASE_TERMINATED,
                                detail, sizeof detail)) {
        snprintf(text, text_size, "model data out of range: %s", detail);
        return text;
    }
    return NULL;
}

/* Check a state buffer; on success copy it into the component. */
static fmi2Status read_state(Component *comp, const unsigned char *buffer, size_t size,
                             const char *function)
{
    StateHeader header;
    char text[MESSAGE_CAPACITY / 2];
    if (state_problem(buffer, size, text, sizeof text) != NULL) {
        return refuse_state(comp, function, text);
    }
    memcpy(&header, buffer, sizeof header);
    comp->phase = header.phase;
    comp->time = header.time;
    comp->stop_time = header.stop_time;
    comp->stop_time_defined = header.stop_time_defined;
    comp->last_step_status = header.last_step_status;
    memcpy(comp->model, buffer + sizeof header, eme_model_size());
    eme_model_restored(comp->model);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Component *comp = (Component *)c;
    unsigned char *buffer;
    if (!check_call(comp, "fmi2GetFMUstate", ANY_BUT_ERROR)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fail(comp, "fmi2GetFMUstate: FMUstate pointer is NULL");
    }
    buffer = (unsigned char *)*FMUstate;
    if (buffer == NULL) {
        buffer = (unsigned char *)comp->functions.allocateMemory(1, state_size());
        if (buffer == NULL) {
            return fail(comp, "fmi2GetFMUstate: out of memory");
        }
    }
    /* an existing state (always one of ours, same size) is overwritten in place */
    write_state(comp, buffer);
    *FMUstate = buffer;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2SetFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fail(comp, "fmi2SetFMUstate: FMUstate is NULL");
    }
    return read_state(comp, (const unsigned char *)FMUstate, state_size(), "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2FreeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fmi2OK;
    }
    if (*FMUstate != NULL) {
        comp->functions.freeMemory(*FMUstate);
    }
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2SerializedFMUstateSize", ANY_PHASE)) {
        return fmi2Error;
    }
    if (FMUstate == NULL || size == NULL) {
        return fail(comp, "fmi2SerializedFMUstateSize: NULL FMU state or size pointer");
    }
    *size = state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    Component *comp = (Component *)c;
    if (!check_call(comp, "fmi2SerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (FMUstate == NULL || serializedState == NULL) {
        return fail(comp, "fmi2SerializeFMUstate: NULL FMU state or buffer");
    }
    if (size < state_size()) {
        return fail(comp, "fmi2SerializeFMUstate: buffer has %lu bytes; %lu needed",
                    (unsigned long)size, (unsigned long)state_size());
    }
    memcpy(serializedState, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    static const char function[] = "fmi2DeSerializeFMUstate";
    Component *comp = (Component *)c;
    unsigned char *scratch;
    char text[MESSAGE_CAPACITY / 2];
    if (!check_call(comp, function, ANY_PHASE)) {
        return fmi2Error;
    }
    if (serializedState == NULL || FMUstate == NULL) {
        return refuse_state(comp, function, "NULL buffer or FMU state pointer");
    }
    if (size != state_size()) {
        snprintf(text, sizeof text, "it has %lu bytes; expected %lu", (unsigned long)size,
                 (unsigned long)state_size());
        return refuse_state(comp, function, text);
    }
    /* checked in an aligned copy of our own, so a refused state overwrites nothing */
    scratch = (unsigned char *)comp->functions.allocateMemory(1, state_size());
    if (scratch == NULL) {
        return fail(comp, "%s: out of memory", function);
    }
    memcpy(scratch, serializedState, state_size());
    if (state_problem(scratch, size, text, sizeof text) != NULL) {
        comp->functions.freeMemory(scratch);
        return refuse_state(comp, function, text);
    }
    if (*FMUstate == NULL) {
        *FMUstate = scratch;
    } else {
        /* an existing state (always one of ours, same size) is overwritten in place */
        memcpy(*FMUstate, scratch, state_size());
        comp->functions.freeMemory(scratch);
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------- */
/* Co-Simulation                                                                           */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Component *comp = (Component *)c;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!check_call(comp, "fmi2DoStep", PHASE(EME_PHASE_STEPPING))) {
        return fmi2Error;
    }
    if (!step_arguments_usable(comp, currentCommunicationPoint, communicationStepSize)) {
        return fmi2Error;
    }
    status = eme_model_do_step(comp->model, communicationStepSize, comp);
    comp->last_step_status = status;
    if (status == fmi2Error || status == fmi2Fatal) {
        comp->phase = EME_PHASE_ERROR;
        return status;
    }
    comp->time = currentCommunicationPoint + communicationStepSize;
    return status;
}
