/* The exact stepper of a linear model with unilateral contacts (see lti.h): the algorithm of
 * TruckStepper.advance, _advance_polynomial, _advance_with_contact_events and first_event
 * (src/pneumaroll/truck_stepper.py), statement for statement where it matters for the
 * results (the same pieces, the same bisections, the same tolerances). */
#include "lti.h"

#include <math.h>
#include <stdalign.h>
#include <string.h>

#include "expm.h"

enum { KIND_STEP, KIND_DERIVATIVE };  /* M (n x N) and D (n x 2m) */

typedef struct {
    int valid;
    double h;
    uint32_t mode;
    unsigned long used;  /* the instance's clock at the last use: least recently used goes */
    double *matrix;
} CacheSlot;

struct LtiInstance {
    const LtiModel *model;
    int n, m, n_out, nc, N, K;  /* N = n + m + 1 (w), K = n + 3 m (the derivative exponent) */
    uint32_t mode;
    int cache_off;              /* trial steps of first_event's bisection: matrices not kept */
    unsigned long clock;
    const char *reason;
    double *state;              /* the accepted state (n) */
    double *w;                  /* [s, u, 1]: w[:n] equals state between calls */
    double *d;                  /* [u', u''] moved along the pieces of a step (2m) */
    double *next, *start, *s_hi, *s_mid, *trial;  /* n each; trial: first_event's saved state */
    double *ds, *d2s, *zeros;   /* n, n, m: lti_output_derivatives */
    double *G;                  /* the would-be loads: the contact rows of the ground C */
    double *Am, *Bm, *cm, *Cm;  /* the current mode's matrices (outputs, derivatives) */
    double *At, *Bt, *ct;       /* a mode's matrices while its step matrix is formed */
    double *aug, *E, *work;     /* the exponent, its exponential and expm's work (K x K) */
    int *pivots;
    double *scratch[2];         /* a matrix not kept (per kind) */
    CacheSlot cache[2][LTI_CACHE_SLOTS];
    unsigned char *in_loads;    /* per input: whether it reaches a would-be load */
    unsigned char *in_outputs;  /* per input: whether it reaches an output in some mode */
};

/* ------------------------------------------------------------------ model and memory */

/* The matrix an assignment targets (LTI_SET_A ... LTI_SET_C), whether it sets or adds. */
static int target(const LtiAssignment *a) {
    return a->which >= LTI_ADD_A ? a->which - LTI_ADD_A : a->which;
}

static const char *assignment_problem(const LtiModel *mo, const LtiAssignment *a) {
    if (a->which < LTI_SET_A || a->which > LTI_ADD_C) return "an assignment's target is unknown";
    int to = target(a);
    int rows = to == LTI_SET_C ? mo->n_out : mo->n;
    int cols = to == LTI_SET_A ? mo->n : to == LTI_SET_B ? mo->m
             : to == LTI_SET_c ? 1 : mo->n + mo->m + 1;
    if (a->row < 0 || a->row >= rows || a->col < 0 || a->col >= cols)
        return "an assignment's entry lies outside its matrix";
    if (!isfinite(a->value)) return "an assignment's value is not finite";
    return NULL;
}

const char *lti_model_problem(const LtiModel *mo) {
    if (!mo || mo->n < 1 || mo->m < 0 || mo->n_out < 0 || !mo->A || !mo->C
        || (mo->m > 0 && !mo->B))
        return "the model's sizes or matrices are missing";
    if (mo->n_contacts < 0 || mo->n_contacts > LTI_MAX_CONTACTS
        || (mo->n_contacts > 0 && (!mo->contact_rows || !mo->contacts)))
        return "the model's contacts are missing or more than LTI_MAX_CONTACTS";
    if (!(mo->max_state_magnitude >= 0.0)) return "the model's max_state_magnitude is negative";
    for (int k = 0; k < mo->n_contacts; k++) {
        if (mo->contact_rows[k] < 0 || mo->contact_rows[k] >= mo->n_out)
            return "a contact row is not a row of C";
        const LtiContact *c = &mo->contacts[k];
        if (c->n_assignments < 0 || (c->n_assignments > 0 && !c->assignments))
            return "a contact's assignments are missing";
        for (int i = 0; i < c->n_assignments; i++) {
            const char *problem = assignment_problem(mo, &c->assignments[i]);
            if (problem) return problem;
        }
    }
    return NULL;
}

/* Carves the instance's arrays out of one block: with base NULL only counts the bytes. */
typedef struct { char *base; size_t used; } Carver;

static void *carve(Carver *cv, size_t count, size_t size) {
    size_t align = alignof(max_align_t);
    size_t at = (cv->used + align - 1) / align * align;
    cv->used = at + count * size;
    return cv->base ? cv->base + at : NULL;
}

static size_t layout(LtiInstance *inst, char *base, const LtiModel *mo) {
    Carver cv = {base, 0};
    LtiInstance *self = carve(&cv, 1, sizeof *self);
    const size_t n = mo->n, m = mo->m, N = n + m + 1, nc = mo->n_contacts;
    const size_t K = N > n + 3 * m ? N : n + 3 * m;  /* the larger exponent: aug, E, work */
    double **doubles[] = {&inst->state, &inst->w, &inst->d, &inst->next, &inst->start,
                          &inst->s_hi, &inst->s_mid, &inst->trial, &inst->ds, &inst->d2s,
                          &inst->zeros, &inst->G, &inst->Am,
                          &inst->Bm, &inst->cm, &inst->Cm, &inst->At, &inst->Bt, &inst->ct,
                          &inst->aug, &inst->E, &inst->work, &inst->scratch[KIND_STEP],
                          &inst->scratch[KIND_DERIVATIVE]};
    const size_t counts[] = {n, N, 2 * m, n, n, n, n, n, n, n, m, nc * N, n * n, n * m, n,
                             mo->n_out * N, n * n, n * m, n, K * K, K * K,
                             expm_work_doubles((int)K), n * N, 2 * n * m};
    _Static_assert(sizeof doubles / sizeof doubles[0] == sizeof counts / sizeof counts[0],
                   "one count per array");
    (void)self;
    for (size_t k = 0; k < sizeof counts / sizeof counts[0]; k++) {
        double *p = carve(&cv, counts[k] ? counts[k] : 1, sizeof(double));
        if (base) *doubles[k] = p;
    }
    for (int kind = 0; kind < 2; kind++)
        for (int slot = 0; slot < LTI_CACHE_SLOTS; slot++) {
            double *p = carve(&cv, kind == KIND_STEP ? n * N : 2 * n * m + 1, sizeof(double));
            if (base) inst->cache[kind][slot].matrix = p;
        }
    int *pivots = carve(&cv, K, sizeof(int));
    unsigned char *in_loads = carve(&cv, m + 1, 1), *in_outputs = carve(&cv, m + 1, 1);
    if (base) {
        inst->pivots = pivots;
        inst->in_loads = in_loads;
        inst->in_outputs = in_outputs;
    }
    return cv.used;
}

size_t lti_instance_size(const LtiModel *model) {
    LtiInstance counting;
    return lti_model_problem(model) ? 0 : layout(&counting, NULL, model);
}

/* A, B, c and (unless C_out is NULL) C of `mode`: the ground's with the open contacts'
 * assignments applied. */
static void mode_matrices(const LtiInstance *inst, uint32_t mode, double *A, double *B,
                          double *c, double *C_out) {
    const LtiModel *mo = inst->model;
    const int n = inst->n, m = inst->m, N = inst->N;
    memcpy(A, mo->A, sizeof(double) * n * n);
    if (m > 0) memcpy(B, mo->B, sizeof(double) * n * m);
    for (int i = 0; i < n; i++) c[i] = mo->c ? mo->c[i] : 0.0;
    if (C_out) memcpy(C_out, mo->C, sizeof(double) * inst->n_out * N);
    for (int k = 0; k < inst->nc; k++) {
        if (!(mode >> k & 1u)) continue;
        const LtiContact *contact = &mo->contacts[k];
        for (int i = 0; i < contact->n_assignments; i++) {
            const LtiAssignment *a = &contact->assignments[i];
            double *entry = target(a) == LTI_SET_A ? &A[a->row * n + a->col]
                          : target(a) == LTI_SET_B ? &B[a->row * m + a->col]
                          : target(a) == LTI_SET_c ? &c[a->row]
                          : C_out ? &C_out[a->row * N + a->col] : NULL;
            if (entry) *entry = a->which >= LTI_ADD_A ? *entry + a->value : a->value;
        }
    }
}

static void set_mode(LtiInstance *inst, uint32_t mode) {
    if (mode == inst->mode) return;
    inst->mode = mode;
    mode_matrices(inst, mode, inst->Am, inst->Bm, inst->cm, inst->Cm);
}

/* Which inputs reach a would-be load (their derivatives move the loads within a step) and
 * which reach an output in some mode. */
static void input_reach(LtiInstance *inst) {
    const LtiModel *mo = inst->model;
    const int n = inst->n, N = inst->N;
    for (int j = 0; j < inst->m; j++) {
        int loads = 0, outputs = 0;
        for (int k = 0; k < inst->nc; k++) loads |= inst->G[k * N + n + j] != 0.0;
        for (int r = 0; r < inst->n_out; r++) outputs |= mo->C[r * N + n + j] != 0.0;
        for (int k = 0; k < inst->nc; k++)
            for (int i = 0; i < mo->contacts[k].n_assignments; i++) {
                const LtiAssignment *a = &mo->contacts[k].assignments[i];
                outputs |= target(a) == LTI_SET_C && a->col == n + j && a->value != 0.0;
            }
        inst->in_loads[j] = (unsigned char)loads;
        inst->in_outputs[j] = (unsigned char)outputs;
    }
}

static uint32_t mode_of(const LtiInstance *inst, const double *w);

LtiInstance *lti_init(void *memory, size_t bytes, const LtiModel *model) {
    if (!memory || lti_model_problem(model) || bytes < lti_instance_size(model)) return NULL;
    LtiInstance *inst = memory;
    memset(inst, 0, sizeof *inst);
    layout(inst, memory, model);
    inst->model = model;
    inst->n = model->n;
    inst->m = model->m;
    inst->n_out = model->n_out;
    inst->nc = model->n_contacts;
    inst->N = model->n + model->m + 1;
    inst->K = model->n + 3 * model->m;
    inst->reason = "";
    memset(inst->state, 0, sizeof(double) * inst->n);
    memset(inst->w, 0, sizeof(double) * inst->N);
    memset(inst->zeros, 0, sizeof(double) * (inst->m > 0 ? inst->m : 1));
    inst->w[inst->N - 1] = 1.0;
    for (int k = 0; k < inst->nc; k++)
        memcpy(inst->G + k * inst->N, model->C + model->contact_rows[k] * inst->N,
               sizeof(double) * inst->N);
    input_reach(inst);
    mode_matrices(inst, 0, inst->Am, inst->Bm, inst->cm, inst->Cm);
    set_mode(inst, mode_of(inst, inst->w));
    return inst;
}

/* ------------------------------------------------------------------ step matrices */

/* The first n rows of exp(aug) into `out` (rows of `cols` entries from column `from`). */
static int exponential_rows(LtiInstance *inst, int size, int from, int cols, double *out) {
    int status = expm(size, inst->aug, inst->E, inst->work, inst->pivots);
    if (status != EXPM_OK) {
        inst->reason = status == EXPM_TOO_LARGE ? "the step is too long for its matrix exponential"
                                                : "the step's matrix exponential failed";
        return -1;
    }
    for (int i = 0; i < inst->n; i++)
        memcpy(out + (size_t)i * cols, inst->E + (size_t)i * size + from, sizeof(double) * cols);
    return 0;
}

/* The exponent's first n rows, [A h, B h], of `mode` in aug (size x size, the rest zero). */
static void exponent_rows(LtiInstance *inst, double h, uint32_t mode, int size) {
    const int n = inst->n, m = inst->m;
    mode_matrices(inst, mode, inst->At, inst->Bt, inst->ct, NULL);
    memset(inst->aug, 0, sizeof(double) * size * size);
    for (int i = 0; i < n; i++) {
        double *row = inst->aug + (size_t)i * size;
        for (int j = 0; j < n; j++) row[j] = inst->At[i * n + j] * h;
        for (int j = 0; j < m; j++) row[n + j] = inst->Bt[i * m + j] * h;
    }
}

/* M (n x N) of `mode` over h: s(t + h) = M [s, u, 1] with u held. */
static int form_step(LtiInstance *inst, double h, uint32_t mode, double *M) {
    const int N = inst->N;
    exponent_rows(inst, h, mode, N);
    for (int i = 0; i < inst->n; i++) inst->aug[(size_t)i * N + N - 1] = inst->ct[i] * h;
    return exponential_rows(inst, N, 0, N, M);
}

/* D (n x 2m) of `mode` over h: what inputs moving along u' t + u'' t^2 / 2 add. */
static int form_derivative(LtiInstance *inst, double h, uint32_t mode, double *D) {
    const int n = inst->n, m = inst->m, K = inst->K;
    exponent_rows(inst, h, mode, K);
    for (int j = 0; j < 2 * m; j++)  /* d(u)/dt = u', d(u')/dt = u'' */
        inst->aug[(size_t)(n + j) * K + n + m + j] = h;
    return exponential_rows(inst, K, n + m, 2 * m, D);
}

/* The step (kind KIND_STEP) or derivative matrix of (h, mode): from the cache, else formed
 * (kept in the least recently used slot unless `keep` is 0).  NULL with the reason set. */
static const double *matrix_for(LtiInstance *inst, int kind, double h, uint32_t mode, int keep) {
    CacheSlot *slots = inst->cache[kind], *oldest = NULL;
    inst->clock++;
    for (int k = 0; k < LTI_CACHE_SLOTS; k++) {
        if (slots[k].valid && slots[k].h == h && slots[k].mode == mode) {
            slots[k].used = inst->clock;
            return slots[k].matrix;
        }
        if (!oldest || (oldest->valid && (!slots[k].valid || slots[k].used < oldest->used)))
            oldest = &slots[k];  /* an empty slot first, else the least recently used */
    }
    keep = keep && !inst->cache_off;
    double *out = keep ? oldest->matrix : inst->scratch[kind];
    if (keep) oldest->valid = 0;  /* until it holds the new matrix */
    int failed = kind == KIND_STEP ? form_step(inst, h, mode, out)
                                   : form_derivative(inst, h, mode, out);
    if (failed) return NULL;
    if (keep) *oldest = (CacheSlot){1, h, mode, inst->clock, out};
    return out;
}

/* ------------------------------------------------------------------ contact modes */

static void matvec(int rows, int cols, const double *M, const double *x, double *y) {
    for (int i = 0; i < rows; i++) {
        const double *r = M + (size_t)i * cols;
        double sum = 0.0;
        for (int j = 0; j < cols; j++) sum += r[j] * x[j];
        y[i] = sum;
    }
}

static uint32_t mode_from_loads(const LtiInstance *inst, const double *loads) {
    uint32_t mode = 0;
    for (int k = 0; k < inst->nc; k++) mode |= (uint32_t)(loads[k] < 0.0) << k;
    return mode;
}

/* The mode a state (in w) is in: a contact is open while its would-be load is negative. */
static uint32_t mode_of(const LtiInstance *inst, const double *w) {
    double loads[LTI_MAX_CONTACTS];
    matvec(inst->nc, inst->N, inst->G, w, loads);
    return mode_from_loads(inst, loads);
}

/* mode_of w with its inputs moved s along their polynomial d (NULL: held). */
static uint32_t mode_after(const LtiInstance *inst, double s, const double *d) {
    if (!d) return mode_of(inst, inst->w);
    const int n = inst->n, m = inst->m, N = inst->N;
    double loads[LTI_MAX_CONTACTS];
    const double half = 0.5 * s * s;
    matvec(inst->nc, N, inst->G, inst->w, loads);
    for (int k = 0; k < inst->nc; k++) {
        const double *g = inst->G + (size_t)k * N + n;
        double sum = 0.0;
        for (int j = 0; j < m; j++) sum += g[j] * (d[j] * s + d[m + j] * half);
        loads[k] += sum;
    }
    return mode_from_loads(inst, loads);
}

/* The state after h from w in `mode` into out (inputs along d from w's, or held). */
static int piece(LtiInstance *inst, double h, uint32_t mode, const double *d, int keep,
                 double *out) {
    const double *M = matrix_for(inst, KIND_STEP, h, mode, keep);
    if (!M) return -1;
    matvec(inst->n, inst->N, M, inst->w, out);
    if (!d) return 0;
    const double *D = matrix_for(inst, KIND_DERIVATIVE, h, mode, keep);
    if (!D) return -1;
    for (int i = 0; i < inst->n; i++) {
        const double *r = D + (size_t)i * 2 * inst->m;
        double sum = 0.0;
        for (int j = 0; j < 2 * inst->m; j++) sum += r[j] * d[j];
        out[i] += sum;
    }
    return 0;
}

/* Move w's inputs and d along the polynomial by s (the start of the next piece). */
static void shift_inputs(LtiInstance *inst, double s, double *d) {
    const int n = inst->n, m = inst->m;
    const double half = 0.5 * s * s;
    for (int j = 0; j < m; j++) {
        inst->w[n + j] += d[j] * s + d[m + j] * half;
        d[j] += d[m + j] * s;
    }
}

/* The instant in (0, rest] at which the mode first differs from `mode`, by bisection from
 * the state `start` to LTI_EVENT_TOLERANCE * H; leaves the state there in w and returns the
 * instant (-1 when a step matrix fails). */
static double locate_switch(LtiInstance *inst, double rest, double H, uint32_t mode,
                            const double *d) {
    const int n = inst->n;
    double lo = 0.0, hi = rest;
    memcpy(inst->s_hi, inst->next, sizeof(double) * n);
    while (hi - lo > LTI_EVENT_TOLERANCE * H) {
        double mid = 0.5 * (lo + hi);
        memcpy(inst->w, inst->start, sizeof(double) * n);
        if (piece(inst, mid, mode, d, 0, inst->s_mid)) return -1.0;
        memcpy(inst->w, inst->s_mid, sizeof(double) * n);
        if (mode_after(inst, mid, d) == mode) {
            lo = mid;
        } else {
            hi = mid;
            memcpy(inst->s_hi, inst->s_mid, sizeof(double) * n);
        }
    }
    memcpy(inst->w, inst->s_hi, sizeof(double) * n);
    return hi;
}

/* The step as exact pieces between contact switches: w holds the start state and the
 * inputs, d (NULL: held) their derivatives, moved along each piece.  The end state goes to
 * next and w, the end mode to the instance. */
static int step_with_switches(LtiInstance *inst, double H, double *d) {
    const int n = inst->n;
    double done = 0.0;
    uint32_t mode = inst->mode;
    for (int event = 0; event < LTI_MAX_EVENTS; event++) {
        double rest = H - done;
        memcpy(inst->start, inst->w, sizeof(double) * n);
        if (piece(inst, rest, mode, d, 1, inst->next)) return -1;
        memcpy(inst->w, inst->next, sizeof(double) * n);
        if (mode_after(inst, rest, d) == mode) return 0;
        double at = locate_switch(inst, rest, H, mode, d);
        if (at < 0.0) return -1;
        done += at;
        if (d) shift_inputs(inst, at, d);
        mode = mode_of(inst, inst->w);
        set_mode(inst, mode);
        if (H - done <= LTI_EVENT_TOLERANCE * H) {
            memcpy(inst->next, inst->s_hi, sizeof(double) * n);
            return 0;
        }
    }
    /* Still switching (a contact chattering faster than this): the rest in today's mode. */
    double rest = H - done;
    if (piece(inst, rest, mode, d, 1, inst->next)) return -1;
    memcpy(inst->w, inst->next, sizeof(double) * n);
    set_mode(inst, mode_after(inst, rest, d));
    return 0;
}

/* ------------------------------------------------------------------ steps */

static int any_crossing(const LtiInstance *inst, uint32_t mode) {
    return mode_of(inst, inst->w) != mode;
}

/* TruckStepper.advance with the inputs (in w) held: the end state into next. */
static int step_held(LtiInstance *inst, double H) {
    if (piece(inst, H, inst->mode, NULL, 1, inst->next)) return -1;
    memcpy(inst->w, inst->next, sizeof(double) * inst->n);
    if (!any_crossing(inst, inst->mode)) return 0;
    memcpy(inst->w, inst->state, sizeof(double) * inst->n);
    return step_with_switches(inst, H, NULL);
}

/* TruckStepper._advance_polynomial: inputs (in w) moving along d. */
static int step_polynomial(LtiInstance *inst, const double *u, const double *d, double H) {
    const int n = inst->n, m = inst->m;
    if (piece(inst, H, inst->mode, d, 1, inst->next)) return -1;
    memcpy(inst->w, inst->next, sizeof(double) * n);
    /* When an input under a contact moves, its would-be load at the step's end counts the
     * inputs there; otherwise the loads of w tell, as for held inputs. */
    int loads_move = 0;
    for (int j = 0; j < m; j++) loads_move |= inst->in_loads[j] && (d[j] != 0.0 || d[m + j] != 0.0);
    int crossing = loads_move ? mode_after(inst, H, d) != inst->mode
                              : any_crossing(inst, inst->mode);
    if (crossing) {
        memcpy(inst->w, inst->state, sizeof(double) * n);
        memcpy(inst->d, d, sizeof(double) * 2 * m);
        if (step_with_switches(inst, H, inst->d)) return -1;
    }
    lti_inputs_after(inst, u, d, H, inst->w + n);
    return 0;
}

static int all_finite(int count, const double *x) {
    for (int i = 0; i < count; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static int all_zero(int count, const double *x) {
    for (int i = 0; i < count; i++)
        if (x[i] != 0.0) return 0;
    return 1;
}

/* The state as it was: w's state and the mode (the matrices go with it). */
static int refuse(LtiInstance *inst, uint32_t mode, int status, const char *reason) {
    memcpy(inst->w, inst->state, sizeof(double) * inst->n);
    set_mode(inst, mode);
    inst->reason = reason;
    return status;
}

int lti_step(LtiInstance *inst, const double *u, const double *d, double H) {
    const int n = inst->n, m = inst->m;
    const uint32_t before = inst->mode;
    if (!(isfinite(H) && H >= 0.0))
        return refuse(inst, before, LTI_ERROR, "the step size is not a finite number >= 0");
    if (!all_finite(m, u)) return refuse(inst, before, LTI_DISCARD, "an input is not finite");
    if (d && !all_finite(2 * m, d))
        return refuse(inst, before, LTI_DISCARD, "an input derivative is not finite");
    if (d && all_zero(2 * m, d)) d = NULL;  /* held: the zero-order hold, bit for bit */
    memcpy(inst->w + n, u, sizeof(double) * m);
    int failed = d ? step_polynomial(inst, u, d, H) : step_held(inst, H);
    if (failed) return refuse(inst, before, LTI_DISCARD, inst->reason);
    if (!all_finite(n, inst->next))
        return refuse(inst, before, LTI_DISCARD, "the state is no longer finite");
    memcpy(inst->state, inst->next, sizeof(double) * n);
    memcpy(inst->w, inst->state, sizeof(double) * n);
    return LTI_OK;
}

void lti_inputs_after(const LtiInstance *inst, const double *u, const double *d, double H,
                      double *u_end) {
    const int m = inst->m;
    const double half = 0.5 * H * H;
    for (int j = 0; j < m; j++) u_end[j] = d ? u[j] + d[j] * H + d[m + j] * half : u[j];
}

/* ------------------------------------------------------------------ outputs */

/* y = C x over the state part, plus the reached inputs' part: C [s, u, 1] without reading an
 * input whose column is zero. */
static void output_product(const LtiInstance *inst, const double *s, const double *u,
                           double constant, double *y) {
    const int n = inst->n, m = inst->m, N = inst->N;
    for (int r = 0; r < inst->n_out; r++) {
        const double *row = inst->Cm + (size_t)r * N;
        double sum = 0.0;
        for (int j = 0; j < n; j++) sum += row[j] * s[j];
        for (int j = 0; j < m; j++)
            if (inst->in_outputs[j]) sum += row[n + j] * u[j];
        y[r] = sum + row[N - 1] * constant;
    }
}

void lti_outputs(const LtiInstance *inst, const double *u, double *out) {
    output_product(inst, inst->state, u, 1.0, out);
}

void lti_output_derivatives(LtiInstance *inst, const double *u, const double *d,
                            double *first, double *second) {
    const int n = inst->n, m = inst->m;
    double *ds = inst->ds, *d2s = inst->d2s;
    for (int i = 0; i < n; i++) {
        double a = 0.0, b = 0.0;
        for (int j = 0; j < n; j++) a += inst->Am[i * n + j] * inst->state[j];
        for (int j = 0; j < m; j++) b += inst->Bm[i * m + j] * u[j];
        ds[i] = a + b + inst->cm[i];
    }
    for (int i = 0; i < n; i++) {
        double a = 0.0, b = 0.0;
        for (int j = 0; j < n; j++) a += inst->Am[i * n + j] * ds[j];
        if (d)
            for (int j = 0; j < m; j++) b += inst->Bm[i * m + j] * d[j];
        d2s[i] = a + b;
    }
    output_product(inst, ds, d ? d : inst->zeros, 0.0, first);
    output_product(inst, d2s, d ? d + m : inst->zeros, 0.0, second);
}

/* ------------------------------------------------------------------ events */

/* The mode after a trial step of s (undone), or -1 when the step leaves the domain. */
static int64_t mode_after_trial(LtiInstance *inst, const double *u, double s, double *saved) {
    const uint32_t mode = inst->mode;
    memcpy(saved, inst->state, sizeof(double) * inst->n);
    int status = lti_step(inst, u, NULL, s);
    int64_t after = status == LTI_OK ? (int64_t)inst->mode : -1;
    memcpy(inst->state, saved, sizeof(double) * inst->n);
    memcpy(inst->w, saved, sizeof(double) * inst->n);
    set_mode(inst, mode);
    return after;
}

double lti_first_event(LtiInstance *inst, const double *u, double H) {
    const char *reason = inst->reason;
    double *saved = inst->trial;
    const int64_t now = inst->mode;
    int64_t after = mode_after_trial(inst, u, H, saved);
    double lo = 0.0, hi = H;
    if (after >= 0 && after != now) {
        inst->cache_off = 1;  /* the midpoints' matrices are never asked for again */
        while (hi - lo > LTI_EVENT_TIME_TOLERANCE) {
            double mid = 0.5 * (lo + hi);
            if (mode_after_trial(inst, u, mid, saved) == now) lo = mid;
            else hi = mid;
        }
        inst->cache_off = 0;
    }
    inst->reason = reason;
    return hi;
}

/* ------------------------------------------------------------------ state */

void lti_get_state(const LtiInstance *inst, double *state) {
    memcpy(state, inst->state, sizeof(double) * inst->n);
}

int lti_set_state(LtiInstance *inst, const double *state, const double *u) {
    const double bound = inst->model->max_state_magnitude;
    for (int i = 0; i < inst->n; i++)
        if (!isfinite(state[i]) || (bound > 0.0 && fabs(state[i]) > bound)) {
            inst->reason = bound > 0.0 ? "a state value is not finite or beyond the model's bound"
                                       : "a state value is not finite";
            return LTI_ERROR;
        }
    if (u && !all_finite(inst->m, u)) {
        inst->reason = "an input is not finite";
        return LTI_ERROR;
    }
    memcpy(inst->state, state, sizeof(double) * inst->n);
    memcpy(inst->w, state, sizeof(double) * inst->n);
    if (u) memcpy(inst->w + inst->n, u, sizeof(double) * inst->m);
    set_mode(inst, mode_of(inst, inst->w));
    return LTI_OK;
}

uint32_t lti_mode(const LtiInstance *inst) {
    return inst->mode;
}

int lti_restore(LtiInstance *inst, const double *state, uint32_t mode) {
    if (inst->nc < 32 && mode >> inst->nc) {
        inst->reason = "the contact mode names contacts the model does not have";
        return LTI_ERROR;
    }
    for (int i = 0; i < inst->n; i++)
        if (!isfinite(state[i])) {
            inst->reason = "a state value is not finite";
            return LTI_ERROR;
        }
    memcpy(inst->state, state, sizeof(double) * inst->n);
    memcpy(inst->w, state, sizeof(double) * inst->n);
    set_mode(inst, mode);
    return LTI_OK;
}

const char *lti_reason(const LtiInstance *inst) {
    return inst->reason;
}
