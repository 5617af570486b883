/* Optional C accelerator of sim.plant.step: the same arithmetic as the Python reference.
 *
 * Every expression below is the Python code of sim/plant.py and sim/rigid_body.py
 * transcribed with the same operand order and parentheses, so with IEEE doubles, no
 * fused multiply-add (built with -ffp-contract=off) and the same libm for exp/atan2/
 * cos/sin the result equals the Python one bit for bit; tests/unit/test_fastplant.py holds
 * the two together over a flight. The Python code stays the reference: change it first.
 *
 * step(consts, state, duty, dt_s, wind, failed_motor_mask, ground_d_m) -> PlantState
 *   consts: bytes of N_CONSTS native doubles (sim.plant._Constants.packed)
 * bind(PlantState) must be called once: it records the slot offsets of the dataclass so
 * the state is read and built without attribute lookups or the frozen __init__.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <math.h>
#include <string.h>

/* layout of the constants (sim.plant._Constants.packed builds the same order) */
enum {
    K_APV, K_B, K_B2, K_C4, K_INV2C, K_INV_C, K_KV, K_INV_RM, K_RB_RM,
    K_KT, K_KTL, K_KTL3, K_KQ, K_WEIGHT, K_INV_M, K_CV,
    K_BODY, /* 14 body constants of sim.rigid_body.body_constants */
    K_CELLS = K_BODY + 14, K_CELL_EMPTY, K_CELL_FULL, K_CAPACITY_AH,
    K_OCV, /* 11 points of sim.battery.OCV_SHAPE */
    K_GRAVITY = K_OCV + 11,
    N_CONSTS
};

#define N_FIELDS 10
static const char *FIELD_NAMES[N_FIELDS] = {
    "pos_ned_m", "vel_ned_m_s", "quat_wxyz", "rates_body_rad_s", "rotor_rad_s",
    "charge_used_c", "on_ground", "accel_body_m_s2", "battery_voltage_v",
    "battery_current_a",
};
static Py_ssize_t offsets[N_FIELDS];
static PyTypeObject *state_type = NULL;

#define SLOT(obj, i) (*(PyObject **)((char *)(obj) + offsets[i]))

static PyObject *
bind(PyObject *module, PyObject *cls)
{
    (void)module;
    if (!PyType_Check(cls)) {
        PyErr_SetString(PyExc_TypeError, "bind() needs the PlantState class");
        return NULL;
    }
    Py_ssize_t offs[N_FIELDS];
    for (int i = 0; i < N_FIELDS; i++) {
        PyObject *d = PyObject_GetAttrString(cls, FIELD_NAMES[i]);
        if (d == NULL)
            return NULL;
        if (!Py_IS_TYPE(d, &PyMemberDescr_Type) ||
            ((PyMemberDescrObject *)d)->d_member->type != T_OBJECT_EX) {
            Py_DECREF(d);
            PyErr_Format(PyExc_TypeError, "PlantState.%s is not a slot", FIELD_NAMES[i]);
            return NULL;
        }
        offs[i] = ((PyMemberDescrObject *)d)->d_member->offset;
        Py_DECREF(d);
    }
    memcpy(offsets, offs, sizeof(offs));
    Py_INCREF(cls);
    Py_XSETREF(state_type, (PyTypeObject *)cls);
    Py_RETURN_NONE;
}

/* n doubles from a sequence of exactly n numbers */
static int
read_vec(PyObject *seq, Py_ssize_t n, double *out, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        double v = PyFloat_AsDouble(items[i]);
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
        out[i] = v;
    }
    Py_DECREF(fast);
    return 0;
}

static PyObject *
tuple_of(const double *v, Py_ssize_t n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

static double
clip01(double d)
{
    return !(d > 0.0) ? 0.0 : (d > 1.0 ? 1.0 : d);
}

/* sim.battery.open_circuit_voltage_v; returns -1 with an exception set on NaN charge */
static int
open_circuit_v(const double *k, double charge_used_c, double *out)
{
    double x = 10.0 - charge_used_c * 10.0 / (k[K_CAPACITY_AH] * 3600.0);
    if (x <= 0.0) {
        *out = k[K_CELLS] * k[K_CELL_EMPTY];
        return 0;
    }
    if (isnan(x)) {
        PyErr_SetString(PyExc_ValueError, "cannot convert float NaN to integer");
        return -1;
    }
    long i;
    if (x >= 10.0) {
        i = 9;
        x = 10.0;
    }
    else {
        i = (long)x;
    }
    double lo = k[K_OCV + i];
    double shape = lo + (k[K_OCV + i + 1] - lo) * (x - (double)i);
    *out = k[K_CELLS] * (k[K_CELL_EMPTY] + (k[K_CELL_FULL] - k[K_CELL_EMPTY]) * shape);
    return 0;
}

/* one rotor: exact solution at t + h/2 (*hm) and t + h (*he) */
static void
rotor(double o, double d, double c4v, double b, double b2, double inv2c, double inv_c,
      double hh, double *hm, double *he)
{
    double sq = sqrt(b2 + c4v * d);
    double wp = (sq - b) * inv2c;
    double span = sq * inv_c;
    double x0 = o - wp;
    double ex = exp(-sq * hh);
    double xe = x0 * ex;
    *hm = wp + span * xe / (x0 - xe + span);
    xe *= ex;
    *he = wp + span * xe / (x0 - xe + span);
}

/* (F_w, M_p, M_q, M_r, W_G) of six rotor speeds */
static void
rotor_inputs(const double *k, const double *o, double *u)
{
    double s1 = o[0] * o[0], s2 = o[1] * o[1], s3 = o[2] * o[2];
    double s4 = o[3] * o[3], s5 = o[4] * o[4], s6 = o[5] * o[5];
    u[0] = k[K_KT] * (s1 + s2 + s3 + s4 + s5 + s6);
    u[1] = k[K_KTL] * (s5 - s2 + 0.5 * (s4 + s6 - s1 - s3));
    u[2] = k[K_KTL3] * (s1 - s3 - s4 + s6);
    u[3] = k[K_KQ] * (s2 + s4 + s6 - s1 - s3 - s5);
    u[4] = o[1] + o[3] + o[5] - o[0] - o[2] - o[4];
}

/* sim.rigid_body.rk4_step, x = (n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r) */
static void
rk4(const double *bk, const double *x, const double *u0, const double *uh, const double *u1,
    const double *wind, double h, double *out)
{
    double inv_m = bk[0], cv = bk[1], g = bk[2], cp1 = bk[3], ijxx = bk[4], jpx = bk[5];
    double arx = bk[6], cq1 = bk[7], ijyy = bk[8], jpy = bk[9], ary = bk[10], cr1 = bk[11];
    double ijzz = bk[12], arz = bk[13];
    double inv_m2 = 2.0 * inv_m;
    double wn = wind[0], we = wind[1], wd = wind[2];
    double n0 = x[0], e0 = x[1], d0 = x[2], vn0 = x[3], ve0 = x[4], vd0 = x[5];
    double qw0 = x[6], qx0 = x[7], qy0 = x[8], qz0 = x[9], p0 = x[10], q0 = x[11], r0 = x[12];
    double fw0 = u0[0], mp0 = u0[1], mq0 = u0[2], mr0 = u0[3], wg0 = u0[4];
    double fwh = uh[0], mph = uh[1], mqh = uh[2], mrh = uh[3], wgh = uh[4];
    double fw1 = u1[0], mp1 = u1[1], mq1 = u1[2], mr1 = u1[3], wg1 = u1[4];
    double hh = 0.5 * h;
    double hq = 0.25 * h;
    double tw;
    /* stage 1 */
    tw = inv_m2 * fw0;
    double dvn1 = cv * (wn - vn0) - tw * (qx0 * qz0 + qw0 * qy0);
    double dve1 = cv * (we - ve0) - tw * (qy0 * qz0 - qw0 * qx0);
    double dvd1 = g + cv * (wd - vd0) - tw * (0.5 - qx0 * qx0 - qy0 * qy0);
    double dqw1 = -qx0 * p0 - qy0 * q0 - qz0 * r0;
    double dqx1 = qw0 * p0 + qy0 * r0 - qz0 * q0;
    double dqy1 = qw0 * q0 - qx0 * r0 + qz0 * p0;
    double dqz1 = qw0 * r0 + qx0 * q0 - qy0 * p0;
    double dp1 = cp1 * q0 * r0 + ijxx * mp0 + jpx * q0 * wg0 - arx * p0;
    double dq1 = cq1 * r0 * p0 + ijyy * mq0 - jpy * p0 * wg0 - ary * q0;
    double dr1 = cr1 * p0 * q0 + ijzz * mr0 - arz * r0;
    double vna = vn0 + hh * dvn1;
    double vea = ve0 + hh * dve1;
    double vda = vd0 + hh * dvd1;
    double qwa = qw0 + hq * dqw1;
    double qxa = qx0 + hq * dqx1;
    double qya = qy0 + hq * dqy1;
    double qza = qz0 + hq * dqz1;
    double pa = p0 + hh * dp1;
    double qa = q0 + hh * dq1;
    double ra = r0 + hh * dr1;
    /* stage 2 */
    tw = inv_m2 * fwh;
    double dvn2 = cv * (wn - vna) - tw * (qxa * qza + qwa * qya);
    double dve2 = cv * (we - vea) - tw * (qya * qza - qwa * qxa);
    double dvd2 = g + cv * (wd - vda) - tw * (0.5 - qxa * qxa - qya * qya);
    double dqw2 = -qxa * pa - qya * qa - qza * ra;
    double dqx2 = qwa * pa + qya * ra - qza * qa;
    double dqy2 = qwa * qa - qxa * ra + qza * pa;
    double dqz2 = qwa * ra + qxa * qa - qya * pa;
    double dp2 = cp1 * qa * ra + ijxx * mph + jpx * qa * wgh - arx * pa;
    double dq2 = cq1 * ra * pa + ijyy * mqh - jpy * pa * wgh - ary * qa;
    double dr2 = cr1 * pa * qa + ijzz * mrh - arz * ra;
    double vnb = vn0 + hh * dvn2;
    double veb = ve0 + hh * dve2;
    double vdb = vd0 + hh * dvd2;
    double qwb = qw0 + hq * dqw2;
    double qxb = qx0 + hq * dqx2;
    double qyb = qy0 + hq * dqy2;
    double qzb = qz0 + hq * dqz2;
    double pb = p0 + hh * dp2;
    double qb = q0 + hh * dq2;
    double rb = r0 + hh * dr2;
    /* stage 3 */
    tw = inv_m2 * fwh;
    double dvn3 = cv * (wn - vnb) - tw * (qxb * qzb + qwb * qyb);
    double dve3 = cv * (we - veb) - tw * (qyb * qzb - qwb * qxb);
    double dvd3 = g + cv * (wd - vdb) - tw * (0.5 - qxb * qxb - qyb * qyb);
    double dqw3 = -qxb * pb - qyb * qb - qzb * rb;
    double dqx3 = qwb * pb + qyb * rb - qzb * qb;
    double dqy3 = qwb * qb - qxb * rb + qzb * pb;
    double dqz3 = qwb * rb + qxb * qb - qyb * pb;
    double dp3 = cp1 * qb * rb + ijxx * mph + jpx * qb * wgh - arx * pb;
    double dq3 = cq1 * rb * pb + ijyy * mqh - jpy * pb * wgh - ary * qb;
    double dr3 = cr1 * pb * qb + ijzz * mrh - arz * rb;
    double vnc = vn0 + h * dvn3;
    double vec = ve0 + h * dve3;
    double vdc = vd0 + h * dvd3;
    double qwc = qw0 + hh * dqw3;
    double qxc = qx0 + hh * dqx3;
    double qyc = qy0 + hh * dqy3;
    double qzc = qz0 + hh * dqz3;
    double pc = p0 + h * dp3;
    double qc = q0 + h * dq3;
    double rc = r0 + h * dr3;
    /* stage 4 */
    tw = inv_m2 * fw1;
    double dvn4 = cv * (wn - vnc) - tw * (qxc * qzc + qwc * qyc);
    double dve4 = cv * (we - vec) - tw * (qyc * qzc - qwc * qxc);
    double dvd4 = g + cv * (wd - vdc) - tw * (0.5 - qxc * qxc - qyc * qyc);
    double dqw4 = -qxc * pc - qyc * qc - qzc * rc;
    double dqx4 = qwc * pc + qyc * rc - qzc * qc;
    double dqy4 = qwc * qc - qxc * rc + qzc * pc;
    double dqz4 = qwc * rc + qxc * qc - qyc * pc;
    double dp4 = cp1 * qc * rc + ijxx * mp1 + jpx * qc * wg1 - arx * pc;
    double dq4 = cq1 * rc * pc + ijyy * mq1 - jpy * pc * wg1 - ary * qc;
    double dr4 = cr1 * pc * qc + ijzz * mr1 - arz * rc;

    double h6 = h / 6.0;
    double h12 = h / 12.0;
    out[0] = n0 + h6 * (vn0 + 2.0 * (vna + vnb) + vnc);
    out[1] = e0 + h6 * (ve0 + 2.0 * (vea + veb) + vec);
    out[2] = d0 + h6 * (vd0 + 2.0 * (vda + vdb) + vdc);
    out[3] = vn0 + h6 * (dvn1 + 2.0 * (dvn2 + dvn3) + dvn4);
    out[4] = ve0 + h6 * (dve1 + 2.0 * (dve2 + dve3) + dve4);
    out[5] = vd0 + h6 * (dvd1 + 2.0 * (dvd2 + dvd3) + dvd4);
    out[6] = qw0 + h12 * (dqw1 + 2.0 * (dqw2 + dqw3) + dqw4);
    out[7] = qx0 + h12 * (dqx1 + 2.0 * (dqx2 + dqx3) + dqx4);
    out[8] = qy0 + h12 * (dqy1 + 2.0 * (dqy2 + dqy3) + dqy4);
    out[9] = qz0 + h12 * (dqz1 + 2.0 * (dqz2 + dqz3) + dqz4);
    out[10] = p0 + h6 * (dp1 + 2.0 * (dp2 + dp3) + dp4);
    out[11] = q0 + h6 * (dq1 + 2.0 * (dq2 + dq3) + dq4);
    out[12] = r0 + h6 * (dr1 + 2.0 * (dr2 + dr3) + dr4);
}

static PyObject *
step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError,
                        "step(consts, state, duty, dt_s, wind, failed_motor_mask, ground_d_m)");
        return NULL;
    }
    if (state_type == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "_fastplant.bind(PlantState) was not called");
        return NULL;
    }
    PyObject *kbytes = args[0], *s = args[1];
    if (!PyBytes_Check(kbytes) || PyBytes_GET_SIZE(kbytes) != N_CONSTS * sizeof(double)) {
        PyErr_SetString(PyExc_TypeError, "consts must be the packed plant constants");
        return NULL;
    }
    if (!PyObject_TypeCheck(s, state_type)) {
        PyErr_SetString(PyExc_TypeError, "state must be a PlantState");
        return NULL;
    }
    double k[N_CONSTS];
    memcpy(k, PyBytes_AS_STRING(kbytes), sizeof(k));
    double h = PyFloat_AsDouble(args[3]);
    if (h == -1.0 && PyErr_Occurred())
        return NULL;
    if (!(h > 0.0)) {
        PyObject *r = PyObject_Repr(args[3]);
        if (r != NULL) {
            PyErr_Format(PyExc_ValueError, "dt_s must be > 0, got %U", r);
            Py_DECREF(r);
        }
        return NULL;
    }
    double wind[3], ground_d;
    if (read_vec(args[4], 3, wind, "wind_ned_m_s") < 0)
        return NULL;
    long mask = PyLong_AsLong(args[5]);
    if (mask == -1 && PyErr_Occurred())
        return NULL;
    ground_d = PyFloat_AsDouble(args[6]);
    if (ground_d == -1.0 && PyErr_Occurred())
        return NULL;

    PyObject *s_pos = SLOT(s, 0), *s_vel = SLOT(s, 1), *s_quat = SLOT(s, 2);
    PyObject *s_rates = SLOT(s, 3), *s_rotors = SLOT(s, 4), *s_charge = SLOT(s, 5);
    PyObject *s_ground = SLOT(s, 6);
    if (!s_pos || !s_vel || !s_quat || !s_rates || !s_rotors || !s_charge || !s_ground) {
        PyErr_SetString(PyExc_AttributeError, "PlantState field not set");
        return NULL;
    }
    double x[13], o[6], d[6];
    if (read_vec(s_pos, 3, x, "pos_ned_m") < 0 || read_vec(s_vel, 3, x + 3, "vel_ned_m_s") < 0 ||
        read_vec(s_quat, 4, x + 6, "quat_wxyz") < 0 ||
        read_vec(s_rates, 3, x + 10, "rates_body_rad_s") < 0 ||
        read_vec(s_rotors, 6, o, "rotor_rad_s") < 0 || read_vec(args[2], 6, d, "duty") < 0)
        return NULL;
    double charge0 = PyFloat_AsDouble(s_charge);
    if (charge0 == -1.0 && PyErr_Occurred())
        return NULL;
    int was_on_ground = PyObject_IsTrue(s_ground);
    if (was_on_ground < 0)
        return NULL;
    if (was_on_ground) /* lift-off starts from rest (see sim.plant.step_python) */
        x[10] = x[11] = x[12] = 0.0;

    /* 1. duties */
    for (int i = 0; i < 6; i++) {
        d[i] = clip01(d[i]);
        if (mask & (1L << i))
            d[i] = 0.0;
    }
    /* 2. battery */
    double apv = k[K_APV], b = k[K_B], b2 = k[K_B2], c4 = k[K_C4], inv2c = k[K_INV2C];
    double inv_c = k[K_INV_C], kv = k[K_KV], inv_rm = k[K_INV_RM], rb_rm = k[K_RB_RM];
    double hh = 0.5 * h;
    double sum_d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + d[3] * d[3] + d[4] * d[4] +
                    d[5] * d[5];
    double sum_do = d[0] * o[0] + d[1] * o[1] + d[2] * o[2] + d[3] * o[3] + d[4] * o[4] +
                    d[5] * o[5];
    double v_oc;
    if (open_circuit_v(k, charge0, &v_oc) < 0)
        return NULL;
    double vb = (v_oc + rb_rm * kv * sum_do) / (1.0 + rb_rm * sum_d2);
    if (vb < 0.0)
        vb = 0.0;
    double i_bat = (vb * sum_d2 - kv * sum_do) * inv_rm;
    /* 3. rotors */
    double c4v = c4 * apv * vb;
    double oh[6], oe[6];
    for (int i = 0; i < 6; i++)
        rotor(o[i], d[i], c4v, b, b2, inv2c, inv_c, hh, &oh[i], &oe[i]);
    double u0[5], uh[5], u1[5];
    rotor_inputs(k, o, u0);
    rotor_inputs(k, oh, uh);
    rotor_inputs(k, oe, u1);

    /* 4./5. rigid body and ground */
    int on_ground = was_on_ground;
    int keep_pos = 0, keep_vel = 0, keep_quat = 0, zero_motion = 0;
    double pos[3], vel[3], quat[4], rates[3];
    int touchdown_rates = 0;
    if (on_ground && !(u1[0] > k[K_WEIGHT])) {
        keep_pos = keep_vel = keep_quat = 1;
        rates[0] = rates[1] = rates[2] = 0.0; /* resting: no levelling rates persist */
        memcpy(quat, x + 6, sizeof(quat));
    }
    else {
        double y[13];
        rk4(k + K_BODY, x, u0, uh, u1, wind, h, y);
        double qn = 1.0 / sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8] + y[9] * y[9]);
        quat[0] = y[6] * qn;
        quat[1] = y[7] * qn;
        quat[2] = y[8] * qn;
        quat[3] = y[9] * qn;
        if (y[2] >= ground_d) {
            on_ground = 1;
            zero_motion = 1;
            if (was_on_ground) {
                keep_pos = keep_quat = 1;
                memcpy(quat, x + 6, sizeof(quat));
            }
            else {
                pos[0] = y[0];
                pos[1] = y[1];
                pos[2] = ground_d;
                /* sim.ground.resting_quat */
                double qw = quat[0], qx = quat[1], qy = quat[2], qz = quat[3];
                double half = 0.5 * atan2(2.0 * (qw * qz + qx * qy),
                                          1.0 - 2.0 * (qy * qy + qz * qz));
                quat[0] = cos(half);
                quat[1] = 0.0;
                quat[2] = 0.0;
                quat[3] = sin(half);
                /* sim.ground.touchdown_rates_rad_s: the gyro sees the levelling */
                double rw = quat[0], rx = quat[1], ry = quat[2], rz = quat[3];
                double ew = qw * rw + qx * rx + qy * ry + qz * rz;
                double ex = qw * rx - qx * rw - qy * rz + qz * ry;
                double ey = qw * ry + qx * rz - qy * rw - qz * rx;
                double ez = qw * rz - qx * ry + qy * rx - qz * rw;
                if (ew < 0.0) {
                    ew = -ew;
                    ex = -ex;
                    ey = -ey;
                    ez = -ez;
                }
                double sn = sqrt(ex * ex + ey * ey + ez * ez);
                if (sn < 1e-12) {
                    rates[0] = rates[1] = rates[2] = 0.0;
                }
                else {
                    double kk = 2.0 * atan2(sn, ew) / (sn * h);
                    rates[0] = ex * kk;
                    rates[1] = ey * kk;
                    rates[2] = ez * kk;
                }
                touchdown_rates = 1;
            }
        }
        else {
            on_ground = 0;
            memcpy(pos, y, 3 * sizeof(double));
            memcpy(vel, y + 3, 3 * sizeof(double));
            memcpy(rates, y + 10, 3 * sizeof(double));
        }
    }
    if (zero_motion) {
        vel[0] = vel[1] = vel[2] = 0.0;
    }
    else if (keep_vel) {
        memcpy(vel, x + 3, sizeof(vel));
    }

    /* specific force in the body frame */
    double qw = quat[0], qx = quat[1], qy = quat[2], qz = quat[3];
    double accel[3];
    if (on_ground) {
        double g = k[K_GRAVITY];
        accel[0] = -g * 2.0 * (qx * qz - qw * qy);
        accel[1] = -g * 2.0 * (qy * qz + qw * qx);
        accel[2] = -g * (1.0 - 2.0 * (qx * qx + qy * qy));
    }
    else {
        double cv = k[K_CV];
        double fx = cv * (wind[0] - vel[0]);
        double fy = cv * (wind[1] - vel[1]);
        double fz = cv * (wind[2] - vel[2]);
        accel[0] = (1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy + qw * qz) * fy +
                   2.0 * (qx * qz - qw * qy) * fz;
        accel[1] = 2.0 * (qx * qy - qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy +
                   2.0 * (qy * qz + qw * qx) * fz;
        accel[2] = 2.0 * (qx * qz + qw * qy) * fx + 2.0 * (qy * qz - qw * qx) * fy +
                   (1.0 - 2.0 * (qx * qx + qy * qy)) * fz - u1[0] * k[K_INV_M];
    }
    /* charge drawn (Simpson) */
    double sum_do_h = d[0] * oh[0] + d[1] * oh[1] + d[2] * oh[2] + d[3] * oh[3] +
                      d[4] * oh[4] + d[5] * oh[5];
    double sum_do_e = d[0] * oe[0] + d[1] * oe[1] + d[2] * oe[2] + d[3] * oe[3] +
                      d[4] * oe[4] + d[5] * oe[5];
    double mean_do = (sum_do + 4.0 * sum_do_h + sum_do_e) / 6.0;
    double charge = charge0 + (vb * sum_d2 - kv * mean_do) * inv_rm * h;

    /* build the new state (same objects reused where the Python code reuses them) */
    PyObject *vals[N_FIELDS] = {NULL};
    if (keep_pos) {
        Py_INCREF(s_pos);
        vals[0] = s_pos;
    }
    else {
        vals[0] = tuple_of(pos, 3);
    }
    if (keep_vel) {
        Py_INCREF(s_vel);
        vals[1] = s_vel;
    }
    else {
        vals[1] = tuple_of(vel, 3);
    }
    if (keep_quat) {
        Py_INCREF(s_quat);
        vals[2] = s_quat;
    }
    else {
        vals[2] = tuple_of(quat, 4);
    }
    if (touchdown_rates || keep_vel) {
        vals[3] = tuple_of(rates, 3);
    }
    else if (zero_motion) {
        Py_XINCREF(vals[1]);
        vals[3] = vals[1]; /* vel = rates = (0.0, 0.0, 0.0): one tuple, as in Python */
    }
    else {
        vals[3] = tuple_of(rates, 3);
    }
    vals[4] = tuple_of(oe, 6);
    vals[5] = PyFloat_FromDouble(charge);
    vals[6] = PyBool_FromLong(on_ground);
    vals[7] = tuple_of(accel, 3);
    vals[8] = PyFloat_FromDouble(vb);
    vals[9] = PyFloat_FromDouble(i_bat);
    PyObject *out = NULL;
    for (int i = 0; i < N_FIELDS; i++) {
        if (vals[i] == NULL)
            goto fail;
    }
    out = state_type->tp_alloc(state_type, 0);
    if (out == NULL)
        goto fail;
    for (int i = 0; i < N_FIELDS; i++)
        SLOT(out, i) = vals[i]; /* steals the reference */
    return out;
fail:
    for (int i = 0; i < N_FIELDS; i++)
        Py_XDECREF(vals[i]);
    return NULL;
}

static PyMethodDef methods[] = {
    {"bind", (PyCFunction)bind, METH_O, "bind(PlantState): record the state's slot layout."},
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "step(consts, state, duty, dt_s, wind, failed_motor_mask, ground_d_m) -> PlantState"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "_fastplant",
    "C accelerator of sim.plant.step (the Python code is the reference).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__fastplant(void)
{
    PyObject *m = PyModule_Create(&module_def);
    if (m == NULL)
        return NULL;
    if (PyModule_AddIntConstant(m, "N_CONSTS", N_CONSTS) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
