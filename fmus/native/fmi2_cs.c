/* FMI 2.0 Co-Simulation functions of the pneumaroll FMUs: each call checks the state machine
 * and its arguments in C, then takes the GIL and calls the pythonfmu slave object.  What the
 * FMI 3.0 binary does the same way is in fmi_common.c (the calls into Python, instantiation,
 * reset, FMU states) and fmi_core.c (logging, the state and argument checks); this file holds
 * the FMI 2.0 calls, types and variable checks.
 *
 * Call errors (a call not allowed in the current state, an unknown value reference, a value of
 * the wrong type, setting an output, a non-finite or negative step) return fmi2Error with one
 * logged line naming the call and the variable, and change nothing.  An exception raised by
 * the slave's Python code returns fmi2Error with its traceback logged and puts the instance in
 * the error state (fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance still work).  fmi2Fatal is
 * reserved for an instance whose Python side is gone.  Freeing is safe after any of them. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_shared.h"
#include "fmi_common.h"
#include "python_api.h"
#include "state_machine.h"

_Static_assert(fmi2OK == FMU_OK && fmi2Warning == FMU_WARNING && fmi2Discard == FMU_DISCARD &&
               fmi2Error == FMU_ERROR && fmi2Fatal == FMU_FATAL, "FMI 2.0 status codes");

enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN, TYPE_STRING, TYPE_COUNT };
static const char *TYPE_NAMES[TYPE_COUNT] = {"Real", "Integer", "Boolean", "String"};
enum { CAUSALITY_PARAMETER, CAUSALITY_CALCULATED, CAUSALITY_INPUT, CAUSALITY_OUTPUT,
       CAUSALITY_LOCAL, CAUSALITY_INDEPENDENT };
static const char *CAUSALITY_NAMES[] = {"parameter", "calculatedParameter", "input", "output",
                                        "local", "independent"};
enum { VARIABILITY_CONSTANT, VARIABILITY_FIXED, VARIABILITY_TUNABLE };

typedef struct {
    int present, type, causality, variability;
    char *name;
} Variable;

struct Instance {
    FmuCommon fmu; /* first: the part fmi_common.c and fmi_core.c work on */
    fmi2CallbackFunctions callbacks;
    PyObject *set_derivatives, *get_derivatives; /* NULL: the slave has none */
    int interpolates;          /* canInterpolateInputs, from the slave's interface table */
    long max_output_order;     /* maxOutputDerivativeOrder, likewise */
    PyObject *get[TYPE_COUNT], *set[TYPE_COUNT];
    Variable *vars;
    size_t n_vars;
};

static const char *TYPE_METHODS[2][TYPE_COUNT] = {
    {"get_real", "get_integer", "get_boolean", "get_string"},
    {"set_real", "set_integer", "set_boolean", "set_string"},
};

/* ------------------------------------------------------------------------ logging */

static void log_message(Instance *inst, int status, const char *category, const char *text)
{
    fmi2_log(&inst->callbacks, inst->fmu.core.name, status, category, text);
}

/* ---------------------------------------------------------------- instance helpers */

static void unbind(Instance *inst)
{
    for (int t = 0; t < TYPE_COUNT; t++) { release(&inst->get[t]); release(&inst->set[t]); }
    release(&inst->set_derivatives);
    release(&inst->get_derivatives);
    unbind_slave(inst);
}

static int read_variables(Instance *inst);

/* A new slave object for the instance, its bound methods and its log queue; the variable table
 * the first time (a reset makes a slave of the same class). */
static int bind(Instance *inst)
{
    PyObject *slave = create_slave(inst);
    if (!slave) return -1;
    if (take_slave(inst, slave) != 0) return -1;
    /* Input and output derivatives: what the slave declares (a slave without them has none). */
    PyObject *flag = py.PyObject_GetAttrString(slave, "can_interpolate_inputs");
    inst->interpolates = flag ? py.PyObject_IsTrue(flag) > 0 : 0;
    if (flag) py.Py_DecRef(flag);
    PyObject *order = py.PyObject_GetAttrString(slave, "max_output_derivative_order");
    inst->max_output_order = order ? py.PyLong_AsLong(order) : 0;
    if (order) py.Py_DecRef(order);
    if (inst->max_output_order < 0) inst->max_output_order = 0;
    py.PyErr_Clear();
    if (inst->interpolates)
        inst->set_derivatives = py.PyObject_GetAttrString(slave, "set_real_input_derivatives");
    if (inst->max_output_order > 0)
        inst->get_derivatives = py.PyObject_GetAttrString(slave, "get_real_output_derivatives");
    py.PyErr_Clear();
    if (!inst->set_derivatives) inst->interpolates = 0;
    if (!inst->get_derivatives) inst->max_output_order = 0;
    for (int t = 0; t < TYPE_COUNT; t++) {
        inst->get[t] = py.PyObject_GetAttrString(slave, TYPE_METHODS[0][t]);
        inst->set[t] = py.PyObject_GetAttrString(slave, TYPE_METHODS[1][t]);
        if (!inst->get[t] || !inst->set[t]) return -1;
    }
    return inst->vars ? 0 : read_variables(inst);
}

static int read_variables(Instance *inst)
{
    PyObject *table = bridge_call("variables", pack(1, ref(inst->fmu.slave)));
    if (!table) return -1;
    Py_ssize_t n = py.PyList_Size(table);
    long max_vr = -1;
    for (Py_ssize_t i = 0; i < n; i++) {
        long vr = py.PyLong_AsLong(py.PyTuple_GetItem(py.PyList_GetItem(table, i), 0));
        if (vr > max_vr) max_vr = vr;
    }
    inst->n_vars = (size_t)(max_vr + 1);
    inst->vars = calloc(inst->n_vars ? inst->n_vars : 1, sizeof(Variable));
    for (Py_ssize_t i = 0; inst->vars && i < n; i++) {
        PyObject *row = py.PyList_GetItem(table, i);
        long vr = py.PyLong_AsLong(py.PyTuple_GetItem(row, 0));
        if (vr < 0) continue;
        Variable *v = &inst->vars[vr];
        v->present = 1;
        v->type = (int)py.PyLong_AsLong(py.PyTuple_GetItem(row, 1));
        v->causality = (int)py.PyLong_AsLong(py.PyTuple_GetItem(row, 2));
        v->variability = (int)py.PyLong_AsLong(py.PyTuple_GetItem(row, 3));
        const char *name = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(row, 4), NULL);
        v->name = strdup(name ? name : "?");
    }
    py.Py_DecRef(table);
    return inst->vars ? 0 : -1;
}

/* The variable table (C memory) of an instance being freed. */
static void free_variables(Instance *inst)
{
    for (size_t i = 0; inst->vars && i < inst->n_vars; i++) free(inst->vars[i].name);
    free(inst->vars);
}

const FmuRules FMU_RULES = {
    .instance_magic = 0x504E524Cu, /* "PNRL" */
    .state_magic = 0x504E5253u,    /* "PNRS" */
    .instantiate = "fmi2Instantiate",
    .state_type = "FMUstate",
    .token_name = "GUID",
    .allowed = FMI2_ALLOWED,
    .state_names = FMI2_STATE_NAMES,
    .log = log_message,
};

const FmuVersion FMU_VERSION = {
    .bridge_file = "pneumaroll_fmi2_bridge.py",
    .bridge_module = "pneumaroll_fmi2_bridge",
    .token = "guid",
    .bind = bind,
    .unbind = unbind,
    .free_own = free_variables,
};

/* fmuResourceLocation (a file URI) as a local path, without a trailing separator. */
static char *uri_to_path(const char *uri)
{
    if (!uri) return NULL;
    const char *p = uri;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "///", 3) == 0) p += 2;
        else if (strncmp(p, "//localhost/", 12) == 0) p += 11;
        else if (strncmp(p, "//", 2) == 0) return NULL; /* a remote host */
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') p++; /* /C:/... */
#endif
    char *path = malloc(strlen(p) + 1), *out = path;
    if (!path) return NULL;
    for (; *p; p++) {
        unsigned hex;
        if (*p == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &hex) == 1) { *out++ = (char)hex; p += 2; }
        else *out++ = *p;
    }
    *out = 0;
    while (out > path + 1 && (out[-1] == '/' || out[-1] == '\\')) *--out = 0;
    return path;
}

/* ---------------------------------------------------------------- common functions */

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resource_uri,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging_on)
{
    Instance *inst = new_core(sizeof *inst, name, visible != fmi2False, logging_on != fmi2False);
    if (!inst) return NULL;
    if (functions) inst->callbacks = *functions;
    inst->fmu.resources = uri_to_path(resource_uri);
    if (type != fmi2CoSimulation) {
        say(inst, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only");
    } else if (!inst->fmu.resources) {
        say(inst, fmi2Error, "fmi2Instantiate: fmuResourceLocation %s is not a local file URI",
            resource_uri ? resource_uri : "(null)");
    } else if (start_instance(inst, guid)) {
        return inst;
    }
    free_instance(inst);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) { free_instance(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tolerance_defined; (void)tolerance;
    Instance *inst = checked(c, "fmi2SetupExperiment", CALL_SETUP_EXPERIMENT);
    if (!inst) return fmi2Error;
    if (bad_experiment(inst, "fmi2SetupExperiment", start, stop_defined, stop)) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = run(inst, "fmi2SetupExperiment", "setup_experiment", pack(1, py.PyFloat_FromDouble(start)));
    py.PyGILState_Release(gil);
    if (status == fmi2OK) inst->fmu.core.time = start;
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return transition(c, "fmi2EnterInitializationMode", CALL_ENTER_INITIALIZATION,
                      "enter_initialization_mode", STATE_INITIALIZATION_MODE);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return transition(c, "fmi2ExitInitializationMode", CALL_EXIT_INITIALIZATION,
                      "exit_initialization_mode", STATE_STEP_COMPLETE);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return transition(c, "fmi2Terminate", CALL_TERMINATE, "terminate", STATE_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c) { return reset_instance(c, "fmi2Reset", CALL_RESET); }

/* ------------------------------------------------------------ getting and setting */

/* The variable of value reference `vr`, or NULL (a call error logged) when there is none. */
static const Variable *variable(Instance *inst, const char *function, fmi2ValueReference vr)
{
    const Variable *v = vr < inst->n_vars ? &inst->vars[vr] : NULL;
    if (!v || !v->present) {
        no_variable(inst, function, vr);
        return NULL;
    }
    return v;
}

/* Call error in the value references of a get or set of `type`; 0 when all are fine. */
static int bad_references(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t n,
                          const void *values, int type, int setting)
{
    if (n > 0 && (!vr || !values)) {
        say(inst, fmi2Error, "%s: NULL value reference or value array for %zu variables", function, n);
        return 1;
    }
    for (size_t i = 0; i < n; i++) {
        const Variable *v = variable(inst, function, vr[i]);
        if (!v) return 1;
        if (v->type != type) {
            say(inst, fmi2Error, "%s: variable %s (value reference %u) is a %s, not a %s; nothing changed",
                function, v->name, vr[i], v->type >= 0 && v->type < TYPE_COUNT ? TYPE_NAMES[v->type] : "?",
                TYPE_NAMES[type]);
            return 1;
        }
        if (!setting) continue;
        int settable = v->causality == CAUSALITY_INPUT || v->causality == CAUSALITY_PARAMETER;
        if (!settable || v->variability == VARIABILITY_CONSTANT) {
            say(inst, fmi2Error, "%s: variable %s (value reference %u) is %s %s; only inputs and "
                "parameters can be set; nothing changed", function, v->name, vr[i],
                v->variability == VARIABILITY_CONSTANT ? "a constant" : "an",
                v->variability == VARIABILITY_CONSTANT ? "" :
                (v->causality >= 0 && v->causality <= CAUSALITY_INDEPENDENT ? CAUSALITY_NAMES[v->causality] : "?"));
            return 1;
        }
        if (inst->fmu.core.state == STATE_STEP_COMPLETE && v->causality == CAUSALITY_PARAMETER &&
            v->variability != VARIABILITY_TUNABLE)
            return fixed_parameter(inst, function, v->name, vr[i], "fmi2ExitInitializationMode");
    }
    return 0;
}

/* A list of n Python ints: value references (vr) or derivative orders (order). */
static PyObject *integer_list(const fmi2ValueReference vr[], const fmi2Integer order[], size_t n)
{
    PyObject *list = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; list && i < n; i++)
        py.PyList_SetItem(list, (Py_ssize_t)i, py.PyLong_FromLong(vr ? (long)vr[i] : (long)order[i]));
    return list;
}

static PyObject *reference_list(const fmi2ValueReference vr[], size_t n) { return integer_list(vr, NULL, n); }

static PyObject *value_object(int type, const void *values, size_t i)
{
    switch (type) {
    case TYPE_REAL: return py.PyFloat_FromDouble(((const fmi2Real *)values)[i]);
    case TYPE_INTEGER: return py.PyLong_FromLong(((const fmi2Integer *)values)[i]);
    case TYPE_BOOLEAN: return py.PyBool_FromLong(((const fmi2Boolean *)values)[i] != fmi2False);
    default: {
        const char *s = ((const fmi2String *)values)[i];
        return py.PyUnicode_FromString(s ? s : "");
    }
    }
}

/* Store item (borrowed) as values[i]; -1 on a conversion error (Python error set). */
static int store_value(Instance *inst, int type, void *values, size_t i, PyObject *item)
{
    switch (type) {
    case TYPE_REAL: ((fmi2Real *)values)[i] = py.PyFloat_AsDouble(item); break;
    case TYPE_INTEGER: ((fmi2Integer *)values)[i] = (fmi2Integer)py.PyLong_AsLong(item); break;
    case TYPE_BOOLEAN: {
        int truth = py.PyObject_IsTrue(item);
        ((fmi2Boolean *)values)[i] = truth > 0 ? fmi2True : fmi2False;
        return truth < 0 ? -1 : 0;
    }
    default: {
        const char *s = py.PyUnicode_AsUTF8AndSize(item, NULL);
        if (!s) return -1;
        inst->fmu.strings[i] = strdup(s);
        ((fmi2String *)values)[i] = inst->fmu.strings[i];
        inst->fmu.n_strings = i + 1;
        return 0;
    }
    }
    return py.PyErr_Occurred() ? -1 : 0;
}

/* fmi2OK when the slave answered a get with a list of at least n values; else the error. */
static fmi2Status list_result(Instance *inst, const char *function, PyObject *result, size_t n)
{
    if (!result) return python_failed(inst, function, 1);
    if (py.PyList_Size(result) >= (Py_ssize_t)n) return fmi2OK;
    py.PyErr_Clear();
    say(inst, fmi2Error, "%s: the slave returned fewer values than the %zu asked for", function, n);
    return fmi2Error;
}

static fmi2Status get_values(fmi2Component c, const char *function, int type,
                             const fmi2ValueReference vr[], size_t n, void *values)
{
    Instance *inst = checked(c, function, CALL_GET);
    if (!inst) return fmi2Error;
    if (bad_references(inst, function, vr, n, values, type, 0)) return fmi2Error;
    if (n == 0) return fmi2OK;
    if (type == TYPE_STRING) {
        free_strings(inst);
        if (!(inst->fmu.strings = calloc(n, sizeof(char *)))) {
            say(inst, fmi2Error, "%s: out of memory for %zu strings", function, n);
            return fmi2Error;
        }
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *result = invoke(inst->get[type], pack(1, reference_list(vr, n)));
    fmi2Status status = list_result(inst, function, result, n);
    if (status == fmi2OK) {
        for (size_t i = 0; i < n && status == fmi2OK; i++) {
            if (store_value(inst, type, values, i, py.PyList_GetItem(result, (Py_ssize_t)i)) != 0) {
                char what[300];
                snprintf(what, sizeof what, "%s (converting %s)", function, inst->vars[vr[i]].name);
                status = python_failed(inst, what, 0);
            }
        }
    }
    if (result) py.Py_DecRef(result);
    if (status == fmi2OK) drain_log(inst);
    py.PyGILState_Release(gil);
    return status;
}

static fmi2Status set_values(fmi2Component c, const char *function, int type,
                             const fmi2ValueReference vr[], size_t n, const void *values)
{
    Instance *inst = checked(c, function, CALL_SET);
    if (!inst) return fmi2Error;
    if (bad_references(inst, function, vr, n, values, type, 1)) return fmi2Error;
    if (type == TYPE_STRING) {
        for (size_t i = 0; i < n; i++) {
            if (!((const fmi2String *)values)[i]) {
                say(inst, fmi2Error, "%s: NULL string for %s; nothing changed", function, inst->vars[vr[i]].name);
                return fmi2Error;
            }
        }
    }
    if (n == 0) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *list = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; list && i < n; i++) py.PyList_SetItem(list, (Py_ssize_t)i, value_object(type, values, i));
    PyObject *result = invoke(inst->set[type], pack(2, reference_list(vr, n), list));
    fmi2Status status = fmi2OK;
    if (!result) status = python_failed(inst, function, 1);
    else { py.Py_DecRef(result); drain_log(inst); }
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{ return get_values(c, "fmi2GetReal", TYPE_REAL, vr, n, v); }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ return get_values(c, "fmi2GetInteger", TYPE_INTEGER, vr, n, v); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ return get_values(c, "fmi2GetBoolean", TYPE_BOOLEAN, vr, n, v); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ return get_values(c, "fmi2GetString", TYPE_STRING, vr, n, (void *)v); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{ return set_values(c, "fmi2SetReal", TYPE_REAL, vr, n, v); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ return set_values(c, "fmi2SetInteger", TYPE_INTEGER, vr, n, v); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ return set_values(c, "fmi2SetBoolean", TYPE_BOOLEAN, vr, n, v); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ return set_values(c, "fmi2SetString", TYPE_STRING, vr, n, (const void *)v); }

/* --------------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void)no_set_prior;
    Instance *inst = checked(c, "fmi2DoStep", CALL_DO_STEP);
    if (!inst) return fmi2Error;
    if (bad_step(inst, "fmi2DoStep", t, h)) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status;
    PyObject *result = invoke(inst->fmu.do_step, pack(2, py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h)));
    if (!result) {
        status = python_failed(inst, "fmi2DoStep", 1);
    } else {
        int accepted = py.PyObject_IsTrue(result);
        py.Py_DecRef(result);
        drain_log(inst);
        status = accepted > 0 ? fmi2OK : fmi2Discard; /* discarded: the slave kept its state */
        if (accepted > 0) inst->fmu.core.time = t + h;
        py.PyErr_Clear();
    }
    py.PyGILState_Release(gil);
    return status;
}

/* Call error in the arguments of an input- or output-derivative call: every reference a Real
 * variable of `causality`, every order from 1 to `max_order` (0: any order >= 1); 0 when all
 * are fine. */
static int bad_derivative_arguments(Instance *inst, const char *function, const fmi2ValueReference vr[],
                                    size_t n, const fmi2Integer order[], const void *values,
                                    int causality, long max_order)
{
    if (n > 0 && (!vr || !order || !values)) {
        say(inst, fmi2Error, "%s: NULL value reference, order or value array for %zu variables",
            function, n);
        return 1;
    }
    for (size_t i = 0; i < n; i++) {
        const Variable *v = variable(inst, function, vr[i]);
        if (!v) return 1;
        if (v->type != TYPE_REAL || v->causality != causality) {
            say(inst, fmi2Error, "%s: variable %s (value reference %u) is not a Real %s; nothing "
                "changed", function, v->name, vr[i], CAUSALITY_NAMES[causality]);
            return 1;
        }
        if (bad_order(inst, function, v->name, (int)order[i], max_order)) return 1;
    }
    return 0;
}

static PyObject *order_list(const fmi2Integer order[], size_t n) { return integer_list(NULL, order, n); }

/* Derivatives of inputs at the current communication point, for the next fmi2DoStep only (the
 * slave forgets them after a step it takes).  An order the model does not use is ignored with
 * a logged warning (fmi2Warning); a call error changes nothing. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    const char *function = "fmi2SetRealInputDerivatives";
    Instance *inst = checked(c, function, CALL_SET_INPUT_DERIVATIVES);
    if (!inst) return fmi2Error;
    if (!inst->interpolates) return refuse(c, function, "canInterpolateInputs is false");
    if (bad_derivative_arguments(inst, function, vr, n, order, value, CAUSALITY_INPUT, 0)) return fmi2Error;
    if (n == 0) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; i++) py.PyList_SetItem(values, (Py_ssize_t)i, py.PyFloat_FromDouble(value[i]));
    PyObject *result = invoke(inst->set_derivatives, pack(3, reference_list(vr, n), order_list(order, n), values));
    fmi2Status status = fmi2OK;
    if (!result) {
        status = python_failed(inst, function, 1);
    } else {
        status = py.PyObject_IsTrue(result) > 0 ? fmi2OK : fmi2Warning; /* false: some ignored */
        py.Py_DecRef(result);
        py.PyErr_Clear();
        drain_log(inst);
    }
    py.PyGILState_Release(gil);
    return status;
}

/* Time derivatives of outputs at the current state and inputs (orders 1 ... the FMU's
 * maxOutputDerivativeOrder). */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    const char *function = "fmi2GetRealOutputDerivatives";
    Instance *inst = checked(c, function, CALL_GET_OUTPUT_DERIVATIVES);
    if (!inst) return fmi2Error;
    if (inst->max_output_order <= 0) return refuse(c, function, "maxOutputDerivativeOrder is 0");
    if (bad_derivative_arguments(inst, function, vr, n, order, value, CAUSALITY_OUTPUT,
                                 inst->max_output_order)) return fmi2Error;
    if (n == 0) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *result = invoke(inst->get_derivatives, pack(2, reference_list(vr, n), order_list(order, n)));
    fmi2Status status = list_result(inst, function, result, n);
    if (status == fmi2OK) {
        for (size_t i = 0; i < n; i++) value[i] = py.PyFloat_AsDouble(py.PyList_GetItem(result, (Py_ssize_t)i));
        if (py.PyErr_Occurred()) status = python_failed(inst, function, 0);
        else drain_log(inst);
    }
    if (result) py.Py_DecRef(result);
    py.PyGILState_Release(gil);
    return status;
}
