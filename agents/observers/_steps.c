/*
 * agents.observers._steps: the observers' compiled period steps (issue 24, item 5).
 *
 * - levant_advance: one period of Levant's second-order differentiator, the twin of
 *   agents.observers.nonlinear.levant_advance_py (|x|^p by the C library's pow(), as Python's
 *   float ** does; the sign by copysign);
 * - sliding_linear_step: the SO's or SPO's exact step inside the boundary layer, the twin of
 *   agents.observers.sliding.sliding_linear_step_py.
 *
 * Each does the same floating-point operations in the same order as its twin, so that the two
 * give the same bits (tests/controllers/test_observer_steps_native.py).
 * Build flag -ffp-contract=off: no fused multiply-add. Plain Python floats and lists in and out.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "pyseq.h"

static double sgn_pow(double x, double p) { return x != 0.0 ? copysign(pow(fabs(x), p), x) : 0.0; }

/* The n doubles of a sequence into out (pyseq.h). */
static int read_doubles(PyObject *obj, double *out, Py_ssize_t n, const char *what) {
    return sm_read_doubles(obj, out, n, 0, "observer step", what);
}

/* levant_advance(z, y0, y1, v, gains, tau, substeps) -> new z (n lists of 3 floats). */
static PyObject *levant_advance(PyObject *self, PyObject *args) {
    PyObject *z_obj, *y0_obj, *y1_obj, *v_obj, *k_obj;
    double tau;
    long m;
    if (!PyArg_ParseTuple(args, "OOOOOdl", &z_obj, &y0_obj, &y1_obj, &v_obj, &k_obj, &tau, &m))
        return NULL;
    PyObject *zs = PySequence_Fast(z_obj, "levant_advance: z must be a sequence");
    if (zs == NULL) return NULL;
    PyObject *ks = PySequence_Fast(k_obj, "levant_advance: gains must be a sequence");
    if (ks == NULL) {
        Py_DECREF(zs);
        return NULL;
    }
    Py_ssize_t n = PySequence_Fast_GET_SIZE(zs);
    PyObject *out = NULL;
    double *buf = PyMem_Malloc(sizeof(double) * (size_t)(3 * n + 1));
    if (buf == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *y0 = buf, *y1 = buf + n, *v = buf + 2 * n;
    if (PySequence_Fast_GET_SIZE(ks) != n) {
        PyErr_SetString(PyExc_ValueError, "levant_advance: one gain triple per joint");
        goto done;
    }
    if (read_doubles(y0_obj, y0, n, "y0") || read_doubles(y1_obj, y1, n, "y1") ||
        read_doubles(v_obj, v, n, "v"))
        goto done;
    out = PyList_New(n);
    if (out == NULL) goto done;
    for (Py_ssize_t j = 0; j < n; j++) {
        double zj[3], kj[3];
        if (read_doubles(PySequence_Fast_GET_ITEM(zs, j), zj, 3, "z[j]") ||
            read_doubles(PySequence_Fast_GET_ITEM(ks, j), kj, 3, "gains[j]")) {
            Py_CLEAR(out);
            goto done;
        }
        double z0 = zj[0], z1 = zj[1], z2 = zj[2];
        double k0 = kj[0], k1 = kj[1], k2 = kj[2];
        double a = y0[j], vj = v[j];
        double slope = (y1[j] - a) / (double)m;
        for (long i = 0; i < m; i++) {
            double y = a + (double)i * slope;
            double n0 = -k0 * sgn_pow(z0 - y, 2.0 / 3.0) + z1;
            double n1 = -k1 * sgn_pow(z1 - n0, 0.5) + z2;
            double gap = z2 - n1;
            double reach = k2 * tau;
            double z2_new = fabs(gap) <= reach ? n1 : z2 - copysign(reach, gap);
            double z0_new = z0 + tau * n0;
            double z1_new = z1 + tau * (n1 + vj);
            z0 = z0_new;
            z1 = z1_new;
            z2 = z2_new;
        }
        PyObject *row = Py_BuildValue("[ddd]", z0, z1, z2);
        if (row == NULL) {
            Py_CLEAR(out);
            goto done;
        }
        PyList_SET_ITEM(out, j, row);
    }
done:
    PyMem_Free(buf);
    Py_DECREF(zs);
    Py_DECREF(ks);
    return out;
}

/* sliding_linear_step(z, y0, y1, v, rows, eps) -> new z, or None outside the boundary layer.
 * rows[j][i] holds state i's coefficients of [z..., y0, v, y1 - y0] (m + 3 of them). */
static PyObject *sliding_linear_step(PyObject *self, PyObject *args) {
    PyObject *z_obj, *y0_obj, *y1_obj, *v_obj, *rows_obj, *eps_obj;
    if (!PyArg_ParseTuple(args, "OOOOOO", &z_obj, &y0_obj, &y1_obj, &v_obj, &rows_obj, &eps_obj))
        return NULL;
    PyObject *zs = PySequence_Fast(z_obj, "sliding_linear_step: z must be a sequence");
    if (zs == NULL) return NULL;
    PyObject *rs = PySequence_Fast(rows_obj, "sliding_linear_step: rows must be a sequence");
    if (rs == NULL) {
        Py_DECREF(zs);
        return NULL;
    }
    Py_ssize_t n = PySequence_Fast_GET_SIZE(zs);
    PyObject *out = NULL;
    int outside = 0;
    double *buf = PyMem_Malloc(sizeof(double) * (size_t)(4 * n + 1));
    if (buf == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *y0 = buf, *y1 = buf + n, *v = buf + 2 * n, *eps = buf + 3 * n;
    if (PySequence_Fast_GET_SIZE(rs) != n) {
        PyErr_SetString(PyExc_ValueError, "sliding_linear_step: one row block per joint");
        goto done;
    }
    if (read_doubles(y0_obj, y0, n, "y0") || read_doubles(y1_obj, y1, n, "y1") ||
        read_doubles(v_obj, v, n, "v") || read_doubles(eps_obj, eps, n, "eps"))
        goto done;
    out = PyList_New(n);
    if (out == NULL) goto done;
    for (Py_ssize_t j = 0; j < n; j++) {
        PyObject *zj_obj = PySequence_Fast_GET_ITEM(zs, j);
        Py_ssize_t m = PySequence_Size(zj_obj);
        if (m != 2 && m != 3) {
            if (!PyErr_Occurred())
                PyErr_SetString(PyExc_ValueError, "sliding_linear_step: 2 or 3 states per joint");
            Py_CLEAR(out);
            goto done;
        }
        double zj[3], in[6], row[6], zn[3];
        PyObject *block = PySequence_Fast(PySequence_Fast_GET_ITEM(rs, j),
                                          "sliding_linear_step: rows[j] must be a sequence");
        if (block == NULL || read_doubles(zj_obj, zj, m, "z[j]")) {
            Py_XDECREF(block);
            Py_CLEAR(out);
            goto done;
        }
        if (PySequence_Fast_GET_SIZE(block) != m) {
            PyErr_SetString(PyExc_ValueError, "sliding_linear_step: one row per state");
            Py_DECREF(block);
            Py_CLEAR(out);
            goto done;
        }
        double y0j = y0[j], y1j = y1[j];
        if (fabs(zj[0] - y0j) > eps[j]) { /* outside the boundary layer: the caller's RK4 */
            Py_DECREF(block);
            outside = 1;
            goto done;
        }
        for (Py_ssize_t i = 0; i < m; i++) in[i] = zj[i];
        in[m] = y0j;
        in[m + 1] = v[j];
        in[m + 2] = y1j - y0j;
        for (Py_ssize_t i = 0; i < m; i++) {
            if (read_doubles(PySequence_Fast_GET_ITEM(block, i), row, m + 3, "rows[j][i]")) {
                Py_DECREF(block);
                Py_CLEAR(out);
                goto done;
            }
            double acc = 0.0;
            for (Py_ssize_t b = 0; b < m + 3; b++) acc = acc + row[b] * in[b];
            zn[i] = acc;
            if (i == 0 && fabs(zn[0] - y1j) > eps[j]) {
                Py_DECREF(block);
                outside = 1;
                goto done;
            }
        }
        Py_DECREF(block);
        PyObject *r = m == 3 ? Py_BuildValue("[ddd]", zn[0], zn[1], zn[2])
                             : Py_BuildValue("[dd]", zn[0], zn[1]);
        if (r == NULL) {
            Py_CLEAR(out);
            goto done;
        }
        PyList_SET_ITEM(out, j, r);
    }
done:
    PyMem_Free(buf);
    Py_DECREF(zs);
    Py_DECREF(rs);
    if (outside) {
        Py_CLEAR(out);
        Py_RETURN_NONE;
    }
    return out;
}

static PyMethodDef methods[] = {
    {"levant_advance", levant_advance, METH_VARARGS,
     "See agents.observers.nonlinear.levant_advance_py."},
    {"sliding_linear_step", sliding_linear_step, METH_VARARGS,
     "See agents.observers.sliding.sliding_linear_step_py."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "agents.observers._steps",
    "The observers' compiled period steps (twins: levant_advance_py, sliding_linear_step_py).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__steps(void) { return PyModule_Create(&module); }
