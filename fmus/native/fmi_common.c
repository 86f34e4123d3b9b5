/* The logic the FMI 2.0 and FMI 3.0 Python binaries share (see fmi_common.h): what differs
 * between the versions comes from FMU_RULES and FMU_VERSION, defined by the version's file. */
#include "fmi_common.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The common part of an instance: its first member (C11 6.7.2.1: a pointer to a structure,
 * converted, points to its first member). */
static FmuCommon *common(Instance *inst) { return (FmuCommon *)(void *)inst; }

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
    if (breaks) common(inst)->core.state = FMU_BROKEN;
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
    if (!source) { say(inst, FMU_ERROR, "%s: cannot read %s", FMU_RULES.instantiate, path); return -1; }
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
        snprintf(what, sizeof what, "%s (loading %s)", FMU_RULES.instantiate, FMU_VERSION.bridge_file);
        python_failed(inst, what, 0);
        bridge = NULL;
        release(&namespace);
        return -1;
    }
    add_extra_paths();
    return 0;
}

/* ---------------------------------------------------------------- the instance */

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
        say(inst, FMU_ERROR, "%s: %s %s does not match this FMU's %s", FMU_RULES.instantiate,
            FMU_RULES.token_name, token, text);
        ok = 0;
    }
    if (expected) py.Py_DecRef(expected);
    py.PyErr_Clear();
    if (!ok) return 0;
    fmu->cls = bridge_call("slave_class", pack(1, py.PyUnicode_FromString(fmu->resources)));
    if (!(fmu->cls && FMU_VERSION.bind(inst) == 0)) {
        python_failed(inst, FMU_RULES.instantiate, 1);
        return 0;
    }
    drain_log(inst);
    return 1;
}

int start_instance(Instance *inst, const char *token)
{
    char why[2048];
    if (python_load(common(inst)->resources, why, sizeof why) != 0) {
        say(inst, FMU_ERROR, "%s: %s", FMU_RULES.instantiate, why);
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
    free(fmu->resources);
    free_core(inst);
}

PyObject *create_slave(Instance *inst)
{
    FmuCommon *fmu = common(inst);
    return bridge_call("create", pack(4, ref(fmu->cls), py.PyUnicode_FromString(fmu->core.name),
                                      py.PyUnicode_FromString(fmu->resources), py.PyBool_FromLong(fmu->core.visible)));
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
    if (status == FMU_OK) common(inst)->core.state = next;
    return status;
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
        fmu->core.state = FMU_FATAL_STATE; /* no slave object any more */
        status = FMU_FATAL;
    } else {
        drain_log(inst);
        fmu->core.state = FMU_INSTANTIATED;
        fmu->core.time = 0.0;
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
    if (!saved || saved->magic != FMU_RULES.state_magic) {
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
    if (!s) { say(inst, FMU_ERROR, "%s: NULL %s pointer", function, FMU_RULES.state_type); return FMU_ERROR; }
    SavedState *saved = *s && ((SavedState *)*s)->magic == FMU_RULES.state_magic ? (SavedState *)*s : NULL;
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
            saved->magic = FMU_RULES.state_magic;
            saved->state = fmu->core.state;
            saved->time = fmu->core.time;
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
        if (status == FMU_OK) { common(inst)->core.state = saved->state; common(inst)->core.time = saved->time; }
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

int deserialize_fmu_state(void *handle, const char *function, unsigned call, const void *in, size_t size,
                          void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s || (!in && size)) {
        say(inst, FMU_ERROR, "%s: NULL bytes or %s pointer", function, FMU_RULES.state_type);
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
        saved->magic = FMU_RULES.state_magic;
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
