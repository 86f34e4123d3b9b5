/* FMI 2.0 Co-Simulation functions of a native FMU: the model of model.h (MODEL) behind the FMI
 * 2.0 calls, with no Python anywhere.  The state checks and messages are those of the Python
 * binary (fmi_core.c, state_machine.c, fmi2_shared.c); the instance over the model is
 * model_instance.c, its FMU states model_state.c.
 *
 * Call errors (a call not allowed in the current state, an unknown value reference, a value of
 * the wrong type, setting an output, a value outside its variable's range, a non-finite or
 * non-positive step) return fmi2Error with one logged line naming the call and the variable,
 * and change nothing.  A step the model cannot take returns fmi2Discard and leaves the
 * instance where it was; a model error puts it in the error state. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_shared.h"
#include "fmi_core.h"
#include "model_instance.h"
#include "state_machine.h"

_Static_assert(fmi2OK == FMU_OK && fmi2Warning == FMU_WARNING && fmi2Discard == FMU_DISCARD &&
               fmi2Error == FMU_ERROR && fmi2Fatal == FMU_FATAL, "FMI 2.0 status codes");
_Static_assert(MODEL_OK == FMU_OK && MODEL_DISCARD == FMU_DISCARD && MODEL_ERROR == FMU_ERROR,
               "model status codes");

struct Instance {
    ModelInstance m; /* first: the part model_instance.c and fmi_core.c work on */
    fmi2CallbackFunctions callbacks;
};

static void log_message(Instance *inst, int status, const char *category, const char *text)
{
    fmi2_log(&inst->callbacks, inst->m.core.name, status, category, text);
}

const FmuRules FMU_RULES = {
    .instance_magic = 0x504E4D32u, /* "PNM2" */
    .state_magic = 0x504E5332u,    /* "PNS2" */
    .instantiate = "fmi2Instantiate",
    .state_type = "FMUstate",
    .token_name = "GUID",
    .allowed = FMI2_ALLOWED,
    .state_names = FMI2_STATE_NAMES,
    .log = log_message,
};

/* ---------------------------------------------------------------- common functions */

/* fmuResourceLocation is not read: a native model carries everything in its binary. */
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resource_uri,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging_on)
{
    (void)resource_uri;
    Instance *inst = (Instance *)new_core(sizeof *inst, name, visible != fmi2False, logging_on != fmi2False);
    if (!inst) return NULL;
    if (functions) inst->callbacks = *functions;
    if (type != fmi2CoSimulation)
        say(inst, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only");
    else if (model_start(inst, guid))
        return inst;
    model_free(inst);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) { model_free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tolerance_defined; (void)tolerance;
    Instance *inst = checked(c, "fmi2SetupExperiment", CALL_SETUP_EXPERIMENT);
    if (!inst) return fmi2Error;
    if (bad_experiment(inst, "fmi2SetupExperiment", start, stop_defined, stop)) return fmi2Error;
    inst->m.core.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return model_transition(c, "fmi2EnterInitializationMode", CALL_ENTER_INITIALIZATION,
                            STATE_INITIALIZATION_MODE);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return model_exit_initialization(c, "fmi2ExitInitializationMode", CALL_EXIT_INITIALIZATION);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return model_transition(c, "fmi2Terminate", CALL_TERMINATE, STATE_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c) { return model_reset(c, "fmi2Reset", CALL_RESET); }

/* ------------------------------------------------------------ getting and setting */

/* Call error in the value references of a Real get or set: NULL arrays, an unknown reference;
 * 0 when all are fine (in FMI 2.0 the value reference is the index into values[]). */
static int bad_references(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t n,
                          const void *values)
{
    if (n > 0 && (!vr || !values)) {
        say(inst, fmi2Error, "%s: NULL value reference or value array for %zu variables", function, n);
        return 1;
    }
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= MODEL.n_variables) return no_variable(inst, function, vr[i]);
    return 0;
}

/* Call error (logged; 1) when a variable is not of the call's type. */
static int wrong_type(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t n,
                      int boolean)
{
    for (size_t i = 0; i < n; i++)
        if (model_wrong_type(inst, function, vr[i], vr[i], boolean)) return 1;
    return 0;
}

/* The values of vr[0..n) as doubles (a Boolean's 0 or 1), or the call error. */
static int get_values(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t n,
                      void *values, int boolean)
{
    Instance *inst = checked(c, function, CALL_GET);
    if (!inst || bad_references(inst, function, vr, n, values) || wrong_type(inst, function, vr, n, boolean))
        return fmi2Error;
    int status = model_refresh(inst, function);
    for (size_t i = 0; i < n && status < fmi2Error; i++) {
        double value = inst->m.values[vr[i]];
        if (boolean) ((fmi2Boolean *)values)[i] = value != 0.0 ? fmi2True : fmi2False;
        else ((fmi2Real *)values)[i] = value;
    }
    return status;
}

static int set_values(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t n,
                      const void *values, int boolean)
{
    Instance *inst = checked(c, function, CALL_SET);
    if (!inst || bad_references(inst, function, vr, n, values) || wrong_type(inst, function, vr, n, boolean))
        return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        double value = boolean ? (((const fmi2Boolean *)values)[i] ? 1.0 : 0.0) : ((const fmi2Real *)values)[i];
        if (model_bad_set(inst, function, vr[i], vr[i], value, "fmi2ExitInitializationMode")) return fmi2Error;
    }
    for (size_t i = 0; i < n; i++)
        model_set(inst, vr[i], boolean ? (((const fmi2Boolean *)values)[i] ? 1.0 : 0.0)
                                       : ((const fmi2Real *)values)[i]);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real values[])
{ return (fmi2Status)get_values(c, "fmi2GetReal", vr, n, values, 0); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real values[])
{ return (fmi2Status)set_values(c, "fmi2SetReal", vr, n, values, 0); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ return (fmi2Status)get_values(c, "fmi2GetBoolean", vr, n, v, 1); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ return (fmi2Status)set_values(c, "fmi2SetBoolean", vr, n, v, 1); }

/* A get or set of a type the model has no variable of: every reference is a call error. */
static fmi2Status not_real(fmi2Component c, const char *function, unsigned call, const char *type,
                           const fmi2ValueReference vr[], size_t n, const void *values)
{
    Instance *inst = checked(c, function, call);
    if (!inst || bad_references(inst, function, vr, n, values)) return fmi2Error;
    if (n == 0) return fmi2OK;
    say(inst, fmi2Error, "%s: variable %s (value reference %u) is a %s, not a %s; nothing changed",
        function, MODEL.variables[vr[0]].name, vr[0], MODEL.variables[vr[0]].boolean ? "Boolean" : "Real",
        type);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ return not_real(c, "fmi2GetInteger", CALL_GET, "Integer", vr, n, v); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ return not_real(c, "fmi2GetString", CALL_GET, "String", vr, n, v); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ return not_real(c, "fmi2SetInteger", CALL_SET, "Integer", vr, n, v); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ return not_real(c, "fmi2SetString", CALL_SET, "String", vr, n, (const void *)v); }

/* --------------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void)no_set_prior;
    Instance *inst = checked(c, "fmi2DoStep", CALL_DO_STEP);
    if (!inst || bad_step(inst, "fmi2DoStep", t, h)) return fmi2Error;
    return (fmi2Status)model_step(inst, t, h);
}

/* Call error in the arrays of a derivative call (NULL with n > 0, an unknown reference). */
static int bad_derivative_arrays(Instance *inst, const char *function, const fmi2ValueReference vr[],
                                 size_t n, const fmi2Integer order[], const void *values)
{
    if (n > 0 && (!vr || !order || !values)) {
        say(inst, fmi2Error, "%s: NULL value reference, order or value array for %zu variables", function, n);
        return 1;
    }
    return bad_references(inst, function, vr, n, values);
}

/* Derivatives of inputs at the current communication point, for the next fmi2DoStep only.  An
 * order the model does not use is ignored with a logged warning (fmi2Warning). */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    const char *function = "fmi2SetRealInputDerivatives";
    Instance *inst = checked(c, function, CALL_SET_INPUT_DERIVATIVES);
    if (!inst) return fmi2Error;
    if (!model_input_derivative_allowed()) return refuse(c, function, "canInterpolateInputs is false");
    if (bad_derivative_arrays(inst, function, vr, n, order, value)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < n; i++) {
        int own = model_set_input_derivative(inst, function, vr[i], vr[i], (int)order[i], value[i]);
        if (own == fmi2Error) return fmi2Error;
        if (own > (int)status) status = (fmi2Status)own;
    }
    return status;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    const char *function = "fmi2GetRealOutputDerivatives";
    Instance *inst = checked(c, function, CALL_GET_OUTPUT_DERIVATIVES);
    if (!inst) return fmi2Error;
    if (MODEL.max_output_derivative_order <= 0) return refuse(c, function, "maxOutputDerivativeOrder is 0");
    if (bad_derivative_arrays(inst, function, vr, n, order, value)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < n; i++) {
        int own = model_output_derivative(inst, function, vr[i], vr[i], (int)order[i], &value[i]);
        if (own >= fmi2Error) return (fmi2Status)own;
        if (own > (int)status) status = (fmi2Status)own;
    }
    return status;
}
