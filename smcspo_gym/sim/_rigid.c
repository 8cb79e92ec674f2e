/* The mass matrix of a URDF's actuated chain in C: the composite-rigid-body algorithm of
 * smcspo_gym.sim.urdf.RigidTree.mass_matrix_numpy, step for step (that numpy method is the
 * reference; tests/sim/test_urdf.py checks that the two agree to rounding).
 *
 * pack(parent, rotations, translations, axes, masses, coms, inertias) -> bytes
 *     The tree as doubles, 29 per body: parent, R0 (9, row-major), p0 (3), axis (3), mass,
 *     centre of mass (3), inertia about it (9), all in the frames of RigidTree.
 * mass_matrix(packed, q) -> list of n lists of n floats
 * mass_matrix_into(packed, q, out) -> None: writes M(q) into the C-contiguous float64 buffer
 *     out of n*n doubles (a numpy array). q is any sequence of n numbers or a float64 buffer.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define STRIDE 29
#define MAX_BODIES 64

static int read_q(PyObject *obj, Py_ssize_t n, double *q) {
    Py_buffer view;
    if (PyObject_CheckBuffer(obj) && PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) == 0) {
        int ok = view.itemsize == 8 && view.format && strcmp(view.format, "d") == 0 &&
                 view.len == (Py_ssize_t)(n * 8);
        if (ok) memcpy(q, view.buf, n * sizeof(double));
        PyBuffer_Release(&view);
        if (ok) return 0;
    } else {
        PyErr_Clear();
    }
    PyObject *seq = PySequence_Fast(obj, "q must be a sequence of numbers");
    if (!seq) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "q must have %zd entries", n);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t i = 0; i < n; i++) {
        q[i] = PyFloat_AsDouble(items[i]);
        if (q[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

static void matmul3(const double *a, const double *b, double *out) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

static void matvec3(const double *a, const double *v, double *out) {
    for (int i = 0; i < 3; i++) out[i] = a[3 * i] * v[0] + a[3 * i + 1] * v[1] + a[3 * i + 2] * v[2];
}

static void cross(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* out += m (|d|^2 E - d d^T) */
static void add_shift(double m, const double *d, double *out) {
    double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) out[3 * i + j] += m * ((i == j ? dd : 0.0) - d[i] * d[j]);
}

static void crba(const double *tree, Py_ssize_t n, const double *q, double *out) {
    double rot[MAX_BODIES][9], pos[MAX_BODIES][3], z[MAX_BODIES][3];
    double cm[MAX_BODIES], cc[MAX_BODIES][3], ci[MAX_BODIES][9];
    for (Py_ssize_t k = 0; k < n; k++) {
        const double *b = tree + STRIDE * k;
        int parent = (int)b[0];
        const double *r0 = b + 1, *p0 = b + 10, *ax = b + 13, *com = b + 17, *in = b + 20;
        double x = ax[0], y = ax[1], w = ax[2];
        double c = cos(q[k]), s = sin(q[k]), t = 1.0 - c;
        double ra[9] = {c + x * x * t,     x * y * t - w * s, x * w * t + y * s,
                        y * x * t + w * s, c + y * y * t,     y * w * t - x * s,
                        w * x * t - y * s, w * y * t + x * s, c + w * w * t};
        double rj[9];
        matmul3(r0, ra, rj);
        if (parent < 0) {
            memcpy(rot[k], rj, sizeof rj);
            memcpy(pos[k], p0, 3 * sizeof(double));
        } else {
            double tmp[3];
            matmul3(rot[parent], rj, rot[k]);
            matvec3(rot[parent], p0, tmp);
            for (int i = 0; i < 3; i++) pos[k][i] = pos[parent][i] + tmp[i];
        }
        matvec3(rot[k], ax, z[k]);
        double d[3];
        matvec3(rot[k], com, d);
        for (int i = 0; i < 3; i++) cc[k][i] = pos[k][i] + d[i];
        cm[k] = b[16];
        double ri[9], rt[9];
        matmul3(rot[k], in, ri);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) rt[3 * i + j] = rot[k][3 * j + i];
        matmul3(ri, rt, ci[k]);
    }
    for (Py_ssize_t k = n - 1; k >= 0; k--) {
        int b = (int)tree[STRIDE * k];
        if (b < 0) continue;
        double total = cm[b] + cm[k], centre[3], d[3];
        for (int i = 0; i < 3; i++)
            centre[i] = total > 0.0 ? (cm[b] * cc[b][i] + cm[k] * cc[k][i]) / total : cc[b][i];
        double sum[9];
        for (int i = 0; i < 9; i++) sum[i] = ci[b][i];
        for (int i = 0; i < 3; i++) d[i] = cc[b][i] - centre[i];
        add_shift(cm[b], d, sum);
        for (int i = 0; i < 9; i++) sum[i] += ci[k][i];
        for (int i = 0; i < 3; i++) d[i] = cc[k][i] - centre[i];
        add_shift(cm[k], d, sum);
        memcpy(ci[b], sum, sizeof sum);
        cm[b] = total;
        memcpy(cc[b], centre, sizeof centre);
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        double arm[3], linear[3], iz[3];
        for (int a = 0; a < 3; a++) arm[a] = cc[i][a] - pos[i][a];
        cross(z[i], arm, linear);
        for (int a = 0; a < 3; a++) linear[a] *= cm[i];
        matvec3(ci[i], z[i], iz);
        Py_ssize_t j = i;
        while (j >= 0) {
            double r[3], moment[3];
            for (int a = 0; a < 3; a++) r[a] = cc[i][a] - pos[j][a];
            cross(r, linear, moment);
            double v = z[j][0] * (iz[0] + moment[0]) + z[j][1] * (iz[1] + moment[1]) +
                       z[j][2] * (iz[2] + moment[2]);
            out[j * n + i] = v;
            out[i * n + j] = v;
            j = (Py_ssize_t)tree[STRIDE * j];
        }
    }
}

static int read_tree(PyObject *packed, const double **tree, Py_ssize_t *n) {
    if (!PyBytes_Check(packed)) {
        PyErr_SetString(PyExc_TypeError, "packed must be the bytes of pack()");
        return -1;
    }
    Py_ssize_t size = PyBytes_GET_SIZE(packed);
    if (size % (STRIDE * 8) != 0 || size / (STRIDE * 8) > MAX_BODIES || size == 0) {
        PyErr_SetString(PyExc_ValueError, "packed has the wrong size");
        return -1;
    }
    *tree = (const double *)PyBytes_AS_STRING(packed);
    *n = size / (STRIDE * 8);
    return 0;
}

static PyObject *mass_matrix(PyObject *self, PyObject *args) {
    PyObject *packed, *qobj;
    if (!PyArg_ParseTuple(args, "OO", &packed, &qobj)) return NULL;
    const double *tree;
    Py_ssize_t n;
    if (read_tree(packed, &tree, &n) < 0) return NULL;
    double q[MAX_BODIES], out[MAX_BODIES * MAX_BODIES];
    if (read_q(qobj, n, q) < 0) return NULL;
    crba(tree, n, q, out);
    PyObject *rows = PyList_New(n);
    if (!rows) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *row = PyList_New(n);
        if (!row) {
            Py_DECREF(rows);
            return NULL;
        }
        for (Py_ssize_t j = 0; j < n; j++) PyList_SET_ITEM(row, j, PyFloat_FromDouble(out[i * n + j]));
        PyList_SET_ITEM(rows, i, row);
    }
    return rows;
}

static PyObject *mass_matrix_into(PyObject *self, PyObject *args) {
    PyObject *packed, *qobj, *outobj;
    if (!PyArg_ParseTuple(args, "OOO", &packed, &qobj, &outobj)) return NULL;
    const double *tree;
    Py_ssize_t n;
    if (read_tree(packed, &tree, &n) < 0) return NULL;
    double q[MAX_BODIES];
    if (read_q(qobj, n, q) < 0) return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(outobj, &view, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE | PyBUF_FORMAT) < 0)
        return NULL;
    if (view.itemsize != 8 || !view.format || strcmp(view.format, "d") != 0 ||
        view.len != (Py_ssize_t)(n * n * 8)) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_ValueError, "out must be a C-contiguous float64 buffer of n*n");
        return NULL;
    }
    crba(tree, n, q, (double *)view.buf);
    PyBuffer_Release(&view);
    Py_RETURN_NONE;
}

static PyObject *pack(PyObject *self, PyObject *args) {
    PyObject *parts[7];
    if (!PyArg_ParseTuple(args, "OOOOOOO", &parts[0], &parts[1], &parts[2], &parts[3], &parts[4],
                          &parts[5], &parts[6]))
        return NULL;
    static const int width[7] = {1, 9, 3, 3, 1, 3, 9};
    static const int offset[7] = {0, 1, 10, 13, 16, 17, 20};
    Py_ssize_t n = PySequence_Size(parts[0]);
    if (n < 1 || n > MAX_BODIES) {
        PyErr_SetString(PyExc_ValueError, "a tree of 1 to 64 bodies");
        return NULL;
    }
    PyObject *bytes = PyBytes_FromStringAndSize(NULL, n * STRIDE * 8);
    if (!bytes) return NULL;
    double *tree = (double *)PyBytes_AS_STRING(bytes);
    for (int p = 0; p < 7; p++) {
        PyObject *seq = PySequence_Fast(parts[p], "pack takes flat sequences of numbers");
        if (!seq) goto fail;
        if (PySequence_Fast_GET_SIZE(seq) != n * width[p]) {
            Py_DECREF(seq);
            PyErr_SetString(PyExc_ValueError, "pack: a part has the wrong length");
            goto fail;
        }
        PyObject **items = PySequence_Fast_ITEMS(seq);
        for (Py_ssize_t k = 0; k < n; k++)
            for (int i = 0; i < width[p]; i++) {
                double v = PyFloat_AsDouble(items[k * width[p] + i]);
                if (v == -1.0 && PyErr_Occurred()) {
                    Py_DECREF(seq);
                    goto fail;
                }
                tree[STRIDE * k + offset[p] + i] = v;
            }
        Py_DECREF(seq);
    }
    return bytes;
fail:
    Py_DECREF(bytes);
    return NULL;
}

static PyMethodDef methods[] = {
    {"pack", pack, METH_VARARGS, "The tree as packed doubles."},
    {"mass_matrix", mass_matrix, METH_VARARGS, "M(q) as nested lists."},
    {"mass_matrix_into", mass_matrix_into, METH_VARARGS, "M(q) written into a float64 buffer."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_rigid",
                                    "The composite-rigid-body mass matrix in C.", -1, methods};

PyMODINIT_FUNC PyInit__rigid(void) { return PyModule_Create(&module); }
