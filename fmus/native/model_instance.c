/* An FMU instance over a native model (see model_instance.h and model.h). */
#include "model_instance.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

ModelInstance *model_of(Instance *inst) { return (ModelInstance *)(void *)inst; }

static const char *const CAUSALITY_PHRASES[] = {"a parameter", "an input", "an output"};

/* The model's messages go to this instance's host logger. */
static void model_log(void *env, int status, const char *text)
{
    emit(env, status >= FMU_OK && status <= FMU_FATAL ? status : FMU_ERROR, NULL, text);
}

/* ---------------------------------------------------------------- the instance */

/* Start values, no derivatives, the model's data zeroed: an instance as instantiated. */
static void model_clear(ModelInstance *m)
{
    for (size_t i = 0; i < MODEL.n_variables; i++) m->values[i] = MODEL.variables[i].start;
    memset(m->derivatives, 0, MODEL.n_variables * m->input_order * sizeof(double) + sizeof(double));
    if (MODEL.instance_size) memset(m->model, 0, MODEL.instance_size);
    m->derivatives_set = 0;
    m->outputs_stale = 1;
    m->ready = 0;
}

int model_start(Instance *inst, const char *token)
{
    ModelInstance *m = model_of(inst);
    if (!token || strcmp(token, MODEL.instantiation_token) != 0) {
        say(inst, FMU_ERROR, "%s: %s %s does not match this FMU's %s", FMU_RULES.instantiate,
            FMU_RULES.token_name,
            token ? token : "(null)", MODEL.instantiation_token);
        return 0;
    }
    for (size_t i = 0; i < MODEL.n_variables; i++)
        if ((size_t)MODEL.variables[i].derivative_order > m->input_order)
            m->input_order = (size_t)MODEL.variables[i].derivative_order;
    size_t n = MODEL.n_variables + 1; /* + 1: no zero-size allocation */
    m->model = calloc(1, MODEL.instance_size + 1);
    m->values = calloc(n, sizeof(double));
    m->before = calloc(n, sizeof(double));
    m->derivatives = calloc(n * m->input_order + 1, sizeof(double));
    if (!m->model || !m->values || !m->before || !m->derivatives) {
        say(inst, FMU_ERROR, "%s: out of memory", FMU_RULES.instantiate);
        return 0;
    }
    m->context.env = inst;
    m->context.log = model_log;
    m->context.time = &core_of(inst)->time;
    model_clear(m);
    return 1;
}

void model_free(void *handle)
{
    Instance *inst = instance_of(handle);
    if (!inst) return;
    ModelInstance *m = model_of(inst);
    free(m->model);
    free(m->values);
    free(m->before);
    free(m->derivatives);
    free_core(inst);
}

int model_reset(void *handle, const char *function, unsigned call)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    model_clear(model_of(inst));
    core_of(inst)->state = FMU_INSTANTIATED;
    core_of(inst)->time = 0.0;
    return FMU_OK;
}

int model_transition(void *handle, const char *function, unsigned call, unsigned next)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    core_of(inst)->state = next;
    return FMU_OK;
}

/* MODEL.initialize on the parameters now in values[]; an error leaves the instance as it was
 * (instantiated or in initialisation mode: the host may set other parameters). */
static int initialize(Instance *inst, const char *function)
{
    ModelInstance *m = model_of(inst);
    int status = MODEL.initialize(m->model, m->values, &m->context);
    if (status >= MODEL_ERROR) {
        say(inst, FMU_ERROR, "%s: the model refused its parameters (reason above); nothing changed", function);
        m->ready = 0;
        return FMU_ERROR;
    }
    m->ready = 1;
    m->outputs_stale = 0;
    return status;
}

int model_exit_initialization(void *handle, const char *function, unsigned call)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    int status = model_of(inst)->ready ? FMU_OK : initialize(inst, function);
    if (status < FMU_ERROR) core_of(inst)->state = FMU_STEP;
    return status;
}

/* ------------------------------------------------------------ getting and setting */

int model_refresh(Instance *inst, const char *function)
{
    ModelInstance *m = model_of(inst);
    if (!m->ready) {
        if (core_of(inst)->state != FMU_INITIALIZATION) return FMU_OK; /* the start values */
        return initialize(inst, function);
    }
    if (!m->outputs_stale) return FMU_OK;
    int status = MODEL.outputs(m->model, m->values, &m->context);
    if (status >= MODEL_ERROR) {
        say(inst, FMU_ERROR, "%s: the model could not compute its outputs (reason above)", function);
        return FMU_ERROR;
    }
    m->outputs_stale = 0;
    return status;
}

int model_bad_set(Instance *inst, const char *function, size_t index, unsigned vr, double value,
                  const char *exit_call)
{
    const ModelVariable *v = &MODEL.variables[index];
    if (v->causality != VAR_PARAMETER && v->causality != VAR_INPUT)
        return not_settable(inst, function, v->name, vr, CAUSALITY_PHRASES[VAR_OUTPUT]);
    unsigned state = core_of(inst)->state;
    if (v->causality == VAR_PARAMETER && !(state & (FMU_INSTANTIATED | FMU_INITIALIZATION)))
        return fixed_parameter(inst, function, v->name, vr, exit_call);
    /* A variable without a range (-HUGE_VAL, HUGE_VAL: the generated models') takes any value,
     * NaN too: the model checks its values itself, at initialisation and at the step, in its
     * own words, as the Python slaves do.  A bounded range refuses what lies outside it. */
    if (v->min == -HUGE_VAL && v->max == HUGE_VAL) return 0;
    if (isfinite(value) && value >= v->min && value <= v->max) return 0;
    say(inst, FMU_ERROR, "%s: %g for %s (value reference %u) is outside its range [%g, %g] or not "
        "finite; nothing changed", function, value, v->name, vr, v->min, v->max);
    return 1;
}

int model_wrong_type(Instance *inst, const char *function, size_t index, unsigned vr, int boolean)
{
    const ModelVariable *v = &MODEL.variables[index];
    if (!v->boolean == !boolean) return 0;
    say(inst, FMU_ERROR, "%s: variable %s (value reference %u) is a %s, not a %s; nothing changed",
        function, v->name, vr, v->boolean ? "Boolean" : "Real", boolean ? "Boolean" : "Real");
    return 1;
}

void model_set(Instance *inst, size_t index, double value)
{
    ModelInstance *m = model_of(inst);
    m->values[index] = value;
    m->outputs_stale = 1;
    /* A new parameter needs a new initialisation; so does a new input in initialisation mode
     * (the initial state may depend on the inputs too: a levelling on the loads). */
    if (MODEL.variables[index].causality == VAR_PARAMETER || core_of(inst)->state == FMU_INITIALIZATION)
        m->ready = 0;
}

/* --------------------------------------------------------------------- stepping */

int model_step(Instance *inst, double t, double h)
{
    ModelInstance *m = model_of(inst);
    size_t bytes = MODEL.n_variables * sizeof(double);
    memcpy(m->before, m->values, bytes);
    int status = MODEL.step(m->model, m->values, m->derivatives_set ? m->derivatives : NULL, t, h,
                            &m->context);
    if (status == MODEL_DISCARD) {
        memcpy(m->values, m->before, bytes); /* the model kept its state: so do the outputs */
        return FMU_DISCARD;
    }
    if (status != MODEL_OK && status != MODEL_WARNING) {
        core_of(inst)->state = FMU_BROKEN;
        return FMU_ERROR;
    }
    if (m->derivatives_set) memset(m->derivatives, 0, MODEL.n_variables * m->input_order * sizeof(double));
    m->derivatives_set = 0; /* for one step only, as the Python slaves take them */
    m->outputs_stale = 0;
    core_of(inst)->time = t + h;
    return status;
}

double model_step_length(Instance *inst, double h)
{
    if (!MODEL.next_event) return h;
    ModelInstance *m = model_of(inst);
    double s = MODEL.next_event(m->model, m->values, h);
    return s > 0.0 && s < h ? s : h;
}

/* ------------------------------------------------------------------ derivatives */

int model_input_derivative_allowed(void)
{
    for (size_t i = 0; i < MODEL.n_variables; i++)
        if (MODEL.variables[i].derivative_order > 0) return 1;
    return 0;
}

static int bad_causality(Instance *inst, const char *function, size_t index, unsigned vr, int causality)
{
    const ModelVariable *v = &MODEL.variables[index];
    if (v->causality == causality) return 0;
    say(inst, FMU_ERROR, "%s: variable %s (value reference %u) is not a Real %s; nothing changed",
        function, v->name, vr, causality == VAR_INPUT ? "input" : "output");
    return 1;
}

int model_set_input_derivative(Instance *inst, const char *function, size_t index, unsigned vr,
                               int order, double value)
{
    const ModelVariable *v = &MODEL.variables[index];
    if (bad_causality(inst, function, index, vr, VAR_INPUT) || bad_order(inst, function, v->name, order, 0))
        return FMU_ERROR;
    if (!isfinite(value)) {
        say(inst, FMU_ERROR, "%s: derivative %d of %s is not finite; nothing changed", function, order, v->name);
        return FMU_ERROR;
    }
    if (order > v->derivative_order) {
        say(inst, FMU_WARNING, "%s: the model uses derivatives of %s up to order %d; order %d ignored",
            function, v->name, v->derivative_order, order);
        return FMU_WARNING;
    }
    ModelInstance *m = model_of(inst);
    m->derivatives[index * m->input_order + (size_t)order - 1] = value;
    m->derivatives_set = 1;
    return FMU_OK;
}

int model_output_derivative(Instance *inst, const char *function, size_t index, unsigned vr,
                            int order, double *value)
{
    if (bad_causality(inst, function, index, vr, VAR_OUTPUT) ||
        bad_order(inst, function, MODEL.variables[index].name, order, MODEL.max_output_derivative_order))
        return FMU_ERROR;
    int status = model_refresh(inst, function);
    if (status >= FMU_ERROR) return status;
    ModelInstance *m = model_of(inst);
    int own = MODEL.output_derivative(m->model, m->values, m->derivatives_set ? m->derivatives : NULL,
                                      index, order, value);
    return own > status ? own : status;
}
