/*
 * Pedestal: a mass-spring-damper in x and y (same mass, stiffness, damping both ways),
 *     m x'' + c x' + k x = F_x(t),   m y'' + c y' + k y = F_y(t),
 * starting at rest at x = y = 0.  A model for the native FMI glue (fmu_src/fmi/model.h).
 *
 * Index spaces:  inputs  [0] force_x, [1] force_y (N),
 *                        [2] journal_vx, [3] journal_vy (m/s)
 *                outputs [0] x, [1] y (m), [2] vx, [3] vy (m/s)
 *                params  [0] mass (kg, > 0), [1] stiffness (N/m, >= 0),
 *                        [2] damping (N s/m, >= 0), [3] bearing_stiffness (N/m, >= 0)
 *
 * Step: exact for a force quadratic within the step, F(t + s) = F + F' s + F'' s^2 / 2: the
 * augmented system w = (x, v, F, F', F''), w' = M w, advanced with Phi = expm(M h) (scaling
 * and squaring of a Taylor series; 5 x 5, cached per h).  With an input derivative from the
 * master the force is F + dF s.  Without (what a force-out / displacement-in coupling
 * gives: a held force lags half a step and feeds energy into the pedestal mode), the step
 * predicts and, when the next sample arrives, redoes the previous step with the force
 * through that sample and the two before it (quadratic; linear through two on the second
 * step), as the rotor step redoes its steps.  Outputs at a communication point are
 * therefore predictions, corrected once the next force sample is known; ramps are exact,
 * and after the correction parabolas too.  The prediction continues the force:
 *   - for a bearing's force (bearing_stiffness kb > 0 and the journal's velocity vj in
 *     journal_vx/_vy: the rotor's bearing<k>_vx/_vy), from its rate r = kb (vj - v), v the
 *     pedestal's velocity at the sample, and the backward difference of the last two rate
 *     samples for the second derivative:
 *         F(t + s) = F + r s + (r - r_prev) / h_prev s^2 / 2
 *     (linear on the first step, without r_prev).  The rate is that of the force between
 *     the journal and the pedestal, so on soft pedestals, where journal and pedestal move
 *     nearly together, the second derivative is estimated from their relative motion, not
 *     from the journal's acceleration alone.  For a sampled sinusoid e^{i theta} per step
 *     its one-step error |1 + i theta + i theta (1 - e^{-i theta}) / 2 - e^{i theta}| is
 *     ~5 theta^3 / 12 (0.017 at the 1X of 55 Hz at 1 ms, against 0.060 with the rate alone
 *     and 0.118 with the secant); its gain at the Nyquist frequency is |1 + 2 pi i| = 6.4.
 *     The bearing's damping part of the rate, cb (aj - a), is left out (the journal's
 *     acceleration is not an output; cb w / kb is 0.4 % at 55 Hz for the example's
 *     bearings);
 *   - else with the secant of the last two samples (the first step: held).
 * Continuing the force's quadratic through its samples instead, or a second-order backward
 * difference of the rate, makes the 1 ms coupling of the issue-8 example (README "Coupling
 * example") unstable: their extrapolation gain near the Nyquist frequency closes a loop
 * with the rotor's 590 Hz journal mode.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

enum { N_IN = 4, N_OUT = 4, N_PAR = 4, N_AUG = 5 };

typedef struct {
    double par[N_PAR];
    double x[2], v[2];     /* x and y axes */
    double t;
    /* prediction of the last step (no derivative given): its start and its force sample,
     * and the sample before it (n_old: how many samples before f_base are known, 0 or 1) */
    int pending, n_old;
    double h_prev, x_base[2], v_base[2], f_base[2], slope[2];
    double h_old, f_old[2];
    /* the bearing force's rate kb (vj - v) at the last sample (has_rate: known) */
    int has_rate;
    double rate_prev[2];
} ped_state;

struct model {
    ped_state s;
    double out[N_OUT];
    double phi_h, phi[2][N_AUG]; /* cached first two rows of expm(M h) for phi_h */
    double phi_par[N_PAR];
    char err[256];
};

static void outputs(model *m) {
    m->out[0] = m->s.x[0];
    m->out[1] = m->s.x[1];
    m->out[2] = m->s.v[0];
    m->out[3] = m->s.v[1];
}

model *model_new(const void *data, size_t size, char *err, size_t errlen) {
    (void)data, (void)size;
    model *m = calloc(1, sizeof *m);
    if (!m) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    m->s.par[0] = 50.0;
    m->s.par[1] = 1e7;
    m->s.par[2] = 0.0;
    m->s.par[3] = 0.0;
    outputs(m);
    return m;
}

void model_free(model *m) { free(m); }

void model_sizes(const model *m, int *n_in, int *n_out, int *n_par) {
    (void)m;
    *n_in = N_IN;
    *n_out = N_OUT;
    *n_par = N_PAR;
}

const char *model_error(const model *m) { return m->err; }

int model_set_param(model *m, int index, double value) {
    static const char *names[N_PAR] = {"mass", "stiffness", "damping",
                                       "bearing_stiffness"};
    if (index < 0 || index >= N_PAR) {
        snprintf(m->err, sizeof m->err, "parameter index %d: expected 0 .. %d", index,
                 N_PAR - 1);
        return 1;
    }
    if (!isfinite(value) || (index == 0 ? value <= 0.0 : value < 0.0)) {
        snprintf(m->err, sizeof m->err, "%s = %g: expected a finite value %s", names[index],
                 value, index == 0 ? "> 0" : ">= 0");
        return 1;
    }
    m->s.par[index] = value;
    return 0;
}

int model_get_param(const model *m, int index, double *value) {
    if (index < 0 || index >= N_PAR) return 1;
    *value = m->s.par[index];
    return 0;
}

int model_init(model *m, double t0, const double *in, const double *din) {
    (void)in, (void)din;
    m->s.t = t0;
    m->s.x[0] = m->s.x[1] = m->s.v[0] = m->s.v[1] = 0.0;
    m->s.pending = 0;
    m->s.n_old = 0;
    m->s.has_rate = 0;
    m->s.slope[0] = m->s.slope[1] = 0.0;
    outputs(m);
    return 0;
}

/* expm of the N_AUG x N_AUG augmented matrix: scaling and squaring, Taylor to machine
 * precision */
static void expm_aug(double a[N_AUG][N_AUG], double r[N_AUG][N_AUG]) {
    enum { N = N_AUG };
    double norm = 0.0;
    for (int i = 0; i < N; i++) {
        double row = 0.0;
        for (int j = 0; j < N; j++) row += fabs(a[i][j]);
        if (row > norm) norm = row;
    }
    int sq = 0;
    while (norm > 0.5) {
        norm *= 0.5;
        sq++;
    }
    double scale = ldexp(1.0, -sq), term[N][N], tmp[N][N];
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) {
            a[i][j] *= scale;
            r[i][j] = term[i][j] = (i == j);
        }
    for (int k = 1; k <= 20; k++) {
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) {
                double s = 0.0;
                for (int l = 0; l < N; l++) s += term[i][l] * a[l][j];
                tmp[i][j] = s / k;
            }
        memcpy(term, tmp, sizeof term);
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) r[i][j] += term[i][j];
    }
    for (int s = 0; s < sq; s++) {
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) {
                double v = 0.0;
                for (int l = 0; l < N; l++) v += r[i][l] * r[l][j];
                tmp[i][j] = v;
            }
        memcpy(r, tmp, sizeof tmp);
    }
}

static void propagator(model *m, double h) {
    if (m->phi_h == h && memcmp(m->phi_par, m->s.par, sizeof m->phi_par) == 0) return;
    double mass = m->s.par[0], k = m->s.par[1], c = m->s.par[2];
    /* w = (x, v, F, F', F'') */
    double a[N_AUG][N_AUG] = {{0, 1, 0, 0, 0}, {-k / mass, -c / mass, 1.0 / mass, 0, 0},
                              {0, 0, 0, 1, 0}, {0, 0, 0, 0, 1}, {0, 0, 0, 0, 0}};
    for (int i = 0; i < N_AUG; i++)
        for (int j = 0; j < N_AUG; j++) a[i][j] *= h;
    double r[N_AUG][N_AUG];
    expm_aug(a, r);
    memcpy(m->phi, r, sizeof m->phi);
    m->phi_h = h;
    memcpy(m->phi_par, m->s.par, sizeof m->phi_par);
}

/* Both axes over the cached step under F(s) = f + df s + d2f s^2 / 2. */
static void advance(model *m, const double *x0, const double *v0, const double *f,
                    const double *df, const double *d2f, double *x1, double *v1) {
    for (int ax = 0; ax < 2; ax++) {
        double w[N_AUG] = {x0[ax], v0[ax], f[ax], df[ax], d2f[ax]};
        double x = 0.0, v = 0.0;
        for (int j = 0; j < N_AUG; j++) {
            x += m->phi[0][j] * w[j];
            v += m->phi[1][j] * w[j];
        }
        x1[ax] = x;
        v1[ax] = v;
    }
}

int model_step(model *m, double t, double h, const double *in, const double *din) {
    if (!(h > 0.0) || !isfinite(h)) {
        snprintf(m->err, sizeof m->err, "step size %g: expected > 0", h);
        return 1;
    }
    static const char *input_names[N_IN] = {"force_x", "force_y", "journal_vx",
                                            "journal_vy"};
    for (int i = 0; i < N_IN; i++)
        if (!isfinite(in[i]) || (din && !isfinite(din[i]))) {
            snprintf(m->err, sizeof m->err, "input %s or its derivative is not finite",
                     input_names[i]);
            return 1;
        }
    ped_state *s = &m->s;
    double slope[2] = {s->slope[0], s->slope[1]}, curv[2] = {0.0, 0.0};
    static const double zero[2] = {0.0, 0.0};
    if (s->pending) {
        /* correct the predicted step: the force through the new sample and the two before
         * it (Newton form about the previous sample; linear with only one before it) */
        for (int ax = 0; ax < 2; ax++) {
            double d1 = (in[ax] - s->f_base[ax]) / s->h_prev;
            if (s->n_old) {
                double d0 = (s->f_base[ax] - s->f_old[ax]) / s->h_old;
                double b2 = (d1 - d0) / (s->h_prev + s->h_old);
                curv[ax] = 2.0 * b2;
                slope[ax] = d1 - b2 * s->h_prev;
            } else
                slope[ax] = d1;
        }
        propagator(m, s->h_prev);
        advance(m, s->x_base, s->v_base, s->f_base, slope, curv, s->x, s->v);
    }
    /* the prediction: a bearing's force from its rate kb (vj - v) at the step's start and
     * the backward difference of the rates for its second derivative; else the secant of
     * the last two samples (the first step: held) */
    const double kb = s->par[3];
    for (int ax = 0; ax < 2; ax++)
        if (kb > 0.0) {
            slope[ax] = kb * (in[2 + ax] - s->v[ax]);
            curv[ax] = s->has_rate ? (slope[ax] - s->rate_prev[ax]) / s->h_prev : 0.0;
            s->rate_prev[ax] = slope[ax];
        } else {
            curv[ax] = 0.0;
            if (s->pending) slope[ax] = (in[ax] - s->f_base[ax]) / s->h_prev;
        }
    s->has_rate = kb > 0.0;
    const double *use = din ? din : slope;
    propagator(m, h);
    double x1[2], v1[2];
    advance(m, s->x, s->v, in, use, din ? zero : curv, x1, v1);
    /* sample history for the next correction: one sample before f_base when the step
     * before this one was also a prediction */
    s->n_old = din == NULL && s->pending;
    s->h_old = s->h_prev;
    for (int ax = 0; ax < 2; ax++) s->f_old[ax] = s->f_base[ax];
    s->pending = din == NULL;
    for (int ax = 0; ax < 2; ax++) {
        s->x_base[ax] = s->x[ax];
        s->v_base[ax] = s->v[ax];
        s->f_base[ax] = in[ax];
        s->slope[ax] = use[ax];
        s->x[ax] = x1[ax];
        s->v[ax] = v1[ax];
    }
    s->h_prev = h;
    s->t = t + h;
    outputs(m);
    return 0;
}

const double *model_outputs(const model *m) { return m->out; }

size_t model_state_size(const model *m) {
    (void)m;
    return sizeof(ped_state);
}

int model_get_state(const model *m, void *buf, size_t size) {
    if (size != sizeof(ped_state)) return 1;
    memcpy(buf, &m->s, size);
    return 0;
}

int model_set_state(model *m, const void *buf, size_t size) {
    if (size != sizeof(ped_state)) {
        snprintf(m->err, sizeof m->err, "state of %zu bytes: expected %zu", size,
                 sizeof(ped_state));
        return 1;
    }
    memcpy(&m->s, buf, size);
    outputs(m);
    return 0;
}
