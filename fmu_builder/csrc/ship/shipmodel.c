/* shipmodel.c: the model-independent engine of every shipid FMU (see shipmodel.h). */
#include "shipmodel.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------ variables */
enum { T_REAL = 'R', T_INT = 'I', T_BOOL = 'B' };
enum { K_INPUT = 1, K_OUTPUT = 2, K_PARAMETER = 3, K_INDEPENDENT = 4 };

static const char *const sm_names[SM_N_VR] = SM_VR_NAMES;
static const char sm_types[SM_N_VR] = SM_VR_TYPES;
static const char sm_kinds[SM_N_VR] = SM_VR_KINDS;

static const char *mode_name(int mode)
{
    switch (mode) {
    case SM_MODE_INSTANTIATED: return "instantiated";
    case SM_MODE_INIT: return "initialization mode";
    case SM_MODE_STEP: return "step mode";
    case SM_MODE_TERMINATED: return "terminated";
    case SM_MODE_ERROR: return "error";
    default: return "unknown";
    }
}

static const char *type_name(int type)
{
    return type == T_REAL ? "Real/Float64" : type == T_INT ? "Integer/Int32" : "Boolean";
}

/* ------------------------------------------------------------------ numerics
 * The evaluation order follows ShipModel.accelerations so that the result agrees with the
 * Python model to round-off: z = (x - mean) / scale; diff = c - z; sum of squares; exp;
 * f = bias + sum_i k_i w_i, then f += sum_p m_p a_p with m_p = ((z_0^e0 z_1^e1) z_2^e2) z_3^e3
 * (np.prod over the inputs; a factor z^0 = 1 is exact). */
static double kernel_sum(const sm_expansion *e, const double z[SM_N_INPUTS], double *k_out)
{
    double acc = 0.0;
    int i;
    for (i = 0; i < e->n_vectors; i++) {
        const double *c = e->centres + (size_t)i * SM_N_INPUTS;
        double k;
        if (e->kernel == SM_KERNEL_RBF) {
            double d0 = c[0] - z[0], d1 = c[1] - z[1], d2 = c[2] - z[2], d3 = c[3] - z[3];
            double sq = d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3;
            k = exp(-e->gamma * sq);
        } else {
            k = c[0] * z[0] + c[1] * z[1] + c[2] * z[2] + c[3] * z[3];
        }
        if (k_out) k_out[i] = k;
        acc += k * e->weights[i];
    }
    return acc;
}

/* pw[j * SM_POW_TABLE + k] = z_j^k for k = 0 .. min(max_exponent, SM_POW_TABLE - 1). */
static void power_table(const double z[SM_N_INPUTS], int max_exponent, double *pw)
{
    int j, k, top = max_exponent < SM_POW_TABLE - 1 ? max_exponent : SM_POW_TABLE - 1;
    for (j = 0; j < SM_N_INPUTS; j++) {
        double *row = pw + j * SM_POW_TABLE;
        row[0] = 1.0;
        if (top >= 1) row[1] = z[j];
        for (k = 2; k <= top; k++) row[k] = row[k - 1] * z[j];
    }
}

/* z_j^e by repeated multiplication, past the table (exponents >= SM_POW_TABLE). */
static double long_power(const double *pw, const double z[SM_N_INPUTS], int j, int e)
{
    double p;
    int k;
    if (e < SM_POW_TABLE) return pw[j * SM_POW_TABLE + e];
    p = pw[j * SM_POW_TABLE + SM_POW_TABLE - 1];
    for (k = SM_POW_TABLE - 1; k < e; k++) p *= z[j];
    return p;
}

static double monomial_sum(const sm_expansion *e, const double z[SM_N_INPUTS], const double *pw,
                           double *m_out)
{
    double acc = 0.0;
    int p;
    if (e->max_exponent < SM_POW_TABLE) {
        const double *p0 = pw, *p1 = pw + SM_POW_TABLE, *p2 = pw + 2 * SM_POW_TABLE,
                     *p3 = pw + 3 * SM_POW_TABLE;
        for (p = 0; p < e->n_monomials; p++) {
            const int *x = e->monomials + (size_t)p * SM_N_INPUTS;
            double m = p0[x[0]] * p1[x[1]] * p2[x[2]] * p3[x[3]];
            if (m_out) m_out[p] = m;
            acc += m * e->monomial_weights[p];
        }
        return acc;
    }
    for (p = 0; p < e->n_monomials; p++) {
        const int *x = e->monomials + (size_t)p * SM_N_INPUTS;
        double m = long_power(pw, z, 0, x[0]) * long_power(pw, z, 1, x[1]) *
                   long_power(pw, z, 2, x[2]) * long_power(pw, z, 3, x[3]);
        if (m_out) m_out[p] = m;
        acc += m * e->monomial_weights[p];
    }
    return acc;
}

/* bias + kernels, then + monomials (pw: the power table of z, unused without monomials). */
static double basis_sum(const sm_expansion *e, const double z[SM_N_INPUTS], const double *pw)
{
    double f = e->bias + kernel_sum(e, z, NULL);
    if (e->n_monomials > 0) f += monomial_sum(e, z, pw, NULL);
    return f;
}

static void standardise(const sm_expansion *e, const double x[SM_N_INPUTS], double z[SM_N_INPUTS])
{
    int j;
    for (j = 0; j < SM_N_INPUTS; j++) z[j] = (x[j] - e->input_mean[j]) / e->input_scale[j];
}

double sm_expansion_predict(const sm_expansion *e, const double x[SM_N_INPUTS])
{
    double z[SM_N_INPUTS], pw[SM_N_INPUTS * SM_POW_TABLE];
    standardise(e, x, z);
    if (e->n_monomials > 0) power_table(z, e->max_exponent, pw);
    return e->output_mean + e->output_scale * basis_sum(e, z, pw);
}

double sm_expansion_std(const sm_expansion *e, const double x[SM_N_INPUTS], double *work)
{
    double z[SM_N_INPUTS], pw[SM_N_INPUTS * SM_POW_TABLE], var = 0.0;
    int i, j, n;
    if (!e->has_variance || work == NULL) return 0.0;
    standardise(e, x, z);
    n = 1 + e->n_monomials + e->n_vectors;
    work[0] = 1.0;
    if (e->n_monomials > 0) {
        power_table(z, e->max_exponent, pw);
        monomial_sum(e, z, pw, work + 1);
    }
    kernel_sum(e, z, work + 1 + e->n_monomials);
    for (i = 0; i < n; i++) {
        const double *row = e->sigma + (size_t)i * (size_t)n;
        double t = 0.0;
        for (j = 0; j < n; j++) t += row[j] * work[j];
        var += work[i] * t;
    }
    var += e->noise_variance;
    if (var < 0.0) var = 0.0;
    return e->output_scale * sqrt(var);
}

void sm_accelerations(const sm_model *m, double u, double v, double r, double delta, double acc[3])
{
    double x[SM_N_INPUTS];
    int k;
    x[0] = u; x[1] = v; x[2] = r; x[3] = delta;
    if (m->shared_standardisation) {
        /* the same z and powers for all three (bit for bit what each would compute on its own) */
        double z[SM_N_INPUTS], pw[SM_N_INPUTS * SM_POW_TABLE];
        standardise(&m->expansion[0], x, z);
        if (m->max_exponent > 0) power_table(z, m->max_exponent, pw);
        for (k = 0; k < 3; k++) {
            const sm_expansion *e = &m->expansion[k];
            acc[k] = e->output_mean + e->output_scale * basis_sum(e, z, pw);
        }
        return;
    }
    for (k = 0; k < 3; k++) acc[k] = sm_expansion_predict(&m->expansion[k], x);
}

void sm_derivatives(const sm_model *m, const double s[SM_N_STATES], double delta, double ds[SM_N_STATES])
{
    double acc[3], c, sn;
    sm_accelerations(m, s[0], s[1], s[2], delta, acc);
    c = cos(s[3]);
    sn = sin(s[3]);
    ds[0] = acc[0];
    ds[1] = acc[1];
    ds[2] = acc[2];
    ds[3] = s[2];
    ds[4] = s[0] * c - s[1] * sn;
    ds[5] = s[0] * sn + s[1] * c;
}

long sm_advance(const sm_model *m, int integrator, double dt, double s[SM_N_STATES], double delta,
                double H)
{
    double k1[SM_N_STATES], k2[SM_N_STATES], k3[SM_N_STATES], k4[SM_N_STATES], tmp[SM_N_STATES];
    double h;
    long n, step;
    int i;
    n = (long)ceil(H / dt - 1e-9);
    if (n < 1) n = 1;
    h = H / (double)n;
    for (step = 0; step < n; step++) {
        if (integrator == SM_EULER) {
            sm_derivatives(m, s, delta, k1);
            for (i = 0; i < SM_N_STATES; i++) s[i] = s[i] + h * k1[i];
        } else {
            sm_derivatives(m, s, delta, k1);
            for (i = 0; i < SM_N_STATES; i++) tmp[i] = s[i] + 0.5 * h * k1[i];
            sm_derivatives(m, tmp, delta, k2);
            for (i = 0; i < SM_N_STATES; i++) tmp[i] = s[i] + 0.5 * h * k2[i];
            sm_derivatives(m, tmp, delta, k3);
            for (i = 0; i < SM_N_STATES; i++) tmp[i] = s[i] + h * k3[i];
            sm_derivatives(m, tmp, delta, k4);
            for (i = 0; i < SM_N_STATES; i++)
                s[i] = s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    return n;
}

int sm_outside_envelope(const sm_model *m, const double s[SM_N_STATES], double delta)
{
    double x[SM_N_INPUTS];
    int j;
    x[0] = s[0]; x[1] = s[1]; x[2] = s[2]; x[3] = delta;
    for (j = 0; j < SM_N_INPUTS; j++)
        if (x[j] < m->envelope_low[j] || x[j] > m->envelope_high[j]) return 1;
    return 0;
}

/* ------------------------------------------------------------------ instance */
void sm_instance_init(sm_instance *inst, const sm_model *m, double *work)
{
    memset(inst, 0, sizeof(*inst));
    inst->model = m;
    inst->work = work;
    sm_reset(inst);
}

void sm_reset(sm_instance *inst)
{
    const sm_model *m = inst->model;
    int i;
    memset(&inst->s, 0, sizeof(inst->s));
    inst->s.mode = SM_MODE_INSTANTIATED;
    inst->s.integrator = m->integrator;
    inst->s.dt = m->dt;
    for (i = 0; i < SM_N_STATES; i++) {
        inst->s.start[i] = m->initial_state[i];
        inst->s.state[i] = m->initial_state[i];
    }
}

void sm_logf(sm_instance *inst, int status, const char *category, const char *fmt, ...)
{
    va_list ap;
    if (inst == NULL || inst->log == NULL) return;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof(inst->message), fmt, ap);
    va_end(ap);
    inst->log(inst, status, category, inst->message);
}

int sm_fail(sm_instance *inst, int status)
{
    if (status >= SM_ERROR) inst->s.mode = SM_MODE_ERROR;
    return status;
}

int sm_require_mode(sm_instance *inst, int allowed, const char *fname)
{
    if (inst->s.mode & allowed) return SM_OK;
    {
        char expected[160];
        int bit, first = 1;
        expected[0] = '\0';
        for (bit = 1; bit < SM_MODE_ANY; bit <<= 1) {
            if (allowed & bit) {
                if (!first) strncat(expected, " or ", sizeof(expected) - strlen(expected) - 1);
                strncat(expected, mode_name(bit), sizeof(expected) - strlen(expected) - 1);
                first = 0;
            }
        }
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: illegal call sequence: the instance is in %s, expected %s",
                fname, mode_name(inst->s.mode), expected);
    }
    return sm_fail(inst, SM_ERROR);
}

static int check_arrays(sm_instance *inst, const void *vr, size_t nvr, const void *value,
                        const char *fname)
{
    if (nvr > 0 && vr == NULL) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: vr is NULL, expected an array of %lu value references", fname,
                (unsigned long)nvr);
        return SM_ERROR;
    }
    if (nvr > 0 && value == NULL) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: value is NULL, expected an array of %lu values", fname, (unsigned long)nvr);
        return SM_ERROR;
    }
    return SM_OK;
}

/* SM_OK when vr names a variable of `type`; logs otherwise. */
static int check_vr(sm_instance *inst, unsigned int vr, int type, const char *fname)
{
    if (vr >= SM_N_VR || sm_types[vr] != type || (vr == SM_VR_TIME && !inst->has_time_variable)) {
        if (vr < SM_N_VR && sm_types[vr] != type && !(vr == SM_VR_TIME && !inst->has_time_variable))
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: value reference %u is the %s variable '%s', expected a %s variable",
                    fname, vr, type_name(sm_types[vr]), sm_names[vr], type_name(type));
        else
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: unknown value reference %u, expected one of 0..%d (see modelDescription.xml)",
                    fname, vr, inst->has_time_variable ? SM_N_VR - 1 : SM_N_VR - 2);
        return SM_ERROR;
    }
    return SM_OK;
}

/* SM_OK when the variable vr may be set now. */
static int check_settable(sm_instance *inst, unsigned int vr, const char *fname)
{
    int kind = sm_kinds[vr];
    if (kind == K_OUTPUT || kind == K_INDEPENDENT) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: variable '%s' (vr %u) is %s and cannot be set; expected the input 'delta' or a parameter",
                fname, sm_names[vr], vr, kind == K_OUTPUT ? "an output" : "the independent variable");
        return SM_ERROR;
    }
    if (kind == K_PARAMETER && !(inst->s.mode & (SM_MODE_INSTANTIATED | SM_MODE_INIT))) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: parameter '%s' (vr %u) is fixed; it can be set before the end of initialization only, the instance is in %s",
                fname, sm_names[vr], vr, mode_name(inst->s.mode));
        return SM_ERROR;
    }
    return SM_OK;
}

int sm_set_real(sm_instance *inst, const unsigned int vr[], size_t nvr, const double value[],
                const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, SM_MODE_INSTANTIATED | SM_MODE_INIT | SM_MODE_STEP, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    /* check every value first: a call that fails changes nothing */
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, vr[i], T_REAL, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
        if (check_settable(inst, vr[i], fname) != SM_OK) return sm_fail(inst, SM_ERROR);
        if (!isfinite(value[i])) {
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: '%s' (vr %u) = %g is not finite; expected a finite number%s", fname,
                    sm_names[vr[i]], vr[i], value[i],
                    vr[i] == SM_VR_DELTA ? " (rudder angle in rad)" : "");
            return sm_fail(inst, SM_ERROR);
        }
        if (vr[i] == SM_VR_DELTA && fabs(value[i]) > SM_MAX_RUDDER) {
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: 'delta' = %.17g rad; expected radians within +-pi/2 (|delta| <= %.17g rad; "
                    "a value above looks like degrees: were degrees given?)", fname, value[i],
                    SM_MAX_RUDDER);
            return sm_fail(inst, SM_ERROR);
        }
        if (vr[i] == SM_VR_DT && !(value[i] > 0.0)) {
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: 'dt' = %g; expected a positive internal step in s", fname, value[i]);
            return sm_fail(inst, SM_ERROR);
        }
    }
    for (i = 0; i < nvr; i++) {
        unsigned int r = vr[i];
        if (r == SM_VR_DELTA) {
            inst->s.delta = value[i];
        } else if (r >= SM_VR_U0 && r <= SM_VR_Y0) {
            inst->s.start[r - SM_VR_U0] = value[i];
            inst->s.state[r - SM_VR_U0] = value[i];
        } else if (r == SM_VR_DT) {
            inst->s.dt = value[i];
        }
    }
    return SM_OK;
}

static double std_of(sm_instance *inst, int k)
{
    double x[SM_N_INPUTS];
    x[0] = inst->s.state[0]; x[1] = inst->s.state[1]; x[2] = inst->s.state[2]; x[3] = inst->s.delta;
    return sm_expansion_std(&inst->model->expansion[k], x, inst->work);
}

static const int GET_MODES = SM_MODE_INIT | SM_MODE_STEP | SM_MODE_TERMINATED | SM_MODE_ERROR;

int sm_get_real(sm_instance *inst, const unsigned int vr[], size_t nvr, double value[],
                const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, GET_MODES, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++)
        if (check_vr(inst, vr[i], T_REAL, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++) {
        unsigned int r = vr[i];
        if (r == SM_VR_DELTA) value[i] = inst->s.delta;
        else if (r >= SM_VR_U && r <= SM_VR_Y) value[i] = inst->s.state[r - SM_VR_U];
        else if (r >= SM_VR_U0 && r <= SM_VR_Y0) value[i] = inst->s.start[r - SM_VR_U0];
        else if (r == SM_VR_DT) value[i] = inst->s.dt;
        else if (r >= SM_VR_STD_DU && r <= SM_VR_STD_DR) value[i] = std_of(inst, (int)(r - SM_VR_STD_DU));
        else if (r == SM_VR_TIME) value[i] = inst->s.time;
    }
    return SM_OK;
}

int sm_set_int(sm_instance *inst, const unsigned int vr[], size_t nvr, const int value[],
               const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, SM_MODE_INSTANTIATED | SM_MODE_INIT | SM_MODE_STEP, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, vr[i], T_INT, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
        if (check_settable(inst, vr[i], fname) != SM_OK) return sm_fail(inst, SM_ERROR);
        if (value[i] != SM_EULER && value[i] != SM_RK4) {
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: 'integrator' = %d; expected 0 (euler) or 1 (rk4)", fname, value[i]);
            return sm_fail(inst, SM_ERROR);
        }
    }
    for (i = 0; i < nvr; i++) inst->s.integrator = value[i];
    return SM_OK;
}

int sm_get_int(sm_instance *inst, const unsigned int vr[], size_t nvr, int value[],
               const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, GET_MODES, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++)
        if (check_vr(inst, vr[i], T_INT, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++) value[i] = inst->s.integrator;
    return SM_OK;
}

int sm_set_bool(sm_instance *inst, const unsigned int vr[], size_t nvr, const int value[],
                const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, SM_MODE_INSTANTIATED | SM_MODE_INIT | SM_MODE_STEP, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++) {
        if (check_vr(inst, vr[i], T_BOOL, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
        if (check_settable(inst, vr[i], fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    }
    return SM_OK; /* no settable Boolean exists: nvr == 0 here */
}

int sm_get_bool(sm_instance *inst, const unsigned int vr[], size_t nvr, int value[],
                const char *fname)
{
    size_t i;
    int status = sm_require_mode(inst, GET_MODES, fname);
    if (status != SM_OK) return status;
    if (check_arrays(inst, vr, nvr, value, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++)
        if (check_vr(inst, vr[i], T_BOOL, fname) != SM_OK) return sm_fail(inst, SM_ERROR);
    for (i = 0; i < nvr; i++) value[i] = sm_outside_envelope(inst->model, inst->s.state, inst->s.delta);
    return SM_OK;
}

int sm_enter_init(sm_instance *inst, double start_time, const char *fname)
{
    int status = sm_require_mode(inst, SM_MODE_INSTANTIATED, fname);
    if (status != SM_OK) return status;
    if (!isfinite(start_time)) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: startTime = %g; expected a finite time in s",
                fname, start_time);
        return sm_fail(inst, SM_ERROR);
    }
    inst->s.start_time = start_time;
    inst->s.time = start_time;
    inst->s.mode = SM_MODE_INIT;
    return SM_OK;
}

int sm_exit_init(sm_instance *inst, const char *fname)
{
    int i, status = sm_require_mode(inst, SM_MODE_INIT, fname);
    if (status != SM_OK) return status;
    for (i = 0; i < SM_N_STATES; i++) inst->s.state[i] = inst->s.start[i];
    inst->s.time = inst->s.start_time;
    inst->s.mode = SM_MODE_STEP;
    return SM_OK;
}

/* The speed the surge limits scale: the largest of the envelope's u, the model's u0 and the
 * instance's start u (shipid.model.ShipModel.reference_speed). */
static double sm_reference_speed(const sm_instance *inst)
{
    double ref = fabs(inst->s.start[0]), high = inst->model->envelope_high[0];
    if (fabs(inst->model->initial_state[0]) > ref) ref = fabs(inst->model->initial_state[0]);
    if (isfinite(high) && high > ref) ref = high;
    return ref;
}

/* 1 when a state of a simulation means it diverged (shipid.model.ShipModel.diverged). */
static int sm_diverged(const sm_instance *inst, const double s[SM_N_STATES])
{
    double ref = sm_reference_speed(inst);
    return fabs(s[2]) > SM_MAX_YAW_RATE || s[0] < SM_SURGE_LOW * ref || s[0] > SM_SURGE_HIGH * ref;
}

int sm_do_step(sm_instance *inst, double t, double H, const char *fname)
{
    double next[SM_N_STATES];
    int i, status = sm_require_mode(inst, SM_MODE_STEP, fname);
    if (status != SM_OK) return status;
    if (!isfinite(H) || !(H > 0.0)) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: communicationStepSize = %g; expected a positive finite step in s", fname, H);
        return sm_fail(inst, SM_ERROR);
    }
    if (!isfinite(t) || fabs(t - inst->s.time) > 1e-9 * (1.0 + fabs(inst->s.time))) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: currentCommunicationPoint = %.17g; expected the instance's time %.17g", fname,
                t, inst->s.time);
        return sm_fail(inst, SM_ERROR);
    }
    if (H / inst->s.dt > 1e9) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: communicationStepSize = %g would take %g internal steps of dt = %g; expected at most 1e9",
                fname, H, H / inst->s.dt, inst->s.dt);
        return sm_fail(inst, SM_ERROR);
    }
    if (!inst->s.envelope_warned && sm_outside_envelope(inst->model, inst->s.state, inst->s.delta)) {
        inst->s.envelope_warned = 1;
        sm_logf(inst, SM_WARNING, "logStatusWarning",
                "%s: at t = %g s the inputs (u, v, r, delta) = (%g, %g, %g, %g) leave the training envelope; the model extrapolates (out_of_envelope = true; warned once)",
                fname, t, inst->s.state[0], inst->s.state[1], inst->s.state[2], inst->s.delta);
    }
    for (i = 0; i < SM_N_STATES; i++) next[i] = inst->s.state[i];
    sm_advance(inst->model, inst->s.integrator, inst->s.dt, next, inst->s.delta, H);
    for (i = 0; i < SM_N_STATES; i++) {
        if (!isfinite(next[i])) {
            sm_logf(inst, SM_ERROR, "logStatusError",
                    "%s: the state became non-finite ('%s' = %g) over [%g, %g] s; expected finite values",
                    fname, sm_names[SM_VR_U + i], next[i], t, t + H);
            return sm_fail(inst, SM_ERROR);
        }
    }
    if (sm_diverged(inst, next)) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: the model diverged over [%g, %g] s: (u, r) = (%g m/s, %g rad/s), expected |r| <= %g "
                "rad/s and u within [%g, %g] x %g m/s (no ship turns faster, goes astern or runs at twice "
                "its fastest record); the inputs (u, v, r, delta) = (%g, %g, %g, %g) at %g s are far "
                "outside the training envelope. The state stays at t = %g s",
                fname, t, t + H, next[0], next[2], SM_MAX_YAW_RATE, SM_SURGE_LOW, SM_SURGE_HIGH,
                sm_reference_speed(inst), inst->s.state[0], inst->s.state[1], inst->s.state[2],
                inst->s.delta, t, t);
        return sm_fail(inst, SM_ERROR);
    }
    for (i = 0; i < SM_N_STATES; i++) inst->s.state[i] = next[i];
    inst->s.time = t + H;
    return SM_OK;
}

int sm_serialize(sm_instance *inst, const sm_state *st, unsigned char *buf, size_t size,
                 const char *fname)
{
    sm_snapshot snap;
    if (st == NULL || buf == NULL) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: %s is NULL, expected a valid pointer", fname,
                st == NULL ? "FMUstate" : "serializedState");
        return sm_fail(inst, SM_ERROR);
    }
    if (size < sizeof(sm_snapshot)) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: size = %lu, expected at least %lu bytes",
                fname, (unsigned long)size, (unsigned long)sizeof(sm_snapshot));
        return sm_fail(inst, SM_ERROR);
    }
    memset(&snap, 0, sizeof(snap));
    strncpy(snap.magic, SM_MAGIC, sizeof(snap.magic) - 1);
    strncpy(snap.token, inst->model->token, sizeof(snap.token) - 1);
    snap.s = *st;
    memcpy(buf, &snap, sizeof(snap));
    return SM_OK;
}

int sm_deserialize(sm_instance *inst, const unsigned char *buf, size_t size, sm_state *st,
                   const char *fname)
{
    sm_snapshot snap;
    char token[64];
    if (buf == NULL || st == NULL) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: %s is NULL, expected a valid pointer", fname,
                buf == NULL ? "serializedState" : "FMUstate");
        return sm_fail(inst, SM_ERROR);
    }
    if (size != sizeof(sm_snapshot)) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: size = %lu bytes, expected %lu", fname,
                (unsigned long)size, (unsigned long)sizeof(sm_snapshot));
        return sm_fail(inst, SM_ERROR);
    }
    memcpy(&snap, buf, sizeof(snap));
    snap.magic[sizeof(snap.magic) - 1] = '\0';
    snap.token[sizeof(snap.token) - 1] = '\0';
    memset(token, 0, sizeof(token));
    strncpy(token, inst->model->token, sizeof(token) - 1);
    if (strcmp(snap.magic, SM_MAGIC) != 0 || strcmp(snap.token, token) != 0) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: the serialized state is not from this model (magic '%s', token '%s'; expected '%s', '%s')",
                fname, snap.magic, snap.token, SM_MAGIC, token);
        return sm_fail(inst, SM_ERROR);
    }
    if (snap.s.mode != SM_MODE_INSTANTIATED && snap.s.mode != SM_MODE_INIT &&
        snap.s.mode != SM_MODE_STEP && snap.s.mode != SM_MODE_TERMINATED &&
        snap.s.mode != SM_MODE_ERROR) {
        sm_logf(inst, SM_ERROR, "logStatusError", "%s: the serialized state has mode %d, expected 1, 2, 4, 8 or 16",
                fname, snap.s.mode);
        return sm_fail(inst, SM_ERROR);
    }
    if ((snap.s.integrator != SM_EULER && snap.s.integrator != SM_RK4) || !(snap.s.dt > 0.0) ||
        !isfinite(snap.s.dt) || !isfinite(snap.s.time) || !isfinite(snap.s.delta)) {
        sm_logf(inst, SM_ERROR, "logStatusError",
                "%s: the serialized state holds integrator %d, dt %g, time %g, delta %g; expected 0 or 1 and finite values with dt > 0",
                fname, snap.s.integrator, snap.s.dt, snap.s.time, snap.s.delta);
        return sm_fail(inst, SM_ERROR);
    }
    *st = snap.s;
    return SM_OK;
}
