/*
 * rsbench: time the C step alone in a C loop (no Python; CPU time of the process).  Usage:
 *   rsbench MODEL_FILE N_STEPS REPEATS
 * Prints one line per figure, "name value": rs_init CPU time (s, first init of an instance:
 * table set-up) and ns per 1 ms step (median over REPEATS) for a constant speed, a run-up
 * with the speed derivative given, and the same run-up as samples (no derivatives).
 * Tables are warmed by a first pass, as in a long simulation.  Then "cold": ns per step of
 * a whole run-up 5 -> 180 Hz over 35 s (1 ms, derivatives) from a fresh instance, its speed
 * and propagator tables built on the way (median over REPEATS fresh instances).  Last, a
 * yardstick of the machine itself, independent of the step: ns per product of a fixed
 * 28 x 28 matrix with a vector (the size of the default rotor's propagator; median over
 * REPEATS), so that figures measured on different days can be compared (this code and its
 * flags stay fixed).  On stderr: checksum (the sum of output 0 over every step run),
 * checksum_abs (the sum of its magnitude: the checksum's scale) and isa (rs_isa).
 */
#include "rotorstep.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* sum of |output 0| over every step run (the scale of the checksum, a sum of signed values
 * that largely cancel) */
static double sink_abs;

/* process CPU time: the machine is shared, wall time would count other processes */
static double now(void) { return (double)clock() / CLOCKS_PER_SEC; }

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* mode 0: constant 100 Hz; 1: run-up 5 -> 180 Hz with derivatives; 2: same, samples */
static double run(rs_instance *in, rs_layout_t l, int n, int mode, double *sink) {
    double *u = calloc((size_t)l.n_in, sizeof(double)), *du = calloc((size_t)l.n_in, sizeof(double));
    const double h = 1e-3, w0 = 6.283185307179586 * 5.0, w1 = 6.283185307179586 * 180.0;
    double acc = mode ? (w1 - w0) / (n * h) : 0.0;
    u[0] = mode ? w0 : 6.283185307179586 * 100.0;
    du[0] = acc;
    if (rs_init(in, 0.0, u, NULL) != RS_OK) { fprintf(stderr, "%s\n", rs_error(in)); exit(1); }
    double t0 = now();
    for (int k = 0; k < n; ++k) {
        u[0] = (mode ? w0 : u[0]) + (mode ? acc * k * h : 0.0);
        if (rs_step(in, k * h, h, u, mode == 1 ? du : NULL) != RS_OK) {
            fprintf(stderr, "%s\n", rs_error(in));
            exit(1);
        }
        *sink += rs_outputs(in)[0];
        sink_abs += fabs(rs_outputs(in)[0]);
    }
    double dt = now() - t0;
    free(u);
    free(du);
    return dt / n * 1e9;
}

/* The machine's yardstick: ns per y = A x, A 28 x 28 (column by column), fixed data. */
static double yardstick_ns(double *sink) {
    enum { N = 28, REPS = 200000 };
    static double a[N * N], x[N], y[N];
    for (int i = 0; i < N * N; ++i) a[i] = 1e-3 * (double)((i * 37) % 101) - 0.05;
    for (int i = 0; i < N; ++i) x[i] = 1.0 / (1.0 + i);
    double t0 = now();
    for (int rep = 0; rep < REPS; ++rep) {
        for (int i = 0; i < N; ++i) y[i] = 0.0;
        for (int k = 0; k < N; ++k) {
            double xk = x[k];
            for (int i = 0; i < N; ++i) y[i] += a[k * N + i] * xk;
        }
        x[rep % N] = y[(rep + 1) % N] * 1e-3 + 1.0;   /* a dependence between products */
    }
    double dt = now() - t0;
    for (int i = 0; i < N; ++i) *sink += y[i];
    return dt / REPS * 1e9;
}

int main(int argc, char **argv) {
    if (argc < 4) { fprintf(stderr, "usage: rsbench MODEL N_STEPS REPEATS\n"); return 2; }
    char err[512];
    rs_model *m = rs_model_load(argv[1], err, sizeof err);
    if (!m) { fprintf(stderr, "%s\n", err); return 1; }
    int n = atoi(argv[2]), reps = atoi(argv[3]);
    rs_layout_t l = rs_layout(m);
    rs_instance *in = rs_new(m, err, sizeof err);
    rs_set_param(in, 27, 7);        /* unbalance 1 at node 7 (when the model has one) */
    rs_set_param(in, 28, 1e-5);
    if (27 + 3 * l.n_unbalance > 27 && l.n_nodes < 7) rs_set_param(in, 27, 1);
    double *u = calloc((size_t)l.n_in, sizeof(double));
    double t0 = now();
    if (rs_init(in, 0.0, u, NULL) != RS_OK) { fprintf(stderr, "%s\n", rs_error(in)); return 1; }
    printf("init_s %.6g\n", now() - t0);
    free(u);
    double sink = 0, *v = malloc(sizeof(double) * (size_t)(reps > 0 ? reps : 1));
    static const char *names[3] = {"constant_speed_ns_per_step", "runup_derivatives_ns_per_step",
                                   "runup_samples_ns_per_step"};
    for (int mode = 0; mode < 3; ++mode) {
        run(in, l, n, mode, &sink);                 /* warm the tables */
        for (int r = 0; r < reps; ++r) v[r] = run(in, l, n, mode, &sink);
        qsort(v, (size_t)reps, sizeof(double), cmp);
        printf("%s %.6g\n", names[mode], v[reps / 2]);
    }
    for (int r = 0; r < reps; ++r) {
        rs_instance *fresh = rs_new(m, err, sizeof err);
        if (!fresh) { fprintf(stderr, "%s\n", err); return 1; }
        rs_set_param(fresh, 27, 7);
        rs_set_param(fresh, 28, 1e-5);
        if (l.n_nodes < 7) rs_set_param(fresh, 27, 1);
        v[r] = run(fresh, l, 35000, 1, &sink);
        rs_free(fresh);
    }
    qsort(v, (size_t)reps, sizeof(double), cmp);
    printf("runup_cold_ns_per_step %.6g\n", v[reps / 2]);
    for (int r = 0; r < reps; ++r) v[r] = yardstick_ns(&sink);
    qsort(v, (size_t)reps, sizeof(double), cmp);
    printf("yardstick_matvec28_ns %.6g\n", v[reps / 2]);
    fprintf(stderr, "checksum %.17g\nchecksum_abs %.17g\nisa %s\n", sink, sink_abs, rs_isa());
    free(v);
    rs_free(in);
    rs_model_free(m);
    return 0;
}
