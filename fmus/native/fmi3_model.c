/* FMI 3.0 Co-Simulation functions of a native FMU: the model of model.h (MODEL) behind the FMI
 * 3.0 calls, with no Python anywhere.  The FMI 3.0 variables are the model's ModelArray table:
 * scalars, and arrays whose elements are entries of the model's values[]; `time` is
 * MODEL.time_reference.  The state checks and messages are those of the Python binary
 * (fmi_core.c, state_machine3.c, fmi3_shared.c); the instance over the model is
 * model_instance.c, its FMU states model_state.c.
 *
 * Call errors return fmi3Error with one logged line and change nothing; a step the model cannot
 * take returns fmi3Discard and leaves the instance where it was.  With early return allowed, a
 * step ends at the model's next event (MODEL.next_event).  A model with intermediate_pieces
 * offers intermediate update as the Python binary does (fmi3_cs.c): the step is cut into its
 * pieces, and at the end of each but the last the inputs move on (MODEL.advance_inputs) and the
 * host's callback may read the outputs, set the inputs and end the step there. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmi3_shared.h"
#include "fmi_core.h"
#include "model_instance.h"
#include "state_machine3.h"

_Static_assert(fmi3OK == FMU_OK && fmi3Warning == FMU_WARNING && fmi3Discard == FMU_DISCARD &&
               fmi3Error == FMU_ERROR && fmi3Fatal == FMU_FATAL, "FMI 3.0 status codes");

struct Instance {
    ModelInstance m; /* first: the part model_instance.c and fmi_core.c work on */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger;
    int early_return_allowed;
    fmi3IntermediateUpdateCallback update; /* NULL: no intermediate update (host or model) */
    int host_set;      /* the host set a variable in Intermediate Update Mode in this step */
    int free_pending;  /* fmi3FreeInstance came from the intermediate-update callback */
};

/* FMI 3 loggers take the text as it is, not a format. */
static void log_message(Instance *inst, int status, const char *category, const char *text)
{
    if (inst->logger) inst->logger(inst->environment, (fmi3Status)status, category, text);
}

const FmuRules FMU_RULES = {
    .instance_magic = 0x504E4D33u, /* "PNM3" */
    .state_magic = 0x504E5334u,    /* "PNS4" */
    .instantiate = "fmi3InstantiateCoSimulation",
    .state_type = "FMUState",
    .token_name = "instantiationToken",
    .allowed = FMI3_ALLOWED,
    .state_names = FMI3_STATE_NAMES,
    .log = log_message,
};

/* ---------------------------------------------------------------- the variables */

/* One FMI 3.0 variable as the layer sees it: its elements in values[] (time: none, is_time). */
typedef struct { const char *name; size_t n; const size_t *elements; int is_time; size_t scalar; } Variable;

static int by_reference(const void *key, const void *row)
{
    unsigned vr = *(const unsigned *)key, other = ((const ModelArray *)row)->value_reference;
    return vr < other ? -1 : vr > other;
}

/* The variable of value reference vr (the table is sorted by value reference); 0 when there is
 * none (a call error logged). */
static int variable(Instance *inst, const char *function, fmi3ValueReference vr, Variable *out)
{
    memset(out, 0, sizeof *out);
    if (vr == MODEL.time_reference) { out->name = "time"; out->is_time = 1; out->n = 1; return 1; }
    if (MODEL.n_arrays == 0 && vr < MODEL.n_variables) { /* the FMI 2.0 scalars as they are */
        out->scalar = vr;
        *out = (Variable){MODEL.variables[vr].name, 1, &out->scalar, 0, vr};
        return 1;
    }
    const ModelArray *row = MODEL.n_arrays ? bsearch(&vr, MODEL.arrays, MODEL.n_arrays, sizeof *row, by_reference) : NULL;
    if (!row) { no_variable(inst, function, vr); return 0; }
    *out = (Variable){row->name, row->n_elements, row->elements, 0, 0};
    return 1;
}

/* The values variables vr[0..n) hold, checked against nValues; -1 for a call error (logged). */
static long count_values(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t n,
                         const void *values, size_t n_values)
{
    if ((n > 0 && !vr) || (n_values > 0 && !values)) {
        say(inst, fmi3Error, "%s: NULL value reference or value array", function);
        return -1;
    }
    size_t total = 0;
    Variable v;
    for (size_t i = 0; i < n; i++) {
        if (!variable(inst, function, vr[i], &v)) return -1;
        total += v.n;
    }
    if (total == n_values) return (long)total;
    say(inst, fmi3Error, "%s: the %zu variables hold %zu values, not nValues = %zu; nothing changed",
        function, n, total, n_values);
    return -1;
}

/* Call error (logged; 1) when a variable (any element) is not of the call's type; time is a
 * Float64. */
static int wrong_type(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t n,
                      int boolean)
{
    Variable v;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        if (v.is_time && boolean) {
            say(inst, fmi3Error, "%s: variable time (value reference %u) is a Float64, not a Boolean; "
                "nothing changed", function, vr[i]);
            return 1;
        }
        for (size_t j = 0; !v.is_time && j < v.n; j++)
            if (model_wrong_type(inst, function, v.elements[j], vr[i], boolean)) return 1;
    }
    return 0;
}

/* ------------------------------------------------------------ common functions */

/* resourcePath is not read: a native model carries everything in its binary. */
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resource_path,
                                         fmi3Boolean visible, fmi3Boolean logging_on,
                                         fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediate_update)
{
    (void)resource_path; (void)required;
    Instance *inst = (Instance *)new_core(sizeof *inst, name, visible, logging_on);
    if (!inst) return NULL;
    inst->environment = environment;
    inst->logger = logger;
    inst->early_return_allowed = early_return_allowed;
    inst->update = MODEL.intermediate_pieces ? intermediate_update : NULL;
    if (!refused_instantiation(inst, event_mode_used, n_required) && model_start(inst, token))
        return inst;
    model_free(inst);
    return NULL;
}

/* Freed from inside the intermediate-update callback, the instance would be written to when
 * the callback returns into fmi3DoStep: the free is deferred until fmi3DoStep returns (the step
 * ends at that point, with fmi3Error), and said so (the Python binary's words). */
void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *inst = instance_of(instance);
    if (inst && inst->m.core.state == S_INTERMEDIATE) {
        say(inst, FMU_ERROR, "fmi3FreeInstance: called from the intermediate-update callback; "
            "the instance is freed when fmi3DoStep returns (the step ends here, with fmi3Error)");
        inst->free_pending = 1;
        return;
    }
    model_free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined,
                                       fmi3Float64 tolerance, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop)
{
    (void)tolerance_defined; (void)tolerance;
    Instance *inst = checked(instance, "fmi3EnterInitializationMode", C_ENTER_INIT);
    if (!inst || bad_experiment(inst, "fmi3EnterInitializationMode", start, stop_defined, stop)) return fmi3Error;
    inst->m.core.time = start;
    inst->m.core.state = S_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return model_exit_initialization(instance, "fmi3ExitInitializationMode", C_EXIT_INIT);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    return model_transition(instance, "fmi3Terminate", C_TERMINATE, S_TERMINATED);
}

fmi3Status fmi3Reset(fmi3Instance instance) { return model_reset(instance, "fmi3Reset", C_RESET); }

/* ------------------------------------------------------------ getting and setting */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t n_values)
{
    const char *function = "fmi3GetFloat64";
    Instance *inst = checked(instance, function, C_GET);
    if (!inst || count_values(inst, function, vr, n, values, n_values) < 0
        || wrong_type(inst, function, vr, n, 0)) return fmi3Error;
    int status = model_refresh(inst, function);
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n && status < fmi3Error; i++) {
        variable(inst, function, vr[i], &v);
        if (v.is_time) values[k++] = inst->m.core.time;
        for (size_t j = 0; !v.is_time && j < v.n; j++) values[k++] = inst->m.values[v.elements[j]];
    }
    return (fmi3Status)status;
}

/* Call error in setting the variables: time, an output, a fixed parameter after initialisation,
 * a value outside its range; 0 when all are fine. */
static int bad_set(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t n,
                   const fmi3Float64 values[])
{
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        if (v.is_time) {
            say(inst, fmi3Error, "%s: variable time (value reference %u) is the independent variable; "
                "it cannot be set; nothing changed", function, vr[i]);
            return 1;
        }
        for (size_t j = 0; j < v.n; j++, k++)
            if (model_bad_set(inst, function, v.elements[j], vr[i], values[k], "fmi3ExitInitializationMode"))
                return 1;
    }
    return 0;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t n_values)
{
    const char *function = "fmi3SetFloat64";
    Instance *inst = checked(instance, function, C_SET);
    if (!inst || count_values(inst, function, vr, n, values, n_values) < 0
        || wrong_type(inst, function, vr, n, 0)) return fmi3Error;
    if (bad_set(inst, function, vr, n, values)) return fmi3Error;
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        for (size_t j = 0; j < v.n; j++) model_set(inst, v.elements[j], values[k++]);
    }
    if (inst->m.core.state == S_INTERMEDIATE) inst->host_set = 1;
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean values[], size_t n_values)
{
    const char *function = "fmi3GetBoolean";
    Instance *inst = checked(instance, function, C_GET);
    if (!inst || count_values(inst, function, vr, n, values, n_values) < 0
        || wrong_type(inst, function, vr, n, 1)) return fmi3Error;
    int status = model_refresh(inst, function);
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n && status < fmi3Error; i++) {
        variable(inst, function, vr[i], &v);
        for (size_t j = 0; j < v.n; j++) values[k++] = inst->m.values[v.elements[j]] != 0.0;
    }
    return (fmi3Status)status;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean values[], size_t n_values)
{
    const char *function = "fmi3SetBoolean";
    Instance *inst = checked(instance, function, C_SET);
    if (!inst || count_values(inst, function, vr, n, values, n_values) < 0
        || wrong_type(inst, function, vr, n, 1)) return fmi3Error;
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        for (size_t j = 0; j < v.n; j++, k++)
            if (model_bad_set(inst, function, v.elements[j], vr[i], values[k] ? 1.0 : 0.0,
                              "fmi3ExitInitializationMode"))
                return fmi3Error;
    }
    k = 0;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        for (size_t j = 0; j < v.n; j++) model_set(inst, v.elements[j], values[k++] ? 1.0 : 0.0);
    }
    return fmi3OK;
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv)
{ (void)v; (void)nv; return no_such_type(c, "fmi3GetString", 0, n, vr); }
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv)
{ (void)v; (void)nv; return no_such_type(c, "fmi3SetString", 1, n, vr); }

/* Derivatives of outputs at the current point: each variable's order for all its elements. */
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t n_values)
{
    const char *function = "fmi3GetOutputDerivatives";
    Instance *inst = checked(instance, function, C_OUTPUT_DERIVATIVES);
    if (!inst) return fmi3Error;
    if (MODEL.max_output_derivative_order <= 0) return refuse(instance, function, "maxOutputDerivativeOrder is 0");
    if (n > 0 && !orders) { say(inst, fmi3Error, "%s: NULL order array", function); return fmi3Error; }
    if (count_values(inst, function, vr, n, values, n_values) < 0) return fmi3Error;
    int status = fmi3OK;
    size_t k = 0;
    Variable v;
    for (size_t i = 0; i < n; i++) {
        variable(inst, function, vr[i], &v);
        if (v.is_time) return (fmi3Status)refuse(instance, function, "time is not an output");
        for (size_t j = 0; j < v.n; j++) {
            int own = model_output_derivative(inst, function, v.elements[j], vr[i], orders[i], &values[k++]);
            if (own >= fmi3Error) return (fmi3Status)own;
            if (own > status) status = own;
        }
    }
    return (fmi3Status)status;
}

/* --------------------------------------------------------------------- stepping */

/* Hand the host the intermediate point t; 1 when the step ends here (the host asked for it,
 * early return allowed, or freed the instance). */
static int intermediate_point(Instance *inst, double t)
{
    fmi3Boolean requested = fmi3False;
    fmi3Float64 when = t;
    inst->m.core.state = S_INTERMEDIATE;
    inst->update(inst->environment, t, fmi3True, fmi3True, fmi3False,
                 inst->early_return_allowed ? fmi3True : fmi3False, &requested, &when);
    inst->m.core.state = S_STEP;
    return inst->free_pending || (inst->early_return_allowed && requested);
}

/* The step [t, t + h] in the model's pieces, as the Python binary's run_step: after each piece
 * but the last the inputs move on by their rates and the host may read and set; at the end the
 * inputs the host set before the step are put back unless it set others.  *early: the step
 * ended at an intermediate point. */
static int step_in_pieces(Instance *inst, double t, double h, int *early)
{
    ModelInstance *m = &inst->m;
    int n = MODEL.intermediate_pieces(m->model, h), status = FMU_OK;
    double *held = NULL;
    if (n < 1) n = 1;
    for (int i = 0; i < n; i++) {
        double piece = h / n, t_i = t + piece * i, h_i = i + 1 < n ? piece : h - piece * i;
        int piece_status = model_step(inst, t_i, h_i);
        if (piece_status > status) status = piece_status;
        if (piece_status >= FMU_DISCARD || i + 1 == n) break;
        if (!held) {
            held = malloc(MODEL.n_variables * sizeof(double));
            if (!held) { say(inst, FMU_ERROR, "fmi3DoStep: out of memory"); return FMU_ERROR; }
            memcpy(held, m->values, MODEL.n_variables * sizeof(double));
            inst->host_set = 0;
        }
        MODEL.advance_inputs(m->values, h_i);
        m->outputs_stale = 1;
        if (intermediate_point(inst, t_i + h_i)) { *early = 1; break; }
    }
    if (held && !inst->host_set) {
        for (size_t k = 0; k < MODEL.n_variables; k++)
            if (MODEL.variables[k].causality == VAR_INPUT) m->values[k] = held[k];
        m->outputs_stale = 1;
    }
    free(held);
    return status;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time)
{
    (void)no_set_prior;
    Instance *inst = checked(instance, "fmi3DoStep", C_DO_STEP);
    if (!inst || bad_step(inst, "fmi3DoStep", t, h)) return fmi3Error;
    if (event_handling_needed) *event_handling_needed = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (early_return) *early_return = fmi3False;
    double length = inst->early_return_allowed ? model_step_length(inst, h) : h;
    int early = length < h;
    int status = inst->update ? step_in_pieces(inst, t, length, &early) : model_step(inst, t, length);
    if (status < fmi3Discard && early_return) *early_return = early ? fmi3True : fmi3False;
    if (last_successful_time) *last_successful_time = inst->m.core.time;
    if (inst->free_pending) {
        model_free(instance);
        return fmi3Error;
    }
    return (fmi3Status)status;
}
