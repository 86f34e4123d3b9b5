/* Minimal non-Python FMI 2.0 co-simulation host: runs TruckMultibody with a_y set, prints roll. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                   fmi2String cat, fmi2String msg, ...) { printf("[%d] %s\n", s, msg); }

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { puts(#f); return 1; }
int main(int argc, char **argv) {
    /* argv: <binary .so> <resources URI> <guid> <a_y vr> <roll vr> <a_y> */
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { printf("dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("truck", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2False);
    if (!c) { puts("instantiate failed"); return 1; }
    fmi2ValueReference vr_ay = atoi(argv[4]), vr_roll = atoi(argv[5]);
    fmi2Real a_y = atof(argv[6]), roll = 0.0;
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
    fmi2SetReal(c, &vr_ay, 1, &a_y);
    fmi2ExitInitializationMode(c);
    for (int k = 0; k < 1000; k++) {
        if (fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True) != fmi2OK) { puts("doStep failed"); return 1; }
    }
    fmi2GetReal(c, &vr_roll, 1, &roll);
    printf("roll(1 s) = %.17g rad\n", roll);
    fflush(stdout); fmi2Terminate(c); puts("terminated"); fflush(stdout);
    fmi2FreeInstance(c); puts("freed"); fflush(stdout);
    return 0;
}
