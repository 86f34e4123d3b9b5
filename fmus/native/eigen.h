/* The eigenvalues of a small real nonsymmetric matrix, and its spectral radius.
 *
 * Why here: a native pneumatic FMU caps its RK4 sub-step by the network's fastest time
 * constant, the inverse of the spectral radius of the network's Jacobian at rest
 * (pneumaroll.time_constants, numpy.linalg.eigvals there).  The FMU may need nothing but the
 * C library, so the eigenvalues are computed here: balancing by powers of two, Householder
 * reduction to upper Hessenberg form and the Francis double-shift QR algorithm (Golub & Van
 * Loan, "Matrix Computations", 4th ed., algorithms 7.4.2 and 7.5.2; in the arrangement of
 * EISPACK's balanc, orthes and hqr).  No state outside the call's own stack: reentrant and
 * thread safe. */
#ifndef PNEUMAROLL_EIGEN_H
#define PNEUMAROLL_EIGEN_H

/* Largest order handled: the Jacobian's air masses and airspring temperatures of any layout
 * the stepper compiles stay far below (balanced with the heat model: 8); bounded so that the
 * work matrix lives on the stack (8 KiB), with no allocation that could fail. */
#define PR_EIGEN_MAX_ORDER 32

/* Results of the entry points below. */
typedef enum {
    PR_EIGEN_OK = 0,
    PR_EIGEN_BAD_ORDER = 1,      /* n < 0 or n > PR_EIGEN_MAX_ORDER */
    PR_EIGEN_NOT_FINITE = 2,     /* an entry is NaN or infinite */
    PR_EIGEN_NO_CONVERGENCE = 3  /* the QR iteration did not split off every eigenvalue */
} PrEigenStatus;

/* The n eigenvalues (real parts wr, imaginary parts wi; complex pairs adjacent, positive
 * imaginary part first) of the n x n matrix a (row-major, not modified). */
int pr_eigenvalues(int n, const double *a, double *wr, double *wi);

/* The largest eigenvalue modulus of the n x n matrix a (row-major, not modified); 0 for n == 0
 * (as pneumaroll.time_constants takes an empty Jacobian). */
int pr_spectral_radius(int n, const double *a, double *radius);

/* One line naming a status of the entry points above (for the FMU's logger). */
const char *pr_eigen_status_message(int status);

#endif
