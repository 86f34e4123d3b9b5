/* FMI 3.0 Co-Simulation functions of the pneumaroll FMUs: each call checks the FMI 3 state
 * machine in C, then takes the GIL and calls the pythonfmu slave object through the adapter of
 * fmi3_bridge.py, which maps the FMI 3 variables (Float64 arrays for the per-corner signals) to
 * the slave's scalar value references and checks value references, types, sizes and
 * causalities.
 *
 * Call errors (a call not allowed in the current state, an unknown value reference, a wrong
 * type or number of values, setting an output, a non-finite or non-positive step) return
 * fmi3Error with one logged line naming the call and the variable, and change nothing.  An
 * exception raised by the slave's Python code returns fmi3Error with its traceback logged and
 * puts the instance in the error state (fmi3SetFMUState, fmi3Reset and fmi3FreeInstance still
 * work).  fmi3Fatal is reserved for an instance whose Python side is gone.  What the FMI 2.0
 * binary does the same way (logging, the calls into Python, instantiation, reset, FMU states)
 * is in fmi_common.c and fmi_core.c; the state table in state_machine3.c. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmi_common.h"
#include "python_api.h"
#include "fmi3_shared.h"
#include "state_machine3.h"

_Static_assert(fmi3OK == FMU_OK && fmi3Warning == FMU_WARNING && fmi3Discard == FMU_DISCARD &&
               fmi3Error == FMU_ERROR && fmi3Fatal == FMU_FATAL, "FMI 3.0 status codes");

struct Instance {
    FmuCommon fmu; /* first: the part fmi_common.c and fmi_core.c work on */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger;
    fmi3IntermediateUpdateCallback update; /* NULL: the host offers no intermediate update */
    int early_return_allowed;
    int free_pending; /* fmi3FreeInstance came from the intermediate-update callback */
    PyObject *adapter; /* fmi3_bridge.py's Adapter of the slave */
};

/* ------------------------------------------------------------------------ logging */

/* Hand one message to the host (FMI 3 loggers take the text as it is, not a format). */
static void log_message(Instance *inst, int status, const char *category, const char *text)
{
    if (inst->logger) inst->logger(inst->environment, (fmi3Status)status, category, text);
}

/* ------------------------------------------------------------------ the adapter */

/* An adapter answer ("reason", value): a call error when the reason is not empty (logged, the
 * value reference named, nothing changed); then NULL.  Else the value (a new reference). */
static PyObject *answer(Instance *inst, const char *function, PyObject *result)
{
    if (!result) { python_failed(inst, function, 1); return NULL; }
    PyObject *reason = py.PyTuple_GetItem(result, 0);
    if (reason && py.PyObject_IsTrue(reason) > 0) {
        const char *text = py.PyUnicode_AsUTF8AndSize(reason, NULL);
        say(inst, fmi3Error, "%s: %s; nothing changed", function, text ? text : "call error");
        py.PyErr_Clear();
        py.Py_DecRef(result);
        return NULL;
    }
    PyObject *value = py.PyTuple_GetItem(result, 1);
    if (value) py.Py_IncRef(value);
    py.Py_DecRef(result);
    py.PyErr_Clear();
    return value;
}

/* ---------------------------------------------------------------- instance helpers */

static void unbind(Instance *inst)
{
    release(&inst->adapter);
    unbind_slave(inst);
}

/* A new slave object for the instance, its adapter, its step method and its log queue. */
static int bind(Instance *inst)
{
    PyObject *slave = create_slave(inst);
    if (!slave) return -1;
    PyObject *adapter = bridge_call("Adapter", pack(1, ref(slave)));
    if (!adapter) { py.Py_DecRef(slave); return -1; }
    int taken = take_slave(inst, slave); /* releases the old adapter */
    inst->adapter = adapter;
    return taken;
}

const FmuRules FMU_RULES = {
    .instance_magic = 0x504E5233u, /* "PNR3" */
    .state_magic = 0x504E5333u,    /* "PNS3" */
    .instantiate = "fmi3InstantiateCoSimulation",
    .state_type = "FMUState",
    .token_name = "instantiationToken",
    .allowed = FMI3_ALLOWED,
    .state_names = FMI3_STATE_NAMES,
    .log = log_message,
};

const FmuVersion FMU_VERSION = {
    .bridge_file = "pneumaroll_fmi3_bridge.py",
    .bridge_module = "pneumaroll_fmi3_bridge",
    .token = "instantiationToken",
    .bind = bind,
    .unbind = unbind,
    .free_own = NULL,
};

/* resourcePath without trailing separators (NULL when not given). */
static char *resource_folder(const char *path)
{
    if (!path || !path[0]) return NULL;
    if (strncmp(path, "file:", 5) == 0) return NULL; /* FMI 3 passes a path, not a URI */
    char *folder = strdup(path);
    size_t n = folder ? strlen(folder) : 0;
    while (n > 1 && (folder[n - 1] == '/' || folder[n - 1] == '\\')) folder[--n] = 0;
    return folder;
}

/* ---------------------------------------------------------------- common functions */

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resource_path,
                                         fmi3Boolean visible, fmi3Boolean logging_on,
                                         fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediate_update)
{
    (void)required;
    Instance *inst = new_core(sizeof *inst, name, visible, logging_on);
    if (!inst) return NULL;
    inst->environment = environment;
    inst->logger = logger;
    inst->update = intermediate_update;
    inst->early_return_allowed = early_return_allowed;
    inst->fmu.resources = resource_folder(resource_path);
    if (refused_instantiation(inst, event_mode_used, n_required)) {
        /* said so */
    } else if (!inst->fmu.resources) {
        say(inst, fmi3Error, "fmi3InstantiateCoSimulation: resourcePath %s is not a local folder",
            resource_path ? resource_path : "(null)");
    } else if (start_instance(inst, token)) {
        return inst;
    }
    free_instance(inst);
    return NULL;
}

/* Freed from inside the intermediate-update callback, the instance would be written to when
 * the callback returns into fmi3DoStep: the free is deferred until fmi3DoStep returns (the step
 * ends at that point, with fmi3Error), and said so. */
void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *inst = instance_of(instance);
    if (inst && inst->fmu.core.state == S_INTERMEDIATE) {
        say(inst, FMU_ERROR, "fmi3FreeInstance: called from the intermediate-update callback; "
            "the instance is freed when fmi3DoStep returns (the step ends here, with fmi3Error)");
        inst->free_pending = 1;
        return;
    }
    free_instance(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined,
                                       fmi3Float64 tolerance, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop)
{
    (void)tolerance_defined; (void)tolerance;
    Instance *inst = checked(instance, "fmi3EnterInitializationMode", C_ENTER_INIT);
    if (!inst) return fmi3Error;
    if (bad_experiment(inst, "fmi3EnterInitializationMode", start, stop_defined, stop)) return fmi3Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi3Status status = run(inst, "fmi3EnterInitializationMode", "setup_experiment",
                            pack(1, py.PyFloat_FromDouble(start)));
    if (status == fmi3OK) status = run(inst, "fmi3EnterInitializationMode", "enter_initialization_mode", NULL);
    py.PyGILState_Release(gil);
    if (status == fmi3OK) { inst->fmu.core.time = start; inst->fmu.core.state = S_INITIALIZATION; }
    return status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return transition(instance, "fmi3ExitInitializationMode", C_EXIT_INIT, "exit_initialization_mode", S_STEP);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    return transition(instance, "fmi3Terminate", C_TERMINATE, "terminate", S_TERMINATED);
}

fmi3Status fmi3Reset(fmi3Instance instance) { return reset_instance(instance, "fmi3Reset", C_RESET); }

/* ------------------------------------------------------------ getting and setting */

static PyObject *references(const fmi3ValueReference vr[], size_t n)
{
    PyObject *list = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; list && i < n; i++) py.PyList_SetItem(list, (Py_ssize_t)i, py.PyLong_FromLong((long)vr[i]));
    return list;
}

enum { KIND_FLOAT64, KIND_BOOLEAN, KIND_STRING };
static const char *KIND_NAMES[] = {"Float64", "Boolean", "String"};

static fmi3Status get_values(fmi3Instance instance, const char *function, int kind,
                             const fmi3ValueReference vr[], size_t n, void *values, size_t n_values)
{
    Instance *inst = checked(instance, function, C_GET);
    if (!inst) return fmi3Error;
    if ((n > 0 && !vr) || (n_values > 0 && !values)) {
        say(inst, fmi3Error, "%s: NULL value reference or value array", function);
        return fmi3Error;
    }
    if (n == 0) return fmi3OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *list = answer(inst, function, method_call(inst->adapter, "get", pack(3,
        py.PyUnicode_FromString(KIND_NAMES[kind]), references(vr, n), py.PyLong_FromLong((long)n_values))));
    fmi3Status status = list ? fmi3OK : fmi3Error;
    if (list && kind == KIND_STRING) free_strings(inst);
    if (list && kind == KIND_STRING) inst->fmu.strings = calloc(n_values ? n_values : 1, sizeof(char *));
    for (size_t i = 0; list && i < n_values; i++) {
        PyObject *item = py.PyList_GetItem(list, (Py_ssize_t)i);
        if (kind == KIND_FLOAT64) ((fmi3Float64 *)values)[i] = py.PyFloat_AsDouble(item);
        else if (kind == KIND_BOOLEAN) ((fmi3Boolean *)values)[i] = py.PyObject_IsTrue(item) > 0;
        else if (inst->fmu.strings) {
            const char *text = py.PyUnicode_AsUTF8AndSize(item, NULL);
            inst->fmu.strings[inst->fmu.n_strings++] = strdup(text ? text : "");
            ((fmi3String *)values)[i] = inst->fmu.strings[inst->fmu.n_strings - 1];
        }
    }
    if (list && py.PyErr_Occurred()) status = python_failed(inst, function, 0);
    if (list) { py.Py_DecRef(list); drain_log(inst); }
    py.PyGILState_Release(gil);
    return status;
}

static fmi3Status set_values(fmi3Instance instance, const char *function, int kind,
                             const fmi3ValueReference vr[], size_t n, const void *values, size_t n_values)
{
    Instance *inst = checked(instance, function, C_SET);
    if (!inst) return fmi3Error;
    if ((n > 0 && !vr) || (n_values > 0 && !values)) {
        say(inst, fmi3Error, "%s: NULL value reference or value array", function);
        return fmi3Error;
    }
    for (size_t i = 0; kind == KIND_STRING && i < n_values; i++) {
        if (!((const fmi3String *)values)[i]) {
            say(inst, fmi3Error, "%s: NULL string at position %zu; nothing changed", function, i);
            return fmi3Error;
        }
    }
    if (n == 0) return fmi3OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *list = py.PyList_New((Py_ssize_t)n_values);
    for (size_t i = 0; list && i < n_values; i++) {
        PyObject *item = kind == KIND_FLOAT64 ? py.PyFloat_FromDouble(((const fmi3Float64 *)values)[i])
                       : kind == KIND_BOOLEAN ? py.PyBool_FromLong(((const fmi3Boolean *)values)[i])
                       : py.PyUnicode_FromString(((const fmi3String *)values)[i]);
        py.PyList_SetItem(list, (Py_ssize_t)i, item);
    }
    PyObject *done = answer(inst, function, method_call(inst->adapter, "set", pack(4,
        py.PyUnicode_FromString(KIND_NAMES[kind]), references(vr, n), list, py.PyLong_FromLong((long)inst->fmu.core.state))));
    fmi3Status status = done ? fmi3OK : fmi3Error;
    if (done) { py.Py_DecRef(done); drain_log(inst); }
    py.PyGILState_Release(gil);
    return status;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{ return get_values(c, "fmi3GetFloat64", KIND_FLOAT64, vr, n, v, nv); }
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv)
{ return set_values(c, "fmi3SetFloat64", KIND_FLOAT64, vr, n, v, nv); }
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv)
{ return get_values(c, "fmi3GetBoolean", KIND_BOOLEAN, vr, n, v, nv); }
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv)
{ return set_values(c, "fmi3SetBoolean", KIND_BOOLEAN, vr, n, v, nv); }
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv)
{ return get_values(c, "fmi3GetString", KIND_STRING, vr, n, (void *)v, nv); }
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv)
{ return set_values(c, "fmi3SetString", KIND_STRING, vr, n, (const void *)v, nv); }

/* ------------------------------------------------------------ dependencies, derivatives */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nv)
{
    (void)vr; (void)n; (void)orders; (void)values; (void)nv;
    if (!checked(instance, "fmi3GetOutputDerivatives", C_OUTPUT_DERIVATIVES)) return fmi3Error;
    return refuse(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

/* --------------------------------------------------------------------- stepping */

/* A number the adapter answers (NULL: it raised). */
static int adapter_number(Instance *inst, const char *method, double h, double *out)
{
    PyObject *r = method_call(inst->adapter, method, pack(1, py.PyFloat_FromDouble(h)));
    if (!r) return -1;
    *out = py.PyFloat_AsDouble(r);
    py.Py_DecRef(r);
    return py.PyErr_Occurred() ? -1 : 0;
}

/* One call of the slave's do_step; 1 accepted, 0 discarded, -1 raised (state error). */
static int slave_step(Instance *inst, double t, double h)
{
    PyObject *result = invoke(inst->fmu.do_step, pack(2, py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h)));
    if (!result) return -1;
    int accepted = py.PyObject_IsTrue(result);
    py.Py_DecRef(result);
    drain_log(inst);
    py.PyErr_Clear();
    return accepted > 0;
}

/* Hand the host the intermediate point t (the GIL released: the host may call back in).
 * Returns 1 when the host asks to end the step here. */
static int intermediate_point(Instance *inst, double t, PyGILState_STATE *gil)
{
    fmi3Boolean requested = fmi3False;
    fmi3Float64 when = t;
    inst->fmu.core.state = S_INTERMEDIATE;
    py.PyGILState_Release(*gil);
    inst->update(inst->environment, t, fmi3True, fmi3True, fmi3False,
                 inst->early_return_allowed ? fmi3True : fmi3False, &requested, &when);
    *gil = py.PyGILState_Ensure();
    inst->fmu.core.state = S_STEP;
    if (inst->free_pending) return 1;
    return inst->early_return_allowed && requested;
}

/* The step [t, t + h] (GIL held): cut at the first valve event when the host allows an early
 * return, and into the slave's sub-steps when the host offers intermediate updates; at each
 * inner point the inputs move on by their rates (the stepper's own input model), then the
 * host may set them.  *done is the time reached; returns the status. */
static fmi3Status run_step(Instance *inst, double t, double h, double *done, int *early,
                           PyGILState_STATE *gil)
{
    double event = -1.0, pieces = 1.0;
    if (inst->early_return_allowed && adapter_number(inst, "event_in", h, &event) != 0)
        return python_failed(inst, "fmi3DoStep", 1);
    if (event > 0.0 && event < h) { h = event; *early = 1; }
    if (inst->update && adapter_number(inst, "intermediate_pieces", h, &pieces) != 0)
        return python_failed(inst, "fmi3DoStep", 1);
    int n = pieces >= 1.0 && pieces < 1e6 ? (int)pieces : 1;
    fmi3Status status = fmi3OK;
    double unused;
    *done = t;
    for (int i = 0; i < n; i++) {
        double piece = h / n, t_i = t + piece * i, h_i = i + 1 < n ? piece : h - piece * i;
        int accepted = slave_step(inst, t_i, h_i);
        if (accepted < 0) return python_failed(inst, "fmi3DoStep", 1);
        if (!accepted) { status = fmi3Discard; break; } /* the slave kept its state at *done */
        *done = t_i + h_i;
        if (i + 1 == n) break;
        if (adapter_number(inst, "advance_inputs", h_i, &unused) != 0)
            return python_failed(inst, "fmi3DoStep", 1);
        if (intermediate_point(inst, *done, gil)) { *early = 1; break; }
    }
    /* The inputs the host set stay as it set them (the FMU moved them only for its pieces). */
    if (n > 1 && adapter_number(inst, "end_pieces", 0.0, &unused) != 0)
        return python_failed(inst, "fmi3DoStep", 1);
    return status;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time)
{
    (void)no_set_prior;
    Instance *inst = checked(instance, "fmi3DoStep", C_DO_STEP);
    if (!inst) return fmi3Error;
    if (bad_step(inst, "fmi3DoStep", t, h)) return fmi3Error;
    if (event_handling_needed) *event_handling_needed = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (early_return) *early_return = fmi3False;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    double done = t;
    int early = 0;
    fmi3Status status = run_step(inst, t, h, &done, &early, &gil);
    py.PyGILState_Release(gil);
    if (inst->free_pending) { /* asked for from the callback: nothing of it is touched after */
        if (last_successful_time) *last_successful_time = done;
        free_instance(inst);
        return fmi3Error;
    }
    if (status == fmi3OK || status == fmi3Discard) inst->fmu.core.time = done;
    if (status == fmi3OK && early_return) *early_return = early ? fmi3True : fmi3False;
    if (last_successful_time) *last_successful_time = inst->fmu.core.time;
    return status;
}
