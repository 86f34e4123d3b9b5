/* The tests' shim over fmus/native/lti.c: an LtiModel built from flat arrays (copied, so
 * the caller's buffers need not live on) and its instance, for ctypes. */
#include <stdlib.h>
#include <string.h>

#include "lti.h"

typedef struct {
    LtiModel model;
    LtiContact contacts[LTI_MAX_CONTACTS];
    LtiInstance *inst;
    void *blocks[8];
} Shim;

static void *copy(Shim *shim, int slot, const void *from, size_t bytes) {
    shim->blocks[slot] = malloc(bytes ? bytes : 1);
    if (bytes && from) memcpy(shim->blocks[slot], from, bytes);
    return shim->blocks[slot];
}

void shim_free(Shim *shim) {
    if (!shim) return;
    for (int k = 0; k < 8; k++) free(shim->blocks[k]);
    free(shim);
}

/* c may be NULL (zero); counts[k]: contact k's assignments, which / row / col / value one entry each, in order. */
Shim *shim_new(int n, int m, int n_out, int nc, const double *A, const double *B,
               const double *c, const double *C, const int *rows, const int *counts, const int *which,
               const int *row, const int *col, const double *value, double bound) {
    Shim *shim = calloc(1, sizeof *shim);
    if (!shim || nc > LTI_MAX_CONTACTS) { free(shim); return NULL; }
    int total = 0;
    for (int k = 0; k < nc; k++) total += counts[k];
    LtiAssignment *assignments = copy(shim, 0, NULL, sizeof(LtiAssignment) * total);
    for (int i = 0; i < total; i++)
        assignments[i] = (LtiAssignment){which[i], row[i], col[i], value[i]};
    for (int k = 0, at = 0; k < nc; at += counts[k], k++)
        shim->contacts[k] = (LtiContact){counts[k], assignments + at};
    shim->model = (LtiModel){n, m, n_out, nc,
                             copy(shim, 1, A, sizeof(double) * n * n),
                             copy(shim, 2, B, sizeof(double) * n * m),
                             c ? copy(shim, 6, c, sizeof(double) * n) : NULL,
                             copy(shim, 3, C, sizeof(double) * n_out * (n + m + 1)),
                             copy(shim, 4, rows, sizeof(int) * nc), shim->contacts, bound};
    size_t size = lti_instance_size(&shim->model);
    if (size) {
        shim->blocks[5] = malloc(size);
        shim->inst = lti_init(shim->blocks[5], size, &shim->model);
    }
    return shim;
}

LtiInstance *shim_instance(Shim *shim) { return shim->inst; }
const char *shim_problem(Shim *shim) { return lti_model_problem(&shim->model); }

/* lti_init in a block one byte short of lti_instance_size: refused (NULL). */
int shim_refuses_short_memory(Shim *shim) {
    size_t size = lti_instance_size(&shim->model);
    void *block = malloc(size);
    LtiInstance *inst = lti_init(block, size - 1, &shim->model);
    free(block);
    return inst == NULL;
}
