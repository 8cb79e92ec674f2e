/*
 * smcspo_gym.sim._substeps: the physics substeps of smcspo_gym.sim.Simulator.step, in C.
 *
 * This is a faster copy of Simulator._step_python and Simulator.joint_torque, the reference
 * implementation in Python (sim.py documents the physics). It makes the same PyBullet calls
 * with the same arguments and does the same floating-point operations in the same order, so
 * that both give bit-identical trajectories (tests/sim/test_native_substeps.py checks this). What
 * it saves is the interpreter: the plain-float arithmetic of the friction and armature terms
 * and the argument building of the PyBullet calls. Build flags: -ffp-contract=off, so that no
 * compiler fuses a multiply and an add into an FMA, which would change the last bit.
 *
 * One function, run(); see its docstring. Arms of 1 to SM_MAX_N (16) joints. The inverse of
 * M + A for armature and Coulomb friction is smcspo_gym.sim.linalg.inv_spd's: its closed forms
 * up to 3x3, and above that the Cholesky factor of agents/smallmat.h, the header of the kernel
 * agents.kernel (one copy of that C code for the kernel and for this loop).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "smallmat.h"

#define MAX_JOINTS SM_MAX_N
#define PGS_ITERATIONS 100

/* Keyword names, interned once at import. */
static PyObject *key_forces, *key_client;

typedef struct {
    PyObject *get_states, *set_motors, *step_sim, *mass_matrix, *inverse_dynamics;
    PyObject *states_args;   /* (body, joints) */
    PyObject *motor_args;    /* (body, joints, TORQUE_CONTROL) */
    PyObject *cid_kwargs;    /* {"physicsClientId": cid} */
    PyObject *body, *zeros;
    PyObject *motor_kwargs;  /* {"forces": forces, "physicsClientId": cid} */
    PyObject *empty, *forces; /* (), and the list of torques handed to PyBullet */
    int n;
} Calls;

/* Fill c for run(): the PyBullet functions and their arguments, built once per call. */
static int calls_open(Calls *c, PyObject *calls, PyObject *body, PyObject *joints, PyObject *mode,
                      PyObject *cid, PyObject *zeros, PyObject *forces) {
    c->n = (int)PyList_GET_SIZE(joints);
    c->get_states = PyTuple_GET_ITEM(calls, 0);
    c->set_motors = PyTuple_GET_ITEM(calls, 1);
    c->step_sim = PyTuple_GET_ITEM(calls, 2);
    c->mass_matrix = PyTuple_GET_ITEM(calls, 3);
    c->inverse_dynamics = PyTuple_GET_ITEM(calls, 4);
    c->body = body;
    c->zeros = zeros;
    c->forces = forces;
    c->states_args = PyTuple_Pack(2, body, joints);
    c->motor_args = PyTuple_Pack(3, body, joints, mode);
    c->cid_kwargs = PyDict_New();
    c->motor_kwargs = PyDict_New();
    c->empty = PyTuple_New(0);
    if (c->forces == NULL || c->states_args == NULL || c->motor_args == NULL ||
        c->cid_kwargs == NULL || c->motor_kwargs == NULL || c->empty == NULL ||
        PyDict_SetItem(c->cid_kwargs, key_client, cid) < 0 ||
        PyDict_SetItem(c->motor_kwargs, key_client, cid) < 0 ||
        PyDict_SetItem(c->motor_kwargs, key_forces, forces) < 0)
        return -1;
    return 0;
}

static void calls_close(Calls *c) {
    Py_XDECREF(c->states_args);
    Py_XDECREF(c->motor_args);
    Py_XDECREF(c->cid_kwargs);
    Py_XDECREF(c->motor_kwargs);
    Py_XDECREF(c->empty);
    Py_XDECREF(c->forces);
}

/* One physics step with the torque in c->forces: setJointMotorControlArray, stepSimulation. */
static int physics_step(const Calls *c) {
    PyObject *out = PyObject_Call(c->set_motors, c->motor_args, c->motor_kwargs);
    if (out == NULL) return -1;
    Py_DECREF(out);
    out = PyObject_Call(c->step_sim, c->empty, c->cid_kwargs);
    if (out == NULL) return -1;
    Py_DECREF(out);
    return 0;
}


/* Python's min(max(x, lo), hi), with its tie and NaN behaviour (keep the first argument). */
static inline double clamp(double x, double lo, double hi) {
    double y = (lo > x) ? lo : x;
    return (hi < y) ? hi : y;
}

/* Read a list or tuple of n floats. */
static int read_doubles(PyObject *seq, double *out, int n, const char *what) {
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %d values, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (int j = 0; j < n; j++) {
        out[j] = PyFloat_AsDouble(items[j]);
        if (out[j] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

/* An optional per-joint list: NULL data for None. */
static int read_optional(PyObject *obj, double *out, int n, const char *what, int *present) {
    *present = obj != Py_None;
    return *present ? read_doubles(obj, out, n, what) : 0;
}

static PyObject *list_of_doubles(const double *x, int n) {
    PyObject *list = PyList_New(n);
    if (list == NULL) return NULL;
    for (int j = 0; j < n; j++) {
        PyObject *f = PyFloat_FromDouble(x[j]);
        if (f == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, j, f);
    }
    return list;
}

/* getJointStates: q and qd as doubles, and as new lists of the same float objects. */
static int read_state(const Calls *c, double *q, double *qd, PyObject **q_list,
                      PyObject **qd_list) {
    PyObject *states = PyObject_Call(c->get_states, c->states_args, c->cid_kwargs);
    if (states == NULL) return -1;
    PyObject *ql = NULL, *qdl = NULL;
    PyObject *rows = PySequence_Fast(states, "getJointStates");
    Py_DECREF(states);
    if (rows == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(rows) != c->n) {
        PyErr_SetString(PyExc_ValueError, "getJointStates: wrong number of joints");
        goto fail;
    }
    ql = PyList_New(c->n);
    qdl = PyList_New(c->n);
    if (ql == NULL || qdl == NULL) goto fail;
    for (int j = 0; j < c->n; j++) {
        PyObject *s = PySequence_Fast_GET_ITEM(rows, j);
        if (!PyTuple_Check(s) || PyTuple_GET_SIZE(s) < 2) {
            PyErr_SetString(PyExc_ValueError, "getJointStates: unexpected joint state");
            goto fail;
        }
        PyObject *pos = PyTuple_GET_ITEM(s, 0), *vel = PyTuple_GET_ITEM(s, 1);
        q[j] = PyFloat_AsDouble(pos);
        qd[j] = PyFloat_AsDouble(vel);
        if (PyErr_Occurred()) goto fail;
        Py_INCREF(pos);
        Py_INCREF(vel);
        PyList_SET_ITEM(ql, j, pos);
        PyList_SET_ITEM(qdl, j, vel);
    }
    Py_DECREF(rows);
    *q_list = ql;
    *qd_list = qdl;
    return 0;
fail:
    Py_DECREF(rows);
    Py_XDECREF(ql);
    Py_XDECREF(qdl);
    return -1;
}

/* Overwrite a list of n floats in place. */
static int set_doubles(PyObject *list, const double *x, int n) {
    for (int j = 0; j < n; j++) {
        PyObject *f = PyFloat_FromDouble(x[j]);
        if (f == NULL) return -1;
        PyList_SetItem(list, j, f); /* steals f, releases the old item */
    }
    return 0;
}

/* calculateInverseDynamics(body, q, qd, zeros): gravity + Coriolis torque h. */
static int bias_torque(const Calls *c, PyObject *q_list, PyObject *qd_list, double *h) {
    PyObject *args = PyTuple_Pack(4, c->body, q_list, qd_list, c->zeros);
    if (args == NULL) return -1;
    PyObject *out = PyObject_Call(c->inverse_dynamics, args, c->cid_kwargs);
    Py_DECREF(args);
    if (out == NULL) return -1;
    int rc = read_doubles(out, h, c->n, "calculateInverseDynamics");
    Py_DECREF(out);
    return rc;
}

/* calculateMassMatrix(body, q), row-major into m. */
static int mass_matrix(const Calls *c, PyObject *q_list, double *m) {
    PyObject *args = PyTuple_Pack(2, c->body, q_list);
    if (args == NULL) return -1;
    PyObject *out = PyObject_Call(c->mass_matrix, args, c->cid_kwargs);
    Py_DECREF(args);
    if (out == NULL) return -1;
    PyObject *rows = PySequence_Fast(out, "calculateMassMatrix");
    Py_DECREF(out);
    if (rows == NULL) return -1;
    int rc = 0;
    if (PySequence_Fast_GET_SIZE(rows) != c->n) {
        PyErr_SetString(PyExc_ValueError, "calculateMassMatrix: wrong size");
        rc = -1;
    }
    for (int i = 0; rc == 0 && i < c->n; i++)
        rc = read_doubles(PySequence_Fast_GET_ITEM(rows, i), m + i * c->n, c->n,
                          "calculateMassMatrix row");
    Py_DECREF(rows);
    return rc;
}

/* smcspo_gym.sim.linalg.inv_spd(m, diag): the same closed forms up to 3x3, operation for
 * operation, and the kernel's Cholesky inverse above (agents.kernel.inv_spd). -1 with the
 * kernel's ValueError set if M + A is refused. */
static int inverse(const double *m, const double *diag, int n, double *r) {
    if (n > 3) {
        double l[MAX_JOINTS * MAX_JOINTS];
        sm_where w = {0};
        int rc = sm_factor(m, diag, n, l, &w);
        if (rc != SM_OK) {
            sm_raise(rc, &w, diag ? "the mass matrix M(q) + A" : "the mass matrix M(q)");
            return -1;
        }
        sm_cho_inverse(l, n, r);
    } else if (n == 1) {
        r[0] = 1.0 / (m[0] + (diag ? diag[0] : 0.0));
    } else if (n == 2) {
        double a = m[0], b = m[1], c = m[2], d = m[3];
        if (diag) {
            a += diag[0];
            d += diag[1];
        }
        double det = a * d - b * c;
        r[0] = d / det;
        r[1] = -b / det;
        r[2] = -c / det;
        r[3] = a / det;
    } else {
        double a = m[0], b = m[1], c = m[2], d = m[3], e = m[4], f = m[5];
        double g = m[6], h = m[7], i = m[8];
        if (diag) {
            a += diag[0];
            e += diag[1];
            i += diag[2];
        }
        double c00 = e * i - f * h, c01 = f * g - d * i, c02 = d * h - e * g;
        double det = a * c00 + b * c01 + c * c02;
        double s = 1.0 / det;
        r[0] = c00 * s;
        r[1] = (c * h - b * i) * s;
        r[2] = (b * f - c * e) * s;
        r[3] = c01 * s;
        r[4] = (a * i - c * g) * s;
        r[5] = (c * d - a * f) * s;
        r[6] = c02 * s;
        r[7] = (b * g - a * h) * s;
        r[8] = (a * e - b * d) * s;
    }
    return 0;
}

/* smcspo_gym.sim.linalg.matvec: its sums for 2 and 3 joints, else the kernel's (from 0.0). */
static void matvec(const double *m, const double *v, int n, double *out) {
    if (n != 2 && n != 3) {
        sm_matvec(m, v, n, out);
        return;
    }
    for (int i = 0; i < n; i++) {
        const double *row = m + i * n;
        if (n == 3)
            out[i] = row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
        else
            out[i] = row[0] * v[0] + row[1] * v[1];
    }
}

/* smcspo_gym.sim.drive.sigmoid_torque: Gaz et al.'s friction, the torque against motion. */
static inline double sigmoid(double a, double b, double c, double zero, double v) {
    return a / (1.0 + exp(-b * (v + c))) - zero;
}

/* smcspo_gym.sim.solve_box_friction: projected Gauss-Seidel, the same sweep order. */
static void solve_box(const double *w, const double *v_free, const double *lo, const double *hi,
                      double *f, int n) {
    for (int j = 0; j < n; j++) f[j] = clamp(f[j], lo[j], hi[j]);
    double top = hi[0], bottom = lo[0];
    for (int j = 1; j < n; j++) {
        if (hi[j] > top) top = hi[j];
        if (lo[j] < bottom) bottom = lo[j];
    }
    double scale = (-bottom > top) ? -bottom : top;
    double tol = 1e-13 * ((scale > 1e-300) ? scale : 1e-300);
    for (int it = 0; it < PGS_ITERATIONS; it++) {
        double change = 0.0;
        for (int j = 0; j < n; j++) {
            const double *row = w + j * n;
            double v = v_free[j];
            for (int i = 0; i < n; i++) v -= row[i] * f[i];
            double next = clamp(f[j] + v / row[j], lo[j], hi[j]);
            double d = fabs(next - f[j]);
            if (d > change) change = d;
            f[j] = next;
        }
        if (change <= tol) break;
    }
}

/* The drive terms of one run() call: per-joint data, with a flag for each term that is on. */
typedef struct {
    int n, has_visc, has_arm, has_hi, has_lo, has_sig, has_lag;
    double dt, lag_gain, lag_mean;
    double visc[MAX_JOINTS], arm[MAX_JOINTS], hi[MAX_JOINTS], lo[MAX_JOINTS];
    double sig_a[MAX_JOINTS], sig_b[MAX_JOINTS], sig_c[MAX_JOINTS], sig_z[MAX_JOINTS];
    double fr[MAX_JOINTS]; /* the Coulomb torques of the last physics step (warm start) */
} DriveC;

/* Read the drive arguments of run() into d (n, dt and the lag gains already set). */
static int read_drive(DriveC *d, PyObject *friction, PyObject *visc_obj, PyObject *arm_obj,
                      PyObject *hi_obj, PyObject *lo_obj, PyObject *sig_obj) {
    const int n = d->n;
    d->has_sig = sig_obj != Py_None;
    if (d->has_sig && (!PyTuple_Check(sig_obj) || PyTuple_GET_SIZE(sig_obj) != 4)) {
        PyErr_SetString(PyExc_ValueError, "run: sigmoid must be None or a tuple of 4 lists");
        return -1;
    }
    /* The actuator lag: off at a gain of exactly 0 (no arithmetic, so no change in any bit). */
    d->has_lag = d->lag_gain != 0.0;
    if (read_doubles(friction, d->fr, n, "friction") ||
        read_optional(visc_obj, d->visc, n, "viscous", &d->has_visc) ||
        read_optional(arm_obj, d->arm, n, "armature", &d->has_arm) ||
        read_optional(hi_obj, d->hi, n, "coulomb_hi", &d->has_hi) ||
        read_optional(lo_obj, d->lo, n, "coulomb_lo", &d->has_lo))
        return -1;
    if (d->has_sig && (read_doubles(PyTuple_GET_ITEM(sig_obj, 0), d->sig_a, n, "sigmoid p1") ||
                       read_doubles(PyTuple_GET_ITEM(sig_obj, 1), d->sig_b, n, "sigmoid p2") ||
                       read_doubles(PyTuple_GET_ITEM(sig_obj, 2), d->sig_c, n, "sigmoid p3") ||
                       read_doubles(PyTuple_GET_ITEM(sig_obj, 3), d->sig_z, n, "sigmoid zero")))
        return -1;
    if (d->has_hi != d->has_lo) {
        PyErr_SetString(PyExc_ValueError, "run: coulomb_hi and coulomb_lo go together");
        return -1;
    }
    return 0;
}

/* The Coulomb solve of joint_torque after the free acceleration qdd: f and dv, fr updated. */
static void coulomb_step(DriveC *d, const double *m_inv, const double *qd, const double *qdd,
                         double *f, double *dv) {
    const int n = d->n;
    const double dt = d->dt;
    double v_free[MAX_JOINTS];
    for (int j = 0; j < n; j++) {
        v_free[j] = qd[j] + dt * qdd[j];
        f[j] = v_free[j] > 0.0 ? d->hi[j] : d->lo[j];
    }
    matvec(m_inv, f, n, dv);
    for (int j = 0; j < n; j++) {
        if ((v_free[j] - dt * dv[j]) * v_free[j] <= 0.0) {
            double w[MAX_JOINTS * MAX_JOINTS];
            for (int k = 0; k < n * n; k++) w[k] = dt * m_inv[k];
            memcpy(f, d->fr, sizeof(double) * MAX_JOINTS);
            solve_box(w, v_free, d->lo, d->hi, f, n);
            matvec(m_inv, f, n, dv);
            break;
        }
    }
    memcpy(d->fr, f, sizeof(double) * MAX_JOINTS);
}

/* smcspo_gym.sim.drive.joint_torque for one physics step: the torque to apply, from the motor
 * torque and the state (q_list, qd_list the same floats as qd, for the PyBullet queries). */
static int substep_torque(const Calls *c, DriveC *d, const double *motor, const double *qd,
                          PyObject *q_list, PyObject *qd_list, double *applied) {
    const int n = d->n;
    double net[MAX_JOINTS], h[MAX_JOINTS];
    for (int j = 0; j < n; j++) net[j] = d->has_visc ? motor[j] - d->visc[j] * qd[j] : motor[j];
    if (d->has_sig)
        for (int j = 0; j < n; j++)
            net[j] = net[j] - sigmoid(d->sig_a[j], d->sig_b[j], d->sig_c[j], d->sig_z[j], qd[j]);
    if (!d->has_arm && !d->has_hi) {
        memcpy(applied, net, sizeof(net));
        return 0;
    }
    int have_h = 0, moving = 0;
    for (int j = 0; j < n; j++) moving |= qd[j] != 0.0;
    if (d->has_hi && !moving) {
        /* At rest: friction holds every joint if it can (see joint_torque). */
        if (bias_torque(c, q_list, qd_list, h)) return -1;
        have_h = 1;
        double stat[MAX_JOINTS];
        int holds = 1;
        for (int j = 0; j < n; j++) {
            stat[j] = net[j] - h[j];
            holds &= d->lo[j] <= stat[j] && stat[j] <= d->hi[j];
        }
        if (holds) {
            memcpy(d->fr, stat, sizeof(stat));
            memcpy(applied, h, sizeof(h));
            return 0;
        }
    }
    double m[MAX_JOINTS * MAX_JOINTS], m_inv[MAX_JOINTS * MAX_JOINTS];
    double rhs[MAX_JOINTS], qdd[MAX_JOINTS];
    if (mass_matrix(c, q_list, m)) return -1;
    if (!have_h && bias_torque(c, q_list, qd_list, h)) return -1;
    if (inverse(m, d->has_arm ? d->arm : NULL, n, m_inv)) return -1;
    for (int j = 0; j < n; j++) rhs[j] = net[j] - h[j];
    matvec(m_inv, rhs, n, qdd);
    if (d->has_hi) {
        double f[MAX_JOINTS], dv[MAX_JOINTS];
        coulomb_step(d, m_inv, qd, qdd, f, dv);
        for (int j = 0; j < n; j++) {
            net[j] = net[j] - f[j];
            qdd[j] = qdd[j] - dv[j];
        }
    }
    for (int j = 0; j < n; j++) applied[j] = d->has_arm ? net[j] - d->arm[j] * qdd[j] : net[j];
    return 0;
}

PyDoc_STRVAR(run_doc,
"run(calls, body, joints, cid, torque_mode, zeros, tau, n_substeps, q, qd, viscous, armature,\n"
"    coulomb_hi, coulomb_lo, dt, friction, lag_gain, lag_mean, lag, sigmoid) -> (q, qd)\n"
"\n"
"Hold the motor torque tau for n_substeps physics steps from the joint state (q, qd).\n"
"\n"
"calls: (getJointStates, setJointMotorControlArray, stepSimulation, calculateMassMatrix,\n"
"calculateInverseDynamics). viscous, armature, coulomb_hi, coulomb_lo: lists of n floats or\n"
"None (coulomb_hi and coulomb_lo together). friction: the list of n friction torques of the\n"
"last physics step (the solver's warm start), updated in place. lag_gain, lag_mean: the\n"
"actuator lag's gains per physics step (drive.lag_gains), 0.0 for no lag; lag: the list of n\n"
"lag states, updated in place (lag += lag_gain (tau - lag) per physics step, whose motor\n"
"torque is lag + lag_mean (tau - lag)); untouched without lag. sigmoid: None, or a tuple of\n"
"four lists of n floats (p1, p2, p3 and the value at rest of drive.sigmoid_torque), whose\n"
"torque is subtracted after the viscous term. Returns the joint state after\n"
"the last step as two lists. When no torque term depends on the state (no viscous, sigmoid,\n"
"armature or Coulomb term), the joints are read once, after the last step, not at every step.\n"
"1 to 16 joints (agents.kernel.MAX_N).");

static PyObject *run(PyObject *self, PyObject *args) {
    PyObject *calls, *body, *joints, *cid, *mode, *zeros, *tau_obj, *q_obj, *qd_obj;
    PyObject *visc_obj, *arm_obj, *hi_obj, *lo_obj, *friction, *lag_obj, *sig_obj;
    int n_substeps;
    DriveC d = {0};
    if (!PyArg_ParseTuple(args, "O!OO!OOO!OiOOOOOOdO!ddO!O:run", &PyTuple_Type, &calls, &body,
                          &PyList_Type, &joints, &cid, &mode, &PyList_Type, &zeros, &tau_obj,
                          &n_substeps, &q_obj, &qd_obj, &visc_obj, &arm_obj, &hi_obj, &lo_obj,
                          &d.dt, &PyList_Type, &friction, &d.lag_gain, &d.lag_mean, &PyList_Type,
                          &lag_obj, &sig_obj))
        return NULL;
    const int n = d.n = (int)PyList_GET_SIZE(joints);
    if (n < 1 || n > MAX_JOINTS) {
        PyErr_Format(PyExc_ValueError, "run: 1 to %d joints, got %d", MAX_JOINTS, n);
        return NULL;
    }
    if (PyTuple_GET_SIZE(calls) != 5 || PyList_GET_SIZE(friction) != n ||
        PyList_GET_SIZE(zeros) != n || PyList_GET_SIZE(lag_obj) != n) {
        PyErr_SetString(PyExc_ValueError, "run: calls must hold 5 functions, friction, lag and "
                                          "zeros one value per joint");
        return NULL;
    }
    double tau[MAX_JOINTS], q[MAX_JOINTS], qd[MAX_JOINTS], lag[MAX_JOINTS];
    if (read_doubles(tau_obj, tau, n, "tau") || read_doubles(q_obj, q, n, "q") ||
        read_doubles(qd_obj, qd, n, "qd") || read_doubles(lag_obj, lag, n, "lag") ||
        read_drive(&d, friction, visc_obj, arm_obj, hi_obj, lo_obj, sig_obj))
        return NULL;
    Calls c = {0};
    PyObject *result = NULL, *q_list = NULL, *qd_list = NULL;
    if (calls_open(&c, calls, body, joints, mode, cid, zeros, list_of_doubles(tau, n))) goto done;
    q_list = list_of_doubles(q, n);
    qd_list = list_of_doubles(qd, n);
    if (q_list == NULL || qd_list == NULL) goto done;
    /* Without viscous, sigmoid, armature and Coulomb terms the torque is the motor torque
     * whatever the state (the lag does not read the state either). */
    const int state_free = !d.has_visc && !d.has_arm && !d.has_hi && !d.has_sig;

    for (int step = 0; step < n_substeps; step++) {
        double applied[MAX_JOINTS], lagged[MAX_JOINTS];
        const double *motor = tau;
        if (d.has_lag) {
            /* drive.lag_step: the step's mean motor torque, then the lag's exact update. */
            for (int j = 0; j < n; j++) lagged[j] = lag[j] + d.lag_mean * (tau[j] - lag[j]);
            for (int j = 0; j < n; j++) lag[j] = lag[j] + d.lag_gain * (tau[j] - lag[j]);
            motor = lagged;
        }
        if (substep_torque(&c, &d, motor, qd, q_list, qd_list, applied)) goto done;
        if ((!state_free || d.has_lag) && set_doubles(c.forces, applied, n)) goto done;
        if (physics_step(&c)) goto done;
        if (!state_free || step == n_substeps - 1) {
            Py_CLEAR(q_list);
            Py_CLEAR(qd_list);
            if (read_state(&c, q, qd, &q_list, &qd_list)) goto done;
        }
    }
    for (int j = 0; j < n; j++) {
        PyObject *f = PyFloat_FromDouble(d.fr[j]);
        if (f == NULL) goto done;
        PyList_SetItem(friction, j, f); /* steals f */
    }
    if (d.has_lag && set_doubles(lag_obj, lag, n)) goto done;
    result = PyTuple_Pack(2, q_list, qd_list);
done:
    calls_close(&c);
    Py_XDECREF(q_list);
    Py_XDECREF(qd_list);
    return result;
}

static PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, run_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    "smcspo_gym.sim._substeps",
    "The physics substeps of smcspo_gym.sim.Simulator.step in C (see sim.py).",
    -1,
    methods,
};

PyMODINIT_FUNC PyInit__substeps(void) {
    key_forces = PyUnicode_InternFromString("forces");
    key_client = PyUnicode_InternFromString("physicsClientId");
    if (key_forces == NULL || key_client == NULL) return NULL;
    return PyModule_Create(&module);
}
