/*
 * pythonfmu_shim.c - FMI 2.0 Co-Simulation guard layer in front of pythonfmu's library.
 *
 * The pythonfmu FMUs (Python EME, NCL) ship this file's binary as
 * binaries/<platform>/<modelIdentifier>.so; pythonfmu's own library sits beside it as
 * SHIM_INNER_LIBRARY and receives every call this layer lets through. pythonfmu 0.7 itself
 * (issue 14) checks no GUID, fmuType, life-cycle order, value reference or step size, turns
 * any Python exception into fmi2Fatal and then segfaults on the next call, segfaults on a
 * resource location it cannot read, can return only fmi2OK or fmi2Discard from a step,
 * answers fmi2Terminated = true after a Discard (fmpy then ends a run quietly) and forwards
 * log messages only with debug logging on. This layer gives these FMUs the native FMU's
 * error policy (fmu_src/native/fmi2_cosim.c, docs/fmu.md "FMU error policy"):
 *
 * - a call that cannot be carried out logs a message naming the function and the problem
 *   (always, whatever the debug-logging setting) and returns fmi2Error; the instance then
 *   accepts only fmi2Get*, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance (FMI 2.0, 2.1.3);
 *   a call in the wrong phase is refused with fmi2Error without changing the phase;
 * - the Python slave reports a rejected value or step by logging an error (it never raises):
 *   a call during which the slave logged an error returns fmi2Error, one with a warning
 *   returns fmi2Warning; a step the slave refused (pythonfmu's Discard) returns fmi2Error;
 * - fmi2Instantiate refuses another fmuType or GUID and a resource location that is not the
 *   file URI of a folder holding this FMU's resources, before pythonfmu sees it.
 *
 * Everything model-specific stays in Python; this file knows only the variable table
 * generated into shim_config.h (names and which ones may be set when).
 */
#define _GNU_SOURCE /* dladdr */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef enum {
    SHIM_NOT_SETTABLE, /* output, local constant */
    SHIM_INPUT,        /* input: settable in every phase before termination */
    SHIM_TUNABLE,      /* tunable parameter: likewise */
    SHIM_FIXED         /* fixed parameter: before fmi2ExitInitializationMode only */
} ShimKind;

typedef struct {
    const char *name;
    ShimKind kind;
} ShimVariable;

#include "shim_config.h"

#define MESSAGE_CAPACITY 2048
#define MESSAGE_PREFIX "eme-cosim FMU"
#define LOG_ERROR "logStatusError"
#define LOG_WARNING "logStatusWarning"
#define STATE_MAGIC 0x454D5053u /* "EMPS" */
#define STATE_VERSION 1u

typedef enum {
    PHASE_INSTANTIATED,
    PHASE_INITIALIZATION,
    PHASE_STEPPING,
    PHASE_TERMINATED,
    PHASE_ERROR,
    PHASE_FATAL /* pythonfmu lost its Python object: nothing may reach it any more */
} Phase;

typedef struct {
    fmi2CallbackFunctions user;  /* the importer's callbacks */
    fmi2CallbackFunctions inner; /* what pythonfmu gets: our logger, this block as env */
    char *name;
    fmi2Boolean logging_on;
    Phase phase;
    fmi2Real time; /* last successful communication point */
    fmi2Status last_step_status;
    fmi2Status logged; /* worst status the slave logged during the current call */
    fmi2Component inner_component;
} Shim;

/* A state handed out by fmi2GetFMUstate: our phase and time around pythonfmu's state. */
typedef struct {
    unsigned int magic;
    Phase phase;
    fmi2Real time;
    fmi2Status last_step_status;
    fmi2FMUstate inner;
} ShimState;

/* Serialised form: this header, then pythonfmu's bytes. */
typedef struct {
    unsigned int magic;
    unsigned int version;
    Phase phase;
    fmi2Real time;
    fmi2Status last_step_status;
} ShimStateHeader;

/* ------------------------------------------------------------------------------------- */
/* pythonfmu's library (loaded once per process, never unloaded)                           */

/* Concurrency (docs/fmu.md, "Threads"): as FMI 2.0 allows, instances may be created, used
 * and freed from different threads at the same time; one instance is used from one thread
 * at a time. The only state this layer shares between instances is INNER below: it is
 * written by exactly one call of load_inner_once (pthread_once, whichever thread
 * instantiates first; the others wait for it and then see every field), and only read
 * afterwards. Every other datum belongs to one Shim. pythonfmu serialises the creation of
 * its interpreter and takes the GIL in every call, so two instances step in parallel threads
 * safely, one at a time inside Python. */

typedef struct {
    void *handle;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetFMUstateTYPE *get_fmu_state;
    fmi2SetFMUstateTYPE *set_fmu_state;
    fmi2FreeFMUstateTYPE *free_fmu_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2DoStepTYPE *do_step;
    void (*finalize)(void); /* finalizePythonInterpreter */
} Inner;

static Inner INNER; /* filled once by load_inner_once; read-only afterwards */
static pthread_once_t INNER_ONCE = PTHREAD_ONCE_INIT;
static char INNER_ERROR[4400]; /* why the load failed; empty once INNER is usable */


static void *symbol(void *handle, const char *name, int *missing)
{
    void *address = dlsym(handle, name);
    if (address == NULL) {
        *missing = 1;
    }
    return address;
}

/* pythonfmu 0.7 releases its interpreter holder (a static shared_ptr) from a library
 * destructor that _dl_fini runs after the C++ static destructors have already destroyed that
 * shared_ptr: valgrind shows the invalid read, and a C host (now and then a Python host)
 * aborts after its work is done (docs/pythonfmu_defects.md, item 7). Releasing it here, from
 * an atexit handler registered after pythonfmu's library was loaded (so it runs before that
 * library's static destructors), leaves both later calls with an empty shared_ptr. (In a C
 * host this is where pythonfmu finalizes the interpreter it started; with scipy loaded,
 * Py_Finalize itself crashes now and then: docs/pythonfmu_defects.md.) */
static void release_interpreter(void)
{
    if (INNER.finalize != NULL) {
        INNER.finalize();
    }
}

/* Load pythonfmu's library from the folder of this one into INNER, or say why not in
 * INNER_ERROR. Run once per process through pthread_once (see load_inner): a failure is
 * final, as it would be on a retry (the library file does not appear later). */
static void load_inner_once(void)
{
    char *error = INNER_ERROR;
    size_t capacity = sizeof INNER_ERROR;
    Dl_info info;
    char path[4096];
    const char *slash;
    void *handle;
    int missing = 0;
    if (dladdr((void *)&INNER, &info) == 0 || info.dli_fname == NULL) {
        snprintf(error, capacity, "cannot find the folder of this library");
        return;
    }
    slash = strrchr(info.dli_fname, '/');
    if (slash == NULL || (size_t)(slash - info.dli_fname) + 2 + strlen(SHIM_INNER_LIBRARY) >=
                             sizeof path) {
        snprintf(error, capacity, "unusable library path '%s'", info.dli_fname);
        return;
    }
    memcpy(path, info.dli_fname, (size_t)(slash - info.dli_fname) + 1);
    strcpy(path + (slash - info.dli_fname) + 1, SHIM_INNER_LIBRARY);
    handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(error, capacity, "cannot load pythonfmu's library %s: %s", path, dlerror());
        return;
    }
    /* object-to-function pointer conversion through memcpy: ISO C has no cast for it */
#define LOAD(field, name)                                                                  \
    do {                                                                                   \
        void *address = symbol(handle, name, &missing);                                    \
        memcpy(&INNER.field, &address, sizeof address);                                    \
    } while (0)
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(setup_experiment, "fmi2SetupExperiment");
    LOAD(enter_initialization_mode, "fmi2EnterInitializationMode");
    LOAD(exit_initialization_mode, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(reset, "fmi2Reset");
    LOAD(get_real, "fmi2GetReal");
    LOAD(set_real, "fmi2SetReal");
    LOAD(get_fmu_state, "fmi2GetFMUstate");
    LOAD(set_fmu_state, "fmi2SetFMUstate");
    LOAD(free_fmu_state, "fmi2FreeFMUstate");
    LOAD(serialized_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
    LOAD(do_step, "fmi2DoStep");
#undef LOAD
    if (missing) {
        snprintf(error, capacity, "pythonfmu's library %s lacks FMI functions", path);
        return;
    }
    {
        void *address = dlsym(handle, "finalizePythonInterpreter");
        memcpy(&INNER.finalize, &address, sizeof address);
        if (address != NULL) {
            atexit(release_interpreter);
        }
    }
    INNER.handle = handle;
}

/* pythonfmu's library, loaded by the first call in the process (from any thread; a call of
 * another thread meanwhile waits): NULL once loaded, else why it cannot be. */
static const char *load_inner(void)
{
    if (pthread_once(&INNER_ONCE, load_inner_once) != 0) {
        return "cannot run the one-time load of pythonfmu's library";
    }
    return INNER_ERROR[0] != '\0' ? INNER_ERROR : NULL;
}

/* ------------------------------------------------------------------------------------- */
/* Logging                                                                                 */

static void emit(const Shim *s, fmi2Status status, const char *category, const char *text)
{
    if (s->user.logger == NULL || (status == fmi2OK && !s->logging_on)) {
        return;
    }
    /* the importer's logger treats its message as a format: pass it through "%s" */
    s->user.logger(s->user.componentEnvironment, s->name, status, category, "%s", text);
}

static void log_message(const Shim *s, fmi2Status status, const char *category,
                        const char *format, va_list args)
{
    char message[MESSAGE_CAPACITY];
    int prefix = snprintf(message, sizeof message, "%s %s: ", MESSAGE_PREFIX, s->name);
    if (prefix < 0 || (size_t)prefix >= sizeof message) {
        prefix = 0;
    }
    vsnprintf(message + prefix, sizeof message - (size_t)prefix, format, args);
    emit(s, status, category, message);
}

/* The shared FMI error policy (life-cycle check, fail, unsupported types and derivatives,
 * step arguments, status inquiry) in fmi2_guard.h, over this layer's Shim; a call that
 * passes the phase check starts with nothing logged by the slave. */
typedef Shim GuardInstance;
typedef Phase GuardPhase;
#define GUARD_INSTANTIATED PHASE_INSTANTIATED
#define GUARD_INITIALIZATION PHASE_INITIALIZATION
#define GUARD_STEPPING PHASE_STEPPING
#define GUARD_TERMINATED PHASE_TERMINATED
#define GUARD_ERROR PHASE_ERROR
#define GUARD_FATAL PHASE_FATAL
#define GUARD_LOG_ERROR LOG_ERROR
#define GUARD_LOG_WARNING LOG_WARNING
#define GUARD_ACCEPTED(g) ((g)->logged = fmi2OK)
#define GUARD_LOG_CATEGORIES SHIM_LOG_CATEGORIES
#include "fmi2_guard.h"

/* The logger pythonfmu calls: records the worst status of the call, then forwards. Its
 * messages (the slave's own start with MESSAGE_PREFIX) are printf formats. */
static void inner_logger(fmi2ComponentEnvironment env, fmi2String instance_name,
                         fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Shim *s = (Shim *)env;
    char text[MESSAGE_CAPACITY];
    va_list args;
    (void)instance_name;
    if (s == NULL) {
        return;
    }
    if (status > s->logged && status <= fmi2Fatal) {
        s->logged = status;
    }
    va_start(args, message);
    vsnprintf(text, sizeof text, message != NULL ? message : "", args);
    va_end(args);
    emit(s, status, category != NULL ? category : "", text);
}

/* Combine pythonfmu's status with what the slave logged during the call. */
static fmi2Status finish(Shim *s, fmi2Status inner)
{
    fmi2Status status = inner;
    if (inner == fmi2Fatal || s->logged == fmi2Fatal) {
        /* pythonfmu has dropped its Python object after an exception: any further call
         * into it would dereference it */
        s->phase = PHASE_FATAL;
        return fmi2Fatal;
    }
    if (inner == fmi2Discard || s->logged == fmi2Error || s->logged == fmi2Discard) {
        status = fmi2Error;
    } else if (inner == fmi2OK && s->logged == fmi2Warning) {
        status = fmi2Warning;
    }
    if (status == fmi2Error) {
        s->phase = PHASE_ERROR;
    }
    return status;
}

/* ------------------------------------------------------------------------------------- */
/* Instantiation                                                                           */

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* Is text valid UTF-8 (what Python needs to put the folder on sys.path)? */
static int valid_utf8(const unsigned char *p)
{
    while (*p) {
        int n = (*p < 0x80) ? 0 : ((*p >> 5) == 0x6) ? 1 : ((*p >> 4) == 0xE) ? 2
              : ((*p >> 3) == 0x1E) ? 3 : -1;
        if (n < 0) {
            return 0;
        }
        p++;
        while (n-- > 0) {
            if ((*p & 0xC0) != 0x80) {
                return 0;
            }
            p++;
        }
    }
    return 1;
}

/* The folder of a resource location (a file URI, RFC 8089: file:///p, file://localhost/p,
 * file:/p), percent-decoded into *folder*; NULL on success, else what is wrong. */
static const char *resource_folder(const char *location, char *folder, size_t capacity)
{
    const char *p;
    size_t n = 0;
    if (location == NULL) {
        return "is NULL";
    }
    if (strncmp(location, "file://localhost/", 17) == 0) {
        p = location + 16;
    } else if (strncmp(location, "file:///", 8) == 0) {
        p = location + 7;
    } else if (strncmp(location, "file:/", 6) == 0 && location[6] != '/') {
        p = location + 5;
    } else {
        return "is not a file URI (expected file:///path/to/resources)";
    }
    for (; *p != '\0'; p++) {
        char c = *p;
        if (c == '%') {
            int high = hex_value(p[1]), low = high < 0 ? -1 : hex_value(p[2]);
            if (low < 0) {
                return "has a malformed percent escape";
            }
            c = (char)(high * 16 + low);
            p += 2;
            if (c == '\0') {
                return "encodes a NUL character";
            }
        }
        if (n + 1 >= capacity) {
            return "is too long";
        }
        folder[n++] = c;
    }
    folder[n] = '\0';
    if (!valid_utf8((const unsigned char *)folder)) {
        return "is not valid UTF-8 once decoded";
    }
    if (strstr(folder, "%20") != NULL) {
        /* pythonfmu decodes %20 once more: such a folder cannot be named to it */
        return "holds a literal '%20' in a folder name, which pythonfmu would misread";
    }
    return NULL;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Shim *s;
    const char *name = (instanceName != NULL) ? instanceName : "";
    size_t name_length = strlen(name);
    char folder[4096], probe[4200], location[4200];
    const char *problem;
    FILE *marker;

    if (!callbacks_usable(functions, name)) {
        return NULL;
    }
    s = (Shim *)functions->allocateMemory(1, sizeof(Shim));
    if (s == NULL) {
        return NULL;
    }
    memset(s, 0, sizeof *s);
    s->user = *functions;
    s->logging_on = loggingOn;
    s->name = (char *)functions->allocateMemory(name_length + 1, 1);
    if (s->name == NULL) {
        functions->freeMemory(s);
        return NULL;
    }
    memcpy(s->name, name, name_length + 1);
    s->phase = PHASE_ERROR;

    if (!instantiation_matches(s, fmuType, fmuGUID, SHIM_GUID)) {
        fmi2FreeInstance(s);
        return NULL;
    }
    problem = resource_folder(fmuResourceLocation, folder, sizeof folder);
    if (problem == NULL) {
        snprintf(probe, sizeof probe, "%s/slavemodule.txt", folder);
        marker = fopen(probe, "r");
        if (marker == NULL) {
            problem = "names no folder holding this FMU's resources (no slavemodule.txt)";
        } else {
            fclose(marker);
        }
    }
    if (problem != NULL) {
        guard_log(s, fmi2Error, "fmi2Instantiate: resource location '%s' %s; expected the file "
                  "URI of the extracted FMU's resources folder",
                  fmuResourceLocation != NULL ? fmuResourceLocation : "(null)", problem);
        fmi2FreeInstance(s);
        return NULL;
    }
    if ((problem = load_inner()) != NULL) {
        guard_log(s, fmi2Error, "fmi2Instantiate: %s", problem);
        fmi2FreeInstance(s);
        return NULL;
    }
    /* pythonfmu strips "file://" and decodes only %20: hand it the decoded folder */
    snprintf(location, sizeof location, "file://%s", folder);
    s->inner = *functions;
    s->inner.logger = inner_logger;
    s->inner.componentEnvironment = s;
    s->logged = fmi2OK;
    /* debug logging on: pythonfmu forwards no message at all otherwise; emit() filters */
    s->inner_component = INNER.instantiate(name, fmuType, fmuGUID, location, &s->inner,
                                           visible, fmi2True);
    if (s->inner_component == NULL) {
        guard_log(s, fmi2Error, "fmi2Instantiate: the Python slave could not be created (see "
                  "the messages above); this FMU needs a Python 3 with numpy%s in the process "
                  "that loads it", SHIM_NEEDS_SCIPY ? " and scipy" : "");
        fmi2FreeInstance(s);
        return NULL;
    }
    s->phase = PHASE_INSTANTIATED;
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2CallbackFreeMemory free_memory;
    if (s == NULL) {
        return;
    }
    if (s->inner_component != NULL && s->phase != PHASE_FATAL) {
        INNER.free_instance(s->inner_component);
    }
    free_memory = s->user.freeMemory;
    free_memory(s->name);
    free_memory(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Shim *s = (Shim *)c;
    if (!check_call(s, "fmi2SetDebugLogging", ANY_PHASE) ||
        !log_categories_known(s, nCategories, categories)) {
        return fmi2Error;
    }
    /* errors and warnings are always forwarded; the switch controls the rest */
    s->logging_on = loggingOn;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------- */
/* Life cycle                                                                              */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Shim *s = (Shim *)c;
    if (!check_call(s, "fmi2SetupExperiment", PHASE(PHASE_INSTANTIATED))) {
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        return fail(s, "fmi2SetupExperiment: startTime is %g; expected a finite number",
                    startTime);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        return fail(s, "fmi2SetupExperiment: stopTime %g is before startTime %g", stopTime,
                    startTime);
    }
    s->time = startTime;
    return finish(s, INNER.setup_experiment(s->inner_component, toleranceDefined, tolerance,
                                            startTime, stopTimeDefined, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!check_call(s, "fmi2EnterInitializationMode", PHASE(PHASE_INSTANTIATED))) {
        return fmi2Error;
    }
    status = finish(s, INNER.enter_initialization_mode(s->inner_component));
    if (status <= fmi2Warning) {
        s->phase = PHASE_INITIALIZATION;
    }
    return status;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!check_call(s, "fmi2ExitInitializationMode", PHASE(PHASE_INITIALIZATION))) {
        return fmi2Error;
    }
    status = finish(s, INNER.exit_initialization_mode(s->inner_component));
    if (status <= fmi2Warning) {
        s->phase = PHASE_STEPPING;
    }
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!check_call(s, "fmi2Terminate", PHASE(PHASE_STEPPING))) {
        return fmi2Error;
    }
    status = finish(s, INNER.terminate(s->inner_component));
    if (status <= fmi2Warning) {
        s->phase = PHASE_TERMINATED;
    }
    return status;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!check_call(s, "fmi2Reset", ANY_PHASE)) {
        return fmi2Error;
    }
    status = finish(s, INNER.reset(s->inner_component));
    if (status <= fmi2Warning) {
        s->phase = PHASE_INSTANTIATED;
        s->time = 0.0;
        s->last_step_status = fmi2OK;
    }
    return status;
}

/* ------------------------------------------------------------------------------------- */
/* Variables                                                                               */

static fmi2Status check_references(Shim *s, const char *function, const fmi2ValueReference vr[],
                                   size_t nvr, const void *values)
{
    size_t i;
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        return fail(s, "%s: NULL array with nvr = %lu", function, (unsigned long)nvr);
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= (fmi2ValueReference)SHIM_N_VARIABLES) {
            return fail(s, "%s: unknown value reference %u; expected 0..%d", function,
                        (unsigned int)vr[i], SHIM_N_VARIABLES - 1);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Shim *s = (Shim *)c;
    if (!check_call(s, "fmi2GetReal", ANY_PHASE)) {
        return fmi2Error;
    }
    if (check_references(s, "fmi2GetReal", vr, nvr, value) != fmi2OK) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    return finish(s, INNER.get_real(s->inner_component, vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Shim *s = (Shim *)c;
    int before_init;
    size_t i;
    if (!check_call(s, "fmi2SetReal", SETTABLE)) {
        return fmi2Error;
    }
    if (check_references(s, "fmi2SetReal", vr, nvr, value) != fmi2OK) {
        return fmi2Error;
    }
    before_init = s->phase == PHASE_INSTANTIATED || s->phase == PHASE_INITIALIZATION;
    for (i = 0; i < nvr; i++) {
        const ShimVariable *var = &SHIM_VARIABLES[vr[i]];
        if (var->kind == SHIM_NOT_SETTABLE) {
            return fail(s, "fmi2SetReal: %s (value reference %u) is not an input or a "
                        "parameter; it cannot be set", var->name, (unsigned int)vr[i]);
        }
        if (var->kind == SHIM_FIXED && !before_init) {
            return fail(s, "fmi2SetReal: parameter %s is fixed; it can only be set before "
                        "fmi2ExitInitializationMode", var->name);
        }
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    return finish(s, INNER.set_real(s->inner_component, vr, nvr, value));
}

static ShimState *checked_state(Shim *s, const char *function, fmi2FMUstate state)
{
    ShimState *wrapped = (ShimState *)state;
    if (wrapped == NULL || wrapped->magic != STATE_MAGIC) {
        fail(s, "%s: not an FMU state of this FMU", function);
        return NULL;
    }
    return wrapped;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Shim *s = (Shim *)c;
    ShimState *wrapped;
    fmi2FMUstate inner = NULL;
    fmi2Status status;
    if (!check_call(s, "fmi2GetFMUstate", ANY_BUT_ERROR)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fail(s, "fmi2GetFMUstate: FMUstate pointer is NULL");
    }
    wrapped = (ShimState *)*FMUstate;
    if (wrapped != NULL && checked_state(s, "fmi2GetFMUstate", wrapped) == NULL) {
        return fmi2Error;
    }
    status = finish(s, INNER.get_fmu_state(s->inner_component, &inner));
    if (status > fmi2Warning) {
        return status;
    }
    if (wrapped == NULL) {
        wrapped = (ShimState *)s->user.allocateMemory(1, sizeof(ShimState));
        if (wrapped == NULL) {
            INNER.free_fmu_state(s->inner_component, &inner);
            return fail(s, "fmi2GetFMUstate: out of memory");
        }
    } else if (wrapped->inner != NULL) {
        /* overwriting a state: release pythonfmu's old one */
        INNER.free_fmu_state(s->inner_component, &wrapped->inner);
    }
    wrapped->magic = STATE_MAGIC;
    wrapped->phase = s->phase;
    wrapped->time = s->time;
    wrapped->last_step_status = s->last_step_status;
    wrapped->inner = inner;
    *FMUstate = wrapped;
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Shim *s = (Shim *)c;
    ShimState *wrapped;
    fmi2Status status;
    if (!check_call(s, "fmi2SetFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    wrapped = checked_state(s, "fmi2SetFMUstate", FMUstate);
    if (wrapped == NULL) {
        return fmi2Error;
    }
    status = finish(s, INNER.set_fmu_state(s->inner_component, wrapped->inner));
    if (status <= fmi2Warning) {
        s->phase = wrapped->phase;
        s->time = wrapped->time;
        s->last_step_status = wrapped->last_step_status;
    }
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Shim *s = (Shim *)c;
    ShimState *wrapped;
    if (!check_call(s, "fmi2FreeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (FMUstate == NULL || *FMUstate == NULL) {
        return fmi2OK;
    }
    wrapped = checked_state(s, "fmi2FreeFMUstate", *FMUstate);
    if (wrapped == NULL) {
        return fmi2Error;
    }
    if (wrapped->inner != NULL) {
        INNER.free_fmu_state(s->inner_component, &wrapped->inner);
    }
    wrapped->magic = 0u;
    s->user.freeMemory(wrapped);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Shim *s = (Shim *)c;
    ShimState *wrapped;
    size_t inner_size = 0;
    fmi2Status status;
    if (!check_call(s, "fmi2SerializedFMUstateSize", ANY_PHASE)) {
        return fmi2Error;
    }
    if (size == NULL) {
        return fail(s, "fmi2SerializedFMUstateSize: size pointer is NULL");
    }
    wrapped = checked_state(s, "fmi2SerializedFMUstateSize", FMUstate);
    if (wrapped == NULL) {
        return fmi2Error;
    }
    status = finish(s, INNER.serialized_size(s->inner_component, wrapped->inner, &inner_size));
    *size = sizeof(ShimStateHeader) + inner_size;
    return status;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    Shim *s = (Shim *)c;
    ShimState *wrapped;
    ShimStateHeader header;
    size_t inner_size = 0;
    fmi2Status status;
    if (!check_call(s, "fmi2SerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    wrapped = checked_state(s, "fmi2SerializeFMUstate", FMUstate);
    if (wrapped == NULL) {
        return fmi2Error;
    }
    if (serializedState == NULL) {
        return fail(s, "fmi2SerializeFMUstate: buffer is NULL");
    }
    status = finish(s, INNER.serialized_size(s->inner_component, wrapped->inner, &inner_size));
    if (status > fmi2Warning) {
        return status;
    }
    if (size != sizeof header + inner_size) {
        return fail(s, "fmi2SerializeFMUstate: buffer has %lu bytes; expected %lu",
                    (unsigned long)size, (unsigned long)(sizeof header + inner_size));
    }
    memset(&header, 0, sizeof header);
    header.magic = STATE_MAGIC;
    header.version = STATE_VERSION;
    header.phase = wrapped->phase;
    header.time = wrapped->time;
    header.last_step_status = wrapped->last_step_status;
    memcpy(serializedState, &header, sizeof header);
    return finish(s, INNER.serialize(s->inner_component, wrapped->inner,
                                     serializedState + sizeof header, inner_size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    Shim *s = (Shim *)c;
    ShimStateHeader header;
    ShimState *wrapped;
    fmi2FMUstate inner = NULL;
    fmi2Status status;
    if (!check_call(s, "fmi2DeSerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (serializedState == NULL || FMUstate == NULL) {
        return fail(s, "fmi2DeSerializeFMUstate: NULL buffer or FMU state pointer");
    }
    if (size <= sizeof header) {
        return fail(s, "fmi2DeSerializeFMUstate: serialised state has %lu bytes; expected "
                    "more than %lu", (unsigned long)size, (unsigned long)sizeof header);
    }
    memcpy(&header, serializedState, sizeof header);
    if (header.magic != STATE_MAGIC || header.version != STATE_VERSION ||
        (unsigned int)header.phase > (unsigned int)PHASE_TERMINATED) {
        return fail(s, "fmi2DeSerializeFMUstate: not a serialised state of this FMU (GUID %s)",
                    SHIM_GUID);
    }
    status = finish(s, INNER.deserialize(s->inner_component, serializedState + sizeof header,
                                         size - sizeof header, &inner));
    if (status > fmi2Warning) {
        return status;
    }
    wrapped = (ShimState *)*FMUstate;
    if (wrapped != NULL) {
        if (checked_state(s, "fmi2DeSerializeFMUstate", wrapped) == NULL) {
            INNER.free_fmu_state(s->inner_component, &inner);
            return fmi2Error;
        }
        if (wrapped->inner != NULL) {
            INNER.free_fmu_state(s->inner_component, &wrapped->inner);
        }
    } else {
        wrapped = (ShimState *)s->user.allocateMemory(1, sizeof(ShimState));
        if (wrapped == NULL) {
            INNER.free_fmu_state(s->inner_component, &inner);
            return fail(s, "fmi2DeSerializeFMUstate: out of memory");
        }
    }
    wrapped->magic = STATE_MAGIC;
    wrapped->phase = header.phase;
    wrapped->time = header.time;
    wrapped->last_step_status = header.last_step_status;
    wrapped->inner = inner;
    *FMUstate = wrapped;
    return status;
}

/* ------------------------------------------------------------------------------------- */
/* Co-Simulation                                                                           */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!check_call(s, "fmi2DoStep", PHASE(PHASE_STEPPING))) {
        return fmi2Error;
    }
    if (!step_arguments_usable(s, currentCommunicationPoint, communicationStepSize)) {
        s->last_step_status = fmi2Error;
        return fmi2Error;
    }
    status = finish(s, INNER.do_step(s->inner_component, currentCommunicationPoint,
                                     communicationStepSize, noSetFMUStatePriorToCurrentPoint));
    s->last_step_status = status;
    if (status <= fmi2Warning) {
        s->time = currentCommunicationPoint + communicationStepSize;
    }
    return status;
}
