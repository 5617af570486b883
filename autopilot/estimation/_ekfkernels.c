/* Optional C accelerator of the EKF covariance arithmetic (autopilot/estimation/ekf_kernels.py).
 *
 * The numpy kernels cost ~9 us per prediction and ~10 us per scalar update, nearly all of
 * it call overhead on 16 x 16 arrays; here a prediction is < 1 us because it uses the
 * sparsity of F = I + G (G nonzero only in dp/dv = I dt, dv/dtheta = -[dv_n]x,
 * dv/dba = -R dt and dtheta/dbg = -R dt) instead of two dense matrix products.
 *
 * Arrays are numpy float64 C-contiguous buffers (read through the buffer protocol, so no
 * numpy headers are needed) and are updated in place:
 *
 * predict(P, r, dvn, dt, q_diag) -> list of the 16 variances
 *     P <- F P F^T + diag(q), then symmetrised; r is R row-major (9), dvn the NED
 *     velocity increment (3).
 * fuse(P, dx, idx, coef, nu, r) -> None
 *     scalar update with H = sum coef_k e_idx_k on P and the summed correction dx.
 * diag(P) -> list of the 16 variances
 *
 * Results agree with the numpy kernels to rounding (tests/unit/test_ekf_kernels.py).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

#define N 16

static int
get_matrix(PyObject *obj, Py_buffer *view, Py_ssize_t len)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    if (view->len != len * (Py_ssize_t)sizeof(double) || view->format == NULL ||
        strcmp(view->format, "d") != 0) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "expected a C-contiguous float64 array of %zd values",
                     len);
        return -1;
    }
    return 0;
}

static int
get_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values", what, n);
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

static PyObject *
diag_list(const double *P)
{
    PyObject *out = PyList_New(N);
    if (out == NULL)
        return NULL;
    for (int i = 0; i < N; i++) {
        PyObject *v = PyFloat_FromDouble(P[i * N + i]);
        if (v == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(out, i, v);
    }
    return out;
}

/* The nonzero entries of G, row by row: (col, value) pairs, at most 6 per row. */
typedef struct {
    int n;
    int col[6];
    double val[6];
} SparseRow;

static void
build_g(SparseRow g[N], const double r[9], const double dvn[3], double dt)
{
    for (int i = 0; i < N; i++)
        g[i].n = 0;
    for (int i = 0; i < 3; i++) { /* dp/dv = I dt */
        g[i].col[0] = 3 + i;
        g[i].val[0] = dt;
        g[i].n = 1;
    }
    /* dv/dtheta = -[dv_n]x : rows 3..5, cols 6..8 (skew with the same signs as numpy) */
    const double nx = dvn[0], ny = dvn[1], nz = dvn[2];
    const double skew[3][3] = {{0.0, nz, -ny}, {-nz, 0.0, nx}, {ny, -nx, 0.0}};
    for (int i = 0; i < 3; i++) {
        SparseRow *row = &g[3 + i];
        for (int j = 0; j < 3; j++) {
            if (skew[i][j] != 0.0) {
                row->col[row->n] = 6 + j;
                row->val[row->n] = skew[i][j];
                row->n++;
            }
        }
        for (int j = 0; j < 3; j++) { /* dv/dba = -R dt */
            row->col[row->n] = 12 + j;
            row->val[row->n] = -r[i * 3 + j] * dt;
            row->n++;
        }
    }
    for (int i = 0; i < 3; i++) { /* dtheta/dbg = -R dt */
        SparseRow *row = &g[6 + i];
        for (int j = 0; j < 3; j++) {
            row->col[row->n] = 9 + j;
            row->val[row->n] = -r[i * 3 + j] * dt;
            row->n++;
        }
    }
}

static PyObject *
predict(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *p_obj, *r_obj, *dvn_obj, *q_obj;
    double dt;
    if (!PyArg_ParseTuple(args, "OOOdO", &p_obj, &r_obj, &dvn_obj, &dt, &q_obj))
        return NULL;
    double r[9], dvn[3];
    if (get_doubles(r_obj, r, 9, "r") < 0 || get_doubles(dvn_obj, dvn, 3, "dvn") < 0)
        return NULL;
    Py_buffer pv, qv;
    if (get_matrix(p_obj, &pv, N * N) < 0)
        return NULL;
    if (PyObject_GetBuffer(q_obj, &qv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    if (qv.len != N * (Py_ssize_t)sizeof(double) || strcmp(qv.format, "d") != 0) {
        PyBuffer_Release(&pv);
        PyBuffer_Release(&qv);
        PyErr_SetString(PyExc_ValueError, "q_diag: expected 16 float64 values");
        return NULL;
    }
    double *P = (double *)pv.buf;
    const double *q = (const double *)qv.buf;
    SparseRow g[N];
    build_g(g, r, dvn, dt);
    /* A = F P = P + G P (rows of G P are combinations of rows of P) */
    double A[N * N];
    memcpy(A, P, sizeof(A));
    for (int i = 0; i < N; i++) {
        for (int k = 0; k < g[i].n; k++) {
            const double gv = g[i].val[k];
            const double *prow = P + g[i].col[k] * N;
            double *arow = A + i * N;
            for (int j = 0; j < N; j++)
                arow[j] += gv * prow[j];
        }
    }
    /* B = A F^T = A + A G^T : B[:, i] += sum_k g[i].val[k] * A[:, g[i].col[k]] */
    double B[N * N];
    memcpy(B, A, sizeof(B));
    for (int i = 0; i < N; i++) {
        for (int k = 0; k < g[i].n; k++) {
            const double gv = g[i].val[k];
            const int c = g[i].col[k];
            for (int row = 0; row < N; row++)
                B[row * N + i] += gv * A[row * N + c];
        }
    }
    /* + Q, symmetrise, keep variances positive */
    for (int i = 0; i < N; i++) {
        B[i * N + i] += q[i];
        for (int j = i + 1; j < N; j++) {
            const double m = 0.5 * (B[i * N + j] + B[j * N + i]);
            B[i * N + j] = m;
            B[j * N + i] = m;
        }
        if (B[i * N + i] < 1e-12)
            B[i * N + i] = 1e-12;
    }
    memcpy(P, B, sizeof(B));
    PyBuffer_Release(&qv);
    PyObject *out = diag_list(P);
    PyBuffer_Release(&pv);
    return out;
}

static PyObject *
fuse(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *p_obj, *dx_obj, *idx_obj, *coef_obj;
    double nu, r;
    if (!PyArg_ParseTuple(args, "OOOOdd", &p_obj, &dx_obj, &idx_obj, &coef_obj, &nu, &r))
        return NULL;
    Py_ssize_t m = PySequence_Size(idx_obj);
    if (m < 1 || m > N || PySequence_Size(coef_obj) != m) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "idx and coef: 1..16 values of the same length");
        return NULL;
    }
    double coef[N], idx_d[N];
    int idx[N];
    if (get_doubles(idx_obj, idx_d, m, "idx") < 0 || get_doubles(coef_obj, coef, m, "coef") < 0)
        return NULL;
    for (Py_ssize_t k = 0; k < m; k++) {
        idx[k] = (int)idx_d[k];
        if (idx[k] < 0 || idx[k] >= N) {
            PyErr_SetString(PyExc_IndexError, "idx: state index out of range");
            return NULL;
        }
    }
    Py_buffer pv, dv;
    if (get_matrix(p_obj, &pv, N * N) < 0)
        return NULL;
    if (get_matrix(dx_obj, &dv, N) < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    double *P = (double *)pv.buf;
    double *dx = (double *)dv.buf;
    double ph[N];
    for (int i = 0; i < N; i++) {
        double s = 0.0;
        for (Py_ssize_t k = 0; k < m; k++)
            s += P[i * N + idx[k]] * coef[k];
        ph[i] = s;
    }
    double s = r;
    for (Py_ssize_t k = 0; k < m; k++) {
        s += coef[k] * ph[idx[k]];
        nu -= coef[k] * dx[idx[k]];
    }
    const double inv_s = 1.0 / s;
    for (int i = 0; i < N; i++) {
        const double ki = ph[i] * inv_s;
        double *prow = P + i * N;
        for (int j = 0; j < N; j++)
            prow[j] -= ki * ph[j];
        dx[i] += ki * nu;
    }
    PyBuffer_Release(&dv);
    PyBuffer_Release(&pv);
    Py_RETURN_NONE;
}

static PyObject *
diag(PyObject *module, PyObject *arg)
{
    (void)module;
    Py_buffer pv;
    if (get_matrix(arg, &pv, N * N) < 0)
        return NULL;
    PyObject *out = diag_list((const double *)pv.buf);
    PyBuffer_Release(&pv);
    return out;
}

static PyMethodDef methods[] = {
    {"predict", predict, METH_VARARGS, "P <- F P F^T + diag(q), in place; returns the diagonal"},
    {"fuse", fuse, METH_VARARGS, "scalar update of P and dx, in place"},
    {"diag", diag, METH_O, "the diagonal of P as a list"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_ekfkernels", "C kernels of the EKF covariance arithmetic", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__ekfkernels(void)
{
    PyObject *m = PyModule_Create(&module_def);
    if (m != NULL && PyModule_AddIntConstant(m, "N", N) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
