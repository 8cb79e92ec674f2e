/*
 * agents._kernel: the small dense kernel of agents.kernel in C (the routines of smallmat.h).
 *
 * Plain Python floats and lists in and out, no numpy. The twin in agents/_kernel_py.py does the
 * same operations in the same order and refuses the same inputs with the same messages, so that
 * the two are interchangeable bit for bit (tests/controllers/test_kernel.py). Build flags:
 * -ffp-contract=off, so that no compiler fuses a multiply and an add into an FMA.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "pyseq.h"
#include "smallmat.h"

static const char *label(const char *name) { return name != NULL ? name : "matrix"; }

/* A sequence of n doubles into out (pyseq.h), the refusal naming the matrix. */
static int read_vector(PyObject *obj, double *out, Py_ssize_t n, const char *what,
                       const char *name) {
    return sm_read_doubles(obj, out, n, 0, name, what);
}

/* A right-hand side: n finite doubles. */
static int read_rhs(PyObject *obj, double *out, int n, const char *name) {
    if (read_vector(obj, out, n, "right-hand side", name)) return -1;
    for (int i = 0; i < n; i++)
        if (!isfinite(out[i])) {
            PyObject *a = sm_repr(out[i]);
            if (a != NULL) {
                PyErr_Format(PyExc_ValueError, "%s: right-hand side entry %d is not finite (%U)",
                             name, i, a);
                Py_DECREF(a);
            }
            return -1;
        }
    return 0;
}

/* A square matrix of 1 to SM_MAX_N rows, row-major into out; its size into *n. */
static int read_square(PyObject *obj, double *out, int *n, const char *name, int factor) {
    PyObject *rows = PySequence_Fast(obj, "expected a sequence of rows");
    if (rows == NULL) return -1;
    Py_ssize_t k = PySequence_Fast_GET_SIZE(rows);
    if (k < 1 || k > SM_MAX_N) {
        if (factor)
            PyErr_Format(PyExc_ValueError, "%s: a factor must be a square matrix of 1 to %d rows",
                         name, SM_MAX_N);
        else
            PyErr_Format(PyExc_ValueError,
                         "%s must be a square matrix of 1 to %d rows, got %zd rows", name,
                         SM_MAX_N, k);
        Py_DECREF(rows);
        return -1;
    }
    for (Py_ssize_t i = 0; i < k; i++) {
        PyObject *row = PySequence_Fast_GET_ITEM(rows, i);
        Py_ssize_t len = PyObject_Length(row);
        if (len != k) {
            if (len >= 0) {
                if (factor)
                    PyErr_Format(PyExc_ValueError,
                                 "%s: a factor must be a square matrix of 1 to %d rows", name,
                                 SM_MAX_N);
                else
                    PyErr_Format(PyExc_ValueError, "%s row %zd has %zd entries, expected %zd",
                                 name, i, len, k);
            }
            Py_DECREF(rows);
            return -1;
        }
        if (read_vector(row, out + i * k, k, "row", name)) {
            Py_DECREF(rows);
            return -1;
        }
    }
    Py_DECREF(rows);
    *n = (int)k;
    return 0;
}

static PyObject *list_of(const double *x, int n) {
    PyObject *list = PyList_New(n);
    if (list == NULL) return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(x[i]);
        if (f == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, f);
    }
    return list;
}

static PyObject *rows_of(const double *x, int n) {
    PyObject *out = PyList_New(n);
    if (out == NULL) return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *row = list_of(x + i * n, n);
        if (row == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(out, i, row);
    }
    return out;
}

/* m (+ diag) checked and factored into l; n set. */
static int factor_args(PyObject *m, PyObject *diag, const char *name, double *l, int *n) {
    double a[SM_MAX_N * SM_MAX_N], d[SM_MAX_N];
    if (read_square(m, a, n, name, 0)) return -1;
    int has_diag = diag != NULL && diag != Py_None;
    if (has_diag && read_vector(diag, d, *n, "diag", name)) return -1;
    sm_where w = {0};
    int rc = sm_factor(a, has_diag ? d : NULL, *n, l, &w);
    if (rc != SM_OK) {
        sm_raise(rc, &w, name);
        return -1;
    }
    return 0;
}

static PyObject *k_cholesky(PyObject *self, PyObject *args, PyObject *kwargs) {
    static char *kw[] = {"m", "diag", "name", NULL};
    PyObject *m, *diag = Py_None;
    const char *name = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|O$z:cholesky", kw, &m, &diag, &name))
        return NULL;
    double l[SM_MAX_N * SM_MAX_N];
    int n;
    if (factor_args(m, diag, label(name), l, &n)) return NULL;
    return rows_of(l, n);
}

static PyObject *k_cho_solve(PyObject *self, PyObject *args, PyObject *kwargs) {
    static char *kw[] = {"factor", "b", "name", NULL};
    PyObject *factor, *b;
    const char *name = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|$z:cho_solve", kw, &factor, &b, &name))
        return NULL;
    double l[SM_MAX_N * SM_MAX_N], x[SM_MAX_N];
    int n;
    if (read_square(factor, l, &n, label(name), 1) || read_rhs(b, x, n, label(name)))
        return NULL;
    sm_cho_solve(l, x, n, x);
    return list_of(x, n);
}

static PyObject *k_solve_spd(PyObject *self, PyObject *args, PyObject *kwargs) {
    static char *kw[] = {"m", "b", "diag", "name", NULL};
    PyObject *m, *b, *diag = Py_None;
    const char *name = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|O$z:solve_spd", kw, &m, &b, &diag, &name))
        return NULL;
    double a[SM_MAX_N * SM_MAX_N], d[SM_MAX_N], s[SM_MAX_N * SM_MAX_N], l[SM_MAX_N * SM_MAX_N];
    double x[SM_MAX_N];
    int n;
    const char *what = label(name);
    if (read_square(m, a, &n, what, 0)) return NULL;
    int has_diag = diag != Py_None;
    if (has_diag && read_vector(diag, d, n, "diag", what)) return NULL;
    /* The twin's order: check the matrix, then the right-hand side, then factor. */
    sm_where w = {0};
    int rc = sm_check(a, has_diag ? d : NULL, n, s, &w);
    if (rc != SM_OK) {
        sm_raise(rc, &w, what);
        return NULL;
    }
    if (read_rhs(b, x, n, what)) return NULL;
    rc = sm_cholesky(s, n, l, &w);
    if (rc != SM_OK) {
        sm_raise(rc, &w, what);
        return NULL;
    }
    sm_cho_solve(l, x, n, x);
    return list_of(x, n);
}

static PyObject *k_inv_spd(PyObject *self, PyObject *args, PyObject *kwargs) {
    static char *kw[] = {"m", "diag", "name", NULL};
    PyObject *m, *diag = Py_None;
    const char *name = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|O$z:inv_spd", kw, &m, &diag, &name))
        return NULL;
    double l[SM_MAX_N * SM_MAX_N], r[SM_MAX_N * SM_MAX_N];
    int n;
    if (factor_args(m, diag, label(name), l, &n)) return NULL;
    sm_cho_inverse(l, n, r);
    return rows_of(r, n);
}

static PyObject *k_matvec(PyObject *self, PyObject *args) {
    PyObject *m, *v;
    if (!PyArg_ParseTuple(args, "OO:matvec", &m, &v)) return NULL;
    Py_ssize_t n = PyObject_Length(v), rows = PyObject_Length(m);
    if (n < 0 || rows < 0) return NULL;
    if (n < 1 || n > SM_MAX_N || rows != n) {
        PyErr_Format(PyExc_ValueError,
                     "matvec: a square matrix of 1 to %d rows and a vector as long", SM_MAX_N);
        return NULL;
    }
    double a[SM_MAX_N * SM_MAX_N], x[SM_MAX_N], out[SM_MAX_N];
    if (read_vector(v, x, n, "vector", "matvec")) return NULL;
    PyObject *fast = PySequence_Fast(m, "expected a sequence of rows");
    if (fast == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *row = PySequence_Fast_GET_ITEM(fast, i);
        Py_ssize_t len = PyObject_Length(row);
        if (len != n) {
            if (len >= 0)
                PyErr_Format(PyExc_ValueError, "matvec: row %zd has %zd entries, expected %zd",
                             i, len, n);
            Py_DECREF(fast);
            return NULL;
        }
        if (read_vector(row, a + i * n, n, "row", "matvec")) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    Py_DECREF(fast);
    sm_matvec(a, x, (int)n, out);
    return list_of(out, (int)n);
}

static PyObject *k_axpy(PyObject *self, PyObject *args) {
    double a;
    PyObject *x_obj, *y_obj;
    if (!PyArg_ParseTuple(args, "dOO:axpy", &a, &x_obj, &y_obj)) return NULL;
    Py_ssize_t n = PyObject_Length(x_obj), ny = PyObject_Length(y_obj);
    if (n < 0 || ny < 0) return NULL;
    if (ny != n || n > SM_MAX_N) {
        PyErr_Format(PyExc_ValueError, "axpy: x and y must have the same length (at most %d)",
                     SM_MAX_N);
        return NULL;
    }
    double x[SM_MAX_N], y[SM_MAX_N], out[SM_MAX_N];
    if (read_vector(x_obj, x, n, "x", "axpy") || read_vector(y_obj, y, n, "y", "axpy"))
        return NULL;
    sm_axpy(a, x, y, (int)n, out);
    return list_of(out, (int)n);
}

static PyMethodDef methods[] = {
    {"cholesky", (PyCFunction)(void (*)(void))k_cholesky, METH_VARARGS | METH_KEYWORDS,
     "See agents.kernel.cholesky."},
    {"cho_solve", (PyCFunction)(void (*)(void))k_cho_solve, METH_VARARGS | METH_KEYWORDS,
     "See agents.kernel.cho_solve."},
    {"solve_spd", (PyCFunction)(void (*)(void))k_solve_spd, METH_VARARGS | METH_KEYWORDS,
     "See agents.kernel.solve_spd."},
    {"inv_spd", (PyCFunction)(void (*)(void))k_inv_spd, METH_VARARGS | METH_KEYWORDS,
     "See agents.kernel.inv_spd."},
    {"matvec", k_matvec, METH_VARARGS, "See agents.kernel.matvec."},
    {"axpy", k_axpy, METH_VARARGS, "See agents.kernel.axpy."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "agents._kernel",
    "The small dense kernel of agents.kernel in C (smallmat.h).", -1, methods,
};

PyMODINIT_FUNC PyInit__kernel(void) {
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    if (PyModule_AddIntConstant(mod, "MAX_N", SM_MAX_N) < 0 ||
        PyModule_AddObject(mod, "SYMMETRY_TOL", PyFloat_FromDouble(SM_SYMMETRY_TOL)) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
