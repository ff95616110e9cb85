/* The compiled control step of afsnc_drake's controllers (module afsnc_drake._step).
 *
 * One sample of SlidingModeControllerBase._update_numpy done in C: the same operations, in the
 * same order, on the same precomputed matrices as the numpy path of controllers.py.
 * The math is not defined here: the surface, feature and torque matrices are those of
 * SurfaceMap, RbfFeatureMap and TorqueMap (surfaces.py, rbf.py, laws.py), passed in
 * when the Kernel is made; this file applies them. What it does itself is the
 * elementwise part that the numpy path also does itself: sig(e)^r = copysign(|e|^r, e),
 * sw(s) (sign or sat(s / Phi)), the features' exp, the weight increment
 * phi (s Q T)^T, the bounded xi step and the two sums of squares of the divergence
 * check. tests/test_compiled_step.py holds it to the numpy path (to 1e-12) in every
 * mode, and docs/PERFORMANCE.md says why it exists.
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

/* Return codes of Kernel.step (mirrored in afsnc_drake/kernel.py). */
enum {
    STEP_DONE = 0,          /* the sample is taken, the torque checked */
    STEP_DUPLICATE = 1,     /* a second update at the time of the last one: nothing done */
    STEP_CHECK_STATE = 2,   /* ||x||^2 beyond the safe bound: nothing done; check, then
                               call again with check_state = 0 */
    STEP_CHECK_TORQUE = 3,  /* the sample is taken; ||tau||^2 beyond the safe bound */
};

enum { SW_SIGN = 0, SW_SATURATION = 1 };

/* The six state groups a step writes, as buffers of the numpy views handed to bind(). */
enum { B_INTERNAL, B_S, B_W, B_FHAT, B_XI_USED, B_TAU, NUM_BOUND };
static const char *bound_names[NUM_BOUND] = {
    "internal", "s", "W", "f_hat", "xi_used", "tau"};

typedef struct {
    PyObject_HEAD
    int n, b, m;              /* joints, centres, network input size 5n */
    int fast, network, adaptive, switching, xi_constant;
    double boundary, gamma_xi, sigma_xi, xi0, xi_max, period;
    double state_safe_sq, torque_safe_sq;
    int nz;                   /* columns of the surface matrix: 2n or 3n */
    double *A;                /* n x nz, SurfaceMap.A */
    double *r;                /* n exponents (fast surface) */
    double *G;                /* b x (m + 2), RbfFeatureMap.G */
    double *K;                /* n x 3n, TorqueMap.K; diagonal of the first block = K1+xi */
    double *k1;               /* n */
    double *q_period;         /* n, Q T */
    double last_xi;           /* the xi the first block's diagonal holds (NAN: none yet) */
    /* scratch */
    double *xa;               /* [x (m), 1, ||x||^2] */
    double *z;                /* [e, edot, sig(e)^r] */
    double *u;                /* [s, sw, f_hat] */
    double *phi;              /* b */
    double *qs;               /* n, s Q T */
    Py_buffer bound[NUM_BOUND];
    int is_bound;
    double *mem;
} Kernel;

static void release_bound(Kernel *k) {
    if (k->is_bound) {
        for (int i = 0; i < NUM_BOUND; i++) PyBuffer_Release(&k->bound[i]);
        k->is_bound = 0;
    }
}

static void Kernel_dealloc(Kernel *k) {
    release_bound(k);
    free(k->mem);
    Py_TYPE(k)->tp_free((PyObject *)k);
}

/* Copies a float64 buffer of exactly `count` values (any shape, C-contiguous) to dst. */
static int copy_doubles(PyObject *obj, const char *name, Py_ssize_t count, double *dst) {
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyErr_Format(PyExc_TypeError, "Kernel: %s must be a C-contiguous float64 array",
                     name);
        return -1;
    }
    int ok = view.itemsize == 8 && view.format && strcmp(view.format, "d") == 0 &&
             view.len == count * 8;
    if (ok) memcpy(dst, view.buf, (size_t)view.len);
    else PyErr_Format(PyExc_ValueError,
                      "Kernel: %s must hold %zd float64 values, got %zd bytes of '%s'",
                      name, count, view.len, view.format ? view.format : "B");
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

static int Kernel_init(Kernel *k, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {
        "n", "b", "fast", "network", "adaptive", "switching", "boundary",
        "A", "r", "G", "K", "k1", "q_period", "gamma_xi", "sigma_xi", "xi0", "xi_max",
        "period", "xi_constant", "state_safe_sq", "torque_safe_sq", NULL};
    PyObject *A, *r, *G, *K, *k1, *q_period;
    int n, b, fast, network, adaptive, switching, xi_constant;
    double boundary, gamma_xi, sigma_xi, xi0, xi_max, period, state_safe_sq, torque_safe_sq;
    if (!PyArg_ParseTupleAndKeywords(
            args, kwds, "iippppdOOOOOOdddddpdd", kwlist, &n, &b, &fast, &network,
            &adaptive, &switching, &boundary, &A, &r, &G, &K, &k1, &q_period, &gamma_xi,
            &sigma_xi, &xi0, &xi_max, &period, &xi_constant, &state_safe_sq,
            &torque_safe_sq))
        return -1;
    if (n < 1 || b < 1) {
        PyErr_SetString(PyExc_ValueError, "Kernel: n and b must be >= 1");
        return -1;
    }
    release_bound(k);
    free(k->mem);
    k->mem = NULL;
    k->n = n; k->b = b; k->m = 5 * n;
    k->fast = fast; k->network = network; k->adaptive = adaptive;
    k->switching = switching ? SW_SATURATION : SW_SIGN;
    k->xi_constant = xi_constant;
    k->boundary = boundary; k->gamma_xi = gamma_xi; k->sigma_xi = sigma_xi;
    k->xi0 = xi0; k->xi_max = xi_max; k->period = period;
    k->state_safe_sq = state_safe_sq; k->torque_safe_sq = torque_safe_sq;
    k->nz = (fast ? 3 : 2) * n;
    k->last_xi = NAN;
    int m = k->m;
    size_t total = (size_t)n * k->nz + n + (size_t)b * (m + 2) + (size_t)n * 3 * n + n + n
                   + (m + 2) + 3 * n + 3 * n + b + n;
    k->mem = calloc(total, sizeof(double));
    if (!k->mem) { PyErr_NoMemory(); return -1; }
    double *p = k->mem;
    k->A = p; p += (size_t)n * k->nz;
    k->r = p; p += n;
    k->G = p; p += (size_t)b * (m + 2);
    k->K = p; p += (size_t)n * 3 * n;
    k->k1 = p; p += n;
    k->q_period = p; p += n;
    k->xa = p; p += m + 2;
    k->z = p; p += 3 * n;
    k->u = p; p += 3 * n;
    k->phi = p; p += b;
    k->qs = p; p += n;
    k->xa[m] = 1.0;
    if (copy_doubles(A, "A", (Py_ssize_t)n * k->nz, k->A) < 0) return -1;
    if (fast && copy_doubles(r, "r", n, k->r) < 0) return -1;
    if (network && copy_doubles(G, "G", (Py_ssize_t)b * (m + 2), k->G) < 0) return -1;
    if (copy_doubles(K, "K", (Py_ssize_t)n * 3 * n, k->K) < 0) return -1;
    if (copy_doubles(k1, "k1", n, k->k1) < 0) return -1;
    if (network && copy_doubles(q_period, "q_period", n, k->q_period) < 0) return -1;
    return 0;
}

/* Kernel.bind(internal, s, W, f_hat, xi_used, tau): the numpy views of the state groups
 * the next steps write (held until the next bind or unbind). */
static PyObject *Kernel_bind(Kernel *k, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != NUM_BOUND) {
        PyErr_Format(PyExc_TypeError, "Kernel.bind takes %d arrays, got %zd", NUM_BOUND,
                     nargs);
        return NULL;
    }
    const Py_ssize_t sizes[NUM_BOUND] = {2, k->n, (Py_ssize_t)k->b * k->n, k->n, 1, k->n};
    Py_buffer views[NUM_BOUND];
    for (int i = 0; i < NUM_BOUND; i++) {
        int got = PyObject_GetBuffer(args[i], &views[i], PyBUF_C_CONTIGUOUS |
                                     PyBUF_WRITABLE | PyBUF_FORMAT) == 0;
        if (got && views[i].itemsize == 8 && views[i].format &&
            strcmp(views[i].format, "d") == 0 && views[i].len == sizes[i] * 8)
            continue;
        if (got) PyBuffer_Release(&views[i]);
        for (int j = 0; j < i; j++) PyBuffer_Release(&views[j]);
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "Kernel.bind: %s must be a writable C-contiguous "
                     "float64 array of %zd values", bound_names[i], sizes[i]);
        return NULL;
    }
    release_bound(k);
    memcpy(k->bound, views, sizeof(views));
    k->is_bound = 1;
    Py_RETURN_NONE;
}

static PyObject *Kernel_unbind(Kernel *k, PyObject *Py_UNUSED(ignored)) {
    release_bound(k);
    Py_RETURN_NONE;
}

static int read_input(PyObject *obj, Py_ssize_t count, const char *name, double *dst) {
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    int ok = view.itemsize == 8 && view.format && view.format[0] == 'd' &&
             view.len == count * 8;
    if (ok) memcpy(dst, view.buf, (size_t)view.len);
    else PyErr_Format(PyExc_ValueError, "Kernel.step: %s must hold %zd float64 values",
                      name, count);
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

/* y = M x for an (rows x cols) row-major M. */
static inline void matvec(const double *M, const double *x, int rows, int cols, double *y) {
    for (int i = 0; i < rows; i++) {
        const double *row = M + (size_t)i * cols;
        double acc = 0.0;
        for (int j = 0; j < cols; j++) acc += row[j] * x[j];
        y[i] = acc;
    }
}

/* Kernel.step(t, x_state, x_desired, x_accel, check_state=1) -> code (see the enum). */
static PyObject *Kernel_step(Kernel *k, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4 && nargs != 5) {
        PyErr_SetString(PyExc_TypeError,
                        "Kernel.step(t, x_state, x_desired, x_accel[, check_state])");
        return NULL;
    }
    if (!k->is_bound) {
        PyErr_SetString(PyExc_RuntimeError, "Kernel.step: bind() the state views first");
        return NULL;
    }
    double t = PyFloat_AsDouble(args[0]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    int check_state = nargs == 5 ? PyObject_IsTrue(args[4]) : 1;
    if (check_state < 0) return NULL;
    const int n = k->n, b = k->b, m = k->m;
    double *internal = (double *)k->bound[B_INTERNAL].buf;
    if (internal[1] == t) return PyLong_FromLong(STEP_DUPLICATE);

    double *x = k->xa;                         /* x = [q, v, qd, vd, ad] */
    if (read_input(args[1], 2 * n, "estimated_state", x) < 0 ||
        read_input(args[2], 2 * n, "desired_state", x + 2 * n) < 0 ||
        read_input(args[3], n, "desired_acceleration", x + 4 * n) < 0)
        return NULL;
    double xx = 0.0;
    for (int i = 0; i < m; i++) xx += x[i] * x[i];
    if (check_state && !(xx <= k->state_safe_sq))
        return PyLong_FromLong(STEP_CHECK_STATE);
    internal[1] = t;

    /* The surface: s = A z, z = [e, edot(, sig(e)^r)]. */
    double *z = k->z, *u = k->u;
    double *s_k = u, *sw = u + n, *f_k = u + 2 * n;
    for (int i = 0; i < 2 * n; i++) z[i] = x[2 * n + i] - x[i];
    if (k->fast)
        for (int i = 0; i < n; i++) z[2 * n + i] = copysign(pow(fabs(z[i]), k->r[i]), z[i]);
    matvec(k->A, z, n, k->nz, s_k);
    if (k->switching == SW_SIGN) {
        for (int i = 0; i < n; i++)
            sw[i] = s_k[i] > 0.0 ? 1.0 : s_k[i] < 0.0 ? -1.0 : s_k[i] == 0.0 ? 0.0 : s_k[i];
    } else {
        for (int i = 0; i < n; i++) {
            double v = s_k[i] / k->boundary;
            sw[i] = v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v);
        }
    }
    memcpy(k->bound[B_S].buf, s_k, n * sizeof(double));

    if (k->network) {
        double *phi = k->phi, *W = (double *)k->bound[B_W].buf;
        x[m + 1] = xx;
        matvec(k->G, x, b, m + 2, phi);
        for (int j = 0; j < b; j++) phi[j] = exp(phi[j]);
        for (int c = 0; c < n; c++) f_k[c] = 0.0;      /* f_hat = W^T phi */
        for (int j = 0; j < b; j++) {
            const double *row = W + (size_t)j * n;
            for (int c = 0; c < n; c++) f_k[c] += phi[j] * row[c];
        }
        memcpy(k->bound[B_FHAT].buf, f_k, n * sizeof(double));
        for (int c = 0; c < n; c++) k->qs[c] = s_k[c] * k->q_period[c];
        for (int j = 0; j < b; j++) {                  /* W += phi (s Q T)^T */
            double *row = W + (size_t)j * n;
            for (int c = 0; c < n; c++) row[c] += phi[j] * k->qs[c];
        }
    }
    double xi = 0.0;
    if (k->adaptive) {
        xi = internal[0];
        ((double *)k->bound[B_XI_USED].buf)[0] = xi;
        if (!(k->xi_constant && 0.0 <= xi && xi <= k->xi_max)) {
            double ss = 0.0;
            for (int i = 0; i < n; i++) ss += s_k[i] * s_k[i];
            double next = xi + k->period * (k->gamma_xi * ss - k->sigma_xi * (xi - k->xi0));
            /* min(max(next, 0), xi_max) as Python's min and max (NaN stays NaN) */
            next = 0.0 > next ? 0.0 : next;
            internal[0] = k->xi_max < next ? k->xi_max : next;
        }
    }
    /* tau = K [s, sw, f_hat], the first block's diagonal K1 + xi. */
    if (!(xi == k->last_xi)) {
        for (int i = 0; i < n; i++) k->K[(size_t)i * 3 * n + i] = k->k1[i] + xi;
        k->last_xi = xi;
    }
    double *tau = (double *)k->bound[B_TAU].buf;
    matvec(k->K, u, n, 3 * n, tau);
    double tt = 0.0;
    for (int i = 0; i < n; i++) tt += tau[i] * tau[i];
    return PyLong_FromLong(tt <= k->torque_safe_sq ? STEP_DONE : STEP_CHECK_TORQUE);
}

static PyMethodDef Kernel_methods[] = {
    {"bind", (PyCFunction)(void (*)(void))Kernel_bind, METH_FASTCALL,
     "bind(internal, s, W, f_hat, xi_used, tau): the state views the steps write."},
    {"unbind", (PyCFunction)Kernel_unbind, METH_NOARGS, "Releases the bound views."},
    {"step", (PyCFunction)(void (*)(void))Kernel_step, METH_FASTCALL,
     "step(t, x_state, x_desired, x_accel[, check_state]) -> code: one sample."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "afsnc_drake._step.Kernel",
    .tp_doc = "One controller's compiled control step (see afsnc_drake/kernel.py).",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Kernel_init,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_methods = Kernel_methods,
};

static struct PyModuleDef step_module = {
    PyModuleDef_HEAD_INIT, "_step",
    "The compiled control step of afsnc_drake (used through afsnc_drake.kernel).", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__step(void) {
    if (PyType_Ready(&KernelType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&step_module);
    if (!mod) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(mod, "Kernel", (PyObject *)&KernelType) < 0 ||
        PyModule_AddStringConstant(mod, "SOURCE_HASH", STEP_SOURCE_HASH) < 0 ||
        PyModule_AddIntConstant(mod, "DONE", STEP_DONE) < 0 ||
        PyModule_AddIntConstant(mod, "DUPLICATE", STEP_DUPLICATE) < 0 ||
        PyModule_AddIntConstant(mod, "CHECK_STATE", STEP_CHECK_STATE) < 0 ||
        PyModule_AddIntConstant(mod, "CHECK_TORQUE", STEP_CHECK_TORQUE) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
