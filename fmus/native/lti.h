/* A linear model with unilateral contacts, stepped exactly: the physics-free runtime of a
 * native FMU whose model is ds/dt = A s + B u + c in each contact mode (the truck of
 * src/pneumaroll/truck.py; docs/native_runtime.md).
 *
 * The model is plain data (LtiModel, filled by a generator from the traced Python model);
 * an instance (LtiInstance) holds the state, the contact mode and the caches of the step
 * matrices.  Everything an instance needs is sized from its model once, at lti_init, in one
 * block the caller provides: a step allocates nothing, and instances share nothing (no
 * global is written), so they run in any number of threads.
 *
 * The algorithm is TruckStepper's (src/pneumaroll/truck_stepper.py) with its tolerances:
 *  - a step of H is the exact zero-order-hold map s+ = M(H) w over w = [s, u, 1], M the first
 *    n rows of exp([[A H, B H, c H], [0, 0, 0]]); with input derivatives d = [u', u''] the
 *    inputs move along u + u' t + u'' t^2 / 2 and the step adds D(H) d, D from
 *    exp([[A H, B H, 0, 0], [0, 0, I H, 0], [0, 0, 0, I H], [0, 0, 0, 0]]);
 *  - contact k is open (its body airborne) while its would-be load g_k = G_k w < 0, G_k the
 *    row contact_rows[k] of the ground output matrix C; when a step would end with a contact
 *    in the wrong mode it is taken again piecewise, each switch located by bisection to
 *    LTI_EVENT_TOLERANCE of the step, at most LTI_MAX_EVENTS switches a step;
 *  - the outputs are C w in the current mode. */
#ifndef PNEUMAROLL_LTI_H
#define PNEUMAROLL_LTI_H

#include <stddef.h>
#include <stdint.h>

/* The statuses: the numbers of the FMI statuses (and of model.h's MODEL_OK ...). */
enum { LTI_OK = 0, LTI_WARNING = 1, LTI_DISCARD = 2, LTI_ERROR = 3 };

/* What an assignment of an open contact writes (the mode's matrices are the ground mode's
 * with the assignments of every open contact applied, in contact order): a SET replaces the
 * entry (an entry one contact alone changes), an ADD adds to it (an entry several contacts
 * change, each its own share: a lash's two sides on one roll row). */
enum { LTI_SET_A, LTI_SET_B, LTI_SET_c, LTI_SET_C, LTI_ADD_A, LTI_ADD_B, LTI_ADD_c, LTI_ADD_C };

typedef struct {
    int which;     /* LTI_SET_A (n x n), LTI_SET_B (n x m), LTI_SET_c (n; col 0) or LTI_SET_C;
                    * LTI_ADD_A ... LTI_ADD_C the same matrices */
    int row, col;  /* the entry; LTI_SET_C's col runs over w = [s, u, 1] (n + m + 1) */
    double value;  /* SET: the entry's value while the contact is open (replaces the ground's);
                    * ADD: what the open contact adds to it */
} LtiAssignment;

typedef struct {
    int n_assignments;
    const LtiAssignment *assignments;
} LtiContact;

#define LTI_MAX_CONTACTS 32  /* a contact mode is a bit mask (bit k: contact k open) */

typedef struct {
    int n, m, n_out, n_contacts;  /* states, inputs, outputs, unilateral contacts */
    const double *A;              /* n x n, row-major: the ground mode (every contact closed) */
    const double *B;              /* n x m */
    const double *c;              /* n: the ground mode's constant term, or NULL for zero */
    const double *C;              /* n_out x (n + m + 1): outputs = C [s, u, 1] */
    const int *contact_rows;      /* n_contacts rows of C: the contacts' loads (closed) */
    const LtiContact *contacts;   /* n_contacts: what each changes while open */
    double max_state_magnitude;   /* lti_set_state refuses |s_i| beyond it (0: no bound) */
} LtiModel;

typedef struct LtiInstance LtiInstance;

#define LTI_EVENT_TOLERANCE 1e-9       /* relative to the step: a switch's instant in a step */
#define LTI_MAX_EVENTS 64              /* switches handled in one step; then its end mode */
#define LTI_EVENT_TIME_TOLERANCE 1e-10 /* [time unit of the model]: lti_first_event */
#define LTI_CACHE_SLOTS 4              /* step matrices kept per kind, by (H, mode) */

/* NULL if the model is well formed, else what is wrong (one line). */
const char *lti_model_problem(const LtiModel *model);

/* Bytes of the instance of `model` (one block, lti_init's memory). */
size_t lti_instance_size(const LtiModel *model);

/* An instance in `memory` of `bytes` (at least lti_instance_size, aligned as malloc aligns;
 * it needs no freeing of its own) at the zero state, the inputs zero, the mode those give.
 * `model` must outlive the instance.  NULL if lti_model_problem says the model is wrong or
 * the memory is too small. */
LtiInstance *lti_init(void *memory, size_t bytes, const LtiModel *model);

/* One exact step of H >= 0 with the inputs u (m values) held, or moving along their
 * polynomial with d = [u' (m), u'' (m)] (NULL or all zero: held).  LTI_OK; LTI_DISCARD
 * when an input, a derivative or the end state is not finite, or a step matrix cannot be
 * formed; LTI_ERROR for an H that is not finite and >= 0.  On any status but LTI_OK the state
 * and the mode are as before the call, and lti_reason says why. */
int lti_step(LtiInstance *inst, const double *u, const double *d, double H);

/* The inputs at the end of a step of H along their polynomial (u_end: m values). */
void lti_inputs_after(const LtiInstance *inst, const double *u, const double *d, double H,
                      double *u_end);

/* The outputs (n_out) at the current state and mode with the inputs u.  An input whose
 * column of C is zero in every mode is not read (an infinite one does not make NaN). */
void lti_outputs(const LtiInstance *inst, const double *u, double *out);

/* The outputs' first and second time derivatives (n_out each) at the current state and mode,
 * the inputs u and their derivatives d (as lti_step; NULL: held): exact, from
 * ds/dt = A s + B u + c and d2s/dt2 = A ds/dt + B u' (the instance's scratch: not const). */
void lti_output_derivatives(LtiInstance *inst, const double *u, const double *d,
                            double *first, double *second);

/* The time from now to the first contact switch within H with the inputs u held, found by
 * bisection on trial steps (each undone) to LTI_EVENT_TIME_TOLERANCE; H when there is none
 * (or the step leaves the model's domain).  The state and mode are unchanged. */
double lti_first_event(LtiInstance *inst, const double *u, double H);

/* The state (n values). */
void lti_get_state(const LtiInstance *inst, double *state);

/* Replace the state; the mode becomes the one the state gives (a contact open while its
 * would-be load is negative) with the inputs u (NULL: those of the last step).  LTI_ERROR
 * with the reason for a value that is not finite or beyond max_state_magnitude. */
int lti_set_state(LtiInstance *inst, const double *state, const double *u);

/* The contact mode (bit k: contact k open), and a state restored with its mode (an FMU state
 * taken with lti_get_state and lti_mode; LTI_ERROR for bits beyond the contacts). */
uint32_t lti_mode(const LtiInstance *inst);
int lti_restore(LtiInstance *inst, const double *state, uint32_t mode);

/* Why the last call that did not return LTI_OK did not (a string literal; "" if none). */
const char *lti_reason(const LtiInstance *inst);

#endif
