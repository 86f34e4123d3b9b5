/* What the FMI 2.0 and the FMI 3.0 Python binaries share: the common part of an instance, the
 * calls into Python and the bridge, the slave object's life (instantiation, reset, free) and
 * the FMU states.  The Python-free part (logging, the state-machine check, the argument checks)
 * is fmi_core.c, shared with the native binaries.
 *
 * Each Python binary compiles fmi_common.c and fmi_core.c with exactly one FMI version's file
 * (fmi2_cs.c or fmi3_cs.c).  That file defines FMU_RULES and FMU_VERSION (its names, magic
 * numbers, state table and hooks) and `struct Instance`, whose first member is an FmuCommon;
 * the functions here take that Instance and see only its FmuCommon. */
#ifndef PNEUMAROLL_FMI_COMMON_H
#define PNEUMAROLL_FMI_COMMON_H

#include <stddef.h>

#include "fmi_core.h"
#include "python_api.h"

typedef struct {
    FmuCore core; /* first: the part fmi_core.c works on */
    char *resources;
    PyObject *cls, *slave, *queue, *do_step;
    char **strings; /* copies handed out by the last get of strings */
    size_t n_strings;
} FmuCommon;

/* What an FMI version's file supplies for its Python side (its FMU_VERSION; the rest is its
 * FMU_RULES, fmi_core.h). */
typedef struct {
    const char *bridge_file;    /* the bridge in resources/ ("pneumaroll_fmi2_bridge.py") */
    const char *bridge_module;  /* __name__ of the bridge's namespace */
    const char *token;          /* modelDescription attribute the instantiation token must match */
    /* A new slave object (fmu_create_slave, fmu_take_slave) and the version's own bound
     * objects; -1 with a Python error set. */
    int (*bind)(Instance *inst);
    /* Release the version's own Python objects (the GIL is held). */
    void (*unbind)(Instance *inst);
    /* Free the version's own C memory of an instance being freed (NULL: none). */
    void (*free_own)(Instance *inst);
} FmuVersion;

extern const FmuVersion FMU_VERSION;

/* ------------------------------------------------------------------------ logging */

/* Forward the slave's queued log messages to the host. */
void drain_log(Instance *inst);
/* The slave raised: log its messages and the traceback; FMU_ERROR.  `breaks` puts the instance
 * in the error state (the exception may have left the slave half-updated). */
int python_failed(Instance *inst, const char *function, int breaks);

/* ------------------------------------------------------------------ Python helpers */

void release(PyObject **object);
/* Call a callable with a tuple of arguments (stolen); NULL on an exception. */
PyObject *invoke(PyObject *f, PyObject *args);
/* Call a function of the bridge's namespace, likewise. */
PyObject *bridge_call(const char *function, PyObject *args);
/* Call a method of `object`, likewise. */
PyObject *method_call(PyObject *object, const char *method, PyObject *args);
/* A tuple of new references (a NULL entry makes the whole tuple NULL). */
PyObject *pack(int n, ...);
/* A new reference to object. */
PyObject *ref(PyObject *object);

/* ---------------------------------------------------------------- the instance */

/* Load Python and the bridge, check the instantiation token, create the first slave object;
 * 1, or 0 with the reason logged. */
int start_instance(Instance *inst, const char *token);
/* Free an instance (safe after any failure; nothing for a handle of another binary). */
void free_instance(void *handle);
void free_strings(Instance *inst);

/* The slave's part of binding: a new slave object (NULL: Python error set), and taking it as
 * the instance's own with its log queue and do_step (the old ones released); 0 or -1. */
PyObject *create_slave(Instance *inst);
int take_slave(Instance *inst, PyObject *slave);
/* Release the common bound objects (the version's unbind calls it). */
void unbind_slave(Instance *inst);

/* ---------------------------------------------------------------- common calls */

/* Call a method of the slave with the given arguments (or none); FMU_OK or the error. */
int run(Instance *inst, const char *function, const char *method, PyObject *args);
/* A call that runs one slave method and moves the instance to `next`. */
int transition(void *handle, const char *function, unsigned call, const char *method, unsigned next);
/* A new slave object, Instantiated again; FMU_FATAL (only freeing works) when none can be made. */
int reset_instance(void *handle, const char *function, unsigned call);

#endif
