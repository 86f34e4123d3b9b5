/* What the FMI 2.0 and the FMI 3.0 binaries share: the common part of an instance, logging,
 * the calls into Python and the bridge, the slave object's life (instantiation, reset, free),
 * the state-machine check and the FMU states.
 *
 * Each binary compiles fmi_common.c with exactly one FMI version's file (fmi2_cs.c or
 * fmi3_cs.c).  That file defines FMU_VERSION (its names, magic numbers, state table and hooks)
 * and `struct Instance`, whose first member is an FmuCommon; the functions here take that
 * Instance and see only its FmuCommon.  No FMI header is needed: statuses and states are the
 * numbers both versions share (each version's file checks that they agree with its own). */
#ifndef PNEUMAROLL_FMI_COMMON_H
#define PNEUMAROLL_FMI_COMMON_H

#include <stddef.h>

#include "python_api.h"

/* The status codes: fmi2Status and fmi3Status have these numbers. */
enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_ERROR, FMU_FATAL };

/* The states both versions have, as bits (a serialised FMU state carries the same code in
 * both).  A version adds its own above these (FMI 3.0's Intermediate Update Mode). */
enum {
    FMU_INSTANTIATED = 1 << 0, FMU_INITIALIZATION = 1 << 1, FMU_STEP = 1 << 2,
    FMU_TERMINATED = 1 << 3, FMU_BROKEN = 1 << 4, FMU_FATAL_STATE = 1 << 5
};

typedef struct { unsigned state; const char *name; } FmuStateName;

/* The FMU's instance, defined by the version's file; its first member is an FmuCommon. */
typedef struct Instance Instance;

typedef struct {
    unsigned magic; /* the version's instance magic while the instance lives, 0 once freed */
    char *name, *resources;
    int visible, logging_on;
    unsigned state; /* one of the state bits */
    double time;    /* end of the last successful step */
    PyObject *cls, *slave, *queue, *do_step;
    char **strings; /* copies handed out by the last get of strings */
    size_t n_strings;
} FmuCommon;

/* What an FMI version's file supplies (its FMU_VERSION). */
typedef struct {
    unsigned instance_magic, state_magic;
    const char *instantiate;    /* the instantiation call, named in its messages */
    const char *bridge_file;    /* the bridge in resources/ ("pneumaroll_fmi2_bridge.py") */
    const char *bridge_module;  /* __name__ of the bridge's namespace */
    const char *token;          /* modelDescription attribute the instantiation token must match */
    const char *token_name;     /* ... and its name in messages ("GUID") */
    const char *state_type;     /* "FMUstate" (FMI 2.0), "FMUState" (FMI 3.0), in messages */
    const unsigned *allowed;    /* per call code: the states it is allowed in */
    const FmuStateName *state_names; /* every state's name, in message order; ends with {0, NULL} */
    /* Hand one message to the host's logger (none given: nothing); category is never empty. */
    void (*log)(Instance *inst, int status, const char *category, const char *text);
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

/* Hand one message to the host: statuses other than OK always, OK only with logging on. */
void emit(Instance *inst, int status, const char *category, const char *text);
void say(Instance *inst, int status, const char *format, ...) __attribute__((format(printf, 3, 4)));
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

/* The instance behind a host's handle (NULL when it is none of this binary's). */
Instance *instance_of(void *handle);
/* The instance behind `handle` if `call` (a version's call code) is allowed in its state; else
 * NULL (the refusal logged). */
Instance *checked(void *handle, const char *function, unsigned call);
/* A call this FMU does not offer (its modelDescription says so): FMU_ERROR, reason logged. */
int refuse(void *handle, const char *function, const char *why);
/* A new instance of `size` bytes (the version's struct Instance), Instantiated; NULL. */
Instance *new_instance(size_t size, const char *name, int visible, int logging_on);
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
int set_debug_logging(void *handle, const char *function, unsigned call, int on);
/* Call errors (logged; 1) in the arguments common to both versions: an experiment's start and
 * stop time (fmi2SetupExperiment, fmi3EnterInitializationMode), a step's time and size. */
int bad_experiment(Instance *inst, const char *function, double start, int stop_defined, double stop);
int bad_step(Instance *inst, const char *function, double t, double h);
/* A new slave object, Instantiated again; FMU_FATAL (only freeing works) when none can be made. */
int reset_instance(void *handle, const char *function, unsigned call);

/* ---------------------------------------------------------------- FMU states */

int get_fmu_state(void *handle, const char *function, unsigned call, void **s);
int set_fmu_state(void *handle, const char *function, unsigned call, void *s);
int free_fmu_state(void *handle, const char *function, unsigned call, void **s);
/* The serialised state s: its size in *needed and, if `copy`, its bytes in out[0..size). */
int serialize_fmu_state(void *handle, const char *function, unsigned call, void *s, size_t *needed,
                        int copy, void *out, size_t size);
int deserialize_fmu_state(void *handle, const char *function, unsigned call, const void *in, size_t size,
                          void **s);

#endif
