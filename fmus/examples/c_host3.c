/* Minimal non-Python FMI 3.0 co-simulation host: runs TruckMultibody_fmi3 with a_y set, prints
 * the roll and the drive-axle compression array x (ml, mr, rl, rr: one fmi3GetFloat64 call).
 *
 * Nothing needs to be set in the environment: the FMU finds a Python interpreter itself (see
 * docs/hosts.md).  Build and run (Linux):
 *
 *   python -m ziglang cc -I fmus/native/fmi3 -o c_host3 c_host3.c -ldl
 *   ./c_host3 <fmu>/binaries/x86_64-linux/TruckMultibody.so <fmu>/resources/ <token> \
 *             <a_y vr> <roll vr> <x vr> <a_y>
 *
 * Before initialising, it calls fmi3DoStep once on purpose: the FMU must refuse it with
 * fmi3Error and a logged reason, and go on working. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status s, fmi3String category, fmi3String message)
{
    (void)env;
    printf("[%d %s] %s\n", s, category, message);
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { printf("missing %s\n", #f); return 1; }

int main(int argc, char **argv)
{
    if (argc < 8) { puts("usage: c_host3 <binary> <resources/> <token> <a_y vr> <roll vr> <x vr> <a_y>"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { printf("dlopen: %s\n", dlerror()); return 1; }
    fmi3ValueReference vr_ay = (fmi3ValueReference)atoi(argv[4]), vr_roll = (fmi3ValueReference)atoi(argv[5]),
                       vr_x = (fmi3ValueReference)atoi(argv[6]);
    fmi3Float64 a_y = atof(argv[7]), roll = 0.0, x[4] = {0};
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3EnterInitializationMode) LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3SetFloat64) LOAD(fmi3GetFloat64) LOAD(fmi3DoStep) LOAD(fmi3Terminate) LOAD(fmi3FreeInstance)
    fmi3Instance c = fmi3InstantiateCoSimulation("truck", argv[3], argv[2], fmi3False, fmi3False, fmi3False,
                                                 fmi3False, NULL, 0, NULL, logger, NULL);
    if (!c) { puts("instantiate failed"); return 1; }
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    if (fmi3DoStep(c, 0.0, 1e-3, fmi3True, &event, &terminate, &early, &last) != fmi3Error) {
        puts("fmi3DoStep before initialisation was not refused");
        return 1;
    }
    int failed = fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK
              || fmi3SetFloat64(c, &vr_ay, 1, &a_y, 1) != fmi3OK || fmi3ExitInitializationMode(c) != fmi3OK;
    for (int k = 0; k < 1000 && !failed; k++) {
        if (fmi3DoStep(c, k * 1e-3, 1e-3, fmi3True, &event, &terminate, &early, &last) != fmi3OK) {
            puts("doStep failed");
            failed = 1;
        }
    }
    if (!failed) failed = fmi3GetFloat64(c, &vr_roll, 1, &roll, 1) != fmi3OK
                       || fmi3GetFloat64(c, &vr_x, 1, x, 4) != fmi3OK;
    if (!failed) failed = fmi3Terminate(c) != fmi3OK;
    fmi3FreeInstance(c);
    if (failed) { puts("truck failed"); return 1; }
    printf("truck roll(1 s) = %.17g rad, x = %.17g %.17g %.17g %.17g m\n", roll, x[0], x[1], x[2], x[3]);
    fflush(stdout);
    return 0;
}
