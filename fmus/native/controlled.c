/* Error-controlled RK4 sub-steps (see controlled.h), operation for operation as
 * pneumaroll.stepper.PneumaticStepper._controlled_substeps computes them, so that a native FMU
 * takes the sub-steps its Python reference takes (tests/test_native_stepping.py). */
#include "controlled.h"

#include <math.h>
#include <string.h>

#include "substep_constants.h"

/* Python's max(a, b) and min(a, b): the first argument unless the second compares greater
 * (smaller); a NaN argument is kept or dropped as Python keeps or drops it. */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

static void copy(double *to, const double *from, int n)
{
    if (n > 0) memcpy(to, from, (size_t)n * sizeof(double));
}

/* max(|a - b| w for each state) as Python's max() of a generator takes it, over 15. */
static double doubling_error(const double *half, const double *full, const double *w, int n)
{
    double worst = fabs(half[0] - full[0]) * w[0];
    for (int k = 1; k < n; k++) {
        const double e = fabs(half[k] - full[k]) * w[k];
        if (e > worst) worst = e;
    }
    return worst / PR_DOUBLING_ERROR_DIVISOR;
}

/* One sub-step of h from s into the step, y and the guesses moved in place. */
static void substep(const PrControlledNetwork *net, double *y, double *pj, double *dpj,
                    const double *x0, const double *v, const double *acc, double s, double h,
                    double *y_new)
{
    net->substep(net->K, y, x0, v, acc, s, h, NULL, pj, dpj, y_new, NULL);
    copy(y, y_new, net->n_state);
}

int pr_controlled_step(const PrControlledNetwork *net, double *y, double *pj, double *dpj,
                       const double *x0, const double *v, const double *acc, double H,
                       double tol, double max_substep, double *h_next, double *work,
                       long *trials, double *h_failed)
{
    const int n = net->n_state, nj = net->n_junctions;
    double *y0 = work, *y_full = y0 + n, *y_new = y_full + n;
    double *pj0 = y_new + n, *dpj0 = pj0 + nj + 1;
    double h = py_min(*h_next != 0.0 ? *h_next : max_substep, max_substep);
    double s = 0.0;
    for (;;) {
        const int last = h >= (H - s) * (1.0 - PR_LAST_SUBSTEP_SLACK);
        const double h_try = last ? H - s : h;
        copy(y0, y, n);
        copy(pj0, pj, nj);
        copy(dpj0, dpj, nj);
        substep(net, y, pj, dpj, x0, v, acc, s, h_try, y_new);
        copy(y_full, y, n);
        copy(y, y0, n);
        copy(pj, pj0, nj);
        copy(dpj, dpj0, nj);
        const double half = 0.5 * h_try;
        substep(net, y, pj, dpj, x0, v, acc, s, half, y_new);
        substep(net, y, pj, dpj, x0, v, acc, s + half, half, y_new);
        *trials += 3;
        const double err = doubling_error(y, y_full, net->inv_scale, n);
        const double factor = err == 0.0 ? PR_CONTROL_MOST_FACTOR
            : py_min(PR_CONTROL_MOST_FACTOR,
                     py_max(PR_CONTROL_LEAST_FACTOR,
                            PR_CONTROL_SAFETY * pow(tol / err, PR_CONTROL_EXPONENT)));
        if (!isfinite(err)) {
            *h_failed = h_try;
            return PR_CONTROLLED_NOT_FINITE;
        }
        const int accepted = err <= tol || h_try <= PR_MIN_SUBSTEP;
        const double h_new = py_min(max_substep, py_max(PR_MIN_SUBSTEP, h_try * factor));
        if (accepted) {
            s += h_try;
            if (last) {
                /* A last sub-step cut short by the step's end says little about the size the
                 * next step can start with. */
                *h_next = py_max(h_new, py_min(h, max_substep));
                return PR_CONTROLLED_OK;
            }
        } else {
            copy(y, y0, n);
            copy(pj, pj0, nj);
            copy(dpj, dpj0, nj);
        }
        h = h_new;
    }
}
