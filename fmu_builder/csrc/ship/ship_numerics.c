/* ship_numerics.c: the numerics of the ship engine (see shipmodel.h): the kernel expansions, the
 * 3-DOF derivatives and the Euler / RK4 sub-steps, in the order of shipid's Python model. */
#include "shipmodel.h"

#include <math.h>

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
