/* The matrix exponential of a small dense matrix: scaling and squaring with Pade approximants
 * after Higham 2005 ("The scaling and squaring method for the matrix exponential revisited",
 * SIAM J. Matrix Anal. Appl. 26(4), Algorithm 2.3), the solve by LU with partial pivoting.
 *
 * Physics-free and allocation-free: the caller owns every buffer (sizes below), so a model
 * that sizes them once at initialisation steps without touching the heap, and two instances
 * in two threads share nothing (no global is written). */
#ifndef PNEUMAROLL_EXPM_H
#define PNEUMAROLL_EXPM_H

#include <stddef.h>

enum { EXPM_OK, EXPM_NOT_FINITE, EXPM_SINGULAR, EXPM_TOO_LARGE };

/* Doubles of work space expm() needs for an n x n matrix. */
size_t expm_work_doubles(int n);

/* E = exp(A) for the n x n row-major A (A and E may not overlap; A is not changed).  work:
 * expm_work_doubles(n) doubles; pivots: n ints.  Returns EXPM_OK, EXPM_NOT_FINITE (A has a
 * NaN or an infinity), EXPM_TOO_LARGE (||A||_1 needs more than 1000 squarings) or
 * EXPM_SINGULAR (the Pade denominator did not factor; not expected for any finite A); E is
 * undefined unless EXPM_OK. */
int expm(int n, const double *A, double *E, double *work, int *pivots);

/* The LU factorisation with partial pivoting of the n x n row-major M, in place (unit lower
 * factor below the diagonal), and the solve of M X = R for the n x k row-major R, in place.
 * lu_factor returns 0, or -1 for an exactly singular M. */
int lu_factor(int n, double *M, int *pivots);
void lu_solve(int n, const double *LU, const int *pivots, int k, double *R);

/* C = A B for the n x n row-major A, B (C overlaps neither). */
void matmul(int n, const double *A, const double *B, double *C);

#endif
