/* The fixed RK4 sub-step of the pneumatic stepper (see substep.h), operation for operation as
 * pneumaroll.time_constants and pneumaroll.stepper compute it, so that a native FMU takes the
 * sub-steps its Python reference takes (tests/test_native_substep.py). */
#include "substep.h"

#include <limits.h>
#include <math.h>
#include <stddef.h>

#include "substep_constants.h"

/* dy/dt of the listed states at y with y[j] set to moved (y[j] restored before return). */
static int listed_rates(PrDerivatives derivatives, const double *K, double *y, int j,
                        double moved, double *dy, const int *states, int n, double *out)
{
    static const double at_rest[4] = {0.0, 0.0, 0.0, 0.0}; /* compressions at design height */
    const double kept = y[j];
    y[j] = moved;
    const int failed = derivatives(K, y, at_rest, dy, NULL, NULL);
    y[j] = kept;
    if (failed)
        return PR_SUBSTEP_DERIVATIVES_FAILED;
    for (int i = 0; i < n; i++)
        out[i] = dy[states[i]];
    return PR_SUBSTEP_OK;
}

/* The Jacobian of the listed states by central differences, column by column as Python
 * builds it: step h = PR_JACOBIAN_PERTURBATION y0[j], y0[j] + h and y0[j] + (-h), then
 * (dy+ - dy-) / (2 h).  jac: n x n, row-major. */
static int jacobian(PrDerivatives derivatives, const double *K, const double *y0, int n_state,
                    const int *states, int n, double *work, double *jac)
{
    double *y = work, *dy = work + n_state;
    double plus[PR_EIGEN_MAX_ORDER], minus[PR_EIGEN_MAX_ORDER];
    for (int k = 0; k < n_state; k++)
        y[k] = y0[k];
    for (int col = 0; col < n; col++) {
        const int j = states[col];
        const double h = PR_JACOBIAN_PERTURBATION * y0[j];
        int status = listed_rates(derivatives, K, y, j, y0[j] + 1.0 * h, dy, states, n, plus);
        if (status == PR_SUBSTEP_OK)
            status = listed_rates(derivatives, K, y, j, y0[j] + -1.0 * h, dy, states, n, minus);
        if (status != PR_SUBSTEP_OK)
            return status;
        for (int row = 0; row < n; row++)
            jac[(size_t)row * (size_t)n + (size_t)col] = (plus[row] - minus[row]) / (2.0 * h);
    }
    return PR_SUBSTEP_OK;
}

int pr_fastest_time_constant(PrDerivatives derivatives, const double *K, const double *y0,
                             int n_state, const int *states, int n, double *work,
                             double *time_constant)
{
    if (n < 0 || n > PR_EIGEN_MAX_ORDER)
        return PR_EIGEN_BAD_ORDER;
    if (n_state < 1)
        return PR_SUBSTEP_BAD_STATES;
    for (int i = 0; i < n; i++)
        if (states[i] < 0 || states[i] >= n_state)
            return PR_SUBSTEP_BAD_STATES;
    double jac[PR_EIGEN_MAX_ORDER * PR_EIGEN_MAX_ORDER];
    int status = jacobian(derivatives, K, y0, n_state, states, n, work, jac);
    double rate = 0.0;
    if (status == PR_SUBSTEP_OK)
        status = pr_spectral_radius(n, jac, &rate);
    if (status != PR_SUBSTEP_OK)
        return status;
    *time_constant = rate == 0.0 ? INFINITY : 1.0 / rate;
    return PR_SUBSTEP_OK;
}

double pr_stable_substep(double time_constant)
{
    return PR_SUBSTEP_PER_TIME_CONSTANT * time_constant;
}

double pr_capped_max_substep(double max_substep, double stable_substep,
                             double substep_tolerance)
{
    /* Error-controlled sub-steps choose their own length; a cap below the shortest one would
     * ask tens of thousands of sub-steps per step. */
    if (substep_tolerance != 0.0 || !(stable_substep >= PR_SHORTEST_CAPPED_SUBSTEP))
        return max_substep;
    return stable_substep < max_substep ? stable_substep : max_substep; /* Python's min() */
}

int pr_substep_count(double H, double max_substep, int *count)
{
    if (!(H > 0.0 && isfinite(H) && max_substep > 0.0 && isfinite(max_substep)))
        return PR_SUBSTEP_BAD_STEP;
    const double n = ceil(H / max_substep - PR_SUBSTEP_COUNT_SLACK);
    if (!(n <= (double)INT_MAX))
        return PR_SUBSTEP_TOO_MANY;
    *count = n < 1.0 ? 1 : (int)n;
    return PR_SUBSTEP_OK;
}

const char *pr_substep_status_message(int status)
{
    switch (status) {
    case PR_SUBSTEP_BAD_STATES:
        return "a state index of the time constant's Jacobian is outside the state vector";
    case PR_SUBSTEP_DERIVATIVES_FAILED:
        return "the network's derivatives failed at its static state";
    case PR_SUBSTEP_BAD_STEP:
        return "a step size or max_substep is not positive and finite";
    case PR_SUBSTEP_TOO_MANY:
        return "the step needs more sub-steps than an int counts";
    default:
        return pr_eigen_status_message(status);
    }
}
