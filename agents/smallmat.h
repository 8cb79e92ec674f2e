/*
 * smallmat.h: the small dense kernel of agents.kernel, one copy of the C code for every layer.
 *
 * Static inline routines on row-major arrays of doubles, n <= SM_MAX_N. Included by
 * agents/_kernel.c (the Python extension agents._kernel) and by smcspo_gym/sim/_substeps.c (the
 * simulator's substeps), so both run the very same operations. agents/kernel.py holds the
 * pure-Python twin, which does the same floating-point operations in the same order: with
 * -ffp-contract=off (no fused multiply-add) and a correctly rounded sqrt, both give the same bits
 * (tests/controllers/test_kernel.py checks this over a grid).
 *
 * The routines use no Python: they return a code. Included after Python.h, the header also gives
 * sm_raise, which turns a code into the ValueError of the twin.
 */
#ifndef SMCSPO_SMALLMAT_H
#define SMCSPO_SMALLMAT_H

#include <math.h>

/* Largest n served (stack arrays of SM_MAX_N * SM_MAX_N doubles). */
#define SM_MAX_N 16
/* Largest |a_ij - a_ji| accepted, relative to sqrt(|a_ii a_jj|) (a bound on |a_ij| for SPD). */
#define SM_SYMMETRY_TOL 1e-9

enum { SM_OK = 0, SM_NONFINITE = 1, SM_ASYMMETRIC = 2, SM_NOT_PD = 3 };

/* Where a refusal was found: the entry (i, j), and the offending value (a pivot, an entry). */
typedef struct {
    int i, j;
    double value, other;
} sm_where;

/* Check a (+ diag(d), d may be NULL) for finite entries and symmetry; the sum goes into s. */
static inline int sm_check(const double *a, const double *d, int n, double *s, sm_where *w) {
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double x = a[i * n + j];
            if (d != NULL && i == j) x = x + d[i];
            if (!isfinite(x)) {
                w->i = i;
                w->j = j;
                w->value = x;
                return SM_NONFINITE;
            }
            s[i * n + j] = x;
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++) {
            double lower = s[i * n + j], upper = s[j * n + i];
            double scale = sqrt(fabs(s[i * n + i] * s[j * n + j]));
            if (fabs(lower - upper) > SM_SYMMETRY_TOL * scale) {
                w->i = i;
                w->j = j;
                w->value = lower;
                w->other = upper;
                return SM_ASYMMETRIC;
            }
        }
    return SM_OK;
}

/*
 * Cholesky factor L (lower, row-major, zeros above the diagonal) of the symmetric positive
 * definite s, by rows (Cholesky-Banachiewicz); reads the lower triangle only. Refuses a pivot
 * that is not > 0 (or not finite): w->i is its row, w->value its value.
 */
static inline int sm_cholesky(const double *s, int n, double *l, sm_where *w) {
    for (int i = 0; i < n; i++) {
        for (int j = 0; j <= i; j++) {
            double acc = s[i * n + j];
            for (int k = 0; k < j; k++) acc = acc - l[i * n + k] * l[j * n + k];
            if (i == j) {
                if (!(acc > 0.0) || !isfinite(acc)) {
                    w->i = i;
                    w->j = i;
                    w->value = acc;
                    return SM_NOT_PD;
                }
                l[i * n + i] = sqrt(acc);
            } else {
                l[i * n + j] = acc / l[j * n + j];
            }
        }
        for (int j = i + 1; j < n; j++) l[i * n + j] = 0.0;
    }
    return SM_OK;
}

/* Check, then factor a + diag(d) (d may be NULL) into l. */
static inline int sm_factor(const double *a, const double *d, int n, double *l, sm_where *w) {
    double s[SM_MAX_N * SM_MAX_N];
    int rc = sm_check(a, d, n, s, w);
    return rc != SM_OK ? rc : sm_cholesky(s, n, l, w);
}

/* x = (L L^T)^-1 b: forward then back substitution (x may alias b). */
static inline void sm_cho_solve(const double *l, const double *b, int n, double *x) {
    double y[SM_MAX_N];
    for (int i = 0; i < n; i++) {
        double acc = b[i];
        for (int k = 0; k < i; k++) acc = acc - l[i * n + k] * y[k];
        y[i] = acc / l[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double acc = y[i];
        for (int k = i + 1; k < n; k++) acc = acc - l[k * n + i] * x[k];
        x[i] = acc / l[i * n + i];
    }
}

/* r = (L L^T)^-1, column by column (row-major r; column j solves the unit vector e_j). */
static inline void sm_cho_inverse(const double *l, int n, double *r) {
    double e[SM_MAX_N], x[SM_MAX_N];
    for (int j = 0; j < n; j++) {
        for (int i = 0; i < n; i++) e[i] = i == j ? 1.0 : 0.0;
        sm_cho_solve(l, e, n, x);
        for (int i = 0; i < n; i++) r[i * n + j] = x[i];
    }
}

/* out = m v, each row summed from 0.0 left to right. */
static inline void sm_matvec(const double *m, const double *v, int n, double *out) {
    for (int i = 0; i < n; i++) {
        double acc = 0.0;
        for (int j = 0; j < n; j++) acc = acc + m[i * n + j] * v[j];
        out[i] = acc;
    }
}

/* out = a x + y. */
static inline void sm_axpy(double a, const double *x, const double *y, int n, double *out) {
    for (int i = 0; i < n; i++) out[i] = a * x[i] + y[i];
}

#ifdef Py_PYTHON_H
/* For the Python extensions that include this header after Python.h: turn a refusal into the
 * ValueError of the twin (agents/_kernel_py.py), word for word. */

/* repr(x), as the twin's f"{x!r}" writes it. New string, or NULL with an error set. */
static inline PyObject *sm_repr(double x) {
    PyObject *f = PyFloat_FromDouble(x);
    if (f == NULL) return NULL;
    PyObject *r = PyObject_Repr(f);
    Py_DECREF(f);
    return r;
}

static inline void sm_raise(int rc, const sm_where *w, const char *name) {
    PyObject *a = sm_repr(w->value);
    if (a == NULL) return;
    if (rc == SM_NONFINITE) {
        PyErr_Format(PyExc_ValueError, "%s: entry (%d, %d) is not finite (%U)", name, w->i, w->j, a);
    } else if (rc == SM_ASYMMETRIC) {
        PyObject *b = sm_repr(w->other);
        if (b != NULL)
            PyErr_Format(PyExc_ValueError,
                         "%s is not symmetric positive definite: entries (%d, %d) = %U and "
                         "(%d, %d) = %U differ",
                         name, w->i, w->j, a, w->j, w->i, b);
        Py_XDECREF(b);
    } else {
        PyErr_Format(PyExc_ValueError,
                     "%s is not symmetric positive definite: pivot %d is %U (must be > 0)", name,
                     w->i, a);
    }
    Py_DECREF(a);
}

#endif /* Py_PYTHON_H */

#endif /* SMCSPO_SMALLMAT_H */
