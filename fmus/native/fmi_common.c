/* The logic the FMI 2.0 and FMI 3.0 binaries share (see fmi_common.h): what differs between
 * the versions comes from FMU_VERSION, defined by the version's file. */
#include "fmi_common.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The common part of an instance: its first member (C11 6.7.2.1: a pointer to a structure,
 * converted, points to its first member). */
static FmuCommon *common(Instance *inst) { return (FmuCommon *)(void *)inst; }

/* ------------------------------------------------------------------------ logging */

static const char *category_of(int status)
{
    static const char *names[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                  "logStatusError", "logStatusFatal"};
    return status >= FMU_OK && status <= FMU_FATAL ? names[status] : "logAll";
}

void emit(Instance *inst, int status, const char *category, const char *text)
{
    if (status == FMU_OK && !common(inst)->logging_on) return;
    FMU_VERSION.log(inst, status, category && category[0] ? category : category_of(status), text);
}

void say(Instance *inst, int status, const char *format, ...)
{
    char text[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(inst, status, NULL, text);
}

/* ------------------------------------------------------------------ Python helpers */

void release(PyObject **object)
{
    if (*object) py.Py_DecRef(*object);
    *object = NULL;
}

static PyObject *bridge; /* namespace of the bridge; created once, under the GIL */

PyObject *invoke(PyObject *f, PyObject *args)
{
    PyObject *result = f && args ? py.PyObject_CallObject(f, args) : NULL;
    if (args) py.Py_DecRef(args);
    return result;
}

PyObject *bridge_call(const char *function, PyObject *args)
{
    return invoke(bridge ? py.PyDict_GetItemString(bridge, function) : NULL, args); /* borrowed */
}

PyObject *method_call(PyObject *object, const char *method, PyObject *args)
{
    PyObject *m = object ? py.PyObject_GetAttrString(object, method) : NULL;
    PyObject *result = invoke(m, args);
    if (m) py.Py_DecRef(m);
    return result;
}

PyObject *pack(int n, ...)
{
    va_list args;
    va_start(args, n);
    PyObject *t = py.PyTuple_New(n);
    for (int i = 0; i < n; i++) {
        PyObject *item = va_arg(args, PyObject *);
        if (!item || !t) { if (item) py.Py_DecRef(item); if (t) py.Py_DecRef(t); t = NULL; continue; }
        py.PyTuple_SetItem(t, i, item);
    }
    va_end(args);
    return t;
}

PyObject *ref(PyObject *object) { py.Py_IncRef(object); return object; }

void drain_log(Instance *inst)
{
    PyObject *queue = common(inst)->queue;
    if (!queue || py.PyList_Size(queue) <= 0) return;
    PyObject *messages = bridge_call("drain", pack(1, ref(queue)));
    if (!messages) { py.PyErr_Clear(); return; }
    Py_ssize_t n = py.PyList_Size(messages);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *m = py.PyList_GetItem(messages, i);
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(m, 0));
        const char *category = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(m, 1), NULL);
        const char *text = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(m, 2), NULL);
        if (text) emit(inst, status >= FMU_OK && status <= FMU_FATAL ? (int)status : FMU_OK, category, text);
    }
    py.PyErr_Clear();
    py.Py_DecRef(messages);
}

int python_failed(Instance *inst, const char *function, int breaks)
{
    PyObject *kind = NULL, *value = NULL, *tb = NULL;
    py.PyErr_Fetch(&kind, &value, &tb);
    py.PyErr_NormalizeException(&kind, &value, &tb);
    drain_log(inst);
    PyObject *text = NULL;
    if (kind && value) /* the references pass to the tuple */
        text = bridge_call("describe_exception", tb ? pack(3, kind, value, tb) : pack(2, kind, value));
    else {
        if (kind) py.Py_DecRef(kind);
        if (value) py.Py_DecRef(value);
        if (tb) py.Py_DecRef(tb);
    }
    const char *message = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    say(inst, FMU_ERROR, "%s failed in the slave's Python code: %s", function,
        message ? message : "(no exception description)");
    if (text) py.Py_DecRef(text);
    py.PyErr_Clear();
    if (breaks) common(inst)->state = FMU_BROKEN;
    return FMU_ERROR;
}

/* ---------------------------------------------------------------------- the bridge */

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = size >= 0 ? malloc((size_t)size + 1) : NULL;
    if (text) text[fread(text, 1, (size_t)size, f)] = 0;
    fclose(f);
    return text;
}

/* Hand the interpreter this binary started the site-packages of its executable. */
static void add_extra_paths(void)
{
    const char *paths = python_extra_paths();
    if (!paths) return;
    PyObject *list = py.PyList_New(0);
    for (const char *p = paths; list && *p;) {
        const char *end = strchr(p, '\n');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        char entry[4096];
        snprintf(entry, sizeof entry, "%.*s", (int)n, p);
        PyObject *r = method_call(list, "append", pack(1, py.PyUnicode_FromString(entry)));
        if (r) py.Py_DecRef(r);
        p += n + (end != NULL);
    }
    PyObject *r = list ? bridge_call("configure", pack(1, list)) : NULL;
    if (!r) py.PyErr_Clear(); else py.Py_DecRef(r);
}

/* Run the bridge once per process (the GIL is held). */
static int load_bridge(Instance *inst)
{
    if (bridge) return 0;
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", common(inst)->resources, FMU_VERSION.bridge_file);
    char *source = read_file(path);
    if (!source) { say(inst, FMU_ERROR, "%s: cannot read %s", FMU_VERSION.instantiate, path); return -1; }
    PyObject *namespace = py.PyDict_New();
    PyObject *builtins = py.PyImport_ImportModule("builtins");
    PyObject *name = py.PyUnicode_FromString(FMU_VERSION.bridge_module);
    PyObject *file = py.PyUnicode_FromString(path);
    int ok = namespace && builtins && name && file && py.PyDict_SetItemString(namespace, "__name__", name) == 0
             && py.PyDict_SetItemString(namespace, "__file__", file) == 0;
    if (ok) {
        PyObject *done = method_call(builtins, "exec", pack(2, py.PyUnicode_FromString(source), ref(namespace)));
        ok = done != NULL;
        if (done) py.Py_DecRef(done);
    }
    free(source);
    release(&name);
    release(&file);
    release(&builtins);
    bridge = namespace;
    if (!ok) {
        char what[300];
        snprintf(what, sizeof what, "%s (loading %s)", FMU_VERSION.instantiate, FMU_VERSION.bridge_file);
        python_failed(inst, what, 0);
        bridge = NULL;
        release(&namespace);
        return -1;
    }
    add_extra_paths();
    return 0;
}

/* ---------------------------------------------------------------- the instance */

Instance *instance_of(void *handle)
{
    Instance *inst = handle;
    return inst && common(inst)->magic == FMU_VERSION.instance_magic ? inst : NULL;
}

static const char *state_name(unsigned state)
{
    for (const FmuStateName *s = FMU_VERSION.state_names; s->name; s++)
        if (s->state == state) return s->name;
    return "unknown";
}

/* The states a call is allowed in, as a readable list. */
static const char *allowed_states(unsigned call, char *buffer, size_t size)
{
    buffer[0] = 0;
    for (const FmuStateName *s = FMU_VERSION.state_names; s->name; s++) {
        if (!(FMU_VERSION.allowed[call] & s->state)) continue;
        size_t used = strlen(buffer);
        snprintf(buffer + used, size - used, "%s%s", used ? ", " : "", s->name);
    }
    if (!buffer[0]) snprintf(buffer, size, "none");
    return buffer;
}

Instance *checked(void *handle, const char *function, unsigned call)
{
    Instance *inst = instance_of(handle);
    if (!inst) return NULL;
    unsigned state = common(inst)->state;
    if (!(FMU_VERSION.allowed[call] & state)) {
        char allowed[200];
        say(inst, FMU_ERROR, "%s: not allowed in state %s (allowed in: %s); nothing changed",
            function, state_name(state), allowed_states(call, allowed, sizeof allowed));
        return NULL;
    }
    return inst;
}

int refuse(void *handle, const char *function, const char *why)
{
    Instance *inst = instance_of(handle);
    if (inst) say(inst, FMU_ERROR, "%s: not supported (%s)", function, why);
    return FMU_ERROR;
}

Instance *new_instance(size_t size, const char *name, int visible, int logging_on)
{
    Instance *inst = calloc(1, size);
    if (!inst) return NULL;
    FmuCommon *fmu = common(inst);
    fmu->magic = FMU_VERSION.instance_magic;
    fmu->name = strdup(name ? name : "");
    fmu->visible = visible;
    fmu->logging_on = logging_on;
    fmu->state = FMU_INSTANTIATED;
    return inst;
}

/* The token check, the slave class and the first slave object (GIL and creation lock held). */
static int first_slave(Instance *inst, const char *token)
{
    FmuCommon *fmu = common(inst);
    if (load_bridge(inst) != 0) return 0;
    PyObject *expected = bridge_call("model_attribute", pack(2, py.PyUnicode_FromString(fmu->resources),
                                                             py.PyUnicode_FromString(FMU_VERSION.token)));
    const char *text = expected ? py.PyUnicode_AsUTF8AndSize(expected, NULL) : NULL;
    int ok = 1;
    if (text && text[0] && token && strcmp(text, token) != 0) {
        say(inst, FMU_ERROR, "%s: %s %s does not match this FMU's %s", FMU_VERSION.instantiate,
            FMU_VERSION.token_name, token, text);
        ok = 0;
    }
    if (expected) py.Py_DecRef(expected);
    py.PyErr_Clear();
    if (!ok) return 0;
    fmu->cls = bridge_call("slave_class", pack(1, py.PyUnicode_FromString(fmu->resources)));
    if (!(fmu->cls && FMU_VERSION.bind(inst) == 0)) {
        python_failed(inst, FMU_VERSION.instantiate, 1);
        return 0;
    }
    drain_log(inst);
    return 1;
}

int start_instance(Instance *inst, const char *token)
{
    char why[2048];
    if (python_load(common(inst)->resources, why, sizeof why) != 0) {
        say(inst, FMU_ERROR, "%s: %s", FMU_VERSION.instantiate, why);
        return 0;
    }
    python_creation_lock(1);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int ok = first_slave(inst, token);
    py.PyGILState_Release(gil);
    python_creation_lock(0);
    return ok;
}

void free_strings(Instance *inst)
{
    FmuCommon *fmu = common(inst);
    for (size_t i = 0; i < fmu->n_strings; i++) free(fmu->strings[i]);
    free(fmu->strings);
    fmu->strings = NULL;
    fmu->n_strings = 0;
}

void free_instance(void *handle)
{
    Instance *inst = instance_of(handle);
    if (!inst) return;
    FmuCommon *fmu = common(inst);
    /* A host may free its instances after its own interpreter has been finalised (a C++ host
     * library's static destructors at process exit): taking the GIL then is undefined
     * behaviour, so the Python objects are left to the ending process. */
    if ((fmu->cls || fmu->slave) && py.Py_IsInitialized && py.Py_IsInitialized()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        FMU_VERSION.unbind(inst);
        release(&fmu->cls);
        py.PyGILState_Release(gil);
    }
    if (FMU_VERSION.free_own) FMU_VERSION.free_own(inst);
    free_strings(inst);
    free(fmu->name);
    free(fmu->resources);
    fmu->magic = 0;
    free(inst);
}

PyObject *create_slave(Instance *inst)
{
    FmuCommon *fmu = common(inst);
    return bridge_call("create", pack(4, ref(fmu->cls), py.PyUnicode_FromString(fmu->name),
                                      py.PyUnicode_FromString(fmu->resources), py.PyBool_FromLong(fmu->visible)));
}

void unbind_slave(Instance *inst)
{
    FmuCommon *fmu = common(inst);
    release(&fmu->do_step);
    release(&fmu->queue);
    release(&fmu->slave);
}

int take_slave(Instance *inst, PyObject *slave)
{
    FmuCommon *fmu = common(inst);
    FMU_VERSION.unbind(inst);
    fmu->slave = slave;
    fmu->queue = py.PyObject_GetAttrString(slave, "log_queue");
    fmu->do_step = py.PyObject_GetAttrString(slave, "do_step");
    return fmu->queue && fmu->do_step ? 0 : -1;
}

/* ---------------------------------------------------------------- common calls */

int run(Instance *inst, const char *function, const char *method, PyObject *args)
{
    PyObject *result = method_call(common(inst)->slave, method, args ? args : py.PyTuple_New(0));
    if (!result) return python_failed(inst, function, 1);
    py.Py_DecRef(result);
    drain_log(inst);
    return FMU_OK;
}

int transition(void *handle, const char *function, unsigned call, const char *method, unsigned next)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int status = run(inst, function, method, NULL);
    py.PyGILState_Release(gil);
    if (status == FMU_OK) common(inst)->state = next;
    return status;
}

int set_debug_logging(void *handle, const char *function, unsigned call, int on)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    common(inst)->logging_on = on;
    return FMU_OK;
}

int bad_experiment(Instance *inst, const char *function, double start, int stop_defined, double stop)
{
    if (isfinite(start) && (!stop_defined || (isfinite(stop) && stop >= start))) return 0;
    say(inst, FMU_ERROR, "%s: startTime %g and stopTime %g must be finite with stopTime >= startTime; "
        "nothing changed", function, start, stop_defined ? stop : start);
    return 1;
}

int bad_step(Instance *inst, const char *function, double t, double h)
{
    if (isfinite(t) && isfinite(h) && h > 0.0) return 0;
    say(inst, FMU_ERROR, "%s: currentCommunicationPoint (%g) must be finite and communicationStepSize "
        "(%g) finite and > 0; nothing changed", function, t, h);
    return 1;
}

int reset_instance(void *handle, const char *function, unsigned call)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    FmuCommon *fmu = common(inst);
    python_creation_lock(1);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int status = FMU_OK;
    if (FMU_VERSION.bind(inst) != 0) {
        python_failed(inst, function, 1);
        fmu->state = FMU_FATAL_STATE; /* no slave object any more */
        status = FMU_FATAL;
    } else {
        drain_log(inst);
        fmu->state = FMU_INSTANTIATED;
        fmu->time = 0.0;
    }
    py.PyGILState_Release(gil);
    python_creation_lock(0);
    return status;
}

/* -------------------------------------------------------------------- FMU states */

typedef struct {
    unsigned magic;
    unsigned state;
    double time;
    PyObject *object;     /* what the slave's _get_fmu_state returned */
    PyObject *serialized; /* its bytes, made by the first size query or serialisation */
} SavedState;

static SavedState *saved_state(Instance *inst, const char *function, void *s)
{
    SavedState *saved = s;
    if (!saved || saved->magic != FMU_VERSION.state_magic) {
        say(inst, FMU_ERROR, "%s: not an FMU state of this FMU (NULL or freed)", function);
        return NULL;
    }
    return saved;
}

static void drop_state(SavedState *saved)
{
    release(&saved->object);
    release(&saved->serialized);
}

int get_fmu_state(void *handle, const char *function, unsigned call, void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    FmuCommon *fmu = common(inst);
    if (!s) { say(inst, FMU_ERROR, "%s: NULL %s pointer", function, FMU_VERSION.state_type); return FMU_ERROR; }
    SavedState *saved = *s && ((SavedState *)*s)->magic == FMU_VERSION.state_magic ? (SavedState *)*s : NULL;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *object = method_call(fmu->slave, "_get_fmu_state", py.PyTuple_New(0));
    int status = FMU_OK;
    if (!object) {
        status = python_failed(inst, function, 0);
    } else {
        if (saved) drop_state(saved);
        else saved = calloc(1, sizeof *saved);
        if (!saved) { py.Py_DecRef(object); status = FMU_ERROR; }
        else {
            saved->magic = FMU_VERSION.state_magic;
            saved->state = fmu->state;
            saved->time = fmu->time;
            saved->object = object;
            *s = saved;
            drain_log(inst);
        }
    }
    py.PyGILState_Release(gil);
    return status;
}

int set_fmu_state(void *handle, const char *function, unsigned call, void *s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    SavedState *saved = saved_state(inst, function, s);
    if (!saved) return FMU_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int status;
    PyObject *ok = bridge_call("check_state", pack(1, ref(saved->object)));
    if (!ok) {
        char what[300];
        snprintf(what, sizeof what, "%s (state refused, nothing changed)", function);
        status = python_failed(inst, what, 0);
    } else {
        py.Py_DecRef(ok);
        status = run(inst, function, "_set_fmu_state", pack(1, ref(saved->object)));
        if (status == FMU_OK) { common(inst)->state = saved->state; common(inst)->time = saved->time; }
    }
    py.PyGILState_Release(gil);
    return status;
}

int free_fmu_state(void *handle, const char *function, unsigned call, void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s || !*s) return FMU_OK;
    SavedState *saved = saved_state(inst, function, *s);
    if (!saved) return FMU_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    drop_state(saved);
    py.PyGILState_Release(gil);
    saved->magic = 0;
    free(saved);
    *s = NULL;
    return FMU_OK;
}

int serialize_fmu_state(void *handle, const char *function, unsigned call, void *s, size_t *needed,
                        int copy, void *out, size_t size)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    SavedState *saved = saved_state(inst, function, s);
    if (!saved || !needed || (copy && !out)) return FMU_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    if (!saved->serialized) {
        saved->serialized = bridge_call("state_to_bytes", pack(4, ref(common(inst)->slave), ref(saved->object),
            py.PyLong_FromLong((long)saved->state), py.PyFloat_FromDouble(saved->time)));
        if (!saved->serialized) python_failed(inst, function, 0);
    }
    char *data;
    Py_ssize_t n = 0;
    int status = saved->serialized && py.PyBytes_AsStringAndSize(saved->serialized, &data, &n) == 0
                 ? FMU_OK : FMU_ERROR;
    if (status == FMU_OK) *needed = (size_t)n;
    if (status == FMU_OK && copy && size < (size_t)n) {
        say(inst, FMU_ERROR, "%s: buffer of %zu bytes, %zu needed", function, size, (size_t)n);
        status = FMU_ERROR;
    }
    if (status == FMU_OK && copy) memcpy(out, data, (size_t)n);
    py.PyErr_Clear();
    py.PyGILState_Release(gil);
    return status;
}

/* Whether a serialised state's state-machine code is one a state is saved in: exactly one of
 * the states fmi2GetFMUstate / fmi3GetFMUState are allowed in, or -1 (none recorded).  Any other
 * code (12345, or the intermediate update's, outside a step) would leave the instance in a
 * state no call leads out of. */
static int saved_in(long machine)
{
    const long codes[] = {-1, FMU_INSTANTIATED, FMU_INITIALIZATION, FMU_STEP, FMU_TERMINATED,
                          FMU_BROKEN};
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        if (machine == codes[i]) return 1;
    return 0;
}

int deserialize_fmu_state(void *handle, const char *function, unsigned call, const void *in, size_t size,
                          void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s || (!in && size)) {
        say(inst, FMU_ERROR, "%s: NULL bytes or %s pointer", function, FMU_VERSION.state_type);
        return FMU_ERROR;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *result = bridge_call("state_from_bytes", pack(2, ref(common(inst)->slave),
                                   py.PyBytes_FromStringAndSize((const char *)in, (Py_ssize_t)size)));
    int status = FMU_OK;
    SavedState *saved = NULL;
    long machine = result ? py.PyLong_AsLong(py.PyTuple_GetItem(result, 1)) : -1;
    if (!result) {
        char what[300];
        snprintf(what, sizeof what, "%s (not a state of this FMU)", function);
        status = python_failed(inst, what, 0);
    } else if (!saved_in(machine)) {
        say(inst, FMU_ERROR, "%s: the state's state-machine state %ld is not one an FMU state is "
            "saved in (instantiated, initialization, step, terminated, error); nothing changed",
            function, machine);
        status = FMU_ERROR;
    } else if (!(saved = calloc(1, sizeof *saved))) {
        status = FMU_ERROR;
    } else {
        const unsigned restorable = FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP | FMU_TERMINATED;
        saved->magic = FMU_VERSION.state_magic;
        /* A state serialised elsewhere without the wrapper's part (-1), or saved in the error
         * state, counts as after a step. */
        saved->state = machine > 0 && ((unsigned)machine & restorable) ? (unsigned)machine : FMU_STEP;
        saved->time = py.PyFloat_AsDouble(py.PyTuple_GetItem(result, 2));
        saved->object = ref(py.PyTuple_GetItem(result, 0));
        *s = saved;
        py.PyErr_Clear();
    }
    if (result) py.Py_DecRef(result);
    py.PyGILState_Release(gil);
    return status;
}
