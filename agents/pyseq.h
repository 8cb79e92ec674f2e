/*
 * pyseq.h: reading a Python sequence of numbers into doubles, for the agents' C extensions
 * (_kernel.c, _laws.c, observers/_steps.c). One copy of the reader: include it after Python.h.
 */
#ifndef AGENTS_PYSEQ_H
#define AGENTS_PYSEQ_H

/* The n doubles of the sequence obj into out (n or more entries when at_least is nonzero).
 * Returns -1 with an error set: a ValueError "<func>: <what> must have [at least ]n entries,
 * got k" on a wrong length, or Python's own on a non-sequence or a non-number. */
static int sm_read_doubles(PyObject *obj, double *out, Py_ssize_t n, int at_least,
                           const char *func, const char *what) {
    PyObject *fast = PySequence_Fast(obj, "expected a sequence of numbers");
    if (fast == NULL) return -1;
    Py_ssize_t k = PySequence_Fast_GET_SIZE(fast);
    if (at_least ? k < n : k != n) {
        PyErr_Format(PyExc_ValueError, "%s: %s must have %s%zd entries, got %zd", func, what,
                     at_least ? "at least " : "", n, k);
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

#endif
