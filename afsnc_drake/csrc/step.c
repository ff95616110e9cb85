/* The compiled control step of afsnc_drake's controllers (module afsnc_drake._step).
 *
 * One controller sample (THEORY.md sections 4 and 10) in one C call: the same operations
 * as afsnc_drake/core/update.py's control_update, which composes the plain functions of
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

/* Return codes of step() (mirrored in afsnc_drake/core/kernel.py). */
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

/* The divergence check's fast path (afsnc_drake/core/limits.py: |q|, |v| <= 1e3,
 * |tau| <= 1e6): a sum of squares within the square of the smallest limit bounds every
 * element by that limit. tests/test_compiled_step.py checks these against limits.py. */
#define STATE_SAFE_SQ 1e6
#define TORQUE_SAFE_SQ 1e12

/* The parameter vector: thirteen per-joint fields (n values each), then eleven scalars. */
enum {
    P_K1, P_K2, P_LAM, P_PHI1, P_PHI2, P_R, P_Q_GAIN, P_DEAD_ZONE, P_TORQUE_LIMIT, P_W_MAX,
    P_KP, P_KD, P_INERTIA, NUM_PER_JOINT
};
enum {
    P_WIDTH, P_C_SPAN, P_XI0, P_GAMMA_XI, P_SIGMA_XI, P_XI_MAX, P_SWITCHING, P_BOUNDARY,
    P_ANTI_WINDUP, P_LEAKAGE, P_SIGMA_W, NUM_SCALAR
};
static const char *param_fields[] = {
    "k1", "k2", "lam", "phi1", "phi2", "r", "q_gain", "dead_zone", "torque_limit", "w_max",
    "kp", "kd", "inertia", "width", "c_span", "xi0", "gamma_xi", "sigma_xi", "xi_max", "switching", "boundary",
    "anti_windup", "leakage", "sigma_w"};
enum { LEAK_NONE = 0, LEAK_SIGMA = 1, LEAK_E = 2 };
enum { SWITCH_SIGN = 0, SWITCH_SATURATION = 1, SWITCH_IMPLICIT = 2 };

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
    const int switching = (int)ps[P_SWITCHING];
    const double *inertia = p + P_INERTIA * n;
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
        if (switching == SWITCH_SATURATION) {
            double u = s[i] / ps[P_BOUNDARY];
            sw[i] = u < -1.0 ? -1.0 : (u > 1.0 ? 1.0 : u);
        } else if (switching == SWITCH_IMPLICIT) {
            /* laws.implicit_switching: proj((m / T - (K1 + xi)) s / K2) */
            double xi_k = (flags & FLAG_ADAPTIVE) ? *xi : 0.0;
            double u = (inertia[i] / T - (k1[i] + xi_k)) * s[i] / k2[i];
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

/* --- f(x) of eq. (15): D(q) a + C(q, v) w + g(q) at many samples ------------------------
 * The recursive Newton-Euler pass of afsnc_drake/model/rnea.py (the reference), one sample at a
 * time, on the tree packed by rnea.pack_tree:
 *   [B, nv, g (3), then per joint k (topological order; body k is its child):
 *    parent (-1: the world), dof (-1: a weld), R (9, row-major: the child's frame in the
 *    parent's at q = 0), p (3: the joint's origin in the parent), axis (3), mass,
 *    com (3), inertia about the com (9)]. */
enum { TREE_HEAD = 5, TREE_JOINT = 30 };

static void cross3(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static void mat_vec(const double *R, const double *x, double *out) { /* R x */
    for (int i = 0; i < 3; i++) out[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
}

static void mat_t_vec(const double *R, const double *x, double *out) { /* R^T x */
    for (int i = 0; i < 3; i++) out[i] = R[i] * x[0] + R[3 + i] * x[1] + R[6 + i] * x[2];
}

/* One inverse dynamics D(q) x + c(u) + g(q) (gravity on the left, as rnea.py). `rot`
 * holds the B rotations parent <- child at q; `work` 18 B doubles. */
static void inverse_dynamics1(const double *tree, const double *rot, const double *u,
                              const double *x, double *tau, double *work) {
    const int B = (int)tree[0], nv = (int)tree[1];
    const double *g = tree + 2;
    for (int j = 0; j < nv; j++) tau[j] = 0.0;
    double *w = work, *wd = work + 3 * B, *a = work + 6 * B;
    double *F = work + 9 * B, *M = work + 12 * B;
    for (int k = 0; k < B; k++) {
        const double *J = tree + TREE_HEAD + TREE_JOINT * k;
        const int parent = (int)J[0], dof = (int)J[1];
        const double *R = rot + 9 * k, *r = J + 11, *axis = J + 14;
        double a_o[3], wc[3] = {0, 0, 0}, wdc[3] = {0, 0, 0};
        if (parent < 0) {
            for (int i = 0; i < 3; i++) a_o[i] = -g[i];
        } else {
            const double *wp = w + 3 * parent, *wdp = wd + 3 * parent, *ap = a + 3 * parent;
            double t1[3], t2[3], t3[3];
            cross3(wdp, r, t1);
            cross3(wp, r, t2);
            cross3(wp, t2, t3);
            for (int i = 0; i < 3; i++) a_o[i] = ap[i] + t1[i] + t3[i];
            mat_t_vec(R, wp, wc);
            mat_t_vec(R, wdp, wdc);
        }
        if (dof >= 0) {
            double spin[3], t[3];
            for (int i = 0; i < 3; i++) spin[i] = axis[i] * u[dof];
            cross3(wc, spin, t);
            for (int i = 0; i < 3; i++) {
                wdc[i] += axis[i] * x[dof] + t[i];
                wc[i] += spin[i];
            }
        }
        for (int i = 0; i < 3; i++) {
            w[3 * k + i] = wc[i];
            wd[3 * k + i] = wdc[i];
        }
        mat_t_vec(R, a_o, a + 3 * k);
    }
    for (int k = 0; k < B; k++) {
        const double *J = tree + TREE_HEAD + TREE_JOINT * k;
        const double m = J[17], *c = J + 18, *I = J + 21;
        const double *wk = w + 3 * k, *wdk = wd + 3 * k, *ak = a + 3 * k;
        double t1[3], t2[3], t3[3], Iw[3], Iwd[3];
        cross3(wdk, c, t1);
        cross3(wk, c, t2);
        cross3(wk, t2, t3);
        for (int i = 0; i < 3; i++) F[3 * k + i] = m * (ak[i] + t1[i] + t3[i]);
        mat_vec(I, wk, Iw);
        mat_vec(I, wdk, Iwd);
        cross3(wk, Iw, t1);
        cross3(c, F + 3 * k, t2);
        for (int i = 0; i < 3; i++) M[3 * k + i] = Iwd[i] + t1[i] + t2[i];
    }
    for (int k = B - 1; k >= 0; k--) {
        const double *J = tree + TREE_HEAD + TREE_JOINT * k;
        const int parent = (int)J[0], dof = (int)J[1];
        const double *R = rot + 9 * k, *r = J + 11, *axis = J + 14;
        if (dof >= 0)
            tau[dof] = axis[0] * M[3 * k] + axis[1] * M[3 * k + 1] + axis[2] * M[3 * k + 2];
        if (parent >= 0) {
            double fp[3], mp[3], t[3];
            mat_vec(R, F + 3 * k, fp);
            mat_vec(R, M + 3 * k, mp);
            cross3(r, fp, t);
            for (int i = 0; i < 3; i++) {
                F[3 * parent + i] += fp[i];
                M[3 * parent + i] += mp[i] + t[i];
            }
        }
    }
}

/* model_terms(tree, q, v, w, a, out): out = D(q) a + C(q, v) w + g(q) row by row, as
 * 2 ID((v + w) / (2 sqrt 2), a / 2) - ID((v - w) / 2, 0) (true_dynamics.model_terms). */
static PyObject *model_terms(PyObject *Py_UNUSED(module), PyObject *const *args,
                             Py_ssize_t nargs) {
    static const char *names[] = {"tree", "q", "v", "w", "a", "out"};
    enum { NUM = 6 };
    if (nargs != NUM) {
        PyErr_SetString(PyExc_TypeError, "model_terms(tree, q, v, w, a, out)");
        return NULL;
    }
    Py_buffer views[NUM];
    Py_ssize_t counts[NUM];
    int acquired[NUM] = {0};
    PyObject *result = NULL;
    for (int i = 0; i < NUM; i++) {
        if (get_doubles(args[i], names[i], i == NUM - 1, &views[i], &counts[i]) < 0) goto done;
        acquired[i] = 1;
    }
    {
        const double *tree = (const double *)views[0].buf;
        if (counts[0] < TREE_HEAD) { size_error("tree", counts[0], TREE_HEAD); goto done; }
        const int B = (int)tree[0], nv = (int)tree[1];
        if (B < 1 || nv < 1 || counts[0] != TREE_HEAD + TREE_JOINT * (Py_ssize_t)B) {
            size_error("tree", counts[0], TREE_HEAD + TREE_JOINT * (Py_ssize_t)(B < 1 ? 1 : B));
            goto done;
        }
        for (int k = 0; k < B; k++) {
            const double *J = tree + TREE_HEAD + TREE_JOINT * k;
            if (!(J[0] >= -1 && J[0] < k) || !(J[1] >= -1 && J[1] < nv)) {
                PyErr_Format(PyExc_ValueError, "model_terms: joint %d of the tree is malformed", k);
                goto done;
            }
        }
        const Py_ssize_t N = counts[1] / nv;
        for (int i = 1; i < NUM; i++)
            if (counts[i] != N * nv) { size_error(names[i], counts[i], N * nv); goto done; }
        double *buf = get_scratch((size_t)(9 * B + 15 * B + 5 * nv));
        if (!buf) goto done;
        double *rot = buf, *work = buf + 9 * B, *u = work + 15 * B, *x = u + nv,
               *t1 = x + nv, *t2 = t1 + nv, *zero = t2 + nv;
        const double half_inv_sqrt2 = 1.0 / (2.0 * sqrt(2.0));
        for (int j = 0; j < nv; j++) zero[j] = 0.0;
        const double *Q = views[1].buf, *V = views[2].buf, *W = views[3].buf, *A = views[4].buf;
        double *out = (double *)views[5].buf;
        for (Py_ssize_t s = 0; s < N; s++) {
            const double *q = Q + s * nv, *v = V + s * nv, *wv = W + s * nv, *av = A + s * nv;
            for (int k = 0; k < B; k++) {
                const double *J = tree + TREE_HEAD + TREE_JOINT * k, *R0 = J + 2;
                double *R = rot + 9 * k;
                const int dof = (int)J[1];
                if (dof < 0) {
                    memcpy(R, R0, 9 * sizeof(double));
                    continue;
                }
                /* R = R0 Rot(axis, q): Rot = cos I + sin [k]x + (1 - cos) k k^T */
                const double *k3 = J + 14, c = cos(q[dof]), sn = sin(q[dof]), vc = 1.0 - c;
                const double Rot[9] = {
                    c + vc * k3[0] * k3[0], vc * k3[0] * k3[1] - sn * k3[2], vc * k3[0] * k3[2] + sn * k3[1],
                    vc * k3[1] * k3[0] + sn * k3[2], c + vc * k3[1] * k3[1], vc * k3[1] * k3[2] - sn * k3[0],
                    vc * k3[2] * k3[0] - sn * k3[1], vc * k3[2] * k3[1] + sn * k3[0], c + vc * k3[2] * k3[2]};
                for (int i = 0; i < 3; i++)
                    for (int j = 0; j < 3; j++)
                        R[3 * i + j] = R0[3 * i] * Rot[j] + R0[3 * i + 1] * Rot[3 + j] +
                                       R0[3 * i + 2] * Rot[6 + j];
            }
            for (int j = 0; j < nv; j++) {
                u[j] = (v[j] + wv[j]) * half_inv_sqrt2;
                x[j] = av[j] * 0.5;
            }
            inverse_dynamics1(tree, rot, u, x, t1, work);
            for (int j = 0; j < nv; j++) u[j] = (v[j] - wv[j]) * 0.5;
            inverse_dynamics1(tree, rot, u, zero, t2, work);
            for (int j = 0; j < nv; j++) out[s * nv + j] = 2.0 * t1[j] - t2[j];
        }
        Py_INCREF(Py_None);
        result = Py_None;
    }
done:
    for (int i = 0; i < NUM; i++)
        if (acquired[i]) PyBuffer_Release(&views[i]);
    return result;
}

static PyMethodDef step_methods[] = {
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "step(flags, period, params, x_state, x_desired, x_accel, state) -> code: one "
     "controller sample (see afsnc_drake/core/kernel.py)."},
    {"model_terms", (PyCFunction)(void (*)(void))model_terms, METH_FASTCALL,
     "model_terms(tree, q, v, w, a, out): D(q) a + C(q, v) w + g(q) per row, into out "
     "(see afsnc_drake/model/rnea.py)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef step_module = {
    PyModuleDef_HEAD_INIT, "_step",
    "The compiled control step of afsnc_drake (used through afsnc_drake.core.kernel).", -1,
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
