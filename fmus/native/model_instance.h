/* An FMU instance over a native model (model.h), as both FMI versions' native binaries use it
 * (fmi2_model.c, fmi3_model.c): its memory, the variables' checks, initialisation, the step and
 * its discard, input and output derivatives, and the FMU states.  No Python; nothing global
 * is written: each instance holds all it uses.
 *
 * The version's `struct Instance` starts with a ModelInstance (which starts with the FmuCore
 * of fmi_core.h); the functions take the host's handle or that Instance.  `function` names the
 * FMI call in messages, `call` is the version's call code for the state check. */
#ifndef PNEUMAROLL_MODEL_INSTANCE_H
#define PNEUMAROLL_MODEL_INSTANCE_H

#include <stddef.h>

#include "fmi_core.h"
#include "model.h"

typedef struct {
    FmuCore core;          /* first: the part fmi_core.c works on */
    void *model;           /* MODEL.instance_size bytes of the model's own data */
    double *values;        /* one per variable, by FMI 2.0 value reference */
    double *before;        /* values[] at the start of a step, put back when it is discarded */
    double *derivatives;   /* input derivatives for the next step (model.h's layout) */
    size_t input_order;    /* the largest derivative_order of the variables */
    int derivatives_set;   /* the host set some since the last step */
    int outputs_stale;     /* an input changed since the outputs were computed */
    int ready;             /* MODEL.initialize ran on the parameters now in values[] */
    ModelContext context;  /* the model's logger: this instance's */
} ModelInstance;

ModelInstance *model_of(Instance *inst);

/* Allocate the model's memory, check the instantiation token, set the start values; 1, or 0
 * with the reason logged (the caller frees the instance). */
int model_start(Instance *inst, const char *token);
void model_free(void *handle);
int model_reset(void *handle, const char *function, unsigned call);

/* A state change with no work of the model's (enter initialisation, terminate). */
int model_transition(void *handle, const char *function, unsigned call, unsigned next);
int model_exit_initialization(void *handle, const char *function, unsigned call);

/* The outputs for the current state and inputs (initialising first in initialisation mode,
 * where the host may read outputs before the model has started). */
int model_refresh(Instance *inst, const char *function);
/* (The values are then read from ModelInstance.values, by index.) */
/* Call error in setting variable `index` (host value reference `vr`) to `value`: 1, logged. */
int model_bad_set(Instance *inst, const char *function, size_t index, unsigned vr, double value,
                  const char *exit_call);
/* Set a checked value (model_bad_set said nothing of it: a call sets all its values or none). */
void model_set(Instance *inst, size_t index, double value);
/* Call error (logged; 1) when variable `index` is not of the call's type (Boolean or Real). */
int model_wrong_type(Instance *inst, const char *function, size_t index, unsigned vr, int boolean);

/* One step of h from t: FMU_OK or FMU_WARNING (time moves on), FMU_DISCARD (nothing changed),
 * FMU_ERROR (the instance in the error state). */
int model_step(Instance *inst, double t, double h);
/* FMI 3.0 early return: how far a step of h may go before the model's next event. */
double model_step_length(Instance *inst, double h);

int model_input_derivative_allowed(void);
/* Store derivative `order` of input `index` (host reference vr); FMU_WARNING when the model
 * does not use that order (ignored, said so), FMU_ERROR for a call error. */
int model_set_input_derivative(Instance *inst, const char *function, size_t index, unsigned vr,
                               int order, double value);
/* Derivative `order` of output `index` into *value; FMU_ERROR (logged) for a call error. */
int model_output_derivative(Instance *inst, const char *function, size_t index, unsigned vr,
                            int order, double *value);

/* Its FMU states (model_state.c) are the get_fmu_state ... of fmi_core.h. */

#endif
