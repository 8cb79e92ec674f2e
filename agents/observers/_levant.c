/*
 * agents.observers._levant: one period of Levant's second-order differentiator, in C.
 *
 * The twin of agents.observers.nonlinear.levant_advance_py, the same floating-point operations
 * in the same order (|x|^p by the C library's pow(), as Python's float ** does; the sign by
 * copysign), so that the two give the same bits (tests/controllers/test_levant_native.py).
 * Build flag -ffp-contract=off: no fused multiply-add. Plain Python floats and lists in and out.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

static double sgn_pow(double x, double p) { return x != 0.0 ? copysign(pow(fabs(x), p), x) : 0.0; }

/* The n doubles of a sequence into out; -1 with an error set on a wrong length or type. */
static int read_doubles(PyObject *obj, double *out, Py_ssize_t n, const char *what) {
    PyObject *fast = PySequence_Fast(obj, "levant_advance: expected a sequence of numbers");
    if (fast == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "levant_advance: %s must have %zd entries", what, n);
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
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

static PyMethodDef methods[] = {
    {"levant_advance", levant_advance, METH_VARARGS,
     "See agents.observers.nonlinear.levant_advance_py."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "agents.observers._levant",
    "One period of Levant's differentiator in C (twin: nonlinear.levant_advance_py).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__levant(void) { return PyModule_Create(&module); }
