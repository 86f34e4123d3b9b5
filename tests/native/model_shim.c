/* A test's window onto a native model (model.h) through ctypes: the calls a host's FMI layer
 * makes, with the model's last message kept for the test to read. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

static char last[1024];
static void keep(void *env, int status, const char *text)
{
    (void)env; (void)status;
    snprintf(last, sizeof last, "%s", text);
}
static const ModelContext CTX = {NULL, keep, NULL};

EXPORT const char *shim_last(void) { return last; }
EXPORT void *shim_new(void) { return calloc(1, MODEL.instance_size); }
EXPORT void shim_free(void *m) { free(m); }
EXPORT int shim_n_variables(void) { return (int)MODEL.n_variables; }
EXPORT int shim_state_size(void) { return (int)MODEL.state_size; }
EXPORT double shim_start(int k) { return MODEL.variables[k].start; }
EXPORT int shim_initialize(void *m, double *values) { return MODEL.initialize(m, values, &CTX); }
EXPORT int shim_outputs(void *m, double *values) { return MODEL.outputs(m, values, &CTX); }
EXPORT int shim_step(void *m, double *values, const double *d, double t, double h)
{
    return MODEL.step(m, values, d, t, h, &CTX);
}
EXPORT int shim_output_derivative(void *m, const double *values, const double *d, int vr,
                                  int order, double *value)
{
    return MODEL.output_derivative(m, values, d, (size_t)vr, order, value);
}
EXPORT void shim_get_state(void *m, double *state) { MODEL.get_state(m, state); }
EXPORT int shim_set_state(void *m, const double *state) { return MODEL.set_state(m, state, &CTX); }
EXPORT double shim_next_event(void *m, const double *values, double h)
{
    return MODEL.next_event(m, values, h);
}
