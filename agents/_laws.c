/*
 * agents._laws: the SMCSPO law of eqs. (31) and (37) per joint, in C (issue 24, item 5).
 *
 * The twin of agents.controllers.smcspo_law_py: the same floating-point operations in the same
 * order, so that the two give the same bits (tests/controllers/test_observer_steps_native.py).
 * Build flag -ffp-contract=off: no fused multiply-add. Plain Python floats and lists in and out.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "pyseq.h"

/* The k doubles of a sequence into out, k or more given (pyseq.h). */
static int read_doubles(PyObject *obj, double *out, Py_ssize_t k, const char *what) {
    return sm_read_doubles(obj, out, k, 1, "smcspo_law", what);
}

static double sat(double r) { return r < -1.0 ? -1.0 : r > 1.0 ? 1.0 : r; }

/* smcspo_law(z, y, psi, values, n, gains) -> (v, s_hat), lists of n floats. */
static PyObject *smcspo_law(PyObject *self, PyObject *args) {
    PyObject *z_obj, *y_obj, *psi_obj, *values_obj, *gains_obj;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "OOOOnO", &z_obj, &y_obj, &psi_obj, &values_obj, &n, &gains_obj))
        return NULL;
    if (n < 1 || n > 64) {
        PyErr_SetString(PyExc_ValueError, "smcspo_law: n must be 1 to 64");
        return NULL;
    }
    double y[64], psi[64], values[4 * 64];
    if (read_doubles(y_obj, y, n, "y") || read_doubles(psi_obj, psi, n, "psi") ||
        read_doubles(values_obj, values, 4 * n, "values"))
        return NULL;
    PyObject *zs = PySequence_Fast(z_obj, "smcspo_law: z must be a sequence");
    if (zs == NULL) return NULL;
    PyObject *gs = PySequence_Fast(gains_obj, "smcspo_law: gains must be a sequence");
    if (gs == NULL) {
        Py_DECREF(zs);
        return NULL;
    }
    PyObject *v_out = NULL, *s_out = NULL, *result = NULL;
    if (PySequence_Fast_GET_SIZE(zs) < n || PySequence_Fast_GET_SIZE(gs) < n) {
        PyErr_SetString(PyExc_ValueError, "smcspo_law: one state and one gain tuple per joint");
        goto done;
    }
    v_out = PyList_New(n);
    s_out = PyList_New(n);
    if (v_out == NULL || s_out == NULL) goto done;
    for (Py_ssize_t j = 0; j < n; j++) {
        double zj[2], g[7];
        if (read_doubles(PySequence_Fast_GET_ITEM(zs, j), zj, 2, "z[j]") ||
            read_doubles(PySequence_Fast_GET_ITEM(gs, j), g, 7, "gains[j]"))
            goto done;
        double k1 = g[0], eps_o = g[1], big_k = g[2], eps_c = g[3], c = g[4], x1_gain = g[5],
               sat_gain = g[6];
        double q_ref = values[n + j], qd_ref = values[2 * n + j], qdd_ref = values[3 * n + j];
        double x1 = zj[0], x2 = zj[1];
        double x1_err = x1 - y[j];
        double sat_o = sat(x1_err / eps_o);
        double correction = fabs(x1_err) <= eps_o ? x1_gain * x1_err : sat_gain * sat_o;
        double s = x2 - k1 * sat_o - qd_ref + c * (x1 - q_ref);
        double sat_s = sat(s / eps_c);
        double v = -big_k * sat_s + correction + qdd_ref - c * (x2 - qd_ref) - psi[j];
        PyObject *vf = PyFloat_FromDouble(v), *sf = PyFloat_FromDouble(s);
        if (vf == NULL || sf == NULL) {
            Py_XDECREF(vf);
            Py_XDECREF(sf);
            goto done;
        }
        PyList_SET_ITEM(v_out, j, vf);
        PyList_SET_ITEM(s_out, j, sf);
    }
    result = PyTuple_Pack(2, v_out, s_out);
done:
    Py_XDECREF(v_out);
    Py_XDECREF(s_out);
    Py_DECREF(zs);
    Py_DECREF(gs);
    return result;
}

static PyMethodDef methods[] = {
    {"smcspo_law", smcspo_law, METH_VARARGS, "See agents.controllers.smcspo_law_py."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "agents._laws",
    "The SMCSPO law of eqs. (31) and (37) in C (twin: agents.controllers.smcspo_law_py).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__laws(void) { return PyModule_Create(&module); }
