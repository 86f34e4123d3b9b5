/* What every FMU binary of the project shares, with or without Python: the status and state
 * numbers, the core of an instance, logging and message formatting, the instance lookup, the
 * state-machine check and the argument checks of the calls both FMI versions have.
 *
 * Each binary compiles fmi_core.c with exactly one FMI version's file (fmi2_cs.c, fmi3_cs.c,
 * fmi2_model.c or fmi3_model.c).  That file defines FMU_RULES (its names, magic number, state
 * table and logger) and `struct Instance`, whose first member starts with an FmuCore; the
 * functions here take that Instance and see only its FmuCore.  No FMI header is needed:
 * statuses and states are the numbers both versions share (each version's file checks that
 * they agree with its own). */
#ifndef PNEUMAROLL_FMI_CORE_H
#define PNEUMAROLL_FMI_CORE_H

#include <stddef.h>

/* The status codes: fmi2Status and fmi3Status have these numbers. */
enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_ERROR, FMU_FATAL };

/* The states both versions have, as bits (a serialised FMU state carries the same code in
 * both).  A version adds its own above these (FMI 3.0's Intermediate Update Mode). */
enum {
    FMU_INSTANTIATED = 1 << 0, FMU_INITIALIZATION = 1 << 1, FMU_STEP = 1 << 2,
    FMU_TERMINATED = 1 << 3, FMU_BROKEN = 1 << 4, FMU_FATAL_STATE = 1 << 5
};

typedef struct { unsigned state; const char *name; } FmuStateName;

/* The FMU's instance, defined by the version's file; it starts with an FmuCore. */
typedef struct Instance Instance;

typedef struct {
    unsigned magic; /* the version's instance magic while the instance lives, 0 once freed */
    char *name;
    int visible, logging_on;
    unsigned state; /* one of the state bits */
    double time;    /* end of the last successful step */
} FmuCore;

/* What an FMI version's file supplies (its FMU_RULES). */
typedef struct {
    unsigned instance_magic, state_magic;
    const char *instantiate;    /* the instantiation call, named in its messages */
    const char *state_type;     /* "FMUstate" (FMI 2.0), "FMUState" (FMI 3.0), in messages */
    const char *token_name;     /* "GUID" (FMI 2.0), "instantiationToken" (FMI 3.0), likewise */
    const unsigned *allowed;    /* per call code: the states it is allowed in */
    const FmuStateName *state_names; /* every state's name, in message order; ends with {0, NULL} */
    /* Hand one message to the host's logger (none given: nothing); category is never empty. */
    void (*log)(Instance *inst, int status, const char *category, const char *text);
} FmuRules;

extern const FmuRules FMU_RULES;

/* ------------------------------------------------------------------------ logging */

/* Hand one message to the host: statuses other than OK always, OK only with logging on. */
void emit(Instance *inst, int status, const char *category, const char *text);
void say(Instance *inst, int status, const char *format, ...) __attribute__((format(printf, 3, 4)));

/* ---------------------------------------------------------------- the instance */

FmuCore *core_of(Instance *inst);
/* The instance behind a host's handle (NULL when it is none of this binary's). */
Instance *instance_of(void *handle);
/* The instance behind `handle` if `call` (a version's call code) is allowed in its state; else
 * NULL (the refusal logged). */
Instance *checked(void *handle, const char *function, unsigned call);
/* A call this FMU does not offer (its modelDescription says so): FMU_ERROR, reason logged. */
int refuse(void *handle, const char *function, const char *why);
/* A new zeroed instance of `size` bytes (the version's struct Instance), Instantiated; NULL. */
Instance *new_core(size_t size, const char *name, int visible, int logging_on);
/* Free the core's memory and the instance itself (the version freed its own parts first). */
void free_core(Instance *inst);

/* ---------------------------------------------------------------- common checks */

int set_debug_logging(void *handle, const char *function, unsigned call, int on);
/* Call errors (logged; 1) in the arguments common to both versions: an experiment's start and
 * stop time (fmi2SetupExperiment, fmi3EnterInitializationMode), a step's time and size. */
int bad_experiment(Instance *inst, const char *function, double start, int stop_defined, double stop);
int bad_step(Instance *inst, const char *function, double t, double h);
/* Whether a serialised state's state-machine code is one a state is saved in: exactly one of
 * the states fmi2GetFMUstate / fmi3GetFMUState are allowed in, or -1 (none recorded). */
int saved_in(long machine);
/* Call errors of a get or set, logged with the wording every binary uses; each returns 1. */
int no_variable(Instance *inst, const char *function, unsigned vr);
/* `what`: "an output", "a constant" ...; `exit_call`: the version's exit-initialisation call. */
int not_settable(Instance *inst, const char *function, const char *name, unsigned vr, const char *what);
int fixed_parameter(Instance *inst, const char *function, const char *name, unsigned vr,
                    const char *exit_call);
/* A derivative order outside 1 ... max_order (0: any order >= 1): logged, 1; else 0. */
int bad_order(Instance *inst, const char *function, const char *name, int order, long max_order);

/* ---------------------------------------------------------------- FMU states */

/* Defined by the binary's back end (fmi_common.c in the Python binaries, model_state.c in the
 * native ones); both versions' FMI calls (fmi2_states.c, fmi3_states.c) forward to them. */
int get_fmu_state(void *handle, const char *function, unsigned call, void **s);
int set_fmu_state(void *handle, const char *function, unsigned call, void *s);
int free_fmu_state(void *handle, const char *function, unsigned call, void **s);
/* The serialised state s: its size in *needed and, if `copy`, its bytes in out[0..size). */
int serialize_fmu_state(void *handle, const char *function, unsigned call, void *s, size_t *needed,
                        int copy, void *out, size_t size);
int deserialize_fmu_state(void *handle, const char *function, unsigned call, const void *in, size_t size,
                          void **s);

#endif
