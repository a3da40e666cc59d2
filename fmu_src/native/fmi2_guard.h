/*
 * fmi2_guard.h - the FMI 2.0 error policy of every eme-cosim FMU, in one piece of C.
 *
 * Included once by each FMI function layer: fmi2_cosim.c (native EME and controller FMUs)
 * and pythonfmu_shim.c (the guard layer in front of pythonfmu's library, Python EME and NCL
 * FMUs). It holds what both layers do alike: the phase masks and the life-cycle check of
 * every call, logging an error and entering the error phase, the functions of variable types
 * these FMUs do not have, the derivative functions they do not provide, the step-argument
 * check, fmi2CancelStep and the status inquiries. The policy (README "FMU error policy"):
 *
 * - a call that cannot be carried out logs a message naming the function and the problem
 *   (always, whatever the debug-logging setting) and returns fmi2Error; the instance then
 *   accepts only fmi2Get*, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance (FMI 2.0, 2.1.3);
 * - a call in the wrong phase is refused with fmi2Error without changing the phase, so that a
 *   wrong call sequence of the importer does not destroy a good instance.
 *
 * The including file defines, before including this header:
 *
 *   GuardInstance       the instance type, with the fields `phase` (GuardPhase),
 *                       `time` (fmi2Real, last successful communication point) and
 *                       `last_step_status` (fmi2Status);
 *   GuardPhase          its phase enumeration, and the phase names GUARD_INSTANTIATED,
 *                       GUARD_INITIALIZATION, GUARD_STEPPING, GUARD_TERMINATED, GUARD_ERROR
 *                       (optionally GUARD_FATAL: a phase no call but fmi2FreeInstance leaves);
 *   GUARD_LOG_ERROR, GUARD_LOG_WARNING   the log categories;
 *   static const char *const GUARD_LOG_CATEGORIES[]   every log category of the FMU (its
 *                       modelDescription's LogCategories), NULL-terminated: the ones
 *                       fmi2SetDebugLogging accepts;
 *   GUARD_ACCEPTED(g)   what to do when a call passes the phase check (may be empty);
 *   static void log_message(const GuardInstance *, fmi2Status, const char *category,
 *                           const char *format, va_list);   the layer's logger.
 */
#ifndef EME_FMI2_GUARD_H
#define EME_FMI2_GUARD_H

#define PHASE(p) (1u << (p))
#define ANY_PHASE                                                                          \
    (PHASE(GUARD_INSTANTIATED) | PHASE(GUARD_INITIALIZATION) | PHASE(GUARD_STEPPING) |     \
     PHASE(GUARD_TERMINATED) | PHASE(GUARD_ERROR))
#define ANY_BUT_ERROR (ANY_PHASE & ~PHASE(GUARD_ERROR))
#define SETTABLE (PHASE(GUARD_INSTANTIATED) | PHASE(GUARD_INITIALIZATION) | PHASE(GUARD_STEPPING))

#if defined(__GNUC__)
static void guard_log(const GuardInstance *g, fmi2Status status, const char *format, ...)
    __attribute__((format(printf, 3, 4)));
static fmi2Status fail(GuardInstance *g, const char *format, ...)
    __attribute__((format(printf, 2, 3)));
#endif

/* Log a message with the category of its status (warning or error). */
static void guard_log(const GuardInstance *g, fmi2Status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    log_message(g, status, status == fmi2Warning ? GUARD_LOG_WARNING : GUARD_LOG_ERROR,
                format, args);
    va_end(args);
}

/* Log an error, put the instance into the error phase, return fmi2Error. */
static fmi2Status fail(GuardInstance *g, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    log_message(g, fmi2Error, GUARD_LOG_ERROR, format, args);
    va_end(args);
    g->phase = GUARD_ERROR;
    return fmi2Error;
}

static const char *phase_name(GuardPhase phase)
{
    switch (phase) {
    case GUARD_INSTANTIATED:
        return "instantiated";
    case GUARD_INITIALIZATION:
        return "initialization mode";
    case GUARD_STEPPING:
        return "step mode";
    case GUARD_TERMINATED:
        return "terminated";
    case GUARD_ERROR:
        return "error state";
    default:
        return "a fatal state (the Python slave is lost; free the instance)";
    }
}

/* Check that `g` is an instance and that the call is allowed in its phase. `allowed` is a
 * bit mask of PHASE(phase). A refusal is logged and leaves the phase as it is. */
static int check_call(GuardInstance *g, const char *function, unsigned int allowed)
{
    if (g == NULL) {
        return 0;
    }
    if ((allowed & PHASE(g->phase)) == 0u) {
        guard_log(g, fmi2Error, "%s: not allowed in %s", function, phase_name(g->phase));
        return 0;
    }
    GUARD_ACCEPTED(g);
    return 1;
}

/* The categories of fmi2SetDebugLogging: 1 when each is one of GUARD_LOG_CATEGORIES, else 0
 * after logging the first unknown one and the allowed ones (the phase stays as it is: the
 * importer's mistake does not spoil the instance; the call returns fmi2Error). */
static int log_categories_known(const GuardInstance *g, size_t n, const fmi2String categories[])
{
    size_t i, k;
    for (i = 0; i < n; i++) {
        const char *category = (categories != NULL) ? categories[i] : NULL;
        char allowed[512];
        size_t used = 0;
        for (k = 0; category != NULL && GUARD_LOG_CATEGORIES[k] != NULL; k++) {
            if (strcmp(category, GUARD_LOG_CATEGORIES[k]) == 0) {
                break;
            }
        }
        if (category != NULL && GUARD_LOG_CATEGORIES[k] != NULL) {
            continue;
        }
        allowed[0] = '\0';
        for (k = 0; GUARD_LOG_CATEGORIES[k] != NULL; k++) {
            int written = snprintf(allowed + used, sizeof allowed - used, "%s%s",
                                   k > 0 ? ", " : "", GUARD_LOG_CATEGORIES[k]);
            if (written < 0 || (size_t)written >= sizeof allowed - used) {
                break;
            }
            used += (size_t)written;
        }
        guard_log(g, fmi2Error, "fmi2SetDebugLogging: unknown log category '%s'; expected one "
                  "of %s", category != NULL ? category : "(null)", allowed);
        return 0;
    }
    return 1;
}

/* The arguments of fmi2DoStep: 1 when they can be used, else 0 after fail(). */
static int step_arguments_usable(GuardInstance *g, fmi2Real current_point, fmi2Real step_size)
{
    if (!(step_size > 0.0) || !isfinite(step_size)) {
        fail(g, "fmi2DoStep: communicationStepSize is %g; expected a finite value > 0",
             step_size);
        return 0;
    }
    if (!isfinite(current_point)) {
        fail(g, "fmi2DoStep: currentCommunicationPoint is %g; expected a finite time",
             current_point);
        return 0;
    }
    return 1;
}

/* fmi2Instantiate, before an instance exists: 1 when the importer's callbacks can allocate
 * and free memory, else 0 after telling the importer's logger (if any). */
static int callbacks_usable(const fmi2CallbackFunctions *functions, const char *name)
{
    if (functions == NULL || functions->allocateMemory == NULL ||
        functions->freeMemory == NULL) {
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error,
                              GUARD_LOG_ERROR, "%s", "fmi2Instantiate: allocateMemory and "
                              "freeMemory callbacks are required");
        }
        return 0;
    }
    return 1;
}

/* fmi2Instantiate: 1 when the importer asks for this FMU (Co-Simulation, its GUID), else 0
 * after logging why not (the caller frees the instance). */
static int instantiation_matches(const GuardInstance *g, fmi2Type fmu_type, fmi2String guid,
                                 const char *expected_guid)
{
    if (fmu_type != fmi2CoSimulation) {
        guard_log(g, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only "
                  "(fmuType %d given)", (int)fmu_type);
        return 0;
    }
    if (guid == NULL || strcmp(guid, expected_guid) != 0) {
        guard_log(g, fmi2Error, "fmi2Instantiate: GUID '%s' does not match this FMU's '%s'",
                  guid != NULL ? guid : "(null)", expected_guid);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------------------------- */
/* Inquiry                                                                                 */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

/* ------------------------------------------------------------------------------------- */
/* Real variables only: other types accept empty requests and refuse any reference.       */

static fmi2Status no_variables_of_type(GuardInstance *g, const char *function,
                                       const fmi2ValueReference vr[], size_t nvr,
                                       unsigned int allowed)
{
    if (!check_call(g, function, allowed)) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    return fail(g, "%s: unknown value reference %u (this FMU has Real variables only)",
                function, vr != NULL ? (unsigned int)vr[0] : 0u);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2GetInteger", vr, nvr, ANY_PHASE);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2GetBoolean", vr, nvr, ANY_PHASE);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2GetString", vr, nvr, ANY_PHASE);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2SetInteger", vr, nvr, SETTABLE);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2SetBoolean", vr, nvr, SETTABLE);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)value;
    return no_variables_of_type((GuardInstance *)c, "fmi2SetString", vr, nvr, SETTABLE);
}

/* ------------------------------------------------------------------------------------- */
/* Derivatives (not provided)                                                              */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                        const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    GuardInstance *g = (GuardInstance *)c;
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (!check_call(g, "fmi2GetDirectionalDerivative", ANY_PHASE)) {
        return fmi2Error;
    }
    guard_log(g, fmi2Error, "fmi2GetDirectionalDerivative: not provided "
              "(providesDirectionalDerivative is false)");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    GuardInstance *g = (GuardInstance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!check_call(g, "fmi2SetRealInputDerivatives", SETTABLE)) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    guard_log(g, fmi2Error, "fmi2SetRealInputDerivatives: inputs are held constant over a "
              "step (canInterpolateInputs is false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    GuardInstance *g = (GuardInstance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!check_call(g, "fmi2GetRealOutputDerivatives", ANY_PHASE)) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    guard_log(g, fmi2Error, "fmi2GetRealOutputDerivatives: not provided "
              "(maxOutputDerivativeOrder is 0)");
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------- */
/* Stepping is synchronous: nothing to cancel, status inquiry                              */

fmi2Status fmi2CancelStep(fmi2Component c)
{
    GuardInstance *g = (GuardInstance *)c;
    if (!check_call(g, "fmi2CancelStep", PHASE(GUARD_STEPPING))) {
        return fmi2Error;
    }
    guard_log(g, fmi2Error,
              "fmi2CancelStep: fmi2DoStep always completes synchronously; nothing to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    GuardInstance *g = (GuardInstance *)c;
    if (!check_call(g, "fmi2GetStatus", ANY_PHASE) || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2DoStepStatus) {
        *value = g->last_step_status;
        return fmi2OK;
    }
    guard_log(g, fmi2Discard, "fmi2GetStatus: status kind %d not provided", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    GuardInstance *g = (GuardInstance *)c;
    if (!check_call(g, "fmi2GetRealStatus", ANY_PHASE) || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = g->time;
        return fmi2OK;
    }
    guard_log(g, fmi2Discard, "fmi2GetRealStatus: status kind %d not provided", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    GuardInstance *g = (GuardInstance *)c;
    (void)value;
    if (!check_call(g, "fmi2GetIntegerStatus", ANY_PHASE)) {
        return fmi2Error;
    }
    guard_log(g, fmi2Discard, "fmi2GetIntegerStatus: status kind %d not provided", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    GuardInstance *g = (GuardInstance *)c;
    if (!check_call(g, "fmi2GetBooleanStatus", ANY_PHASE) || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2Terminated) {
        /* the model never asks to end a simulation on its own */
        *value = fmi2False;
        return fmi2OK;
    }
    guard_log(g, fmi2Discard, "fmi2GetBooleanStatus: status kind %d not provided", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    GuardInstance *g = (GuardInstance *)c;
    if (!check_call(g, "fmi2GetStringStatus", ANY_PHASE) || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2PendingStatus) {
        *value = "no asynchronous step pending";
        return fmi2OK;
    }
    guard_log(g, fmi2Discard, "fmi2GetStringStatus: status kind %d not provided", (int)s);
    return fmi2Discard;
}

#endif /* EME_FMI2_GUARD_H */
