/* The compiled control step of afsnc_drake's controllers (module afsnc_drake._step).
 *
 * One controller sample (THEORY.md sections 4 and 10) in one C call: the same operations
 * as afsnc_drake/update.py's control_update, which composes the plain functions of
 * surfaces.py, rbf.py and laws.py and is the reference this file is held to
 * (tests/test_compiled_step.py, to 1e-12 in every mode). It exists for speed only: one
 * call instead of about forty numpy calls on 2- to 24-element arrays (docs/PERFORMANCE.md).
 *
 * Nothing is kept between calls: every call is handed the controller's parameter vector
 * (its Context's numeric parameter, in the layout of params.PARAM_VECTOR_FIELDS, mirrored
 * by PARAM_FIELDS below), its three inputs and the numpy view of its discrete state,
 * which it updates in place. The scratch memory is this module's own.
 *
 * Only the CPython C API and the buffer protocol are used (no numpy headers), so it
 * builds with any C compiler that builds Python extensions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef STEP_SOURCE_HASH
#define STEP_SOURCE_HASH "unknown"
#endif

/* Return codes of step() (mirrored in afsnc_drake/kernel.py). */
enum {
    STEP_DONE = 0,         /* the sample is taken, the torque checked */
    STEP_CHECK_STATE = 2,  /* ||x||^2 beyond STATE_SAFE_SQ (or not finite): nothing done;
                              check, then call again with FLAG_NO_STATE_CHECK */
    STEP_CHECK_TORQUE = 3, /* the sample is taken; ||tau||^2 beyond TORQUE_SAFE_SQ */
};

/* Flags of step(). */
enum {
    FLAG_FAST = 1,           /* the fast surface of eq. (6) (else the linear one) */
    FLAG_NETWORK = 2,        /* the RBF network */
    FLAG_ADAPTIVE = 4,       /* the adaptive gain xi */
    FLAG_NO_STATE_CHECK = 8, /* skip the state check (the caller has done the exact one) */
};

/* The divergence check's fast path (afsnc_drake/monitor.py's limits: |q|, |v| <= 1e3,
 * |tau| <= 1e6): a sum of squares within the square of the smallest limit bounds every
 * element by that limit. kernel.py checks these against monitor.py. */
#define STATE_SAFE_SQ 1e6
#define TORQUE_SAFE_SQ 1e12

/* The parameter vector: ten per-joint fields (n values each), then eleven scalars. */
enum {
    P_K1, P_K2, P_LAM, P_PHI1, P_PHI2, P_R, P_Q_GAIN, P_DEAD_ZONE, P_TORQUE_LIMIT, P_W_MAX,
    NUM_PER_JOINT
};
enum {
    P_WIDTH, P_C_SPAN, P_XI0, P_GAMMA_XI, P_SIGMA_XI, P_XI_MAX, P_SWITCHING, P_BOUNDARY,
    P_ANTI_WINDUP, P_LEAKAGE, P_SIGMA_W, NUM_SCALAR
};
static const char *param_fields[] = {
    "k1", "k2", "lam", "phi1", "phi2", "r", "q_gain", "dead_zone", "torque_limit", "w_max",
    "width", "c_span", "xi0", "gamma_xi", "sigma_xi", "xi_max", "switching", "boundary",
    "anti_windup", "leakage", "sigma_w"};
enum { LEAK_NONE = 0, LEAK_SIGMA = 1, LEAK_E = 2 };

/* Scratch memory, grown as needed (the GIL serialises the calls). */
static double *scratch = NULL;
static size_t scratch_size = 0;

static double *get_scratch(size_t count) {
    if (count > scratch_size) {
        double *grown = realloc(scratch, count * sizeof(double));
        if (!grown) {
            PyErr_NoMemory();
            return NULL;
        }
        scratch = grown;
        scratch_size = count;
    }
    return scratch;
}

/* A C-contiguous float64 buffer of `obj` (writable if asked); its size in values is
 * returned in *count. On failure: an exception naming `name` and -1. */
static int get_doubles(PyObject *obj, const char *name, int writable, Py_buffer *view,
                       Py_ssize_t *count) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "step: %s must be a %sC-contiguous float64 array",
                     name, writable ? "writable " : "");
        return -1;
    }
    if (view->itemsize != 8 || !view->format || strcmp(view->format, "d") != 0) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "step: %s must hold float64 values", name);
        return -1;
    }
    *count = view->len / 8;
    return 0;
}

static int size_error(const char *name, Py_ssize_t got, Py_ssize_t want) {
    PyErr_Format(PyExc_ValueError, "step: %s must hold %zd values, got %zd", name, want, got);
    return -1;
}

/* The sample itself, on plain arrays (see control_update in update.py). */
static int sample(int flags, double T, const double *p, int n, int b, const double *x,
                  double *tau, double *diag, double *learned, double *work) {
    const int m = 5 * n;
    const double *k1 = p + P_K1 * n, *k2 = p + P_K2 * n, *lam = p + P_LAM * n;
    const double *phi1 = p + P_PHI1 * n, *phi2 = p + P_PHI2 * n, *r = p + P_R * n;
    const double *qg = p + P_Q_GAIN * n, *dz = p + P_DEAD_ZONE * n;
    const double *lim = p + P_TORQUE_LIMIT * n, *wmax = p + P_W_MAX * n;
    const double *ps = p + NUM_PER_JOINT * n;
    const int saturation = ps[P_SWITCHING] != 0.0;
    const int anti_windup = ps[P_ANTI_WINDUP] != 0.0;
    const int leakage = (int)ps[P_LEAKAGE];
    double *s = diag, *f_hat = diag + n, *xi_used = diag + 2 * n, *w_norm = diag + 2 * n + 1;
    double *W = learned, *xi = learned + (size_t)b * n;
    double *sw = work, *tau_raw = work + n, *phi = work + 2 * n;
    int *frozen = (int *)(work + 2 * n + b); /* n ints fit in n doubles */
    const double *q = x, *v = x + n, *qd = x + 2 * n, *vd = x + 3 * n;

    /* 1. The surface and the switching function. */
    for (int i = 0; i < n; i++) {
        double e = qd[i] - q[i], edot = vd[i] - v[i];
        if (flags & FLAG_FAST) {
            double sig = pow(fabs(e), r[i]) * (e > 0.0 ? 1.0 : e < 0.0 ? -1.0 : 0.0);
            s[i] = edot + phi1[i] * e + phi2[i] * sig;
        } else {
            s[i] = edot + lam[i] * e;
        }
        if (saturation) {
            double u = s[i] / ps[P_BOUNDARY];
            sw[i] = u < -1.0 ? -1.0 : (u > 1.0 ? 1.0 : u);
        } else {
            sw[i] = s[i] > 0.0 ? 1.0 : s[i] < 0.0 ? -1.0 : s[i] == 0.0 ? 0.0 : s[i];
        }
    }
    /* 2. The features and the estimate f_hat = W_k^T phi. */
    if (flags & FLAG_NETWORK) {
        const double c = ps[P_C_SPAN], den = 2.0 * ps[P_WIDTH] * ps[P_WIDTH];
        const double step = b > 1 ? (c - (-c)) / (b - 1) : 0.0;
        for (int j = 0; j < b; j++) {
            double level = b == 1 ? 0.0 : (j == b - 1 ? c : j * step + (-c));
            double d2 = 0.0;
            for (int i = 0; i < m; i++) {
                double d = x[i] - level;
                d2 += d * d;
            }
            phi[j] = exp(-d2 / den);
        }
        for (int i = 0; i < n; i++) f_hat[i] = 0.0;
        for (int j = 0; j < b; j++)
            for (int i = 0; i < n; i++) f_hat[i] += phi[j] * W[(size_t)j * n + i];
    } else {
        for (int i = 0; i < n; i++) f_hat[i] = 0.0;
    }
    /* 3. The torque, clipped to the controller's limit. */
    const double xi_k = (flags & FLAG_ADAPTIVE) ? *xi : 0.0;
    *xi_used = xi_k;
    double tt = 0.0;
    int any_frozen = 0;
    for (int i = 0; i < n; i++) {
        tau_raw[i] = f_hat[i] + (k1[i] + xi_k) * s[i] + k2[i] * sw[i];
        double t = tau_raw[i] < -lim[i] ? -lim[i] : (tau_raw[i] > lim[i] ? lim[i] : tau_raw[i]);
        tau[i] = t;
        tt += t * t;
        frozen[i] = anti_windup && fabs(tau_raw[i]) > lim[i] && s[i] * tau_raw[i] > 0.0;
        any_frozen |= frozen[i];
    }
    double ss = 0.0;
    for (int i = 0; i < n; i++) ss += s[i] * s[i];
    /* 4. The weights: leakage, dead zone, anti-windup, projection. */
    if (flags & FLAG_NETWORK) {
        double rho = leakage == LEAK_SIGMA ? ps[P_SIGMA_W]
                     : leakage == LEAK_E   ? ps[P_SIGMA_W] * sqrt(ss)
                                           : 0.0;
        for (int i = 0; i < n; i++) {
            if (fabs(s[i]) > dz[i] && !frozen[i]) {
                for (int j = 0; j < b; j++) {
                    double *w = W + (size_t)j * n + i;
                    *w = *w + T * ((phi[j] * s[i] - rho * *w) * qg[i]);
                }
            }
            double norm2 = 0.0;
            for (int j = 0; j < b; j++) norm2 += W[(size_t)j * n + i] * W[(size_t)j * n + i];
            double norm = sqrt(norm2);
            if (norm > wmax[i]) {
                double scale = wmax[i] / norm;
                norm2 = 0.0;
                for (int j = 0; j < b; j++) {
                    double *w = W + (size_t)j * n + i;
                    *w = *w * scale;
                    norm2 += *w * *w;
                }
                norm = sqrt(norm2);
            }
            w_norm[i] = norm;
        }
    } else {
        for (int i = 0; i < n; i++) {
            double norm2 = 0.0;
            for (int j = 0; j < b; j++) norm2 += W[(size_t)j * n + i] * W[(size_t)j * n + i];
            w_norm[i] = sqrt(norm2);
        }
    }
    /* 5. The bounded gain, held while any joint is frozen. */
    if ((flags & FLAG_ADAPTIVE) && !any_frozen) {
        double next = xi_k + T * (ps[P_GAMMA_XI] * ss - ps[P_SIGMA_XI] * (xi_k - ps[P_XI0]));
        /* min(max(next, 0), xi_max) as Python's min and max (NaN stays NaN) */
        next = 0.0 > next ? 0.0 : next;
        *xi = ps[P_XI_MAX] < next ? ps[P_XI_MAX] : next;
    }
    return tt <= TORQUE_SAFE_SQ ? STEP_DONE : STEP_CHECK_TORQUE;
}

/* step(flags, period, params, x_state, x_desired, x_accel, state) -> code
 *
 * x_accel may be None (zero). state = [tau (n), s (n), f_hat (n), xi_used, w_norm (n),
 * W (b x n, row-major), xi]: the controller's one discrete state group. */
static PyObject *step(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs) {
    static const char *names[] = {"params", "estimated_state", "desired_state",
                                  "desired_acceleration", "state"};
    enum { NUM_BUFFERS = 5 };
    if (nargs != 2 + NUM_BUFFERS) {
        PyErr_SetString(PyExc_TypeError, "step(flags, period, params, x_state, x_desired, "
                                         "x_accel, state)");
        return NULL;
    }
    long flags = PyLong_AsLong(args[0]);
    if (flags == -1 && PyErr_Occurred()) return NULL;
    double T = PyFloat_AsDouble(args[1]);
    if (T == -1.0 && PyErr_Occurred()) return NULL;
    Py_buffer views[NUM_BUFFERS];
    Py_ssize_t counts[NUM_BUFFERS];
    int acquired[NUM_BUFFERS] = {0};
    PyObject *result = NULL;
    for (int i = 0; i < NUM_BUFFERS; i++) {
        PyObject *obj = args[2 + i];
        if (i == 3 && obj == Py_None) {
            counts[i] = -1;
            continue;
        }
        if (get_doubles(obj, names[i], i == 4, &views[i], &counts[i]) < 0) goto done;
        acquired[i] = 1;
    }
    {
        const Py_ssize_t n = counts[2] / 2;
        if (n < 1 || counts[2] != 2 * n) {
            size_error("desired_state", counts[2], 2 * (n < 1 ? 1 : n));
            goto done;
        }
        if (counts[0] != NUM_PER_JOINT * n + NUM_SCALAR) {
            size_error("params", counts[0], NUM_PER_JOINT * n + NUM_SCALAR);
            goto done;
        }
        if (counts[1] != 2 * n) { size_error("estimated_state", counts[1], 2 * n); goto done; }
        if (counts[3] != -1 && counts[3] != n) {
            size_error("desired_acceleration", counts[3], n);
            goto done;
        }
        /* state = [tau, diag (3n + 1), learned (b n + 1)] */
        const Py_ssize_t learned = counts[4] - 4 * n - 1;
        if (learned < n + 1 || (learned - 1) % n != 0) {
            size_error("state", counts[4], 5 * n + 2);
            goto done;
        }
        const Py_ssize_t b = (learned - 1) / n, m = 5 * n;
        double *x = get_scratch((size_t)(m + 3 * n + b));
        if (!x) goto done;
        memcpy(x, views[1].buf, (size_t)(2 * n) * sizeof(double));
        memcpy(x + 2 * n, views[2].buf, (size_t)(2 * n) * sizeof(double));
        if (acquired[3]) memcpy(x + 4 * n, views[3].buf, (size_t)n * sizeof(double));
        else memset(x + 4 * n, 0, (size_t)n * sizeof(double));
        double xx = 0.0;
        for (Py_ssize_t i = 0; i < m; i++) xx += x[i] * x[i];
        int status;
        if (!(flags & FLAG_NO_STATE_CHECK) && !(xx <= STATE_SAFE_SQ)) {
            status = STEP_CHECK_STATE;
        } else {
            double *state = (double *)views[4].buf;
            status = sample((int)flags, T, (const double *)views[0].buf, (int)n, (int)b, x,
                            state, state + n, state + 4 * n + 1, x + m);
        }
        result = PyLong_FromLong(status);
    }
done:
    for (int i = 0; i < NUM_BUFFERS; i++)
        if (acquired[i]) PyBuffer_Release(&views[i]);
    return result;
}

static PyMethodDef step_methods[] = {
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "step(flags, period, params, x_state, x_desired, x_accel, state) -> code: one "
     "controller sample (see afsnc_drake/kernel.py)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef step_module = {
    PyModuleDef_HEAD_INIT, "_step",
    "The compiled control step of afsnc_drake (used through afsnc_drake.kernel).", -1,
    step_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__step(void) {
    PyObject *mod = PyModule_Create(&step_module);
    if (!mod) return NULL;
    PyObject *fields = PyTuple_New(NUM_PER_JOINT + NUM_SCALAR);
    if (!fields) goto fail;
    for (int i = 0; i < NUM_PER_JOINT + NUM_SCALAR; i++)
        PyTuple_SET_ITEM(fields, i, PyUnicode_FromString(param_fields[i]));
    if (PyModule_AddObject(mod, "PARAM_FIELDS", fields) < 0) {
        Py_DECREF(fields);
        goto fail;
    }
    if (PyModule_AddIntConstant(mod, "NUM_PER_JOINT", NUM_PER_JOINT) < 0 ||
        PyModule_AddStringConstant(mod, "SOURCE_HASH", STEP_SOURCE_HASH) < 0 ||
        PyModule_AddIntConstant(mod, "DONE", STEP_DONE) < 0 ||
        PyModule_AddIntConstant(mod, "CHECK_STATE", STEP_CHECK_STATE) < 0 ||
        PyModule_AddIntConstant(mod, "CHECK_TORQUE", STEP_CHECK_TORQUE) < 0 ||
        PyModule_AddIntConstant(mod, "FLAG_FAST", FLAG_FAST) < 0 ||
        PyModule_AddIntConstant(mod, "FLAG_NETWORK", FLAG_NETWORK) < 0 ||
        PyModule_AddIntConstant(mod, "FLAG_ADAPTIVE", FLAG_ADAPTIVE) < 0 ||
        PyModule_AddIntConstant(mod, "FLAG_NO_STATE_CHECK", FLAG_NO_STATE_CHECK) < 0 ||
        PyModule_AddObject(mod, "STATE_SAFE_SQ", PyFloat_FromDouble(STATE_SAFE_SQ)) < 0 ||
        PyModule_AddObject(mod, "TORQUE_SAFE_SQ", PyFloat_FromDouble(TORQUE_SAFE_SQ)) < 0)
        goto fail;
    return mod;
fail:
    Py_DECREF(mod);
    return NULL;
}
