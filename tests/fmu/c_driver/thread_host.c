/*
 * thread_host.c - two threads of one C host instantiate the same pythonfmu FMU at the same
 * moment (tests/fmu/test_conformance.py): the guard layer's first-instance load of
 * pythonfmu's library must happen once, whichever thread gets there first.
 *
 * The host defines dlopen itself (linked with -rdynamic, so the guard layer's call binds to
 * it): it counts the loads of pythonfmu's library (pythonfmu_<id>.so) and holds each one for
 * LOAD_DELAY_US before the real dlopen, so that two threads released by one barrier are both
 * inside an unguarded load, every run. Each round then starts two threads that wait at a
 * barrier, instantiate, run a few steps, terminate and free their own instance.
 *
 * Run with libpython preloaded (LD_PRELOAD) and PYTHONPATH naming a site-packages with numpy.
 * Usage: thread_host LIBRARY GUID RESOURCE_URI ROUNDS
 * Prints "loads N" (the loads of pythonfmu's library) and "threads done ok"; exit status 0
 * when every call of every thread returned OK and the library was loaded once.
 */
#define _GNU_SOURCE /* RTLD_NEXT */

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "host_logger.h"

#define THREADS 2
#define STEPS 5
#define LOAD_DELAY_US 100000L

static int loads;
static pthread_mutex_t loads_lock = PTHREAD_MUTEX_INITIALIZER;

void *dlopen(const char *file, int mode)
{
    void *(*real)(const char *, int);
    void *address = dlsym(RTLD_NEXT, "dlopen");
    memcpy(&real, &address, sizeof address);
    if (file != NULL && strstr(file, "/pythonfmu_") != NULL) {
        struct timespec delay = {0, LOAD_DELAY_US * 1000L};
        pthread_mutex_lock(&loads_lock);
        loads++;
        pthread_mutex_unlock(&loads_lock);
        nanosleep(&delay, NULL);
    }
    return real(file, mode);
}


typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Api;

typedef struct {
    const Api *api;
    const char *guid, *resources;
    pthread_barrier_t *barrier;
    int index;
    int failed;
} Worker;

static void *work(void *arg)
{
    Worker *w = (Worker *)arg;
    const Api *api = w->api;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char name[32];
    fmi2Component c;
    int k;
    snprintf(name, sizeof name, "thread%d", w->index);
    pthread_barrier_wait(w->barrier);
    c = api->instantiate(name, fmi2CoSimulation, w->guid, w->resources, &callbacks, fmi2False,
                         fmi2False);
    if (c == NULL) {
        w->failed = 1;
        return NULL;
    }
    w->failed |= api->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK;
    w->failed |= api->enter(c) != fmi2OK;
    w->failed |= api->exit_init(c) != fmi2OK;
    for (k = 0; k < STEPS; k++) {
        w->failed |= api->step(c, 0.01 * k, 0.01, fmi2True) > fmi2Warning;
    }
    w->failed |= api->terminate(c) != fmi2OK;
    api->free_instance(c);
    return NULL;
}

static int load(void *lib, const char *name, void *field, size_t size)
{
    void *address = dlsym(lib, name);
    if (address == NULL) {
        fprintf(stderr, "missing %s\n", name);
        return 0;
    }
    memcpy(field, &address, size);
    return 1;
}

int main(int argc, char **argv)
{
    Api api;
    void *lib;
    int round, rounds, i, failed = 0;
    if (argc != 5 || (rounds = atoi(argv[4])) < 1) {
        fprintf(stderr, "usage: thread_host LIBRARY GUID RESOURCE_URI ROUNDS\n");
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    if (!load(lib, "fmi2Instantiate", &api.instantiate, sizeof api.instantiate) ||
        !load(lib, "fmi2SetupExperiment", &api.setup, sizeof api.setup) ||
        !load(lib, "fmi2EnterInitializationMode", &api.enter, sizeof api.enter) ||
        !load(lib, "fmi2ExitInitializationMode", &api.exit_init, sizeof api.exit_init) ||
        !load(lib, "fmi2DoStep", &api.step, sizeof api.step) ||
        !load(lib, "fmi2Terminate", &api.terminate, sizeof api.terminate) ||
        !load(lib, "fmi2FreeInstance", &api.free_instance, sizeof api.free_instance)) {
        return 2;
    }
    for (round = 0; round < rounds; round++) {
        pthread_t threads[THREADS];
        Worker workers[THREADS];
        pthread_barrier_t barrier;
        pthread_barrier_init(&barrier, NULL, THREADS);
        for (i = 0; i < THREADS; i++) {
            Worker w = {&api, argv[2], argv[3], &barrier, i, 0};
            workers[i] = w;
            if (pthread_create(&threads[i], NULL, work, &workers[i]) != 0) {
                fprintf(stderr, "pthread_create failed\n");
                return 2;
            }
        }
        for (i = 0; i < THREADS; i++) {
            pthread_join(threads[i], NULL);
            failed |= workers[i].failed;
        }
        pthread_barrier_destroy(&barrier);
    }
    printf("loads %d\n", loads);
    printf("threads done %s\n", failed ? "with failures" : "ok");
    fflush(stdout);
    return (failed || loads != 1) ? 4 : 0;
}
