/*
 * driver.c - C-level test driver of the native EME FMU (tests/fmu/test_native_fmu.py).
 *
 * Loads the FMU's shared library with dlopen (no fmpy, no Python), runs an input path read
 * from a CSV file and compares the outputs with a reference CSV; then checks FMU-state
 * handling: a state serialised half-way is deserialised into a second instance, which must
 * repeat the rest of the run bit for bit, and fmi2Reset must repeat the start. Built and run
 * by the tests, also under valgrind (every allocation goes through the callbacks below).
 *
 * Usage:
 *   driver LIBRARY GUID INPUTS.csv REFERENCE.csv IN_VRS OUT_VRS TOLERANCE [BENCH_REPEATS]
 *
 *   INPUTS.csv     header line, then rows "time,u_1,...,u_m" (held from row k to row k+1)
 *   REFERENCE.csv  header line, then rows "time,y_1,...,y_r" (the outputs at each row)
 *   IN_VRS         comma-separated value references of the inputs, e.g. "0,1"
 *   OUT_VRS        comma-separated value references of the outputs compared
 *   TOLERANCE      largest allowed absolute difference
 *   BENCH_REPEATS  optional: also time the path this many times and print ns per step
 *
 * Output: "max_abs_diff <value>", "state_corruption ok <bytes>" (every one-byte corruption
 * of the serialised state refused), "state_roundtrip ok", "reset ok" and, with benchmarking,
 * "ns_per_step <value>" lines on stdout. Exit status 0 when every check passes.
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAX_COLUMNS 64
#define LINE_CAPACITY 4096

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_fmu_state;
    fmi2SetFMUstateTYPE *set_fmu_state;
    fmi2FreeFMUstateTYPE *free_fmu_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} Api;

typedef struct {
    size_t rows;
    size_t columns;
    double *values; /* rows x columns, row-major */
} Table;

static int errors_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    if (status >= fmi2Error) {
        errors_logged++;
    }
    fprintf(stderr, "[%s] %s (status %d): ", instance, category, (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *load(void *library, const char *name)
{
    void *symbol = dlsym(library, name);
    if (symbol == NULL) {
        fprintf(stderr, "driver: symbol %s missing: %s\n", name, dlerror());
        exit(2);
    }
    return symbol;
}

static void load_api(void *library, Api *api)
{
    /* dlsym returns void*; converting through memcpy keeps -Wpedantic quiet */
#define LOAD(field, name)                                                                  \
    do {                                                                                   \
        void *symbol = load(library, name);                                                \
        memcpy(&api->field, &symbol, sizeof symbol);                                       \
    } while (0)
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(setup_experiment, "fmi2SetupExperiment");
    LOAD(enter_initialization_mode, "fmi2EnterInitializationMode");
    LOAD(exit_initialization_mode, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(reset, "fmi2Reset");
    LOAD(set_real, "fmi2SetReal");
    LOAD(get_real, "fmi2GetReal");
    LOAD(do_step, "fmi2DoStep");
    LOAD(get_fmu_state, "fmi2GetFMUstate");
    LOAD(set_fmu_state, "fmi2SetFMUstate");
    LOAD(free_fmu_state, "fmi2FreeFMUstate");
    LOAD(serialized_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
#undef LOAD
}

/* Read a CSV with one header line and numeric rows. */
static int read_table(const char *path, Table *table)
{
    FILE *file = fopen(path, "r");
    char line[LINE_CAPACITY];
    size_t capacity = 1024;
    if (file == NULL) {
        fprintf(stderr, "driver: cannot open %s\n", path);
        return 0;
    }
    table->rows = 0;
    table->columns = 0;
    table->values = NULL;
    if (fgets(line, sizeof line, file) == NULL) { /* header */
        fclose(file);
        return 0;
    }
    while (fgets(line, sizeof line, file) != NULL) {
        double row[MAX_COLUMNS];
        size_t n = 0;
        char *cursor = line;
        while (n < MAX_COLUMNS) {
            char *end;
            double value = strtod(cursor, &end);
            if (end == cursor) {
                break;
            }
            row[n++] = value;
            cursor = end;
            if (*cursor == ',') {
                cursor++;
            }
        }
        if (n == 0) {
            continue;
        }
        if (table->columns == 0) {
            table->columns = n;
            table->values = malloc(capacity * n * sizeof(double));
        } else if (n != table->columns) {
            fprintf(stderr, "driver: %s row %lu has %lu columns; expected %lu\n", path,
                    (unsigned long)table->rows + 2, (unsigned long)n,
                    (unsigned long)table->columns);
            free(table->values);
            fclose(file);
            return 0;
        }
        if (table->rows == capacity) {
            double *grown;
            capacity *= 2;
            grown = realloc(table->values, capacity * n * sizeof(double));
            if (grown == NULL) {
                free(table->values);
                fclose(file);
                return 0;
            }
            table->values = grown;
        }
        memcpy(table->values + table->rows * n, row, n * sizeof(double));
        table->rows++;
    }
    fclose(file);
    return table->rows > 0;
}

static size_t parse_refs(const char *text, fmi2ValueReference refs[MAX_COLUMNS])
{
    size_t n = 0;
    const char *cursor = text;
    while (*cursor != '\0' && n < MAX_COLUMNS) {
        char *end;
        unsigned long value = strtoul(cursor, &end, 10);
        if (end == cursor) {
            break;
        }
        refs[n++] = (fmi2ValueReference)value;
        cursor = (*end == ',') ? end + 1 : end;
    }
    return n;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define CHECK(call)                                                                        \
    do {                                                                                   \
        fmi2Status status_ = (call);                                                       \
        if (status_ > fmi2Warning) {                                                       \
            fprintf(stderr, "driver: %s returned status %d (line %d)\n", #call,            \
                    (int)status_, __LINE__);                                               \
            exit(1);                                                                       \
        }                                                                                  \
    } while (0)

/* Set inputs of row k. */
static void set_inputs(const Api *api, fmi2Component c, const Table *in, size_t k,
                       const fmi2ValueReference *in_refs, size_t n_in)
{
    CHECK(api->set_real(c, in_refs, n_in, in->values + k * in->columns + 1));
}

/* Run rows first..last-1 -> outputs[k] for k in first+1..last-1 (outputs[first] read
 * before). */
static void run_rows(const Api *api, fmi2Component c, const Table *in, size_t first,
                     size_t last, const fmi2ValueReference *in_refs, size_t n_in,
                     const fmi2ValueReference *out_refs, size_t n_out, double *outputs)
{
    size_t k;
    for (k = first + 1; k < last; k++) {
        double t0 = in->values[(k - 1) * in->columns];
        double t1 = in->values[k * in->columns];
        CHECK(api->do_step(c, t0, t1 - t0, fmi2True));
        set_inputs(api, c, in, k, in_refs, n_in);
        CHECK(api->get_real(c, out_refs, n_out, outputs + k * n_out));
    }
}

static fmi2Component start(const Api *api, const char *name, const char *guid,
                           const fmi2CallbackFunctions *callbacks, const Table *in,
                           const fmi2ValueReference *in_refs, size_t n_in,
                           const fmi2ValueReference *out_refs, size_t n_out, double *outputs)
{
    fmi2Component c = api->instantiate(name, fmi2CoSimulation, guid, "", callbacks, fmi2False,
                                       fmi2False);
    if (c == NULL) {
        fprintf(stderr, "driver: fmi2Instantiate failed\n");
        exit(1);
    }
    CHECK(api->setup_experiment(c, fmi2False, 0.0, in->values[0], fmi2False, 0.0));
    CHECK(api->enter_initialization_mode(c));
    set_inputs(api, c, in, 0, in_refs, n_in);
    CHECK(api->exit_initialization_mode(c));
    CHECK(api->get_real(c, out_refs, n_out, outputs));
    return c;
}

int main(int argc, char **argv)
{
    Api api;
    Table in, ref;
    fmi2ValueReference in_refs[MAX_COLUMNS], out_refs[MAX_COLUMNS];
    size_t n_in, n_out, k, j, half;
    double tolerance, worst = 0.0;
    double *outputs, *outputs2;
    void *library;
    fmi2Component c, c2;
    fmi2FMUstate state = NULL, restored = NULL;
    fmi2Byte *buffer;
    size_t size = 0;
    int repeats = 0, ok = 1;
    fmi2CallbackFunctions callbacks;

    if (argc < 8) {
        fprintf(stderr, "usage: %s LIBRARY GUID INPUTS.csv REFERENCE.csv IN_VRS OUT_VRS "
                "TOLERANCE [BENCH_REPEATS]\n", argv[0]);
        return 2;
    }
    callbacks.logger = logger;
    callbacks.allocateMemory = calloc;
    callbacks.freeMemory = free;
    callbacks.stepFinished = NULL;
    callbacks.componentEnvironment = NULL;
    tolerance = strtod(argv[7], NULL);
    if (argc > 8) {
        repeats = atoi(argv[8]);
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "driver: dlopen(%s) failed: %s\n", argv[1], dlerror());
        return 2;
    }
    load_api(library, &api);
    if (!read_table(argv[3], &in) || !read_table(argv[4], &ref)) {
        return 2;
    }
    n_in = parse_refs(argv[5], in_refs);
    n_out = parse_refs(argv[6], out_refs);
    if (n_in + 1 != in.columns || n_out + 1 != ref.columns || in.rows != ref.rows) {
        fprintf(stderr, "driver: %lu inputs / %lu outputs do not fit the CSV files (%lu and "
                "%lu columns, %lu and %lu rows)\n", (unsigned long)n_in,
                (unsigned long)n_out, (unsigned long)in.columns, (unsigned long)ref.columns,
                (unsigned long)in.rows, (unsigned long)ref.rows);
        return 2;
    }
    outputs = calloc(in.rows * n_out, sizeof(double));
    outputs2 = calloc(in.rows * n_out, sizeof(double));

    /* 1. the whole path, serialising the FMU state half-way */
    half = in.rows / 2;
    c = start(&api, "driver", argv[2], &callbacks, &in, in_refs, n_in, out_refs, n_out,
              outputs);
    run_rows(&api, c, &in, 0, half + 1, in_refs, n_in, out_refs, n_out, outputs);
    CHECK(api.get_fmu_state(c, &state));
    CHECK(api.serialized_size(c, state, &size));
    buffer = malloc(size);
    CHECK(api.serialize(c, state, buffer, size));
    CHECK(api.free_fmu_state(c, &state));
    run_rows(&api, c, &in, half, in.rows, in_refs, n_in, out_refs, n_out, outputs);
    for (k = 0; k < in.rows; k++) {
        for (j = 0; j < n_out; j++) {
            double diff = fabs(outputs[k * n_out + j] - ref.values[k * ref.columns + 1 + j]);
            if (!(diff <= worst)) {
                worst = diff; /* also catches NaN */
            }
        }
    }
    printf("max_abs_diff %.3e\n", worst);
    if (!(worst <= tolerance)) {
        ok = 0;
    }

    /* 2. a second instance restored from the serialised state repeats the second half */
    c2 = start(&api, "driver-2", argv[2], &callbacks, &in, in_refs, n_in, out_refs, n_out,
               outputs2);
    /* 2a. every one-byte corruption of the serialised state is refused (fmi2Error), both
     * into a new FMU state (none is handed out) and into an existing one (left byte for
     * byte as it was), and the instance stays usable for the good state below */
    {
        fmi2FMUstate existing = NULL;
        fmi2Byte *copy = malloc(size), *snapshot = malloc(size);
        size_t i, refused = 0;
        int expected_errors = errors_logged;
        CHECK(api.get_fmu_state(c2, &existing));
        memcpy(snapshot, existing, size); /* an FMU state of this FMU has the same bytes */
        for (i = 0; i < size; i++) {
            fmi2FMUstate fresh = NULL;
            memcpy(copy, buffer, size);
            copy[i] ^= 0xFF;
            if (api.deserialize(c2, copy, size, &fresh) == fmi2Error && fresh == NULL &&
                api.deserialize(c2, copy, size, &existing) == fmi2Error) {
                refused++;
            } else if (fresh != NULL) {
                api.free_fmu_state(c2, &fresh);
            }
        }
        expected_errors = errors_logged - expected_errors;
        if (refused != size || expected_errors != (int)(2 * size) ||
            memcmp(existing, snapshot, size) != 0) {
            fprintf(stderr, "driver: %lu of %lu corrupted states refused (%d errors logged); "
                    "existing state %s\n", (unsigned long)refused, (unsigned long)size,
                    expected_errors, memcmp(existing, snapshot, size) ? "changed" : "intact");
            ok = 0;
        } else {
            printf("state_corruption ok %lu\n", (unsigned long)size);
        }
        errors_logged -= expected_errors; /* these refusals were the point */
        CHECK(api.free_fmu_state(c2, &existing));
        free(copy);
        free(snapshot);
    }
    CHECK(api.deserialize(c2, buffer, size, &restored));
    CHECK(api.set_fmu_state(c2, restored));
    CHECK(api.free_fmu_state(c2, &restored));
    free(buffer);
    run_rows(&api, c2, &in, half, in.rows, in_refs, n_in, out_refs, n_out, outputs2);
    if (memcmp(outputs + (half + 1) * n_out, outputs2 + (half + 1) * n_out,
               (in.rows - half - 1) * n_out * sizeof(double)) != 0) {
        fprintf(stderr, "driver: the restored instance did not repeat the run\n");
        ok = 0;
    } else {
        printf("state_roundtrip ok\n");
    }

    /* 3. fmi2Reset repeats the start (same inputs, bit for bit) */
    CHECK(api.reset(c));
    CHECK(api.setup_experiment(c, fmi2False, 0.0, in.values[0], fmi2False, 0.0));
    CHECK(api.enter_initialization_mode(c));
    set_inputs(&api, c, &in, 0, in_refs, n_in);
    CHECK(api.exit_initialization_mode(c));
    CHECK(api.get_real(c, out_refs, n_out, outputs2));
    run_rows(&api, c, &in, 0, half + 1, in_refs, n_in, out_refs, n_out, outputs2);
    if (memcmp(outputs, outputs2, (half + 1) * n_out * sizeof(double)) != 0) {
        fprintf(stderr, "driver: fmi2Reset did not repeat the run\n");
        ok = 0;
    } else {
        printf("reset ok\n");
    }

    /* 4. optional timing: set inputs, step, get outputs, per communication step */
    if (repeats > 0) {
        int r;
        double t_start = now_s(), elapsed;
        for (r = 0; r < repeats; r++) {
            CHECK(api.reset(c));
            CHECK(api.setup_experiment(c, fmi2False, 0.0, in.values[0], fmi2False, 0.0));
            CHECK(api.enter_initialization_mode(c));
            set_inputs(&api, c, &in, 0, in_refs, n_in);
            CHECK(api.exit_initialization_mode(c));
            run_rows(&api, c, &in, 0, in.rows, in_refs, n_in, out_refs, n_out, outputs2);
        }
        elapsed = now_s() - t_start;
        printf("ns_per_step %.1f\n", 1e9 * elapsed / ((double)repeats * (double)(in.rows - 1)));
    }

    CHECK(api.terminate(c));
    CHECK(api.terminate(c2));
    api.free_instance(c);
    api.free_instance(c2);
    free(outputs);
    free(outputs2);
    free(in.values);
    free(ref.values);
    dlclose(library);
    if (errors_logged > 0) {
        fprintf(stderr, "driver: the FMU logged %d error(s)\n", errors_logged);
        ok = 0;
    }
    return ok ? 0 : 1;
}
