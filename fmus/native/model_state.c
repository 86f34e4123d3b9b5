/* FMU states of a native instance (model_instance.h; the functions of fmi_core.h): plain doubles (the variables' values,
 * the input derivatives set for the next step, the model's state) after a small header.
 *
 * Serialised, the header says what the bytes are: a magic string, the blob's size, a hash of
 * the model's instantiation token (a state of another FMU is refused even when it has the same
 * size), the state-machine state and the time.  A blob is checked whole before anything is
 * restored: a foreign, truncated or damaged one is refused with the reason logged, the
 * instance unchanged. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model_instance.h"

enum { SAVED_READY = 1, SAVED_DERIVATIVES = 2 };

typedef struct {
    unsigned magic;   /* FMU_RULES.state_magic while it lives, 0 once freed */
    unsigned machine; /* the state-machine state it was saved in */
    unsigned flags;   /* SAVED_READY: the model had initialised; SAVED_DERIVATIVES */
    double time;
    double data[];    /* values, derivatives, model state */
} SavedState;

static const char BLOB_MAGIC[8] = "PNRLMS1";

typedef struct {
    char magic[8];
    uint64_t size;   /* bytes of the whole blob */
    uint64_t model;  /* token_hash() of the model it was saved by */
    uint32_t machine, flags;
    double time;
} BlobHeader;

static size_t n_derivatives(const ModelInstance *m) { return MODEL.n_variables * m->input_order; }
static size_t n_data(const ModelInstance *m) { return MODEL.n_variables + n_derivatives(m) + MODEL.state_size; }

/* FNV-1a of the instantiation token: which model a serialised state belongs to. */
static uint64_t token_hash(void)
{
    uint64_t h = 14695981039346656037u;
    for (const char *c = MODEL.instantiation_token; *c; c++) h = (h ^ (unsigned char)*c) * 1099511628211u;
    return h;
}

static SavedState *saved_state(Instance *inst, const char *function, void *s)
{
    SavedState *saved = s;
    if (!saved || saved->magic != FMU_RULES.state_magic) {
        say(inst, FMU_ERROR, "%s: not an FMU state of this FMU (NULL or freed)", function);
        return NULL;
    }
    return saved;
}

static SavedState *new_state(const ModelInstance *m)
{
    SavedState *saved = calloc(1, sizeof *saved + (n_data(m) + 1) * sizeof(double));
    if (saved) saved->magic = FMU_RULES.state_magic;
    return saved;
}

int get_fmu_state(void *handle, const char *function, unsigned call, void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s) { say(inst, FMU_ERROR, "%s: NULL %s pointer", function, FMU_RULES.state_type); return FMU_ERROR; }
    ModelInstance *m = model_of(inst);
    /* Saved with the outputs that belong to it. */
    if (m->ready && model_refresh(inst, function) >= FMU_ERROR) return FMU_ERROR;
    SavedState *saved = *s && ((SavedState *)*s)->magic == FMU_RULES.state_magic ? *s : new_state(m);
    if (!saved) { say(inst, FMU_ERROR, "%s: out of memory", function); return FMU_ERROR; }
    saved->machine = core_of(inst)->state;
    saved->time = core_of(inst)->time;
    saved->flags = (m->ready ? SAVED_READY : 0) | (m->derivatives_set ? SAVED_DERIVATIVES : 0);
    memcpy(saved->data, m->values, MODEL.n_variables * sizeof(double));
    memcpy(saved->data + MODEL.n_variables, m->derivatives, n_derivatives(m) * sizeof(double));
    double *state = saved->data + MODEL.n_variables + n_derivatives(m);
    if (m->ready) MODEL.get_state(m->model, state);
    else memset(state, 0, MODEL.state_size * sizeof(double));
    *s = saved;
    return FMU_OK;
}

/* Whether the parameters in `values` are those the instance's model was initialised on. */
static int same_parameters(const ModelInstance *m, const double *values)
{
    if (!m->ready) return 0;
    for (size_t i = 0; i < MODEL.n_variables; i++)
        if (MODEL.variables[i].causality == VAR_PARAMETER && memcmp(&m->values[i], &values[i], sizeof(double)) != 0)
            return 0;
    return 1;
}

/* The model's state from `saved`, initialised first on the saved parameters when they are not
 * the instance's own (another instance's state); the model's data as it was when refused. */
static int restore_model(Instance *inst, const char *function, const SavedState *saved)
{
    ModelInstance *m = model_of(inst);
    const double *values = saved->data, *state = saved->data + MODEL.n_variables + n_derivatives(m);
    void *backup = malloc(MODEL.instance_size + 1);
    if (!backup) { say(inst, FMU_ERROR, "%s: out of memory", function); return FMU_ERROR; }
    memcpy(backup, m->model, MODEL.instance_size);
    int status = MODEL_OK;
    if (!same_parameters(m, values)) {
        memcpy(m->before, values, MODEL.n_variables * sizeof(double)); /* initialize writes outputs */
        status = MODEL.initialize(m->model, m->before, &m->context);
    }
    if (status < MODEL_ERROR) status = MODEL.set_state(m->model, state, &m->context);
    if (status >= MODEL_ERROR) {
        memcpy(m->model, backup, MODEL.instance_size);
        say(inst, FMU_ERROR, "%s: the model refused the state (reason above); nothing changed", function);
    }
    free(backup);
    return status >= MODEL_ERROR ? FMU_ERROR : FMU_OK;
}

int set_fmu_state(void *handle, const char *function, unsigned call, void *s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    SavedState *saved = saved_state(inst, function, s);
    if (!saved) return FMU_ERROR;
    ModelInstance *m = model_of(inst);
    if ((saved->flags & SAVED_READY) && restore_model(inst, function, saved) != FMU_OK) return FMU_ERROR;
    if (!(saved->flags & SAVED_READY) && MODEL.instance_size) memset(m->model, 0, MODEL.instance_size);
    memcpy(m->values, saved->data, MODEL.n_variables * sizeof(double));
    memcpy(m->derivatives, saved->data + MODEL.n_variables, n_derivatives(m) * sizeof(double));
    m->ready = (saved->flags & SAVED_READY) != 0;
    m->derivatives_set = (saved->flags & SAVED_DERIVATIVES) != 0;
    m->outputs_stale = !m->ready;
    core_of(inst)->state = saved->machine;
    core_of(inst)->time = saved->time;
    return FMU_OK;
}

int free_fmu_state(void *handle, const char *function, unsigned call, void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s || !*s) return FMU_OK;
    SavedState *saved = saved_state(inst, function, *s);
    if (!saved) return FMU_ERROR;
    saved->magic = 0;
    free(saved);
    *s = NULL;
    return FMU_OK;
}

int serialize_fmu_state(void *handle, const char *function, unsigned call, void *s,
                              size_t *needed, int copy, void *out, size_t size)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    SavedState *saved = saved_state(inst, function, s);
    if (!saved) return FMU_ERROR;
    if (!needed || (copy && !out)) { say(inst, FMU_ERROR, "%s: NULL size or buffer", function); return FMU_ERROR; }
    size_t data = n_data(model_of(inst)) * sizeof(double);
    *needed = sizeof(BlobHeader) + data;
    if (!copy) return FMU_OK;
    if (size < *needed) {
        say(inst, FMU_ERROR, "%s: buffer of %zu bytes, %zu needed", function, size, *needed);
        return FMU_ERROR;
    }
    BlobHeader header = {.size = *needed, .model = token_hash(), .machine = saved->machine,
                         .flags = saved->flags, .time = saved->time};
    memcpy(header.magic, BLOB_MAGIC, sizeof header.magic);
    memcpy(out, &header, sizeof header);
    memcpy((char *)out + sizeof header, saved->data, data);
    return FMU_OK;
}

/* Why the blob cannot be this FMU's state (NULL: it can); `why` holds a formatted reason. */
static const char *blob_fault(const ModelInstance *m, const BlobHeader *h, size_t size, char *why, size_t n)
{
    size_t expected = sizeof *h + n_data(m) * sizeof(double);
    if (memcmp(h->magic, BLOB_MAGIC, sizeof h->magic) != 0) return "not a serialised state of a native pneumaroll FMU";
    if (h->model != token_hash()) return "a state of another FMU (another instantiation token)";
    if (h->size != expected || size != expected) {
        snprintf(why, n, "%zu bytes (header says %llu), a state of this FMU has %zu: truncated or damaged",
                 size, (unsigned long long)h->size, expected);
        return why;
    }
    if (!saved_in((long)h->machine) || h->flags > (SAVED_READY | SAVED_DERIVATIVES) || !isfinite(h->time))
        return "its header is damaged (state-machine state, flags or time)";
    return NULL;
}

/* Whether every value of a blob is one the variable could have been set to. */
static const char *values_fault(const double *values, char *why, size_t n)
{
    for (size_t i = 0; i < MODEL.n_variables; i++) {
        const ModelVariable *v = &MODEL.variables[i];
        int settable = v->causality != VAR_OUTPUT;
        if (isfinite(values[i]) && (!settable || (values[i] >= v->min && values[i] <= v->max))) continue;
        snprintf(why, n, "its %s = %g is not finite or outside [%g, %g]", v->name, values[i], v->min, v->max);
        return why;
    }
    return NULL;
}

int deserialize_fmu_state(void *handle, const char *function, unsigned call, const void *in,
                                size_t size, void **s)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    if (!s || (!in && size)) {
        say(inst, FMU_ERROR, "%s: NULL bytes or %s pointer", function, FMU_RULES.state_type);
        return FMU_ERROR;
    }
    ModelInstance *m = model_of(inst);
    char why[300];
    BlobHeader header;
    const char *fault = size < sizeof header ? "shorter than the header: truncated" : NULL;
    if (!fault) { memcpy(&header, in, sizeof header); fault = blob_fault(m, &header, size, why, sizeof why); }
    SavedState *saved = fault ? NULL : new_state(m);
    if (saved) memcpy(saved->data, (const char *)in + sizeof header, n_data(m) * sizeof(double));
    if (saved && !fault) fault = values_fault(saved->data, why, sizeof why);
    if (fault || !saved) {
        say(inst, FMU_ERROR, "%s: refused (%s); nothing changed", function, fault ? fault : "out of memory");
        free(saved);
        return FMU_ERROR;
    }
    /* Saved in the error state: restored as after a step (as the Python binaries do). */
    saved->machine = header.machine == FMU_BROKEN ? FMU_STEP : header.machine;
    saved->flags = header.flags;
    saved->time = header.time;
    *s = saved;
    return FMU_OK;
}
