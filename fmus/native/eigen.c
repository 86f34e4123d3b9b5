/* Eigenvalues of a small real nonsymmetric matrix (see eigen.h): balance, reduce to upper
 * Hessenberg form, then run the Francis double-shift QR algorithm until every eigenvalue has
 * split off.  The steps follow EISPACK's balanc (scaling only), orthes and hqr, which are
 * Golub & Van Loan's algorithms 7.4.2 and 7.5.2 with the deflation and exceptional-shift rules
 * that make them robust; LAPACK's dgeev (behind numpy.linalg.eigvals) does the same in its own
 * arrangement, so the two agree to rounding (tests/test_native_substep.py). */
#include "eigen.h"

#include <math.h>
#include <stddef.h>

/* QR iterations allowed per eigenvalue on average, as EISPACK's hqr (30 n in all); a test
 * build lowers it to reach the failure path. */
#ifndef PR_EIGEN_ITERATIONS_PER_ORDER
#define PR_EIGEN_ITERATIONS_PER_ORDER 30
#endif

typedef double Matrix[PR_EIGEN_MAX_ORDER][PR_EIGEN_MAX_ORDER];

/* Scale rows and columns by powers of two until each row and its column have about the same
 * norm.  Why: QR's rounding errors are relative to the matrix norm, and the pneumatic
 * Jacobian mixes air masses (grams) with temperatures (hundreds of kelvin); balancing shrinks
 * the norm without changing an eigenvalue (a power-of-two scaling is exact). */
static void balance(int n, Matrix a)
{
    const double radix = 2.0, radix2 = radix * radix;
    int converged = 0;
    while (!converged) {
        converged = 1;
        for (int i = 0; i < n; i++) {
            double c = 0.0, r = 0.0;
            for (int j = 0; j < n; j++) {
                if (j != i) {
                    c += fabs(a[j][i]);
                    r += fabs(a[i][j]);
                }
            }
            if (c == 0.0 || r == 0.0)
                continue; /* an isolated eigenvalue: nothing to balance against */
            if (!isfinite(c + r))
                continue; /* norms beyond a double: the scaling loops would not end */
            const double s = c + r;
            double f = 1.0, g = r / radix;
            while (c < g) {
                f *= radix;
                c *= radix2;
            }
            g = r * radix;
            while (c >= g) {
                f /= radix;
                c /= radix2;
            }
            if ((c + r) / f < 0.95 * s) { /* only a worthwhile gain, so that it ends */
                converged = 0;
                for (int j = 0; j < n; j++)
                    a[i][j] /= f;
                for (int j = 0; j < n; j++)
                    a[j][i] *= f;
            }
        }
    }
}

/* Householder reduction to upper Hessenberg form, a = Q^T a Q (orthogonal similarity:
 * backward stable).  Column k below its subdiagonal is annihilated by the reflector
 * I - u u^T / h; the entries below the subdiagonal are set to zero. */
static void hessenberg(int n, Matrix a)
{
    double u[PR_EIGEN_MAX_ORDER];
    for (int m = 1; m < n - 1; m++) {
        double scale = 0.0;
        for (int i = m; i < n; i++)
            scale += fabs(a[i][m - 1]);
        if (scale == 0.0)
            continue; /* the column is already reduced */
        double h = 0.0;
        for (int i = n - 1; i >= m; i--) { /* scaled, so that the squares neither overflow nor underflow */
            u[i] = a[i][m - 1] / scale;
            h += u[i] * u[i];
        }
        const double g = -copysign(sqrt(h), u[m]);
        h -= u[m] * g;
        u[m] -= g;
        for (int j = m; j < n; j++) { /* from the left: (I - u u^T / h) a */
            double f = 0.0;
            for (int i = n - 1; i >= m; i--)
                f += u[i] * a[i][j];
            f /= h;
            for (int i = m; i < n; i++)
                a[i][j] -= f * u[i];
        }
        for (int i = 0; i < n; i++) { /* from the right: a (I - u u^T / h) */
            double f = 0.0;
            for (int j = n - 1; j >= m; j--)
                f += u[j] * a[i][j];
            f /= h;
            for (int j = m; j < n; j++)
                a[i][j] -= f * u[j];
        }
        a[m][m - 1] = scale * g;
        for (int i = m + 1; i < n; i++)
            a[i][m - 1] = 0.0;
    }
}

/* The working rows and columns of the active block l..en of the Hessenberg matrix. */
typedef struct {
    int l, en;
} Block;

/* The shift polynomial's first column (p, q, r) started at row m, the lowest row above which
 * two consecutive subdiagonal entries are negligible (the step may start there: hqr's test). */
static int shift_start(Matrix h, Block b, double x, double y, double w, double pqr[3])
{
    int m;
    for (m = b.en - 2; m >= b.l; m--) {
        const double zz = h[m][m];
        double r = x - zz, s = y - zz;
        double p = (r * s - w) / h[m + 1][m] + h[m][m + 1];
        double q = h[m + 1][m + 1] - zz - r - s;
        r = h[m + 2][m + 1];
        s = fabs(p) + fabs(q) + fabs(r);
        pqr[0] = p / s;
        pqr[1] = q / s;
        pqr[2] = r / s;
        if (m == b.l)
            break;
        const double tst1 = fabs(pqr[0]) * (fabs(h[m - 1][m - 1]) + fabs(zz)
                                            + fabs(h[m + 1][m + 1]));
        if (tst1 + fabs(h[m][m - 1]) * (fabs(pqr[1]) + fabs(pqr[2])) == tst1)
            break;
    }
    return m;
}

/* Apply one 3x3 (or, in the last row, 2x2) reflector at row k to rows k.. and columns ..k+3
 * of the active block: the bulge chase of the implicit double-shift step. */
static void apply_reflector(Matrix h, Block b, int k, int last, const double v[3],
                            const double qr[2])
{
    const double x = v[0], y = v[1], zz = v[2], q = qr[0], r = qr[1];
    for (int j = k; j <= b.en; j++) {
        double p = h[k][j] + q * h[k + 1][j];
        if (!last) {
            p += r * h[k + 2][j];
            h[k + 2][j] -= p * zz;
        }
        h[k][j] -= p * x;
        h[k + 1][j] -= p * y;
    }
    const int top = b.en < k + 3 ? b.en : k + 3;
    for (int i = b.l; i <= top; i++) {
        double p = x * h[i][k] + y * h[i][k + 1];
        if (!last) {
            p += zz * h[i][k + 2];
            h[i][k + 2] -= p * r;
        }
        h[i][k] -= p;
        h[i][k + 1] -= p * q;
    }
}

/* One implicit Francis double-shift QR step on the active block, shifts the eigenvalues of
 * its trailing 2x2 (x, y, w: its diagonal and the product of its off-diagonal). */
static void double_shift_step(Matrix h, Block b, double x, double y, double w)
{
    double pqr[3];
    const int m = shift_start(h, b, x, y, w, pqr);
    for (int i = m + 2; i <= b.en; i++) { /* clear what the previous step's bulge left */
        h[i][i - 2] = 0.0;
        if (i != m + 2)
            h[i][i - 3] = 0.0;
    }
    double p = pqr[0], q = pqr[1], r = pqr[2];
    const int na = b.en - 1;
    for (int k = m; k <= na; k++) {
        const int last = k == na;
        double scale = 1.0;
        if (k != m) {
            p = h[k][k - 1];
            q = h[k + 1][k - 1];
            r = last ? 0.0 : h[k + 2][k - 1];
            scale = fabs(p) + fabs(q) + fabs(r);
            if (scale == 0.0)
                continue; /* nothing to chase in this column */
            p /= scale;
            q /= scale;
            r /= scale;
        }
        const double s = copysign(sqrt(p * p + q * q + r * r), p);
        if (k != m)
            h[k][k - 1] = -s * scale;
        else if (b.l != m)
            h[k][k - 1] = -h[k][k - 1];
        p += s;
        const double v[3] = {p / s, q / s, r / s}, qr[2] = {q / p, r / p};
        apply_reflector(h, b, k, last, v, qr);
    }
}

/* The lowest row l of the active block ending at en: the first negligible subdiagonal entry
 * from the bottom, relative to its diagonal neighbours (or to the matrix norm if they are 0). */
static int block_start(Matrix h, int en, double norm)
{
    int l;
    for (l = en; l > 0; l--) {
        double s = fabs(h[l - 1][l - 1]) + fabs(h[l][l]);
        if (s == 0.0)
            s = norm;
        if (s + fabs(h[l][l - 1]) == s)
            break;
    }
    return l;
}

/* The two eigenvalues of the trailing 2x2 block (rows na, en = na + 1), t the shifts taken
 * out of the diagonal so far. */
static void two_by_two(Matrix h, int en, double t, double *wr, double *wi)
{
    const int na = en - 1;
    const double x = h[en][en], w = h[en][na] * h[na][en];
    const double p = (h[na][na] - x) / 2.0, q = p * p + w;
    double zz = sqrt(fabs(q));
    if (q >= 0.0) { /* a real pair */
        zz = p + copysign(zz, p);
        wr[na] = x + t + zz;
        wr[en] = zz != 0.0 ? x + t - w / zz : wr[na];
        wi[na] = wi[en] = 0.0;
    } else { /* a complex pair */
        wr[na] = wr[en] = x + t + p;
        wi[na] = zz;
        wi[en] = -zz;
    }
}

/* EISPACK hqr: the eigenvalues of the upper Hessenberg matrix h (destroyed). */
static int hessenberg_qr(int n, Matrix h, double *wr, double *wi)
{
    double norm = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = i > 0 ? i - 1 : 0; j < n; j++)
            norm += fabs(h[i][j]);
    double t = 0.0; /* the exceptional shifts, taken out of the diagonal */
    int budget = PR_EIGEN_ITERATIONS_PER_ORDER * n, its = 0;
    int en = n - 1;
    while (en >= 0) {
        const Block b = {block_start(h, en, norm), en};
        if (b.l == en) { /* a 1x1 block split off: a real eigenvalue */
            wr[en] = h[en][en] + t;
            wi[en] = 0.0;
            en -= 1;
            its = 0;
            continue;
        }
        if (b.l == en - 1) { /* a 2x2 block split off */
            two_by_two(h, en, t, wr, wi);
            en -= 2;
            its = 0;
            continue;
        }
        if (budget == 0)
            return PR_EIGEN_NO_CONVERGENCE;
        double x = h[en][en], y = h[en - 1][en - 1], w = h[en][en - 1] * h[en - 1][en];
        if (its == 10 || its == 20) { /* an ad hoc shift, to break a cycle of the standard one */
            t += x;
            for (int i = 0; i <= en; i++)
                h[i][i] -= x;
            const double s = fabs(h[en][en - 1]) + fabs(h[en - 1][en - 2]);
            x = y = 0.75 * s;
            w = -0.4375 * s * s;
        }
        its += 1;
        budget -= 1;
        double_shift_step(h, b, x, y, w);
    }
    return PR_EIGEN_OK;
}

int pr_eigenvalues(int n, const double *a, double *wr, double *wi)
{
    if (n < 0 || n > PR_EIGEN_MAX_ORDER)
        return PR_EIGEN_BAD_ORDER;
    Matrix h;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            h[i][j] = a[(size_t)i * (size_t)n + (size_t)j];
            if (!isfinite(h[i][j]))
                return PR_EIGEN_NOT_FINITE;
        }
    }
    /* Scaled by a power of two to entries of at most 1, and the eigenvalues back: exact, and
     * every step below is homogeneous, so only the range changes: the squares of the QR step
     * and the 2x2 blocks' products then never overflow, and a matrix of tiny entries does not
     * underflow. */
    double largest = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            largest = fmax(largest, fabs(h[i][j]));
    int exponent = 0;
    (void)frexp(largest, &exponent);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            h[i][j] = ldexp(h[i][j], -exponent);
    balance(n, h);
    hessenberg(n, h);
    const int status = hessenberg_qr(n, h, wr, wi);
    for (int i = 0; status == PR_EIGEN_OK && i < n; i++) {
        wr[i] = ldexp(wr[i], exponent);
        wi[i] = ldexp(wi[i], exponent);
    }
    return status;
}

int pr_spectral_radius(int n, const double *a, double *radius)
{
    double wr[PR_EIGEN_MAX_ORDER], wi[PR_EIGEN_MAX_ORDER];
    const int status = pr_eigenvalues(n, a, wr, wi);
    if (status != PR_EIGEN_OK)
        return status;
    double largest = 0.0;
    for (int i = 0; i < n; i++) {
        const double modulus = hypot(wr[i], wi[i]);
        if (!isfinite(modulus))
            return PR_EIGEN_NOT_FINITE; /* overflow of a finite but huge matrix */
        if (modulus > largest)
            largest = modulus;
    }
    *radius = largest;
    return PR_EIGEN_OK;
}

const char *pr_eigen_status_message(int status)
{
    switch (status) {
    case PR_EIGEN_OK:
        return "ok";
    case PR_EIGEN_BAD_ORDER:
        return "the matrix's order is outside 0..32 (PR_EIGEN_MAX_ORDER)";
    case PR_EIGEN_NOT_FINITE:
        return "the matrix holds a NaN or an infinity, or its eigenvalues overflow";
    case PR_EIGEN_NO_CONVERGENCE:
        return "the QR iteration did not converge (30 iterations per eigenvalue)";
    default:
        return "unknown eigenvalue status";
    }
}
