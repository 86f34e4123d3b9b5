/* The pneumatic stepper's choice of its fixed RK4 sub-step, in C: the network's fastest time
 * constant at rest, the stable sub-step it allows, the cap on max_substep and the sub-step
 * count of a communication step.  The same operations in the same order as
 * pneumaroll.time_constants (fastest_time_constant, stable_substep) and
 * pneumaroll.stepper.PneumaticStepper (__init__'s cap, step's count), on the compiled kernel's
 * pr_derivatives (pneumaroll.kernel_c); physics-free: the network enters only through the
 * derivatives function, its constants and the state indices the caller passes.
 *
 * The constants (PR_SUBSTEP_PER_TIME_CONSTANT ...) come from substep_constants.h, which the
 * FMU build writes from the Python values (pneumaroll.fmus.builder.native_constants): one home
 * for each.  Every entry point is reentrant: no state outside its arguments and stack. */
#ifndef PNEUMAROLL_SUBSTEP_H
#define PNEUMAROLL_SUBSTEP_H

#include "eigen.h"

/* The compiled kernel's pr_derivatives: dy/dt at state y and compressions x (arrivals and
 * guess NULL: no transport-delay arrivals, cold junction solves); returns 0 on success. */
typedef int (*PrDerivatives)(const double *K, const double *y, const double *x, double *dy,
                             const double *arrivals, const double *guess);

/* Results: the eigenvalue statuses of eigen.h, and these. */
enum {
    PR_SUBSTEP_OK = PR_EIGEN_OK,
    PR_SUBSTEP_BAD_STATES = 10,         /* a state index outside 0..n_state-1, or n_state < 1 */
    PR_SUBSTEP_DERIVATIVES_FAILED = 11, /* the derivatives function returned nonzero */
    PR_SUBSTEP_BAD_STEP = 12,           /* a step or max_substep not positive and finite */
    PR_SUBSTEP_TOO_MANY = 13            /* more sub-steps than an int holds */
};

/* Doubles of work space pr_fastest_time_constant needs for a state of n_state values. */
#define PR_TIME_CONSTANT_WORK(n_state) (2 * (n_state))

/* The shortest time constant [s] of the states listed in states[0..n-1] (the air masses, and
 * the airsprings' temperatures with the heat model) at the static state y0 (n_state values),
 * compressions zero: 1 / the spectral radius of their Jacobian by central differences of
 * relative step PR_JACOBIAN_PERTURBATION; INFINITY when nothing moves (radius 0 or n == 0).
 * work: PR_TIME_CONSTANT_WORK(n_state) doubles. */
int pr_fastest_time_constant(PrDerivatives derivatives, const double *K, const double *y0,
                             int n_state, const int *states, int n, double *work,
                             double *time_constant);

/* The largest RK4 sub-step [s] the stepper takes for a network of this fastest time constant:
 * PR_SUBSTEP_PER_TIME_CONSTANT time constants. */
double pr_stable_substep(double time_constant);

/* The stepper's max_substep: the parameter max_substep capped by the stable sub-step, unless
 * the sub-steps are error-controlled (substep_tolerance != 0) or the stable sub-step is
 * shorter than PR_SHORTEST_CAPPED_SUBSTEP (then an unstable step is refused by a discard). */
double pr_capped_max_substep(double max_substep, double stable_substep,
                             double substep_tolerance);

/* The number of fixed sub-steps of a communication step H: ceil(H / max_substep) less a
 * slack of PR_SUBSTEP_COUNT_SLACK (a ratio a rounding above a whole number takes that whole
 * number), at least 1. */
int pr_substep_count(double H, double max_substep, int *count);

/* One line naming a status of the entry points above (for the FMU's logger). */
const char *pr_substep_status_message(int status);

#endif
