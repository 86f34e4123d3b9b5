/* Minimal non-Python FMI 2.0 co-simulation host: runs TruckMultibody with a_y set, prints roll.
 *
 * Nothing needs to be set in the environment: the FMU finds a Python interpreter itself (see
 * docs/hosts.md).  Build and run (Linux):
 *
 *   python -m ziglang cc -I <fmpy>/c-code -o c_host c_host.c -ldl -lpthread
 *   ./c_host <fmu>/binaries/linux64/TruckMultibody.so file://<fmu>/resources <guid> \
 *            <a_y vr> <roll vr> <a_y> [main|thread|two]
 *
 * The last argument runs the simulation on the main thread (default), on a second thread, or
 * as two instances on two threads at the same time. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                   fmi2String cat, fmi2String msg, ...)
{
    (void)env; (void)cat;
    printf("[%s %d] %s\n", name, s, msg);
}

static void *lib;
static const char *resources, *guid;
static fmi2ValueReference vr_ay, vr_roll;
static fmi2Real a_y;

typedef struct { const char *name; fmi2Real roll; int failed; } Run;

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { printf("missing %s\n", #f); run->failed = 1; return NULL; }
static void *simulate(void *arg)
{
    Run *run = arg;
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate(run->name, fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2False);
    if (!c) { puts("instantiate failed"); run->failed = 1; return NULL; }
    run->failed = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK
               || fmi2EnterInitializationMode(c) != fmi2OK || fmi2SetReal(c, &vr_ay, 1, &a_y) != fmi2OK
               || fmi2ExitInitializationMode(c) != fmi2OK;
    for (int k = 0; k < 1000 && !run->failed; k++) {
        if (fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True) != fmi2OK) { puts("doStep failed"); run->failed = 1; }
    }
    if (!run->failed) run->failed = fmi2GetReal(c, &vr_roll, 1, &run->roll) != fmi2OK;
    if (!run->failed) run->failed = fmi2Terminate(c) != fmi2OK;
    fmi2FreeInstance(c);
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc < 7) { puts("usage: c_host <binary> <resources URI> <guid> <a_y vr> <roll vr> <a_y> [main|thread|two]"); return 2; }
    lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { printf("dlopen: %s\n", dlerror()); return 1; }
    resources = argv[2];
    guid = argv[3];
    vr_ay = (fmi2ValueReference)atoi(argv[4]);
    vr_roll = (fmi2ValueReference)atoi(argv[5]);
    a_y = atof(argv[6]);
    const char *mode = argc > 7 ? argv[7] : "main";
    Run runs[2] = {{"truck", 0.0, 0}, {"truck2", 0.0, 0}};
    int n = strcmp(mode, "two") == 0 ? 2 : 1;
    if (strcmp(mode, "main") == 0) {
        simulate(&runs[0]);
    } else {
        pthread_t threads[2];
        for (int i = 0; i < n; i++) pthread_create(&threads[i], NULL, simulate, &runs[i]);
        for (int i = 0; i < n; i++) pthread_join(threads[i], NULL);
    }
    for (int i = 0; i < n; i++) {
        if (runs[i].failed) { printf("%s failed\n", runs[i].name); return 1; }
        printf("%s roll(1 s) = %.17g rad\n", runs[i].name, runs[i].roll);
    }
    fflush(stdout);
    return 0;
}
