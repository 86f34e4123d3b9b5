/* Scaling and squaring after Higham 2005, Algorithm 2.3 (see expm.h).
 *
 * The degree m of the diagonal Pade approximant r_m is the smallest of 3, 5, 7, 9 whose
 * theta_m bounds ||A||_1 (then r_m(A) is exp(A) to unit roundoff in exact arithmetic, with no
 * scaling); beyond theta_9 the matrix is scaled by 2^-s until ||A||_1 <= theta_13, r_13 taken
 * and squared s times.  Written with -ffp-contract=off in mind: no fused multiply-add, so
 * every platform rounds the same. */
#include "expm.h"

#include <math.h>
#include <string.h>

/* theta_m of Higham 2005, Table 2.3 (double precision): ||A||_1 up to which r_m suffices. */
static const double THETA[5] = {1.495585217958292e-2, 2.539398330063230e-1,
                                9.504178996162932e-1, 2.097847961257068e0,
                                5.371920351148152e0};
static const int DEGREE[5] = {3, 5, 7, 9, 13};

/* The Pade coefficients b_0..b_m of r_m = q_m(A)^-1 p_m(A) (Higham 2005, eq. 2.2 and the
 * values of its Algorithm 2.3). */
static const double B3[4] = {120., 60., 12., 1.};
static const double B5[6] = {30240., 15120., 3360., 420., 30., 1.};
static const double B7[8] = {17297280., 8648640., 1995840., 277200., 25200., 1512., 56., 1.};
static const double B9[10] = {17643225600., 8821612800., 2075673600., 302702400., 30270240.,
                              2162160., 110880., 3960., 90., 1.};
static const double B13[14] = {64764752532480000., 32382376266240000., 7771770303897600.,
                               1187353796428800., 129060195264000., 10559470521600.,
                               670442572800., 33522128640., 1323241920., 40840800., 960960.,
                               16380., 182., 1.};

/* The most squarings accepted: 2^1000 times theta_13 is beyond any matrix a step makes. */
#define MAX_SQUARINGS 1000
/* Below this ||A||_1 the unscaled A^6 cannot overflow, so the powers computed while choosing
 * the degree are scaled instead of formed again. */
#define POWERS_REUSED_BELOW 1e40

/* Buffers in the work space, each n x n. */
enum { W_SCALED, W_A2, W_A4, W_A6, W_A8, W_U, W_V, W_T, W_COUNT };

size_t expm_work_doubles(int n) {
    return (size_t)W_COUNT * (size_t)n * (size_t)n;
}

void matmul(int n, const double *A, const double *B, double *C) {
    /* i-k-j order: the inner loop runs along rows of B and C (contiguous, vectorisable). */
    for (int i = 0; i < n; i++) {
        double *c = C + (size_t)i * n;
        for (int j = 0; j < n; j++) c[j] = 0.0;
        for (int k = 0; k < n; k++) {
            const double a = A[(size_t)i * n + k];
            if (a == 0.0) continue;  /* the augmented matrices are mostly zeros */
            const double *b = B + (size_t)k * n;
            for (int j = 0; j < n; j++) c[j] += a * b[j];
        }
    }
}

static double norm1(int n, const double *A) {
    double best = 0.0;
    for (int j = 0; j < n; j++) {
        double sum = 0.0;
        for (int i = 0; i < n; i++) sum += fabs(A[(size_t)i * n + j]);
        if (isnan(sum)) return sum;  /* for the caller to see */
        if (sum > best) best = sum;
    }
    return best;
}

/* out = sum_k coef[k] * P[k] + coef_identity * I over `count` n x n matrices. */
static void combine(int n, int count, const double *const *P, const double *coef,
                    double coef_identity, double *out) {
    const size_t nn = (size_t)n * n;
    for (size_t e = 0; e < nn; e++) {
        double sum = 0.0;
        for (int k = 0; k < count; k++) sum += coef[k] * P[k][e];
        out[e] = sum;
    }
    for (int i = 0; i < n; i++) out[(size_t)i * n + i] += coef_identity;
}

/* U (odd part, A times the even polynomial) and V (even part) of r_m for m = 3, 5, 7, 9, from
 * the powers A^2, A^4, ..., A^(m-1) (Higham 2005, eq. 2.10 evaluated directly). */
static void pade_low(int n, int m, const double *A, double *const *powers, double *U,
                     double *V, double *T) {
    const double *b = m == 3 ? B3 : m == 5 ? B5 : m == 7 ? B7 : B9;
    const double *P[4];
    double odd[4], even[4];
    int count = (m - 1) / 2;  /* powers A^2 .. A^(m-1) */
    for (int k = 0; k < count; k++) {
        P[k] = powers[k];
        odd[k] = b[2 * k + 3];
        even[k] = b[2 * k + 2];
    }
    combine(n, count, P, odd, b[1], T);
    matmul(n, A, T, U);
    combine(n, count, P, even, b[0], V);
}

/* U and V of r_13 with the six-multiplication scheme of Higham 2005, eq. 2.11. */
static void pade13(int n, const double *A, const double *A2, const double *A4,
                   const double *A6, double *U, double *V, double *T) {
    const double *b = B13;
    const double *P[3] = {A2, A4, A6};
    const double high_odd[3] = {b[9], b[11], b[13]}, low_odd[3] = {b[3], b[5], b[7]};
    const double high_even[3] = {b[8], b[10], b[12]}, low_even[3] = {b[2], b[4], b[6]};
    const size_t nn = (size_t)n * n;
    combine(n, 3, P, high_odd, 0.0, T);
    matmul(n, A6, T, V);                    /* V as scratch: A6 (b13 A6 + b11 A4 + b9 A2) */
    combine(n, 3, P, low_odd, b[1], T);
    for (size_t e = 0; e < nn; e++) T[e] += V[e];
    matmul(n, A, T, U);
    combine(n, 3, P, high_even, 0.0, T);
    matmul(n, A6, T, V);
    combine(n, 3, P, low_even, b[0], T);
    for (size_t e = 0; e < nn; e++) V[e] += T[e];
}

int lu_factor(int n, double *M, int *pivots) {
    for (int k = 0; k < n; k++) {
        int p = k;
        double big = fabs(M[(size_t)k * n + k]);
        for (int i = k + 1; i < n; i++) {
            double v = fabs(M[(size_t)i * n + k]);
            if (v > big) { big = v; p = i; }
        }
        pivots[k] = p;
        if (big == 0.0) return -1;
        if (p != k) {
            double *a = M + (size_t)k * n, *b = M + (size_t)p * n;
            for (int j = 0; j < n; j++) { double t = a[j]; a[j] = b[j]; b[j] = t; }
        }
        const double *row_k = M + (size_t)k * n;
        for (int i = k + 1; i < n; i++) {
            double *row_i = M + (size_t)i * n;
            double l = row_i[k] / row_k[k];
            row_i[k] = l;
            if (l == 0.0) continue;
            for (int j = k + 1; j < n; j++) row_i[j] -= l * row_k[j];
        }
    }
    return 0;
}

void lu_solve(int n, const double *LU, const int *pivots, int k, double *R) {
    for (int i = 0; i < n; i++) {  /* the row exchanges, in the factorisation's order */
        int p = pivots[i];
        if (p != i) {
            double *a = R + (size_t)i * k, *b = R + (size_t)p * k;
            for (int j = 0; j < k; j++) { double t = a[j]; a[j] = b[j]; b[j] = t; }
        }
    }
    for (int i = 0; i < n; i++) {  /* L y = P r, row by row (rows of R are contiguous) */
        double *r = R + (size_t)i * k;
        for (int q = 0; q < i; q++) {
            double l = LU[(size_t)i * n + q];
            if (l == 0.0) continue;
            const double *y = R + (size_t)q * k;
            for (int j = 0; j < k; j++) r[j] -= l * y[j];
        }
    }
    for (int i = n - 1; i >= 0; i--) {  /* U x = y */
        double *r = R + (size_t)i * k;
        for (int q = i + 1; q < n; q++) {
            double u = LU[(size_t)i * n + q];
            if (u == 0.0) continue;
            const double *x = R + (size_t)q * k;
            for (int j = 0; j < k; j++) r[j] -= u * x[j];
        }
        double d = LU[(size_t)i * n + i];
        for (int j = 0; j < k; j++) r[j] /= d;
    }
}

/* E = (V - U)^-1 (V + U); V - U is overwritten by its factors. */
static int pade_solve(int n, double *U, double *V, double *E, int *pivots) {
    const size_t nn = (size_t)n * n;
    for (size_t e = 0; e < nn; e++) {
        double u = U[e], v = V[e];
        E[e] = v + u;
        V[e] = v - u;
    }
    if (lu_factor(n, V, pivots) != 0) return EXPM_SINGULAR;
    lu_solve(n, V, pivots, n, E);
    return EXPM_OK;
}

int expm(int n, const double *A, double *E, double *work, int *pivots) {
    const size_t nn = (size_t)n * n;
    double *W[W_COUNT];
    for (int k = 0; k < W_COUNT; k++) W[k] = work + (size_t)k * nn;
    const double norm = norm1(n, A);
    if (!isfinite(norm)) return EXPM_NOT_FINITE;
    matmul(n, A, A, W[W_A2]);
    for (int level = 0; level < 4; level++) {
        if (norm > THETA[level]) {
            /* the next degree needs the next even power */
            if (level == 0) matmul(n, W[W_A2], W[W_A2], W[W_A4]);
            if (level == 1) matmul(n, W[W_A2], W[W_A4], W[W_A6]);
            if (level == 2) matmul(n, W[W_A4], W[W_A4], W[W_A8]);
            continue;
        }
        double *powers[4] = {W[W_A2], W[W_A4], W[W_A6], W[W_A8]};
        pade_low(n, DEGREE[level], A, powers, W[W_U], W[W_V], W[W_T]);
        return pade_solve(n, W[W_U], W[W_V], E, pivots);
    }
    /* Degree 13: s = max(0, ceil(log2(||A||_1 / theta_13))); scaling by 2^-s is exact, and so
     * are the even powers' (A/2^s)^(2k) = A^(2k) / 2^(2ks), which reuse the products above. */
    int s = 0;
    if (norm > THETA[4]) {
        double q = ceil(log2(norm / THETA[4]));
        if (q > MAX_SQUARINGS) return EXPM_TOO_LARGE;
        s = (int)q;
    }
    double *As = W[W_SCALED], *A2 = W[W_A2], *A4 = W[W_A4], *A6 = W[W_A6];
    for (size_t e = 0; e < nn; e++) As[e] = ldexp(A[e], -s);
    if (norm < POWERS_REUSED_BELOW) {
        for (size_t e = 0; e < nn; e++) {
            A2[e] = ldexp(A2[e], -2 * s);
            A4[e] = ldexp(A4[e], -4 * s);
            A6[e] = ldexp(A6[e], -6 * s);
        }
    } else {  /* the unscaled powers may have overflowed */
        matmul(n, As, As, A2);
        matmul(n, A2, A2, A4);
        matmul(n, A2, A4, A6);
    }
    pade13(n, As, A2, A4, A6, W[W_U], W[W_V], W[W_T]);
    int status = pade_solve(n, W[W_U], W[W_V], E, pivots);
    if (status != EXPM_OK) return status;
    for (int k = 0; k < s; k++) {
        matmul(n, E, E, W[W_T]);
        memcpy(E, W[W_T], nn * sizeof *E);
    }
    return EXPM_OK;
}
