/*
 * python_host.c - a plain C host of a pythonfmu FMU (tests/fmu/test_conformance.py, issue 14).
 *
 * Loads the FMU's library with dlopen, instantiates it, runs a few steps, frees it and
 * returns from main, so every C exit handler runs (pythonfmu 0.7's exit-time destructor used
 * to abort such a host: docs/pythonfmu_defects.md, item 7). Run with libpython preloaded
 * (LD_PRELOAD) and PYTHONPATH naming a site-packages with numpy.
 *
 * Usage: python_host LIBRARY GUID RESOURCE_URI; exit status 0 when every call returned OK.
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "host_logger.h"


#define LOAD(type, name) type *name##_ = NULL; { void *a = dlsym(lib, #name); \
    if (a == NULL) { fprintf(stderr, "missing %s\n", #name); return 2; } \
    memcpy(&name##_, &a, sizeof a); }

int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    void *lib;
    int k, failed = 0;
    if (argc != 4) {
        fprintf(stderr, "usage: python_host LIBRARY GUID RESOURCE_URI\n");
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate)
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
        LOAD(fmi2DoStepTYPE, fmi2DoStep)
        LOAD(fmi2TerminateTYPE, fmi2Terminate)
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance)
        c = fmi2Instantiate_("host", fmi2CoSimulation, argv[2], argv[3], &callbacks,
                             fmi2False, fmi2False);
        if (c == NULL) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 3;
        }
        failed |= fmi2SetupExperiment_(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK;
        failed |= fmi2EnterInitializationMode_(c) != fmi2OK;
        failed |= fmi2ExitInitializationMode_(c) != fmi2OK;
        for (k = 0; k < 10; k++) {
            failed |= fmi2DoStep_(c, 0.01 * k, 0.01, fmi2True) > fmi2Warning;
        }
        failed |= fmi2Terminate_(c) != fmi2OK;
        fmi2FreeInstance_(c);
    }
    printf("host done %s\n", failed ? "with failures" : "ok");
    fflush(stdout); /* what follows is the exit */
    return failed ? 4 : 0; /* a normal return: the C exit handlers run */
}
