/* The pneumatic stepper's error-controlled RK4 sub-steps, in C: one communication step covered
 * by sub-steps whose local error, estimated by step doubling, is within a tolerance.  The same
 * operations in the same order as pneumaroll.stepper.PneumaticStepper._controlled_substeps
 * (its constants from substep_constants.h, written from the Python values), on the compiled
 * kernel's pr_substep (pneumaroll.kernel_c); physics-free: the network enters only through the
 * sub-step function, its constants and the error scales the caller passes
 * (pneumaroll.stepper._error_scales, generated).  Reentrant: no state outside the arguments. */
#ifndef PNEUMAROLL_CONTROLLED_H
#define PNEUMAROLL_CONTROLLED_H

/* The compiled kernel's pr_substep: one RK4 sub-step of h starting off into the step along
 * x0 + v s + acc s^2 / 2; writes y_new (and the departures of delayed hoses, when arrivals is
 * given), updates the junction guesses pj, dpj in place. */
typedef int (*PrSubstep)(const double *K, const double *y, const double *x0, const double *v,
                         const double *acc, double off, double h, const double *arrivals,
                         double *pj, double *dpj, double *y_new, double *departures);

/* The network a controlled step moves: its kernel, the kernel's constants, sizes. */
typedef struct {
    PrSubstep substep;
    const double *K;
    int n_state;     /* state values */
    int n_junctions; /* junction guesses in pj and dpj */
    const double *inv_scale; /* per state, 1 / the magnitude its error is measured against */
} PrControlledNetwork;

enum {
    PR_CONTROLLED_OK = 0,
    PR_CONTROLLED_NOT_FINITE = 1 /* a trial's error estimate is not finite (*h_failed: its length) */
};

/* Doubles of work space pr_controlled_step needs. */
#define PR_CONTROLLED_WORK(n_state, n_junctions) (3 * (n_state) + 4 * (n_junctions) + 4)

/* Cover a step of H (> 0) from the state y (with its junction guesses pj, dpj, all updated in
 * place) by sub-steps of at most max_substep, each trial one sub-step of h and two of h / 2
 * from the same state, the halves kept when |y_half - y_full| / 15, scaled, is within tol or
 * h is at most PR_MIN_SUBSTEP.  *h_next: the first sub-step tried (0: none yet), on return
 * the next step's.  *trials: kernel calls added (three a trial).  On PR_CONTROLLED_NOT_FINITE
 * y, pj, dpj and *h_next are partly advanced: the caller restores its copy. */
int pr_controlled_step(const PrControlledNetwork *net, double *y, double *pj, double *dpj,
                       const double *x0, const double *v, const double *acc, double H,
                       double tol, double max_substep, double *h_next, double *work,
                       long *trials, double *h_failed);

#endif
