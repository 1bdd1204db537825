/*
 * rotorstep.c: the rotor-bearing time step (see rotorstep.h for the API, README "The C time
 * step" for the method and its error terms).  C99, libc/libm only.
 *
 * Method (one step t -> t + h, speed W(s) = W0 + a s, force-like inputs linear in s):
 *   q = Re(X0(W) e^{i th}) + S F(s) + Phi y
 *   X0(W): full-model synchronous response at the current speed,
 *     D(W) X0 = W^2 Fu + K_shaft B (bow),  D = K - W^2 M + i W (C + W G),
 *     tabulated lazily on a speed grid with exact speed derivatives X0_W, X0_WW, X0_WWW
 *     (band LU of D per grid point), cubic Hermite between grid points; the grid is adaptive
 *     (per cell of 32 export spacings, the coarsest power-of-two spacing whose midpoint
 *     check against the exact entry passes, see X_TOLS);
 *   S = K^-1 B: exact static response to the bearing forces F = u + K_b x_b + C_b v_b;
 *   y: the transient in the undamped non-rotating modes Phi below the cutoff.
 * The moving steady state leaves the modal load Re(e^{i th} (-a Q1(W) - a^2 Phi^T M X0_WW))
 * with Q1 = Phi^T (i Fu + i M X0 + (2 i W M + C + W G) X0_W + Ka X0) (tangential unbalance
 * force and kinematic terms); a force ramp leaves -Phi^T (C + W G) S dF.  Both are taken by
 * particular solutions (the 1X one for a quadratic envelope about mid-step on the carrier
 * e^{i Wm s'}, through the reduced resolvent (Kr - W^2 + i W (Cr + W Gr))^-1, tabulated with
 * its derivative), the rest by the exact exponential E = expm(A(Wm) h) of the reduced system
 * (tabulated per step size on a coarser speed grid, linear between grid points).  Steps in
 * which the speed changes by more than two table spacings are cut into equal sub-steps.
 * Where the sweep is slow against the resonances nearby, the 1X particular solution comes
 * from a series in a instead (sweep_entry, sweep_series), with no resolvent work.
 * The reduced state z (modal displacement and velocity of the whole response) is continuous;
 * the transient takes up every change of the quasi-static parts.
 */
#include "rotorstep.h"

#include <complex.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef double complex cplx;

/* ---- memory: every array of the step starts on a 64-byte boundary ----
 * glibc's and msvcrt's malloc align to 16 bytes only: an array at 16 mod 32 makes every
 * other 32-byte AVX2 load straddle a cache line (measured on the default rotor: the run-up
 * step 1013 -> 921 ns, median of 11 interleaved rsbench pairs, with the same instructions).
 * rs_alloc keeps malloc's pointer just below the aligned block; rs_dealloc frees it.  Both
 * copies of this file (rotorstep_avx2.c) lay the blocks out alike, so either frees what the
 * other allocated. */
#define RS_ALIGN 64

static void *rs_alloc(size_t n) {
    if (n > SIZE_MAX - RS_ALIGN - sizeof(void *)) return NULL;
    unsigned char *raw = malloc(n + RS_ALIGN + sizeof(void *));
    if (!raw) return NULL;
    uintptr_t at = ((uintptr_t)(raw + sizeof(void *)) + RS_ALIGN - 1) & ~(uintptr_t)(RS_ALIGN - 1);
    ((void **)at)[-1] = raw;
    return (void *)at;
}

/* rs_alloc of n zeroed elements of `size` bytes (NULL on overflow, as calloc) */
static void *rs_zalloc(size_t n, size_t size) {
    if (size && n > SIZE_MAX / size) return NULL;
    void *p = rs_alloc(n * size);
    if (p) memset(p, 0, n * size);
    return p;
}

static void rs_dealloc(void *p) {
    if (p) free(((void **)p)[-1]);
}

/* The AVX2 copy of this file (rotorstep_avx2.c): rs_init and rs_step go there when rs_isa()
 * says so.  Not in the copy itself, nor where it is not built. */
#if !defined(RS_ISA_COPY) && defined(__GNUC__) && defined(__x86_64__)
#define RS_AVX2_COPY 1
#if defined(_WIN32)
#define RS_HIDDEN
#else
#define RS_HIDDEN __attribute__((visibility("hidden")))
#endif
int rs_avx2_init(rs_instance *inst, double t0, const double *inputs, const double *dinputs)
    RS_HIDDEN;
int rs_avx2_step(rs_instance *inst, double t, double h, const double *inputs,
                 const double *dinputs) RS_HIDDEN;
static int use_avx2(void) {
    static int isa = -1;   /* decided once per process (a benign race: every thread agrees) */
    if (isa < 0) {
        const char *force = getenv("ROTORSTEP_ISA");
        __builtin_cpu_init();
        isa = !(force && strcmp(force, "baseline") == 0) && __builtin_cpu_supports("avx2") &&
              __builtin_cpu_supports("fma");
    }
    return isa;
}
#endif

const char *rs_isa(void) {
#ifdef RS_AVX2_COPY
    return use_avx2() ? "avx2+fma" : "baseline";
#else
    return "baseline";
#endif
}

#define TWO_PI 6.283185307179586476925286766559
#define N_FIXED_PAR 27
#define N_HSLOTS 4
#define ERRLEN 320
#define STATE_MAGIC 0x52535354u /* "RSST" */
#define WINDOW_SPACINGS 80.0   /* half-width of a window about an unresolved critical (table spacings) */
/* Speed tables: cells of 2^X_LMAX fine spacings (export's speed_step); per cell the coarsest
 * spacing 2^L (L < X_LMAX) whose Hermite interpolation, checked against the exact entry at
 * the midpoints of spacing 2^(L+1), stays within a tolerance (X_TOLS) of the largest entry
 * of each block. */
#define X_LMAX 5
/* Sweep series (sweep_series): a table entry's block tau1, tau1_W, tau1_WW, tau2, tau2_W
 * (r each) and the next term's bound b3 (1); a step takes the series when
 * |a|^3 b3 <= SERIES_TOL at both ends (the neglected term relative to the modal steady
 * state; measured, the outputs then agree with the solved steps to 3e-7 of their peaks). */
#define SERIES_LEN(r) (5 * (size_t)(r) + 1)
#define SERIES_TOL 1e-6
/* Propagator grid (E_at): exponentials are taken at every F-th grid speed (F <= P_FILL_MAX,
 * chosen per step size by fill_factor) and the grid points between them are the cubic
 * through the four nearest of those. */
#define P_FILL_MAX 8

/* ------------------------------------------------------------------ model */
struct rs_model {
    int nd, nn, np, nb, r, nu;
    double cutoff_hz, dW, dWe, Wmax, sdr;
    double *M, *Ksh, *Csh, *G, *Ka;         /* nd x nd, row-major */
    int *bnode, *pnode;
    double *bK, *bC;                        /* nb x 2 x 2 */
    double *phi, *omega;                    /* nd x r, r */
    double *shp[8];                         /* 6 x nd each, order of SHAPE_NAMES */
    double *phitm;                          /* r x nd: Phi^T M */
    double *mphi;                           /* nd x r: M Phi (Phi^T M by columns) */
    int kl;                                 /* half bandwidth of the matrices */
    int nw;                                 /* unresolved critical speeds (rad/s, > 0) */
    double *wins;
    int npole;                              /* complex critical speeds (table_poles) */
    double *poles;                          /* npole x (re, im), rad/s */
    char hash[17];
    void *blob;                             /* the arrays live here */
};

static const char *SHAPE_NAMES[8] = {"ecc_x_f0", "ecc_x_f90", "ecc_y_f0", "ecc_y_f90",
                                     "bow_x_b0", "bow_x_b90", "bow_y_b0", "bow_y_b90"};

static void put_err(char *err, size_t errlen, const char *fmt, ...) {
    if (err && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
}

typedef struct {
    const char *name;
    size_t name_len;
    char kind;
    int ndim;
    uint64_t dims[3];
    const unsigned char *data;
} arr_t;

static uint32_t rd32(const unsigned char *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t rd64(const unsigned char *p) { return (uint64_t)rd32(p) | ((uint64_t)rd32(p + 4) << 32); }

static const arr_t *find_arr(const arr_t *a, int n, const char *name) {
    size_t len = strlen(name);
    for (int i = 0; i < n; ++i)
        if (a[i].name_len == len && memcmp(a[i].name, name, len) == 0) return &a[i];
    return NULL;
}

/* Copy array `name` as doubles of the expected shape into a new buffer. */
static double *get_f(const arr_t *a, int n, const char *name, int ndim, const uint64_t *dims,
                     char *err, size_t errlen) {
    const arr_t *x = find_arr(a, n, name);
    if (!x) { put_err(err, errlen, "model file: array '%s' missing", name); return NULL; }
    if (x->kind != 'f' || x->ndim != ndim) {
        put_err(err, errlen, "model file: array '%s': expected float64 of %d dimensions", name, ndim);
        return NULL;
    }
    size_t count = 1;
    for (int d = 0; d < ndim; ++d) {
        if (x->dims[d] != dims[d]) {
            put_err(err, errlen, "model file: array '%s': dimension %d is %llu, expected %llu",
                    name, d, (unsigned long long)x->dims[d], (unsigned long long)dims[d]);
            return NULL;
        }
        count *= (size_t)dims[d];
    }
    double *out = rs_alloc((count ? count : 1) * sizeof(double));
    if (!out) { put_err(err, errlen, "out of memory"); return NULL; }
    memcpy(out, x->data, count * sizeof(double)); /* little-endian host assumed (x86-64) */
    return out;
}

static int *get_i(const arr_t *a, int n, const char *name, uint64_t len, char *err, size_t errlen) {
    const arr_t *x = find_arr(a, n, name);
    if (!x) { put_err(err, errlen, "model file: array '%s' missing", name); return NULL; }
    if (x->kind != 'i' || x->ndim != 1 || x->dims[0] != len) {
        put_err(err, errlen, "model file: array '%s': expected int64 of length %llu", name,
                (unsigned long long)len);
        return NULL;
    }
    int *out = rs_alloc((len ? len : 1) * sizeof(int));
    if (!out) { put_err(err, errlen, "out of memory"); return NULL; }
    for (uint64_t i = 0; i < len; ++i) out[i] = (int)(int64_t)rd64(x->data + 8 * i);
    return out;
}

void rs_model_free(rs_model *m) {
    if (!m) return;
    rs_dealloc(m->M); rs_dealloc(m->Ksh); rs_dealloc(m->Csh); rs_dealloc(m->G); rs_dealloc(m->Ka);
    rs_dealloc(m->bnode); rs_dealloc(m->pnode); rs_dealloc(m->bK); rs_dealloc(m->bC);
    rs_dealloc(m->phi); rs_dealloc(m->omega); rs_dealloc(m->phitm); rs_dealloc(m->mphi); rs_dealloc(m->wins); rs_dealloc(m->poles);
    for (int i = 0; i < 8; ++i) rs_dealloc(m->shp[i]);
    rs_dealloc(m);
}

rs_model *rs_model_from_memory(const void *data, size_t size, char *err, size_t errlen) {
    const unsigned char *p = data, *end = p + size;
    if (size < 12 || memcmp(p, "RSMODEL1", 8) != 0) {
        put_err(err, errlen, "model file: expected the magic 'RSMODEL1' (a file written by "
                "rotorfe.export), got another file");
        return NULL;
    }
    uint32_t n = rd32(p + 8);
    if (n > 4096) { put_err(err, errlen, "model file: %u arrays, expected at most 4096", n); return NULL; }
    arr_t *arrs = rs_zalloc(n ? n : 1, sizeof(arr_t));
    if (!arrs) { put_err(err, errlen, "out of memory"); return NULL; }
    const unsigned char *q = p + 12;
    for (uint32_t i = 0; i < n; ++i) {
        if (end - q < 4) goto trunc;
        uint32_t ln = rd32(q);
        q += 4;
        if ((uint64_t)(end - q) < (uint64_t)ln + 4) goto trunc;
        arrs[i].name = (const char *)q;
        arrs[i].name_len = ln;
        q += ln;
        arrs[i].kind = (char)q[0];
        arrs[i].ndim = q[1];
        q += 4;
        if (arrs[i].ndim > 3 || (arrs[i].kind != 'f' && arrs[i].kind != 'i')) {
            rs_dealloc(arrs);
            put_err(err, errlen, "model file: array %u: bad kind or dimension count", i);
            return NULL;
        }
        uint64_t count = 1;
        if ((uint64_t)(end - q) < 8u * (uint64_t)arrs[i].ndim) goto trunc;
        for (int d = 0; d < arrs[i].ndim; ++d) {
            arrs[i].dims[d] = rd64(q);
            q += 8;
            count *= arrs[i].dims[d];
        }
        if (count > (uint64_t)(end - q) / 8) goto trunc;
        arrs[i].data = q;
        q += 8 * count;
    }
    rs_model *m = rs_zalloc(1, sizeof(rs_model));
    if (!m) { rs_dealloc(arrs); put_err(err, errlen, "out of memory"); return NULL; }
    int *cnt = get_i(arrs, (int)n, "counts", 6, err, errlen);
    if (!cnt) goto fail;
    m->nd = cnt[0]; m->nn = cnt[1]; m->np = cnt[2]; m->nb = cnt[3]; m->r = cnt[4]; m->nu = cnt[5];
    rs_dealloc(cnt);
    if (m->nd != 4 * m->nn || m->nd <= 0 || m->r <= 0 || m->r > m->nd || m->np < 0 ||
        m->nb < 0 || m->nu < 0 || m->nu > 64) {
        put_err(err, errlen, "model file: counts (ndof %d, nodes %d, probes %d, bearings %d, "
                "modes %d, unbalances %d) are inconsistent", m->nd, m->nn, m->np, m->nb, m->r, m->nu);
        goto fail;
    }
    {
        uint64_t d5[1] = {5}, dnn[2] = {(uint64_t)m->nd, (uint64_t)m->nd};
        uint64_t db[3] = {(uint64_t)m->nb, 2, 2}, dphi[2] = {(uint64_t)m->nd, (uint64_t)m->r};
        uint64_t dr[1] = {(uint64_t)m->r}, ds[2] = {RS_N_POLY, (uint64_t)m->nd};
        double *opt = get_f(arrs, (int)n, "options", 1, d5, err, errlen);
        if (!opt) goto fail;
        m->cutoff_hz = opt[0]; m->dW = opt[1]; m->dWe = opt[2]; m->Wmax = opt[3]; m->sdr = opt[4];
        rs_dealloc(opt);
        if (!(m->dW > 0 && m->dWe > 0 && m->Wmax > 0 && isfinite(m->Wmax))) {
            put_err(err, errlen, "model file: options: speed steps and max_speed must be > 0");
            goto fail;
        }
        if (!(m->M = get_f(arrs, (int)n, "M", 2, dnn, err, errlen))) goto fail;
        if (!(m->Ksh = get_f(arrs, (int)n, "K_shaft", 2, dnn, err, errlen))) goto fail;
        if (!(m->Csh = get_f(arrs, (int)n, "C_shaft", 2, dnn, err, errlen))) goto fail;
        if (!(m->G = get_f(arrs, (int)n, "G", 2, dnn, err, errlen))) goto fail;
        if (!(m->Ka = get_f(arrs, (int)n, "Ka", 2, dnn, err, errlen))) goto fail;
        if (!(m->bK = get_f(arrs, (int)n, "bearing_K", 3, db, err, errlen))) goto fail;
        if (!(m->bC = get_f(arrs, (int)n, "bearing_C", 3, db, err, errlen))) goto fail;
        if (!(m->phi = get_f(arrs, (int)n, "phi", 2, dphi, err, errlen))) goto fail;
        if (!(m->omega = get_f(arrs, (int)n, "omega", 1, dr, err, errlen))) goto fail;
        for (int i = 0; i < 8; ++i)
            if (!(m->shp[i] = get_f(arrs, (int)n, SHAPE_NAMES[i], 2, ds, err, errlen))) goto fail;
        if (!(m->bnode = get_i(arrs, (int)n, "bearing_node", (uint64_t)m->nb, err, errlen))) goto fail;
        const arr_t *wa = find_arr(arrs, (int)n, "window_speed");
        m->nw = wa && wa->kind == 'f' && wa->ndim == 1 ? (int)wa->dims[0] : 0;
        if (m->nw) {
            uint64_t dw1[1] = {(uint64_t)m->nw};
            if (!(m->wins = get_f(arrs, (int)n, "window_speed", 1, dw1, err, errlen))) goto fail;
        }
        if (!(m->pnode = get_i(arrs, (int)n, "probe_node", (uint64_t)m->np, err, errlen))) goto fail;
        /* optional (files written before it have none: the plain Hermite everywhere) */
        const arr_t *pa = find_arr(arrs, (int)n, "table_poles");
        m->npole = pa && pa->kind == 'f' && pa->ndim == 2 && pa->dims[1] == 2 ? (int)pa->dims[0] : 0;
        if (m->npole) {
            uint64_t dp[2] = {(uint64_t)m->npole, 2};
            if (!(m->poles = get_f(arrs, (int)n, "table_poles", 2, dp, err, errlen))) goto fail;
            for (int k = 0; k < m->npole; ++k)
                if (!(isfinite(m->poles[2 * k]) && isfinite(m->poles[2 * k + 1]) &&
                      m->poles[2 * k + 1] != 0.0)) {
                    put_err(err, errlen, "model file: table_poles[%d] = %g%+gi: expected finite, "
                            "off the real axis", k, m->poles[2 * k], m->poles[2 * k + 1]);
                    goto fail;
                }
        }
    }
    for (int k = 0; k < m->nb; ++k)
        if (m->bnode[k] < 1 || m->bnode[k] > m->nn) {
            put_err(err, errlen, "model file: bearing_node[%d] = %d outside 1..%d", k, m->bnode[k], m->nn);
            goto fail;
        }
    for (int k = 0; k < m->np; ++k)
        if (m->pnode[k] < 1 || m->pnode[k] > m->nn) {
            put_err(err, errlen, "model file: probe_node[%d] = %d outside 1..%d", k, m->pnode[k], m->nn);
            goto fail;
        }
    {
        int nd = m->nd, r = m->r, kl = 1;
        const double *mats[5] = {m->M, m->Ksh, m->Csh, m->G, m->Ka};
        for (int t = 0; t < 5; ++t)
            for (int i = 0; i < nd; ++i)
                for (int j = 0; j < nd; ++j)
                    if (mats[t][i * nd + j] != 0.0 && abs(i - j) > kl) kl = abs(i - j);
        m->kl = kl;
        m->phitm = rs_zalloc((size_t)r * nd, sizeof(double));
        if (!m->phitm) { put_err(err, errlen, "out of memory"); goto fail; }
        for (int k = 0; k < r; ++k)
            for (int j = 0; j < nd; ++j) {
                double s = 0;
                for (int i = (j - kl > 0 ? j - kl : 0); i <= j + kl && i < nd; ++i)
                    s += m->phi[i * r + k] * m->M[i * nd + j];
                m->phitm[k * nd + j] = s;
            }
        m->mphi = rs_alloc((size_t)r * nd * sizeof(double));
        if (!m->mphi) { put_err(err, errlen, "out of memory"); goto fail; }
        for (int k = 0; k < r; ++k)
            for (int j = 0; j < nd; ++j) m->mphi[j * r + k] = m->phitm[k * nd + j];
    }
    {   /* FNV-1a 64 of the file bytes */
        uint64_t h = 1469598103934665603ull;
        for (size_t i = 0; i < size; ++i) { h ^= p[i]; h *= 1099511628211ull; }
        snprintf(m->hash, sizeof m->hash, "%016llx", (unsigned long long)h);
    }
    rs_dealloc(arrs);
    return m;
trunc:
    rs_dealloc(arrs);
    put_err(err, errlen, "model file: truncated (%zu bytes)", size);
    return NULL;
fail:
    rs_dealloc(arrs);
    rs_model_free(m);
    return NULL;
}

rs_model *rs_model_load(const char *path, char *err, size_t errlen) {
    FILE *f = fopen(path, "rb");
    if (!f) { put_err(err, errlen, "model file '%s': cannot open", path); return NULL; }
    fseek(f, 0, SEEK_END);
    long sz = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (sz <= 0) { fclose(f); put_err(err, errlen, "model file '%s': empty", path); return NULL; }
    void *buf = rs_alloc((size_t)sz);
    if (!buf) { fclose(f); put_err(err, errlen, "out of memory"); return NULL; }
    size_t got = fread(buf, 1, (size_t)sz, f);
    fclose(f);
    rs_model *m = NULL;
    if (got != (size_t)sz) put_err(err, errlen, "model file '%s': read error", path);
    else {
        char e2[ERRLEN] = "";
        m = rs_model_from_memory(buf, (size_t)sz, e2, sizeof e2);
        if (!m) put_err(err, errlen, "%s: %s", path, e2);
    }
    rs_dealloc(buf);
    return m;
}

rs_layout_t rs_layout(const rs_model *m) {
    rs_layout_t l;
    l.n_probes = m->np;
    l.n_bearings = m->nb;
    l.n_unbalance = m->nu;
    l.n_nodes = m->nn;
    l.n_in = 1 + 6 * m->nb;
    l.n_out = 2 * m->np + 6 * m->nb + 3;
    l.n_par = N_FIXED_PAR + 3 * m->nu + m->nb;
    return l;
}

const char *rs_model_hash(const rs_model *m) { return m->hash; }

/* ------------------------------------------------------------------ instance */
typedef struct {
    double h;
    double **E;     /* per propagator grid point: (2r)^2, NULL until built */
    int fill;       /* exponentials at every fill-th grid point, the cubic between (E_at) */
} hslot_t;

/* Interpolation weights of one grid interval at a speed (hermite_at, x_check). */
typedef struct {
    double w[4];     /* cubic Hermite: f(W) = w0 f_A + w1 f'_A + w2 f_B + w3 f'_B */
    int np;          /* table poles near the interval (0: the plain Hermite) */
    cplx ra, rb;     /* pi(W_A) / pi(W), pi(W_B) / pi(W) */
    cplx sa, sb;     /* pi' / pi at W_A and W_B: sum of 1 / (W_A - p), of 1 / (W_B - p) */
} hw_t;

/* The poles near one grid interval and their products and sums there (pole_weights). */
#define MAX_NEAR_POLES 16
typedef struct {
    double WA, WB;
    int np;
    cplx p[MAX_NEAR_POLES];
    cplx pa, pb, sa, sb;   /* prod (W_A - p), prod (W_B - p), sum 1 / (W_A - p), sum 1 / (W_B - p) */
} pole_iv_t;

/* State vector layout (doubles), see st_* offsets in the instance. */
struct rs_instance {
    const rs_model *m;
    rs_layout_t lay;
    double *par;
    double *par_setup;            /* parameters of the last set-up (tables valid for them) */
    char err[ERRLEN];
    int initialized;
    /* derived at rs_init */
    int nod, nrow, r2;            /* output dofs, table rows (r + nod), 2r */
    int nodp, rp;                 /* nod and r rounded up to whole vectors of 4 (the
                                     leading dimensions of PhT and CrT, GrT, wCt) */
    int *od;                      /* output dof indices: probes u,v then journals u,v */
    double *PhT;                  /* r x nodp: Phi's rows at the output dofs, transposed
                                     (rows nod .. nodp zero) */
    double *Kb, *Cb;              /* active bearing coefficients nb x 4 (0 when detached) */
    cplx *Fu, *Bw;                /* nd: unbalance phasor per W^2, bow phasor */
    double *Kt, *Ct;              /* total K and C (nd x nd) */
    double *Kr, *Cr, *Gr;         /* reduced r x r */
    double *Srow;                 /* nrow x 2nb: rows of S = K^-1 B (modal rows, then od) */
    double *PCS, *PGS;            /* r x 2nb: Phi^T C S, Phi^T G S */
    double *Krinv;                /* r x r */
    double *wk;                   /* r balancing scales */
    int J, Je;                    /* grid half sizes (Je: a multiple of P_FILL_MAX with room
                                     for the fill's outer points) */
    cplx **X;                     /* per grid point: see x_entry_size */
    signed char *Xlev;            /* per cell of 2^X_LMAX grid points: spacing level, -1 unknown */
    cplx *wRc;                    /* 4 r^2 + 22 r complex work: reduced_resolvent and build_X
                                     (4 r^2 + 12 r), Q1_WW (r), sweep_entry (9 r) */
    cplx *sP;                     /* sweep series at two speeds: 2 x 2r (sweep_series) */
    double sW[2], sA[2];          /* their speed and speed derivative */
    cplx *wsq;                    /* 3 r: interpolated blocks (sweep_series) */
    cplx *mlq;                    /* 2 r: Q1, Q2 at speed mlW (modal_load) */
    cplx *wchk;                   /* x_check's interpolant: max(r^2, nrow, 2 nod) */
    double mlW;
    double hcW[3];                /* hermite_at's last three speeds (a step's start, middle
                                     and end), their entries and weights */
    const cplx *hcA[3], *hcB[3];
    hw_t hc[3];
    int hcn;
    pole_iv_t piv_c;              /* pole_weights' last interval */
    int npl;                      /* table poles in use (the model's when no bearing is
                                     detached, else none) */
    cplx *pl;
    double eth[2];                /* e^{i th} at the last two angles asked (expi) */
    cplx ethv[2];
    int ethn;
    int snext, series;            /* slot to fill next; series allowed (rs_set_sweep_series) */
    int pfill;                    /* propagator fill allowed (rs_set_propagator_fill) */
    long nexp;                    /* propagator exponentials taken (rs_propagator_exps) */
    double gnorm;                 /* ||Gr||_2 (fill_factor) */
    long nseries;                 /* steps taken with the series since rs_init */
    cplx *cX;                     /* X0, X0_W rows interpolated at speed cW */
    double cW;
    cplx *wbp, *Bwp;              /* build_X's band products (16 nd); the bow's (4 nd, setup) */
    int bow;                      /* Bw not all zero */
    double *sdv, sdW[2], sdA[2], sdT[2];   /* steady's rows d, v (2 nrow each) at two
                                     (W, a, th): a step's start and end */
    int sdn;                      /* the slot steady fills next */
    double *Ecur, eW, eh;         /* propagator interpolated at speed eW for step eh
                                     (transposed, as E_at) */
    double *wsd, *wsf;            /* advance() scratch */
    int nrowp;                    /* nrow rounded up to whole vectors (4 doubles) */
    double *wstep, *wsub, *wbase; /* rs_step's, advance_sub's and advance_base's scratch */
    cplx *KLU;                    /* band LU of K (static solves) and its pivots */
    cplx *KLc, *wLc, *rLc, *wLUc; /* packed multipliers (band_lu) of KLU, wD (build_X), the
                                     reduced LU of reduced_resolvent and wLU (the window) */
    int *Kpiv;
    double *wCt;                  /* (Cr + W Gr)^T at the step's mid speed */
    double *CrT, *GrT;            /* Cr, Gr transposed (r x rp, rows r .. rp zero) */
    double *wRs;                  /* the step's reduced resolvent, split (2 r^2) */
    cplx *wLU;                    /* window steps: LU of the reduced dynamic stiffness (r^2) */
    int *wpiv;
    cplx *wq;                     /* window split: Rf Fu, Rf Ksh B rows (nrow each), Phi^T Fu,
                                     Phi^T Ksh B (r each); Rf = K^-1 - Phi Kr^-1 Phi^T */
    cplx *wsc;
    double *wsv;                  /* solved steps' split vectors: 16 x rp, pads zero */
    double *wpt;                  /* phit_mv's and rf_rows' work: 2 nd + 2 r + 2 nodp */
    double *KiT;                  /* nd x nodp: the rows of K^-1 at the output dofs, by
                                     columns (rf_rows; columns nod .. nodp zero) */
    hslot_t hs[N_HSLOTS];
    int hnext;
    /* work */
    cplx *wD, *wv, *wx, *wy;
    int *piv;
    double *wA, *wB, *wC, *wE, *wF, *wG;  /* (2r)^2 work */
    /* state */
    double *st;
    size_t nst;
    /* offsets into st */
    size_t o_cur, o_base, o_inb, o_slb, o_out;
};

/* Scalars of a time point (offsets within a block of the state). */
enum { P_T = 0, P_TH, P_REV, P_KP, P_W, P_A, P_HDR };
/* cur block: P_HDR + 2r ; base block same; then flags */
enum { F_PENDING = 0, F_RNG, F_SPARE, F_HDR };

static int fail(rs_instance *in, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(in->err, ERRLEN, fmt, ap);
    va_end(ap);
    return RS_ERROR;
}

/* Every step size's propagators (built again as the steps ask). */
static void free_propagators(rs_instance *in) {
    for (int s = 0; s < N_HSLOTS; ++s) {
        if (in->hs[s].E) {
            for (int j = 0; j <= 2 * in->Je; ++j) rs_dealloc(in->hs[s].E[j]);
            rs_dealloc(in->hs[s].E);
        }
        in->hs[s].E = NULL;
        in->hs[s].h = 0.0;
    }
    in->hnext = 0;
    in->eW = in->eh = NAN;
}

static void free_tables(rs_instance *in) {
    in->hcW[0] = in->hcW[1] = in->hcW[2] = NAN;
    in->piv_c.WA = in->piv_c.WB = NAN;
    if (in->X) {
        for (int j = 0; j <= 2 * in->J; ++j) rs_dealloc(in->X[j]);
        rs_dealloc(in->X);
        in->X = NULL;
    }
    rs_dealloc(in->Xlev);
    in->Xlev = NULL;
    free_propagators(in);
}

static void free_derived(rs_instance *in) {
    free_tables(in);
    rs_dealloc(in->od); rs_dealloc(in->Kb); rs_dealloc(in->Cb); rs_dealloc(in->Fu); rs_dealloc(in->Bw); rs_dealloc(in->Kt);
    rs_dealloc(in->PhT); in->PhT = NULL;
    rs_dealloc(in->Ct); rs_dealloc(in->Kr); rs_dealloc(in->Cr); rs_dealloc(in->Gr); rs_dealloc(in->Srow); rs_dealloc(in->PCS);
    rs_dealloc(in->PGS); rs_dealloc(in->Krinv); rs_dealloc(in->wk);
    rs_dealloc(in->wD); rs_dealloc(in->wv); rs_dealloc(in->wRc); in->wRc = NULL;
    rs_dealloc(in->cX); in->cX = NULL; rs_dealloc(in->sdv); in->sdv = NULL; rs_dealloc(in->wbp); in->wbp = NULL; rs_dealloc(in->Bwp); in->Bwp = NULL; rs_dealloc(in->wsq); in->wsq = NULL; rs_dealloc(in->wsv); in->wsv = NULL; rs_dealloc(in->wpt); in->wpt = NULL; rs_dealloc(in->KiT); in->KiT = NULL; rs_dealloc(in->mlq); in->mlq = NULL; rs_dealloc(in->wchk); in->wchk = NULL; rs_dealloc(in->pl); in->pl = NULL;
    in->npl = 0; rs_dealloc(in->Ecur); in->Ecur = NULL; rs_dealloc(in->sP); in->sP = NULL;
    rs_dealloc(in->wsd); rs_dealloc(in->wsf); rs_dealloc(in->wsc); in->wsd = in->wsf = NULL; in->wsc = NULL;
    rs_dealloc(in->wstep); rs_dealloc(in->wsub); rs_dealloc(in->wbase); in->wstep = in->wsub = in->wbase = NULL;
    rs_dealloc(in->wq); in->wq = NULL;
    rs_dealloc(in->KLU); in->KLU = NULL; rs_dealloc(in->KLc); rs_dealloc(in->wLc); rs_dealloc(in->rLc); rs_dealloc(in->wLUc); in->KLc = in->wLc = in->rLc = in->wLUc = NULL; rs_dealloc(in->Kpiv); in->Kpiv = NULL;
    rs_dealloc(in->wCt); in->wCt = NULL; rs_dealloc(in->CrT); rs_dealloc(in->GrT); rs_dealloc(in->wRs);
    in->CrT = in->GrT = in->wRs = NULL;
    rs_dealloc(in->wLU); in->wLU = NULL; rs_dealloc(in->wpiv); in->wpiv = NULL; rs_dealloc(in->wx); rs_dealloc(in->wy); rs_dealloc(in->piv);
    rs_dealloc(in->wA); rs_dealloc(in->wB); rs_dealloc(in->wC); rs_dealloc(in->wE); rs_dealloc(in->wF); rs_dealloc(in->wG);
    in->od = NULL; in->Kb = in->Cb = NULL; in->Fu = in->Bw = NULL; in->Kt = in->Ct = NULL;
    in->Kr = in->Cr = in->Gr = in->Srow = in->PCS = in->PGS = in->Krinv = in->wk = NULL;
    in->wD = in->wv = in->wx = in->wy = NULL; in->piv = NULL;
    in->wA = in->wB = in->wC = in->wE = in->wF = in->wG = NULL;
}

rs_instance *rs_new(const rs_model *m, char *err, size_t errlen) {
    if (!m) { put_err(err, errlen, "rs_new: no model"); return NULL; }
    rs_instance *in = rs_zalloc(1, sizeof(rs_instance));
    if (!in) { put_err(err, errlen, "out of memory"); return NULL; }
    in->m = m;
    in->lay = rs_layout(m);
    in->par = rs_zalloc((size_t)in->lay.n_par, sizeof(double));
    in->par[26] = 1.0; /* start_steady */
    in->series = 1;
    in->pfill = 1;
    int r = m->r, nin = in->lay.n_in, nout = in->lay.n_out;
    in->o_cur = F_HDR;
    in->o_base = in->o_cur + P_HDR + 2 * r;
    in->o_inb = in->o_base + P_HDR + 2 * r;
    in->o_slb = in->o_inb + nin;
    in->o_out = in->o_slb + nin;
    in->nst = in->o_out + nout;
    in->st = rs_zalloc(in->nst, sizeof(double));
    if (!in->par || !in->st) { rs_dealloc(in->par); rs_dealloc(in->st); rs_dealloc(in); put_err(err, errlen, "out of memory"); return NULL; }
    return in;
}

void rs_free(rs_instance *in) {
    if (!in) return;
    free_derived(in);
    rs_dealloc(in->par);
    rs_dealloc(in->par_setup);
    rs_dealloc(in->st);
    rs_dealloc(in);
}

const char *rs_error(const rs_instance *in) { return in ? in->err : "no instance"; }

int rs_set_param(rs_instance *in, int index, double value) {
    if (index < 0 || index >= in->lay.n_par)
        return fail(in, "parameter index %d: expected 0..%d", index, in->lay.n_par - 1);
    if (!isfinite(value))
        return fail(in, "parameter %d: expected a finite value, got %g", index, value);
    in->par[index] = value;
    return RS_OK;
}

int rs_get_param(const rs_instance *in, int index, double *value) {
    if (index < 0 || index >= in->lay.n_par) {
        snprintf(((rs_instance *)in)->err, ERRLEN, "parameter index %d: expected 0..%d", index,
                 in->lay.n_par - 1);
        return RS_ERROR;
    }
    *value = in->par[index];
    return RS_OK;
}

/* ------------------------------------------------------------------ linear algebra */
/* GNU C vectors for the products below (col_mv and friends, matmul, band_prods): VW doubles, 4 with
 * AVX (the AVX2 copy), 2 with SSE2; elsewhere plain loops. */
#if defined(__GNUC__)
#if defined(__AVX__)
#define VW 4
#else
#define VW 2
#endif
typedef double vd __attribute__((vector_size(8 * VW)));
typedef long long vlong __attribute__((vector_size(8 * VW)));   /* shuffle masks */
/* the mask that swaps the two doubles of each complex number in a vector */
#if VW == 4
#define SWAP_PAIRS {1, 0, 3, 2}
#else
#define SWAP_PAIRS {1, 0}
#endif
/* the masks that take the even and the odd lanes of two vectors (real and imaginary parts of
 * VW interleaved complex numbers) */
#if VW == 4
#define EVEN_LANES {0, 2, 4, 6}
#define ODD_LANES {1, 3, 5, 7}
#else
#define EVEN_LANES {0, 2}
#define ODD_LANES {1, 3}
#endif
#define VLD(v, p) memcpy(&(v), (p), sizeof(vd))
#define VST(p, v) memcpy((p), &(v), sizeof(vd))
/* (Re e, -Im e, Re e, ...): x * re_lanes(e) holds Re(x e) as its even minus odd lanes */
static inline vd re_lanes(cplx e) {
#if VW == 4
    return (vd){creal(e), -cimag(e), creal(e), -cimag(e)};
#else
    return (vd){creal(e), -cimag(e)};
#endif
}
#define COL_VEC 1
#else
#define COL_VEC 0
#endif

static inline double norm2(cplx z) { return creal(z) * creal(z) + cimag(z) * cimag(z); }

/* Complex vector kernels (VW / 2 complex numbers per vector where GNU C vectors exist):
 * y += alpha x, with x alpha = x Re alpha + swap(x) (-Im alpha, Im alpha) ... */
static inline void caxpy(cplx *restrict y, cplx alpha, const cplx *restrict x, int n) {
    int i = 0;
#if COL_VEC
    const vlong swap = SWAP_PAIRS;
    vd ar, ai, xv, yv;
    for (int t = 0; t < VW; ++t) {
        ar[t] = creal(alpha);
        ai[t] = t % 2 ? cimag(alpha) : -cimag(alpha);
    }
    double *yd = (double *)y;
    const double *xd = (const double *)x;
    for (; 2 * i + VW <= 2 * n; i += VW / 2) {
        VLD(xv, xd + 2 * i);
        VLD(yv, yd + 2 * i);
        yv += xv * ar + __builtin_shuffle(xv, swap) * ai;
        VST(yd + 2 * i, yv);
    }
#endif
    for (; i < n; ++i) y[i] += alpha * x[i];
}

/* ... and sum u_j x_j: the products (Re u Re x, Im u Im x) and (Re u Im x, Im u Re x) summed
 * apart. */
static inline cplx cdot(const cplx *u, const cplx *x, int n) {
    int j = 0;
    cplx s = 0;
#if COL_VEC
    const vlong swap = SWAP_PAIRS;
    vd pr = {0}, pi = {0}, uv, xv;
    const double *ud = (const double *)u, *xd = (const double *)x;
    for (; 2 * j + VW <= 2 * n; j += VW / 2) {
        VLD(uv, ud + 2 * j);
        VLD(xv, xd + 2 * j);
        pr += uv * xv;
        pi += uv * __builtin_shuffle(xv, swap);
    }
    double sr = 0, si = 0;
    for (int t = 0; t < VW; t += 2) { sr += pr[t] - pr[t + 1]; si += pi[t] + pi[t + 1]; }
    s = sr + I * si;
#endif
    for (; j < n; ++j) s += u[j] * x[j];
    return s;
}

/* Band LU with partial pivoting of a dense-stored n x n complex matrix with half bandwidth
 * kl (LINPACK style: row interchanges applied step by step; U gets 2 kl super-diagonals).
 * lc (n kl): step k's multipliers again, packed at lc[k kl ..] (zero past the matrix), so
 * that band_solve's elimination reads them contiguously. */
static int band_lu(cplx *a, int n, int kl, int *piv, cplx *lc) {
    for (int k = 0; k < n; ++k) {
        int last = k + kl < n - 1 ? k + kl : n - 1;
        int cend = k + 2 * kl < n - 1 ? k + 2 * kl : n - 1;
        int p = k;
        double best = norm2(a[(size_t)k * n + k]);
        for (int i = k + 1; i <= last; ++i) {
            double v = norm2(a[(size_t)i * n + k]);
            if (v > best) { best = v; p = i; }
        }
        piv[k] = p;
        if (best == 0.0) return 1;
        if (p != k)
            for (int j = k; j <= cend; ++j) {
                cplx t = a[(size_t)k * n + j];
                a[(size_t)k * n + j] = a[(size_t)p * n + j];
                a[(size_t)p * n + j] = t;
            }
        cplx inv = 1.0 / a[(size_t)k * n + k];
        a[(size_t)k * n + k] = inv;   /* U's pivots are kept as reciprocals (band_solve) */
        for (int i = k + 1; i <= last; ++i) {
            cplx l = a[(size_t)i * n + k] * inv;
            a[(size_t)i * n + k] = l;
            if (l != 0.0)
                for (int j = k + 1; j <= cend; ++j) a[(size_t)i * n + j] -= l * a[(size_t)k * n + j];
        }
        for (int t = 0; t < kl; ++t)
            lc[(size_t)k * kl + t] = k + 1 + t <= last ? a[(size_t)(k + 1 + t) * n + k] : 0.0;
    }
    return 0;
}

/* b = A^-1 b from band_lu's factors (lc its packed multipliers). */
static void band_solve(const cplx *a, int n, int kl, const int *piv, const cplx *lc, cplx *b) {
    for (int k = 0; k < n; ++k) {
        int p = piv[k];
        if (p != k) { cplx t = b[k]; b[k] = b[p]; b[p] = t; }
        int last = k + kl < n - 1 ? k + kl : n - 1;
        caxpy(b + k + 1, -b[k], lc + (size_t)k * kl, last - k);
    }
    for (int k = n - 1; k >= 0; --k) {
        int cend = k + 2 * kl < n - 1 ? k + 2 * kl : n - 1;
        const cplx *u = a + (size_t)k * n;
        b[k] = (b[k] - cdot(u + k + 1, b + k + 1, cend - k)) * u[k];   /* reciprocal pivot */
    }
}

/* One step of iterative refinement with the residual in extended precision:
 * x += D^-1 (b - D x), D = Kt - W^2 M + i W (Ct + W G) (band kl, dense storage), lu and piv
 * its band LU.  The band solves lose about cond(D) eps of the speed table entries (1e-6
 * relative on a 444-DOF shaft, cond ~2e12); one step brings them to ~1e-10.  r: n work.
 * Extended means long double: 80-bit with gcc and mingw-w64 on x86-64.  Where it is no
 * wider than double (another compiler, or a host process that runs the x87 unit at double
 * precision) this is an ordinary refinement step: no worse than none, and such fine meshes
 * then get the finer table spacing they had before. */
static void refine(const double *Kt, const double *Mm, const double *Ct, const double *G,
                   int n, int kl, double W, const cplx *lu, const int *piv, const cplx *lc,
                   const cplx *b, cplx *x, cplx *r) {
    long double w = W, w2 = w * w;
    for (int i = 0; i < n; ++i) {
        int j0 = i - kl > 0 ? i - kl : 0, j1 = i + kl < n - 1 ? i + kl : n - 1;
        long double sr = creal(b[i]), si = cimag(b[i]);
        for (int j = j0; j <= j1; ++j) {
            size_t ij = (size_t)i * n + j;
            long double ar = (long double)Kt[ij] - w2 * Mm[ij];
            long double ai = w * ((long double)Ct[ij] + w * G[ij]);
            long double xr = creal(x[j]), xi = cimag(x[j]);
            sr -= ar * xr - ai * xi;
            si -= ar * xi + ai * xr;
        }
        r[i] = (double)sr + I * (double)si;
    }
    band_solve(lu, n, kl, piv, lc, r);
    for (int i = 0; i < n; ++i) x[i] += r[i];
}

/* p[q] = A[q] x for nq <= 4 banded real matrices (dense storage, half bandwidth kl) and a
 * complex x, in one pass over the band: each x loaded once for all the matrices (build_X
 * needs M, Ct, G and Ka times each of X0 and its three speed derivatives; setup a few). */
static void band_prods(const double *const *A, int nq, int n, int kl, const cplx *x,
                       cplx *const *p) {
    const double *xd = (const double *)x;
    for (int i = 0; i < n; ++i) {
        int j0 = i - kl > 0 ? i - kl : 0, j1 = i + kl < n - 1 ? i + kl : n - 1;
        size_t o = (size_t)i * n;
        cplx s[4] = {0, 0, 0, 0};
        int j = j0;
#if COL_VEC
        vd acc[4] = {{0}, {0}, {0}, {0}}, xv;
#if VW == 4
        for (; j + 1 <= j1; j += 2) {
            VLD(xv, xd + 2 * j);
            for (int q = 0; q < nq; ++q) {
                const double *a = A[q] + o;
                vd av = {a[j], a[j], a[j + 1], a[j + 1]};
                acc[q] += av * xv;
            }
        }
        for (int q = 0; q < nq; ++q) s[q] = (acc[q][0] + acc[q][2]) + I * (acc[q][1] + acc[q][3]);
#else
        for (; j <= j1; ++j) {
            VLD(xv, xd + 2 * j);
            for (int q = 0; q < nq; ++q) acc[q] += A[q][o + j] * xv;
        }
        for (int q = 0; q < nq; ++q) s[q] = acc[q][0] + I * acc[q][1];
#endif
#endif
        for (; j <= j1; ++j)
            for (int q = 0; q < nq; ++q) s[q] += A[q][o + j] * x[j];
        for (int q = 0; q < nq; ++q) p[q][i] = s[q];
    }
}

/* Dense real LU (partial pivoting, LINPACK style: interchanges step by step, the multipliers
 * stay where they were computed), in place; returns nonzero when singular. */
static int lu_real(double *a, int n, int *piv) {
    for (int k = 0; k < n; ++k) {
        int p = k;
        double best = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); p = i; }
        piv[k] = p;
        if (best == 0.0) return 1;
        if (p != k)
            for (int j = k; j < n; ++j) { double t = a[k * n + j]; a[k * n + j] = a[p * n + j]; a[p * n + j] = t; }
        for (int i = k + 1; i < n; ++i) {
            double l = a[i * n + k] / a[k * n + k];
            a[i * n + k] = l;
            for (int j = k + 1; j < n; ++j) a[i * n + j] -= l * a[k * n + j];
        }
    }
    return 0;
}

/* Solve (LU) X = B for nrhs columns of B (n x nrhs, row-major), in place. */
static void lu_real_solve(const double *a, int n, const int *piv, double *b, int nrhs) {
    for (int k = 0; k < n; ++k) {
        if (piv[k] != k)
            for (int c = 0; c < nrhs; ++c) { double t = b[k * nrhs + c]; b[k * nrhs + c] = b[piv[k] * nrhs + c]; b[piv[k] * nrhs + c] = t; }
        for (int i = k + 1; i < n; ++i)
            for (int c = 0; c < nrhs; ++c) b[i * nrhs + c] -= a[i * n + k] * b[k * nrhs + c];
    }
    for (int k = n - 1; k >= 0; --k) {   /* row k at once (vectorised over the columns) */
        double *restrict bk = b + (size_t)k * nrhs;
        for (int j = k + 1; j < n; ++j) {
            const double *restrict bj = b + (size_t)j * nrhs;
            double akj = a[k * n + j];
            for (int c = 0; c < nrhs; ++c) bk[c] -= akj * bj[c];
        }
        for (int c = 0; c < nrhs; ++c) bk[c] /= a[k * n + k];
    }
}

/* Products with matrices stored by columns (column k at A + k lda, rows 0 .. n-1), as the
 * step keeps its propagators, output rows and reduced resolvent.  With GNU C the rows go in
 * blocks of up to 8 vectors (col_mv; 4 for col_mv_pair, which keeps two sums per vector)
 * whose sums stay in registers over all the columns, so that a propagator's 28 rows (7 AVX
 * vectors) take one pass over the columns instead of four (a plain column loop loads and
 * stores the whole result once per column); the last rows as one vector overlapping the
 * rows before (which get the same sums again), row by row only when n is below a vector.
 * Each row's sum runs over the columns in order, in the same expression whatever the block;
 * in col_mv with B the A and B terms go to sums of their own, added last, so that each
 * dependent chain of FMAs is m long, not 2 m. */
#if COL_VEC
#define COL_MAX_NV 8
/* y[i .. i + NV VW) of wa A x + wb B x (B NULL: A x); NV a constant after inlining, so that
 * the sums are registers. */
static inline __attribute__((always_inline)) void
col_mv_nv(const double *restrict A, const double *restrict B, double wa, double wb, int lda,
          int m, const double *restrict x, double *restrict y, int i, const int NV) {
    vd s[COL_MAX_NV], t[COL_MAX_NV];
    for (int v = 0; v < NV; ++v) s[v] = t[v] = (vd){0};
    if (B) {
        for (int k = 0; k < m; ++k) {
            const double *a = A + (size_t)k * lda + i, *b = B + (size_t)k * lda + i;
            double xk = x[k];
            for (int v = 0; v < NV; ++v) {
                vd av, bv;
                VLD(av, a + v * VW);
                VLD(bv, b + v * VW);
                s[v] += av * xk;
                t[v] += bv * xk;
            }
        }
        for (int v = 0; v < NV; ++v) s[v] = wa * s[v] + wb * t[v];
    } else
        for (int k = 0; k < m; ++k) {
            const double *a = A + (size_t)k * lda + i;
            double xk = x[k];
            for (int v = 0; v < NV; ++v) {
                vd av;
                VLD(av, a + v * VW);
                s[v] += av * xk;
            }
        }
    for (int v = 0; v < NV; ++v) VST(y + i + v * VW, s[v]);
}

/* y[i .. i + NV VW) of A x and w[...] of A z (one matrix, two vectors). */
static inline __attribute__((always_inline)) void
col_mv_pair_nv(const double *restrict A, int lda, int m, const double *restrict x,
               const double *restrict z, double *restrict y, double *restrict w, int i,
               const int NV) {
    vd sy[COL_MAX_NV / 2], sw[COL_MAX_NV / 2];
    for (int v = 0; v < NV; ++v) sy[v] = sw[v] = (vd){0};
    for (int k = 0; k < m; ++k) {
        const double *a = A + (size_t)k * lda + i;
        double xk = x[k], zk = z[k];
        for (int v = 0; v < NV; ++v) {
            vd av;
            VLD(av, a + v * VW);
            sy[v] += av * xk;
            sw[v] += av * zk;
        }
    }
    for (int v = 0; v < NV; ++v) {
        VST(y + i + v * VW, sy[v]);
        VST(w + i + v * VW, sw[v]);
    }
}
#endif

/* y = wa A x + wb B x over m columns (B NULL: y = A x). */
static void col_mv(const double *restrict A, const double *restrict B, double wa, double wb,
                   int lda, int n, int m, const double *restrict x, double *restrict y) {
    int i = 0;
#if COL_VEC
    while (n - i >= VW) {
        int nv = (n - i) / VW;
        switch (nv > COL_MAX_NV ? COL_MAX_NV : nv) {
        case 1: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 1); break;
        case 2: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 2); break;
        case 3: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 3); break;
        case 4: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 4); break;
        case 5: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 5); break;
        case 6: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 6); break;
        case 7: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 7); break;
        default: col_mv_nv(A, B, wa, wb, lda, m, x, y, i, 8); break;
        }
        i += (nv > COL_MAX_NV ? COL_MAX_NV : nv) * VW;
    }
    if (i < n && n >= VW) {   /* the last rows: overlap (same sums again) */
        col_mv_nv(A, B, wa, wb, lda, m, x, y, n - VW, 1);
        i = n;
    }
#endif
    for (; i < n; ++i) {
        double s = 0.0, t = 0.0;
        for (int k = 0; k < m; ++k) {
            s += A[(size_t)k * lda + i] * x[k];
            if (B) t += B[(size_t)k * lda + i] * x[k];
        }
        y[i] = B ? wa * s + wb * t : s;
    }
}

/* y = A x and w = A z over m columns (one matrix, two vectors). */
static void col_mv_pair(const double *restrict A, int lda, int n, int m, const double *restrict x,
                        const double *restrict z, double *restrict y, double *restrict w) {
    int i = 0;
#if COL_VEC
    while (n - i >= VW) {
        int nv = (n - i) / VW, t = nv > COL_MAX_NV / 2 ? COL_MAX_NV / 2 : nv;
        switch (t) {
        case 1: col_mv_pair_nv(A, lda, m, x, z, y, w, i, 1); break;
        case 2: col_mv_pair_nv(A, lda, m, x, z, y, w, i, 2); break;
        case 3: col_mv_pair_nv(A, lda, m, x, z, y, w, i, 3); break;
        default: col_mv_pair_nv(A, lda, m, x, z, y, w, i, 4); break;
        }
        i += t * VW;
    }
    if (i < n && n >= VW) {
        col_mv_pair_nv(A, lda, m, x, z, y, w, n - VW, 1);
        i = n;
    }
#endif
    for (; i < n; ++i) {
        double sy = 0.0, sw = 0.0;
        for (int k = 0; k < m; ++k) {
            sy += A[(size_t)k * lda + i] * x[k];
            sw += A[(size_t)k * lda + i] * z[k];
        }
        y[i] = sy;
        w[i] = sw;
    }
}

/* (yr + i yi) = (Ar + i Ai)(xr + i xi), Ar and Ai n x n by columns (the split layout). */
static void col_cmv(const double *restrict Ar, const double *restrict Ai, int n,
                    const double *restrict xr, const double *restrict xi, double *restrict yr,
                    double *restrict yi) {
    int i = 0;
#if COL_VEC
    /* two vectors of rows per pass (the last pass overlapping the rows before) */
    for (; n >= 2 * VW && i < n; i += 2 * VW) {
        if (i + 2 * VW > n) i = n - 2 * VW;
        /* the Ar and Ai terms in sums of their own (chains of n FMAs, not 2 n), added last */
        vd sr0 = {0}, si0 = {0}, sr1 = {0}, si1 = {0}, ar0, ai0, ar1, ai1;
        vd tr0 = {0}, ti0 = {0}, tr1 = {0}, ti1 = {0};
        for (int k = 0; k < n; ++k) {
            const double *pr = Ar + (size_t)k * n + i, *pi = Ai + (size_t)k * n + i;
            VLD(ar0, pr); VLD(ar1, pr + VW);
            VLD(ai0, pi); VLD(ai1, pi + VW);
            double xrk = xr[k], xik = xi[k];
            sr0 += ar0 * xrk; tr0 += ai0 * xik;
            si0 += ar0 * xik; ti0 += ai0 * xrk;
            sr1 += ar1 * xrk; tr1 += ai1 * xik;
            si1 += ar1 * xik; ti1 += ai1 * xrk;
        }
        sr0 -= tr0; si0 += ti0; sr1 -= tr1; si1 += ti1;
        VST(yr + i, sr0); VST(yr + i + VW, sr1);
        VST(yi + i, si0); VST(yi + i + VW, si1);
    }
    for (; n >= VW && i < n; i += VW) {
        if (i + VW > n) i = n - VW;
        vd sr = {0}, si = {0}, tr = {0}, ti = {0}, ar, ai;
        for (int k = 0; k < n; ++k) {
            VLD(ar, Ar + (size_t)k * n + i);
            VLD(ai, Ai + (size_t)k * n + i);
            sr += ar * xr[k]; tr += ai * xi[k];
            si += ar * xi[k]; ti += ai * xr[k];
        }
        sr -= tr;
        si += ti;
        VST(yr + i, sr);
        VST(yi + i, si);
    }
#endif
    for (; i < n; ++i) {
        double sr = 0.0, si = 0.0;
        for (int k = 0; k < n; ++k) {
            double ar = Ar[(size_t)k * n + i], ai = Ai[(size_t)k * n + i];
            sr += ar * xr[k] - ai * xi[k];
            si += ar * xi[k] + ai * xr[k];
        }
        yr[i] = sr;
        yi[i] = si;
    }
}

/* c = a b (n x n, row-major).  Tiles of 4 rows x 2 vectors of c (4 x 8 entries with AVX,
 * 4 x 4 with SSE2) held in registers over the whole sum (the products of expm dominate a
 * propagator's cost), then 4 x 1 vector, then 4 x 1 entries; each entry's sum runs over k
 * in order, as in the plain triple loop (the same to the bit in the baseline code; the AVX2
 * copy contracts the sums into FMAs). */
static void matmul(const double *a, const double *b, double *c, int n) {
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        const double *a0 = a + (size_t)i * n, *a1 = a0 + n, *a2 = a1 + n, *a3 = a2 + n;
        double *c0 = c + (size_t)i * n, *c1 = c0 + n, *c2 = c1 + n, *c3 = c2 + n;
        int j = 0;
#if COL_VEC
        for (; j + 2 * VW <= n; j += 2 * VW) {
            vd t00 = {0}, t01 = {0}, t10 = {0}, t11 = {0}, t20 = {0}, t21 = {0}, t30 = {0},
               t31 = {0}, b0, b1;
            for (int k = 0; k < n; ++k) {
                const double *bk = b + (size_t)k * n + j;
                VLD(b0, bk);
                VLD(b1, bk + VW);
                t00 += a0[k] * b0; t01 += a0[k] * b1;
                t10 += a1[k] * b0; t11 += a1[k] * b1;
                t20 += a2[k] * b0; t21 += a2[k] * b1;
                t30 += a3[k] * b0; t31 += a3[k] * b1;
            }
            VST(c0 + j, t00); VST(c0 + j + VW, t01);
            VST(c1 + j, t10); VST(c1 + j + VW, t11);
            VST(c2 + j, t20); VST(c2 + j + VW, t21);
            VST(c3 + j, t30); VST(c3 + j + VW, t31);
        }
        for (; j + VW <= n; j += VW) {
            vd t0 = {0}, t1 = {0}, t2 = {0}, t3 = {0}, b0;
            for (int k = 0; k < n; ++k) {
                VLD(b0, b + (size_t)k * n + j);
                t0 += a0[k] * b0; t1 += a1[k] * b0; t2 += a2[k] * b0; t3 += a3[k] * b0;
            }
            VST(c0 + j, t0); VST(c1 + j, t1); VST(c2 + j, t2); VST(c3 + j, t3);
        }
#endif
        for (; j < n; ++j)
            for (int p = 0; p < 4; ++p) {
                double t = 0.0;
                for (int k = 0; k < n; ++k) t += a[(size_t)(i + p) * n + k] * b[(size_t)k * n + j];
                c[(size_t)(i + p) * n + j] = t;
            }
    }
    for (; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double t = 0.0;
            for (int k = 0; k < n; ++k) t += a[(size_t)i * n + k] * b[(size_t)k * n + j];
            c[(size_t)i * n + j] = t;
        }
}

/* Matrix exponential by Pade(13) scaling and squaring (Higham 2005).  a (n x n) is
 * overwritten; result in out.  Work: w1..w4 of n x n, piv n. */
static int expm(double *a, int n, double *out, double *w1, double *w2, double *w3, double *w4,
                int *piv) {
    static const double b[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
        1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
        33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
    const double theta13 = 5.371920351148152;
    size_t nn = (size_t)n * n;
    double norm = 0.0;
    for (int j = 0; j < n; ++j) {
        double s = 0;
        for (int i = 0; i < n; ++i) s += fabs(a[(size_t)i * n + j]);
        if (s > norm) norm = s;
    }
    int s = 0;
    if (norm > theta13) s = (int)ceil(log2(norm / theta13));
    if (s > 0) { double f = ldexp(1.0, -s); for (size_t i = 0; i < nn; ++i) a[i] *= f; }
    double *a2 = w1, *a4 = w2, *a6 = w3, *t = w4;
    matmul(a, a, a2, n);
    matmul(a2, a2, a4, n);
    matmul(a4, a2, a6, n);
    /* u = a (a6 (b13 a6 + b11 a4 + b9 a2) + b7 a6 + b5 a4 + b3 a2 + b1 I) */
    double *u = rs_alloc(nn * sizeof(double)), *v = rs_alloc(nn * sizeof(double));
    if (!u || !v) { rs_dealloc(u); rs_dealloc(v); return 1; }
    for (size_t i = 0; i < nn; ++i) t[i] = b[13] * a6[i] + b[11] * a4[i] + b[9] * a2[i];
    matmul(a6, t, out, n);
    for (size_t i = 0; i < nn; ++i) out[i] += b[7] * a6[i] + b[5] * a4[i] + b[3] * a2[i];
    for (int i = 0; i < n; ++i) out[(size_t)i * n + i] += b[1];
    matmul(a, out, u, n);
    for (size_t i = 0; i < nn; ++i) t[i] = b[12] * a6[i] + b[10] * a4[i] + b[8] * a2[i];
    matmul(a6, t, v, n);
    for (size_t i = 0; i < nn; ++i) v[i] += b[6] * a6[i] + b[4] * a4[i] + b[2] * a2[i];
    for (int i = 0; i < n; ++i) v[(size_t)i * n + i] += b[0];
    /* (v - u) r = (v + u) */
    for (size_t i = 0; i < nn; ++i) { double vi = v[i], ui = u[i]; t[i] = vi - ui; out[i] = vi + ui; }
    int bad = lu_real(t, n, piv);
    if (!bad) {
        lu_real_solve(t, n, piv, out, n);
        for (int k = 0; k < s; ++k) { matmul(out, out, t, n); memcpy(out, t, nn * sizeof(double)); }
    }
    rs_dealloc(u); rs_dealloc(v);
    return bad;
}

/* ------------------------------------------------------------------ tables */
/* Table entry at grid speed W (complex): rows [Phi^T M x (r); x at the output dofs (nod)] of
 * X0, X0_W, X0_WW, X0_WWW (4 x nrow), then the modal load of the moving steady state
 * Q1 = Phi^T (i Fu + i M X0 + (2 i W M + C + W G) X0_W + Ka X0) and Q1_W (2 x r), then the
 * reduced resolvent R = (Kr - W^2 + i W (Cr + W Gr))^-1 and its speed derivative (2 x r x r,
 * each stored split: to_split), then the high-mode rows of the sweep load at the output dofs
 * (2 x nod: the a and a^2 terms) and their speed derivatives (2 x nod). */
static int reduced_resolvent(rs_instance *in, double w, double Wg, cplx *R);
static void to_split(const cplx *A, int r, double *out);

/* g = A^T x for A nd x r real row-major (Phi, M Phi), x nd complex, g r complex: A's rows
 * are A^T's columns, applied to the real and imaginary parts of x at once (col_mv_pair).
 * Work wpt: x split (2 nd), then A^T x split (2 r); rf_rows reads the split x after it and
 * uses the 2 nodp doubles after those. */
static void phit_mv(rs_instance *in, const double *A, const cplx *x, cplx *g) {
    const rs_model *m = in->m;
    int nd = m->nd, r = m->r;
    double *xr = in->wpt, *xi = xr + nd, *gr = xi + nd, *gi = gr + r;
    for (int j = 0; j < nd; ++j) { xr[j] = creal(x[j]); xi[j] = cimag(x[j]); }
    col_mv_pair(A, r, r, nd, xr, xi, gr, gi);
    for (int k = 0; k < r; ++k) g[k] = gr[k] + I * gi[k];
}

/* out[o] = (Rf x) at the output dofs, Rf = K^-1 - Phi Kr^-1 Phi^T (the static high-mode part).
 * g, y: r complex work. */
static void rf_rows(rs_instance *in, const cplx *x, cplx *out, cplx *g, cplx *y) {
    const rs_model *m = in->m;
    int nd = m->nd, r = m->r, nodp = in->nodp;
    phit_mv(in, m->phi, x, g);   /* leaves x split in wpt */
    for (int k = 0; k < r; ++k) {
        cplx s = 0;
        for (int l = 0; l < r; ++l) s += in->Krinv[k * r + l] * g[l];
        y[k] = s;
    }
    /* K^-1 x at the output dofs: the rows of K^-1 there (KiT, by columns) */
    double *xr = in->wpt, *xi = xr + nd, *kr = xi + nd + 2 * r, *ki = kr + nodp;
    col_mv_pair(in->KiT, nodp, nodp, nd, xr, xi, kr, ki);
    for (int o = 0; o < in->nod; ++o) {
        int j = in->od[o];
        cplx s = kr[o] + I * ki[o];
        for (int k = 0; k < r; ++k) s -= m->phi[(size_t)j * r + k] * y[k];
        out[o] = s;
    }
}

/* The high-mode rows of a table entry: Rf g and Rf mx2 at the output dofs (2 nod); mx2 is
 * M x (band_prods). */
static void hi_rows(rs_instance *in, const cplx *g, const cplx *mx2, cplx *out) {
    const rs_model *m = in->m;
    cplx *gw = in->wy, *yw = in->wy + m->r;
    rf_rows(in, g, out, gw, yw);
    rf_rows(in, mx2, out + in->nod, gw, yw);
}

/* Offset of the high-mode rows in a table entry (hi_rows: 2 nod, then their derivatives). */
static size_t hi_off(const rs_instance *in) {
    size_t r = (size_t)in->m->r;
    return 4 * (size_t)in->nrow + 2 * r + 2 * r * r;
}

/* Offset of the sweep-series block in a table entry (sweep_series). */
static size_t series_off(const rs_instance *in) { return hi_off(in) + 4 * (size_t)in->nod; }

static size_t x_entry_size(const rs_instance *in) {
    return series_off(in) + SERIES_LEN(in->m->r);
}

/* x = D(W)^-1 x with D's band LU in wD (build_X), refined once (refine); work: wx, wv + 5 nd.
 * Used for X0, X0_W and X0_WW, whose noise the midpoint checks of X0 and X0_W (tolerances
 * 1e-6 and 1e-5, X0_WW being X0_W's derivative) fail on fine meshes unrefined (every cell
 * then at the finest spacing: 1677 instead of about 535 entries over a run-up of a 444-DOF
 * shaft, tests/test_step_fine_mesh.py; with the table poles an unrefined X0_WW kept the
 * fine mesh's first cells at the finest spacing, 277 instead of 245 entries); the other
 * blocks' tolerances are far above their noise. */
static void solve_refined(rs_instance *in, double W, cplx *x) {
    const rs_model *m = in->m;
    int nd = m->nd;
    cplx *b = in->wx, *res = in->wv + 5 * (size_t)nd;
    memcpy(b, x, (size_t)nd * sizeof(cplx));
    band_solve(in->wD, nd, m->kl, in->piv, in->wLc, x);
    refine(in->Kt, m->M, in->Ct, m->G, nd, m->kl, W, in->wD, in->piv, in->wLc, b, x, res);
}

/* y = A x, A r x r complex row-major */
static void cmv(const cplx *A, int r, const cplx *x, cplx *y) {
    for (int a = 0; a < r; ++a) y[a] = cdot(A + (size_t)a * r, x, r);
}

/* y = (alpha + beta Cr + gamma Gr) x (Cr, Gr real r x r) */
static void rmv(const rs_instance *in, cplx alpha, cplx beta, cplx gamma, const cplx *x, cplx *y) {
    int r = in->m->r;
    for (int a = 0; a < r; ++a) {
        cplx s = alpha * x[a];
        for (int b = 0; b < r; ++b)
            s += (beta * in->Cr[a * r + b] + gamma * in->Gr[a * r + b]) * x[b];
        y[a] = s;
    }
}

/* The sweep series of a table entry at speed W.  With the speed's derivative a constant, the
 * modal load of the moving steady state, Re(e^{i th} c), c = -a Q1 - a^2 Q2 (Q2 = Phi^T M
 * X0_WW), has the particular solution eta = Re(e^{i th} p(W)) of the reduced equations
 * eta'' + Ct eta' + Kr eta = load (Ct = Cr + W Gr, D = Kr - W^2 + i W Ct = R^-1) as the
 * series in a
 *     D p + a (i p + (2 i W + Ct) p_W) + a^2 p_WW = c   (th' = W, W' = a),
 *     p = -a tau1 - a^2 tau2 + O(a^3),
 *     tau1 = R Q1,   tau2 = R (Q2 - i tau1 - (2 i W + Ct) tau1_W),
 * in state form P = -a T1 - a^2 T2, T1 = [tau1; i W tau1], T2 = [tau2; i W tau2 + tau1_W],
 * which leaves the load -a^3 Re(e^{i th} T2_W) unbalanced.  Its particular solution
 * -a^3 T3, T3 = (i W - A)^-1 (-T2_W) = [x3; i W x3 + tau2_W],
 * x3 = -R (i tau2 + (2 i W + Ct) tau2_W + tau1_WW), is the size of what the series leaves
 * out; b3 = max(|x3| / |X0m|, |i W x3 + tau2_W| / (|W| |X0m|)) in max norms, X0m the
 * modal steady state Phi^T M X0 (infinite at W = 0 or where X0m = 0 and x3 is not).
 * Derivatives: R_W = -R Dr_W R, R_WW Q1 = -R_W Dr_W tau1 - R (Dr_WW tau1 + Dr_W R_W Q1),
 * Dr_W = -2 W + i (Cr + 2 W Gr), Dr_WW = -2 + 2 i Gr.
 * out: tau1, tau1_W, tau1_WW, tau2, tau2_W (r each), b3 (real part). */
static void sweep_entry(rs_instance *in, double W, const cplx *R, const cplx *RW, const cplx *q1,
                        const cplx *q1w, const cplx *q1ww, const cplx *q2, const cplx *q2w,
                        const cplx *x0m, cplx *out) {
    int r = in->m->r;
    cplx *w = in->wRc + 4 * (size_t)r * r + 13 * (size_t)r;   /* 9 r: after q1ww */
    cplx *rq = w, *v1 = w + r, *v2 = w + 2 * r, *a1 = w + 3 * r, *s0 = w + 4 * r,
         *sw = w + 5 * r, *t = w + 6 * r, *u = w + 7 * r, *x3 = w + 8 * r;
    cplx *t1 = out, *t1w = out + r, *t1ww = out + 2 * r, *t2 = out + 3 * r, *t2w = out + 4 * r;
    cplx iW = I * W;
    cmv(R, r, q1, t1);                                   /* tau1 = R Q1 */
    cmv(RW, r, q1, rq);                                  /* R_W Q1 */
    cmv(R, r, q1w, t);
    for (int k = 0; k < r; ++k) t1w[k] = rq[k] + t[k];   /* tau1_W = R_W Q1 + R Q1_W */
    rmv(in, -2 * W, I, 2 * I * W, t1, v1);               /* Dr_W tau1 */
    cmv(RW, r, v1, a1);                                  /* R_W Dr_W tau1 */
    rmv(in, -2.0, 0.0, 2 * I, t1, v2);                   /* Dr_WW tau1 */
    rmv(in, -2 * W, I, 2 * I * W, rq, t);                /* Dr_W R_W Q1 */
    for (int k = 0; k < r; ++k) v2[k] += t[k];
    cmv(R, r, v2, t);
    for (int k = 0; k < r; ++k) u[k] = -a1[k] - t[k];    /* R_WW Q1 */
    cmv(RW, r, q1w, t);
    for (int k = 0; k < r; ++k) u[k] += 2.0 * t[k];
    cmv(R, r, q1ww, t);
    for (int k = 0; k < r; ++k) t1ww[k] = u[k] + t[k];   /* tau1_WW */
    /* s0 = Q2 - i tau1 - (2 i W + Ct) tau1_W ; tau2 = R s0 */
    rmv(in, 2.0 * iW, 1.0, W, t1w, t);
    for (int k = 0; k < r; ++k) s0[k] = q2[k] - I * t1[k] - t[k];
    cmv(R, r, s0, t2);
    /* sw = d s0 / dW = Q2_W - i tau1_W - (2 i + Gr) tau1_W - (2 i W + Ct) tau1_WW */
    rmv(in, 2.0 * I, 0.0, 1.0, t1w, t);
    for (int k = 0; k < r; ++k) sw[k] = q2w[k] - I * t1w[k] - t[k];
    rmv(in, 2.0 * iW, 1.0, W, t1ww, t);
    for (int k = 0; k < r; ++k) sw[k] -= t[k];
    cmv(RW, r, s0, t);
    cmv(R, r, sw, t2w);
    for (int k = 0; k < r; ++k) t2w[k] += t[k];          /* tau2_W = R_W s0 + R sw */
    /* next term: x3 = -R (i tau2 + (2 i W + Ct) tau2_W + tau1_WW) */
    rmv(in, 2.0 * iW, 1.0, W, t2w, t);
    for (int k = 0; k < r; ++k) u[k] = I * t2[k] + t[k] + t1ww[k];
    cmv(R, r, u, x3);
    double xm = 0, dm = 0, vm = 0;
    for (int k = 0; k < r; ++k) {
        double c = cabs(x0m[k]), d = cabs(x3[k]), v = cabs(iW * x3[k] + t2w[k]);
        if (c > xm) xm = c;
        if (d > dm) dm = d;
        if (v > vm) vm = v;
    }
    double b3;
    if (dm == 0.0 && vm == 0.0) b3 = 0.0;
    else if (xm == 0.0 || W == 0.0) b3 = INFINITY;
    else {
        b3 = dm / xm;
        if (vm / (fabs(W) * xm) > b3) b3 = vm / (fabs(W) * xm);
    }
    out[5 * (size_t)r] = b3;
}

/* The n-th speed derivative of the sweep load (build_X), n = 0, 1, 2:
 * Q1^(n) = Phi^T ((2 n + 1) i M X^(n) + n G X^(n) + (2 i W M + C + W G) X^(n+1) + Ka X^(n))
 * (+ Phi^T i Fu for n = 0), X^(n) the n-th derivative of X0, from the products pn = (M, Ct,
 * G, Ka) X^(n) and pn1 = (M, Ct, G) X^(n+1) (band_prods).  g: nd work, holds the full-model
 * vector afterwards (hi_rows takes it); q: r. */
static void sweep_load(rs_instance *in, double W, int n, cplx *const *pn, cplx *const *pn1,
                       cplx *g, cplx *q) {
    const rs_model *m = in->m;
    int nd = m->nd;
    cplx cm = (2.0 * n + 1.0) * I, cm1 = 2 * I * W;
    for (int i = 0; i < nd; ++i)
        g[i] = (n == 0 ? I * in->Fu[i] : 0.0) + cm * pn[0][i] + (double)n * pn[2][i] +
               cm1 * pn1[0][i] + pn1[1][i] + W * pn1[2][i] + pn[3][i];
    phit_mv(in, m->phi, g, q);
}

static int build_X(rs_instance *in, double W, cplx *rows) {
    const rs_model *m = in->m;
    int nd = m->nd, kl = m->kl, r = m->r, nrow = in->nrow;
    cplx *D = in->wD;
    /* D = K - W^2 M + i W (C + W G), band only (plus fill-in columns zeroed) */
    for (int i = 0; i < nd; ++i) {
        int j0 = i - kl > 0 ? i - kl : 0, j1 = i + 2 * kl < nd - 1 ? i + 2 * kl : nd - 1;
        for (int j = j0; j <= j1; ++j) {
            size_t ij = (size_t)i * nd + j;
            if (j - i > kl) { D[ij] = 0; continue; }
            D[ij] = in->Kt[ij] - W * W * m->M[ij] + I * W * (in->Ct[ij] + W * m->G[ij]);
        }
    }
    if (band_lu(D, nd, kl, in->piv, in->wLc))
        return fail(in, "speed %.6g rad/s: the dynamic stiffness is singular (an unsupported "
                    "rotor: every bearing detached?)", W);
    cplx *x0 = in->wv, *x0w = in->wv + nd, *x0ww = in->wv + 2 * nd, *g = in->wv + 3 * nd;
    cplx *x0www = in->wv + 4 * nd;
    /* P[v][q]: matrix q (M, Ct, G, Ka) times X0's v-th speed derivative */
    cplx *P[4][4];
    for (int v = 0; v < 4; ++v)
        for (int q = 0; q < 4; ++q) P[v][q] = in->wbp + (size_t)(4 * v + q) * nd;
    const double *mats[4] = {m->M, in->Ct, m->G, m->Ka};
    /* X0 = Bw + D^-1 (W^2 Fu - (D - K_shaft) Bw) (the bow taken out analytically; the bow's
     * products, (K_shaft - Kt, M, Ct, G) Bw, from setup) */
    for (int i = 0; i < nd; ++i) x0[i] = W * W * in->Fu[i];
    if (in->bow) {
        const cplx *bk = in->Bwp, *bm = bk + nd, *bc = bm + nd, *bg = bc + nd;
        for (int i = 0; i < nd; ++i)
            x0[i] += bk[i] + W * W * bm[i] - I * W * bc[i] - I * W * W * bg[i];
    }
    solve_refined(in, W, x0);
    for (int i = 0; i < nd; ++i) x0[i] += in->Bw[i];
    band_prods(mats, 4, nd, kl, x0, P[0]);
    /* D X0W = 2 W Fu - D_W X0, D_W = -2 W M + i (C + 2 W G) */
    for (int i = 0; i < nd; ++i)
        x0w[i] = 2 * W * in->Fu[i] + 2 * W * P[0][0][i] - I * P[0][1][i] - 2 * I * W * P[0][2][i];
    solve_refined(in, W, x0w);
    band_prods(mats, 4, nd, kl, x0w, P[1]);
    /* D X0WW = 2 Fu - 2 D_W X0W - D_WW X0, D_WW = -2 M + 2 i G */
    for (int i = 0; i < nd; ++i)
        x0ww[i] = 2 * in->Fu[i] + 4 * W * P[1][0][i] - 2 * I * P[1][1][i] -
                  4 * I * W * P[1][2][i] + 2.0 * P[0][0][i] - 2 * I * P[0][2][i];
    solve_refined(in, W, x0ww);   /* refined too: the X0_W block's derivative (below) */
    band_prods(mats, 4, nd, kl, x0ww, P[2]);
    /* D X0WWW = -3 D_W X0WW - 3 D_WW X0W */
    for (int i = 0; i < nd; ++i)
        x0www[i] = 6 * W * P[2][0][i] - 3 * I * P[2][1][i] - 6 * I * W * P[2][2][i] +
                   6.0 * P[1][0][i] - 6 * I * P[1][2][i];
    band_solve(D, nd, kl, in->piv, in->wLc, x0www);
    band_prods(mats, 3, nd, kl, x0www, P[3]);
    for (int q = 0; q < 4; ++q) {
        const cplx *x = q < 3 ? in->wv + (size_t)q * nd : x0www;
        cplx *row = rows + (size_t)q * nrow;
        phit_mv(in, m->mphi, x, row);   /* Phi^T M x */
        for (int o = 0; o < in->nod; ++o) row[r + o] = x[in->od[o]];
    }
    /* Q1: with a = W', the moving steady state Re(X0 e^{i th}) leaves the load
     * Re(e^{i th} (-a Q1 - a^2 Phi^T M X0WW)) on the modes (tangential unbalance force and
     * the kinematic terms a (i M X0 + (2 i W M + C + W G) X0_W + Ka X0) + a^2 M X0_WW). */
    cplx *q1 = rows + 4 * (size_t)nrow, *q1w = q1 + r;
    sweep_load(in, W, 0, P[0], P[1], g, q1);
    /* the static high-mode response to the sweep load at the output dofs:
     * Rf (i Fu + ...) and Rf M X0_WW (the modes above the cutoff follow it quasi-statically) */
    hi_rows(in, g, P[2][0], rows + hi_off(in));
    /* Q1_W = Phi^T (3 i M X0W + G X0W + (2 i W M + C + W G) X0WW + Ka X0W) */
    sweep_load(in, W, 1, P[1], P[2], g, q1w);
    /* their speed derivatives, Rf g_W (g_W the Q1_W vector above) and Rf M X0_WWW, for
     * their Hermite interpolation */
    hi_rows(in, g, P[3][0], rows + hi_off(in) + 2 * (size_t)in->nod);
    /* Q1_WW = Phi^T (5 i M X0WW + 2 G X0WW + (2 i W M + C + W G) X0WWW + Ka X0WW), for the
     * sweep series' tau1_WW */
    cplx *q1ww = in->wRc + 4 * (size_t)r * r + 12 * (size_t)r;
    sweep_load(in, W, 2, P[2], P[3], g, q1ww);
    /* reduced resolvent and its derivative R_W = -R Dr_W R, Dr_W = -2 W I + i (Cr + 2 W Gr) */
    cplx *R = in->wRc + 2 * (size_t)r * r, *RW = R + (size_t)r * r, *T = in->wRc + (size_t)r * r;
    if (reduced_resolvent(in, W, W, R) != RS_OK) return RS_ERROR;
    /* T = Dr_W R ; RW = -R T, row by row (axpy over the rows of R and T) */
    for (int a = 0; a < r; ++a) {
        cplx *ta = T + (size_t)a * r;
        for (int c = 0; c < r; ++c) ta[c] = 0;
        for (int b = 0; b < r; ++b)
            caxpy(ta, I * (in->Cr[a * r + b] + 2 * W * in->Gr[a * r + b]), R + (size_t)b * r, r);
        caxpy(ta, -2 * W, R + (size_t)a * r, r);
    }
    for (int a = 0; a < r; ++a) {
        cplx *wa = RW + (size_t)a * r;
        for (int c = 0; c < r; ++c) wa[c] = 0;
        for (int b = 0; b < r; ++b) caxpy(wa, -R[(size_t)a * r + b], T + (size_t)b * r, r);
    }
    sweep_entry(in, W, R, RW, q1, q1w, q1ww, rows + 2 * (size_t)nrow, rows + 3 * (size_t)nrow,
                rows, rows + series_off(in));
    double *dst = (double *)(q1w + r);
    to_split(R, r, dst);
    to_split(RW, r, dst + 2 * (size_t)r * r);
    return RS_OK;
}

static const cplx *X_at(rs_instance *in, int j) {
    if (!in->X[j]) {
        cplx *rows = rs_alloc(x_entry_size(in) * sizeof(cplx));
        if (!rows) { fail(in, "out of memory"); return NULL; }
        if (build_X(in, (j - in->J) * in->m->dW, rows) != RS_OK) { rs_dealloc(rows); return NULL; }
        in->X[j] = rows;
    }
    return in->X[j];
}

/* Table poles (the complex critical speeds p of table_poles): a block of the speed tables
 * with a pole of order k at p (X0 1, X0_W 2, ...) is, next to a lightly damped critical,
 * far from a cubic in W over a grid interval; pi^k f, pi(W) = prod (W - p) over the poles
 * near the interval, is smooth there.  So near them the tables interpolate pi^k f by its
 * cubic Hermite (value pi^k f and derivative pi^k (f' + k (pi'/pi) f) at each end, exact
 * from the entries' exact derivatives) and divide by pi(W)^k: still exact at the grid
 * points with exact derivatives, and the midpoint checks (x_check) see the same
 * interpolant, so the orders decide only how many entries a cell needs, never the accuracy.
 * Orders: X0 1, X0_W 2, X0_WW 3, Q1 2 (it holds X0_W), R 1, the high-mode rows 2 and 3,
 * tau1 = R Q1 3, tau1_W 4, tau2 4.  tau2's nominal order is 5 (R times tau1_W), but at 5
 * rad/s next to the default rotor's bending critical it then misses its check by 2.2x and
 * with 4 passes (0.70; measured, not derived: a factor more than the block's actual order
 * amplifies the interpolation error where pi is small, as 6 and 7 show).  Near: |W_mid -
 * Re p| <= min(POLE_NEAR |Im p|, |Re p|) + the interval.  Over rsbench's 35 s run-up from a
 * fresh instance: 271 entries with 5, 245 with 10, 229 with 20, 535 without poles; complex
 * weights cost more per step where they apply (callgrind over rsbench's 20 s run-up with
 * tables warm: +5.6 %, +6.8 %, +9.0 % against the plain tables), so 10. */
#define POLE_NEAR 10.0

static void pole_weights(rs_instance *in, double WA, double WB, double W, hw_t *h) {
    pole_iv_t *iv = &in->piv_c;
    if (WA != iv->WA || WB != iv->WB) {   /* the interval's part, kept */
        double Wc = 0.5 * (WA + WB), len = WB - WA;
        iv->WA = WA;
        iv->WB = WB;
        iv->np = 0;
        iv->pa = iv->pb = 1.0;
        iv->sa = iv->sb = 0.0;
        for (int k = 0; k < in->npl && iv->np < MAX_NEAR_POLES; ++k) {
            cplx p = in->pl[k];
            double reach = POLE_NEAR * fabs(cimag(p));
            if (reach > fabs(creal(p))) reach = fabs(creal(p));
            if (fabs(Wc - creal(p)) > reach + len) continue;
            iv->p[iv->np++] = p;
            iv->pa *= WA - p;
            iv->pb *= WB - p;
            iv->sa += 1.0 / (WA - p);
            iv->sb += 1.0 / (WB - p);
        }
    }
    h->np = iv->np;
    h->sa = iv->sa;
    h->sb = iv->sb;
    if (!iv->np) { h->ra = h->rb = 1.0; return; }
    cplx pd = 1.0;
    for (int k = 0; k < iv->np; ++k) pd *= W - iv->p[k];
    cplx inv = 1.0 / pd;
    h->ra = iv->pa * inv;
    h->rb = iv->pb * inv;
}

/* Weights on f_A, f'_A, f_B, f'_B of a block with poles of order k (see POLE_NEAR). */
static void block_weights(const hw_t *h, int k, cplx *c) {
    cplx ra = 1.0, rb = 1.0;
    for (int i = 0; i < k; ++i) { ra *= h->ra; rb *= h->rb; }
    c[0] = ra * (h->w[0] + k * h->sa * h->w[1]);
    c[1] = ra * h->w[1];
    c[2] = rb * (h->w[2] + k * h->sb * h->w[3]);
    c[3] = rb * h->w[3];
}

static void cubic_weights(double u, double dw, double *w) {
    double u2 = u * u, u3 = u2 * u;
    w[0] = 2 * u3 - 3 * u2 + 1;
    w[1] = (u3 - 2 * u2 + u) * dw;
    w[2] = 3 * u2 - 2 * u3;
    w[3] = (u3 - u2) * dw;
}

/* out[i] = w[0] fa[i] + w[1] dfa[i] + w[2] fb[i] + w[3] dfb[i] over n complex numbers, taken
 * as 2 n doubles (vectorised): a Hermite interpolant (hermite_at) of table blocks whose
 * derivative block lies at an offset d from the value block in both entries. */
static void hermite_rows(const cplx *A, const cplx *B, size_t d, const double *w, int n,
                         cplx *out) {
    const double *restrict fa = (const double *)A, *restrict dfa = (const double *)(A + d),
                 *restrict fb = (const double *)B, *restrict dfb = (const double *)(B + d);
    double *restrict o = (double *)out;
    double w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
    int i = 0;
#if COL_VEC
    /* explicit vectors: the blocks are short (2 n = 28 doubles for the default rotor), where
     * the auto-vectoriser's peeling and epilogues cost more than the loop */
    vd v0, v1, v2, v3, a, b, c, e;
    for (int l = 0; l < VW; ++l) { v0[l] = w0; v1[l] = w1; v2[l] = w2; v3[l] = w3; }
    for (; i + VW <= 2 * n; i += VW) {
        VLD(a, fa + i);
        VLD(b, dfa + i);
        VLD(c, fb + i);
        VLD(e, dfb + i);
        a = v0 * a + v1 * b + v2 * c + v3 * e;
        VST(o + i, a);
    }
#endif
    for (; i < 2 * n; ++i) o[i] = w0 * fa[i] + w1 * dfa[i] + w2 * fb[i] + w3 * dfb[i];
}

/* hermite_rows for a block with poles of order k at the table poles (block_weights). */
static void interp_rows(const cplx *A, const cplx *B, size_t d, const hw_t *h, int k, int n,
                        cplx *out) {
    if (!h->np) { hermite_rows(A, B, d, h->w, n, out); return; }
    cplx c[4];
    block_weights(h, k, c);
    const double *src[4] = {(const double *)A, (const double *)(A + d), (const double *)B,
                            (const double *)(B + d)};
    double *o = (double *)out;
    int i = 0;
#if COL_VEC
    /* VW / 2 complex numbers per vector: x c = x Re c + swap(x) (-Im c, Im c) */
    vd cre[4], cim[4];
    for (int q = 0; q < 4; ++q)
        for (int l = 0; l < VW; ++l) {
            cre[q][l] = creal(c[q]);
            cim[q][l] = l % 2 ? cimag(c[q]) : -cimag(c[q]);
        }
    const vlong swap = SWAP_PAIRS;
    for (; 2 * i + VW <= 2 * n; i += VW / 2) {
        vd acc = {0}, x;
        for (int q = 0; q < 4; ++q) {
            VLD(x, src[q] + 2 * i);
            acc += x * cre[q] + __builtin_shuffle(x, swap) * cim[q];
        }
        VST(o + 2 * i, acc);
    }
#endif
    for (; i < n; ++i) out[i] = c[0] * A[i] + c[1] * A[d + i] + c[2] * B[i] + c[3] * B[d + i];
}

/* The reduced resolvent's interpolant in its split layout (to_split): out (2 rr doubles, the
 * real parts, then the imaginary parts) from the split blocks a0 (value) and a1 (derivative)
 * at the interval's start and b0, b1 at its end; pole order 1 (block_weights).  resolvent
 * and x_check. */
static void split_rows(const double *a0, const double *a1, const double *b0, const double *b1,
                       size_t rr, const hw_t *hw, double *out) {
    if (!hw->np) {   /* elementwise over both planes (vectorised) */
        double h00 = hw->w[0], h10 = hw->w[1], h01 = hw->w[2], h11 = hw->w[3];
        for (size_t k = 0; k < 2 * rr; ++k)
            out[k] = h00 * a0[k] + h10 * a1[k] + h01 * b0[k] + h11 * b1[k];
        return;
    }
    cplx c[4];
    block_weights(hw, 1, c);
    double c0r = creal(c[0]), c0i = cimag(c[0]), c1r = creal(c[1]), c1i = cimag(c[1]),
           c2r = creal(c[2]), c2i = cimag(c[2]), c3r = creal(c[3]), c3i = cimag(c[3]);
    const double *restrict a0r = a0, *restrict a1r = a1, *restrict b0r = b0, *restrict b1r = b1,
                 *restrict a0i = a0 + rr, *restrict a1i = a1 + rr, *restrict b0i = b0 + rr,
                 *restrict b1i = b1 + rr;
    double *restrict ore = out, *restrict oim = out + rr;
    size_t k0 = 0;
#if COL_VEC
    for (; k0 + VW <= rr; k0 += VW) {
        vd x0r, x0i, x1r, x1i, y0r, y0i, y1r, y1i;
        VLD(x0r, a0r + k0); VLD(x0i, a0i + k0); VLD(x1r, a1r + k0); VLD(x1i, a1i + k0);
        VLD(y0r, b0r + k0); VLD(y0i, b0i + k0); VLD(y1r, b1r + k0); VLD(y1i, b1i + k0);
        vd sr = c0r * x0r - c0i * x0i + c1r * x1r - c1i * x1i + c2r * y0r - c2i * y0i +
                c3r * y1r - c3i * y1i;
        vd si = c0r * x0i + c0i * x0r + c1r * x1i + c1i * x1r + c2r * y0i + c2i * y0r +
                c3r * y1i + c3i * y1r;
        VST(ore + k0, sr);
        VST(oim + k0, si);
    }
#endif
    for (size_t k = k0; k < rr; ++k) {   /* planes: real parts, then imaginary parts */
        ore[k] = c0r * a0r[k] - c0i * a0i[k] + c1r * a1r[k] - c1i * a1i[k] +
                 c2r * b0r[k] - c2i * b0i[k] + c3r * b1r[k] - c3i * b1i[k];
        oim[k] = c0r * a0i[k] + c0i * a0r[k] + c1r * a1i[k] + c1i * a1r[k] +
                 c2r * b0i[k] + c2i * b0r[k] + c3r * b1i[k] + c3i * b1r[k];
    }
}

/* Tolerances of the midpoint check per block (the error at the spacing kept is about a
 * sixteenth): X0 rows; X0_W (the velocity's sweep term and X0's slope); Phi^T M X0_WW (the
 * a^2 load); Q1 (the sweep load); the reduced resolvent; the high-mode rows (a and a^2 terms
 * of the quasi-static sweep correction); the sweep series' tau1, tau1_W and tau2 (their
 * errors enter multiplied by a, a^2, a^2: 1e-4 of tau1 is below 1e-5 of the steady state
 * wherever the series is taken). */
static const double X_TOLS[9] = {1e-6, 1e-5, 1e-3, 1e-5, 1e-5, 1e-3, 1e-4, 1e-3, 1e-3};

/* Largest deviation of the interpolant between grid points ja and jb (midpoint jm) from the
 * exact entry at jm, relative to the block's largest entry there; blocks as x_entry_size:
 * X0, X0_W, X0_WW rows (Hermite with the next derivative), Q1 (with Q1_W), R (with R_W), the
 * high-mode rows (with their derivatives), the sweep series' tau1 (with tau1_W), tau1_W (with
 * tau1_WW) and tau2 (with tau2_W).  Magnitudes are taken over the stored complex
 * numbers; R is stored split (to_split), so there they are over pairs of adjacent real
 * numbers, a norm within sqrt(2) of the entrywise one. */
static int x_check(rs_instance *in, int ja, int jm, int jb, double dw, double *worst) {
    const cplx *A = X_at(in, ja), *B = A ? X_at(in, jb) : NULL, *C = B ? X_at(in, jm) : NULL;
    if (!C) return RS_ERROR;
    size_t nrow = (size_t)in->nrow, r = (size_t)in->m->r, nod = (size_t)in->nod;
    /* the interpolant at u = 1/2: (f_A + f_B) / 2 + dw (f'_A - f'_B) / 8, near table poles
     * with each block's pole order (hw_t) */
    hw_t hw;
    cubic_weights(0.5, dw, hw.w);
    double dW = in->m->dW;
    pole_weights(in, (ja - in->J) * dW, (jb - in->J) * dW, (jm - in->J) * dW, &hw);
    size_t so = series_off(in);
    size_t off[9] = {0, nrow, 2 * nrow, 4 * nrow, 4 * nrow + 2 * r, hi_off(in), so, so + r,
                     so + 3 * r};
    size_t len[9] = {nrow, nrow, nrow, r, r * r, 2 * nod, r, r, r};
    size_t der[9] = {nrow, nrow, nrow, r, r * r, 2 * nod, r, r, r};
    int order[9] = {1, 2, 3, 2, 1, 2, 3, 4, 4};   /* block 5: 2 for G1, 3 for G2 */
    cplx *f = in->wchk;   /* the interpolant, computed as the step computes it */
    double w = 0;
    for (int b = 0; b < 9; ++b) {
        double big = 0, dev = 0;   /* squared magnitudes */
        size_t o = off[b];
        if (b == 4) {
            const double *a0 = (const double *)(A + o), *b0 = (const double *)(B + o);
            split_rows(a0, a0 + 2 * r * r, b0, b0 + 2 * r * r, r * r, &hw, (double *)f);
        } else if (b == 5) {
            interp_rows(A + o, B + o, der[b], &hw, 2, (int)nod, f);
            interp_rows(A + o + nod, B + o + nod, der[b], &hw, 3, (int)nod, f + nod);
        } else
            interp_rows(A + o, B + o, der[b], &hw, order[b], (int)len[b], f);
        if (b == 4 && hw.np) {   /* split: compare entry by entry from the two planes */
            const double *fd = (const double *)f, *cm = (const double *)(C + o);
            size_t rr = r * r;
            for (size_t k = 0; k < rr; ++k) {
                cplx e0 = cm[k] + I * cm[rr + k];
                double e = norm2(fd[k] + I * fd[rr + k] - e0), cc = norm2(e0);
                if (e > dev) dev = e;
                if (cc > big) big = cc;
            }
        } else
            for (size_t k = 0; k < len[b]; ++k) {
                double e = norm2(f[k] - C[o + k]), cc = norm2(C[o + k]);
                if (e > dev) dev = e;
                if (cc > big) big = cc;
            }
        dev = sqrt(dev);
        big = sqrt(big);
        /* in units of the block's tolerance */
        if (big > 0 && dev / big / X_TOLS[b] > w) w = dev / big / X_TOLS[b];
    }
    *worst = w;
    return RS_OK;
}

/* Spacing level of cell c (grid points c 2^X_LMAX .. (c + 1) 2^X_LMAX), decided once. */
static int x_level(rs_instance *in, int c) {
    if (in->Xlev[c] >= 0) return in->Xlev[c];
    int j0 = c << X_LMAX, lev = 0;       /* level 0 (the export's spacing) unless a check passes */
    for (int L = X_LMAX; L >= 1; --L) {
        int s = 1 << L, ok = 1;
        for (int j = j0; j < j0 + (1 << X_LMAX) && ok; j += s) {
            double e;
            if (x_check(in, j, j + s / 2, j + s, s * in->m->dW, &e) != RS_OK) return -1;
            if (!(e <= 1.0)) ok = 0;
        }
        if (ok) { lev = L - 1; break; }
    }
    in->Xlev[c] = (signed char)lev;
    return lev;
}

/* Grid interval of speed W: entries A, B at its ends (grid speeds *WA, *WB), the fraction u
 * and the spacing dw. */
static int X_interval_dw(rs_instance *in, double W, const cplx **A, const cplx **B, double *u,
                         double *dw, double *WA) {
    const rs_model *m = in->m;
    double x = W / m->dW + in->J;
    int jf = (int)floor(x);
    if (jf < 0 || jf + 1 > 2 * in->J)
        return fail(in, "speed: expected |W| <= max_speed = %.6g rad/s (export option), got %.9g",
                    m->Wmax, W);
    int L = x_level(in, jf >> X_LMAX);   /* 2 J is a whole number of cells */
    if (L < 0) return RS_ERROR;
    int s = 1 << L, j = jf / s * s;
    *u = (x - j) / s;
    *dw = s * m->dW;
    *WA = (j - in->J) * m->dW;
    *A = X_at(in, j);
    *B = *A ? X_at(in, j + s) : NULL;
    return *B ? RS_OK : RS_ERROR;
}

/* Grid interval of W, its entries A, B and the interpolation weights (hw_t); the last three
 * speeds' are kept (a step asks for its start, middle and end speed more than once). */
static int hermite_at(rs_instance *in, double W, const cplx **A, const cplx **B, hw_t *h) {
    for (int c = 0; c < 3; ++c)
        if (W == in->hcW[c]) {
            *A = in->hcA[c];
            *B = in->hcB[c];
            *h = in->hc[c];
            return RS_OK;
        }
    double u = 0.0, dw = 0.0, WA = 0.0;
    if (X_interval_dw(in, W, A, B, &u, &dw, &WA) != RS_OK) return RS_ERROR;
    cubic_weights(u, dw, h->w);
    pole_weights(in, WA, WA + dw, W, h);
    int c = in->hcn;
    in->hcn = (c + 1) % 3;
    in->hcW[c] = W;
    in->hcA[c] = *A;
    in->hcB[c] = *B;
    in->hc[c] = *h;
    return RS_OK;
}

/* e^{i th}, remembered for the last two angles (a step asks for its start and end angle
 * more than once, and its end angle is the next step's start). */
static cplx expi(rs_instance *in, double th) {
    for (int s = 0; s < 2; ++s)
        if (in->eth[s] == th) return in->ethv[s];
    int s = in->ethn;
    in->eth[s] = th;
    in->ethv[s] = cos(th) + I * sin(th);
    in->ethn = 1 - s;
    return in->ethv[s];
}

/* d = Re(x e), v = Re(x f + y g) over n complex rows (steady's rows: x = X0, y = X0_W); with
 * GNU C, VW rows at a time: the products' real parts are the even minus the odd lanes of
 * x (Re e, -Im e, ...) sums. */
static void re_rows(const cplx *x, const cplx *y, cplx e, cplx f, cplx g, int n, double *d,
                    double *v) {
    int k = 0;
#if COL_VEC
    const vlong ev = EVEN_LANES, od = ODD_LANES;
    const vd ce = re_lanes(e), cf = re_lanes(f), cg = re_lanes(g);
    const double *xd = (const double *)x, *yd = (const double *)y;
    for (; k + VW <= n; k += VW) {   /* VW rows: two vectors of each array */
        vd x0, x1, y0, y1;
        VLD(x0, xd + 2 * k); VLD(x1, xd + 2 * k + VW);
        VLD(y0, yd + 2 * k); VLD(y1, yd + 2 * k + VW);
        vd p0 = x0 * ce, p1 = x1 * ce;
        vd q0 = x0 * cf + y0 * cg, q1 = x1 * cf + y1 * cg;
        vd dv = __builtin_shuffle(p0, p1, ev) + __builtin_shuffle(p0, p1, od);
        vd vv = __builtin_shuffle(q0, q1, ev) + __builtin_shuffle(q0, q1, od);
        VST(d + k, dv);
        VST(v + k, vv);
    }
#endif
    for (; k < n; ++k) {
        d[k] = creal(x[k] * e);
        v[k] = creal(x[k] * f + y[k] * g);
    }
}

/* y = Re(x e) (add 0) or y += Re(x e) (add 1) over n complex rows, VW rows at a time as
 * re_rows. */
static void re_mul(const cplx *x, cplx e, int n, int add, double *y) {
    int i = 0;
#if COL_VEC
    const vlong ev = EVEN_LANES, od = ODD_LANES;
    const vd ce = re_lanes(e);
    const double *xd = (const double *)x;
    for (; i + VW <= n; i += VW) {
        vd x0, x1, yv;
        VLD(x0, xd + 2 * i); VLD(x1, xd + 2 * i + VW);
        vd p0 = x0 * ce, p1 = x1 * ce;
        vd q = __builtin_shuffle(p0, p1, ev) + __builtin_shuffle(p0, p1, od);
        if (add) {
            VLD(yv, y + i);
            q += yv;
        }
        VST(y + i, q);
    }
#endif
    for (; i < n; ++i) y[i] = (add ? y[i] : 0.0) + creal(x[i] * e);
}

/* d += Re(x e + y f), v += Re(x g + y k) over n complex rows (steady's high-mode rows: x =
 * G1, y = G2), VW rows at a time as re_rows. */
static void re_rows_add(const cplx *x, const cplx *y, cplx e, cplx f, cplx g, cplx k, int n,
                        double *d, double *v) {
    int i = 0;
#if COL_VEC
    const vlong ev = EVEN_LANES, od = ODD_LANES;
    const vd ce = re_lanes(e), cf = re_lanes(f), cg = re_lanes(g), ck = re_lanes(k);
    const double *xd = (const double *)x, *yd = (const double *)y;
    for (; i + VW <= n; i += VW) {
        vd x0, x1, y0, y1, dv, vv;
        VLD(x0, xd + 2 * i); VLD(x1, xd + 2 * i + VW);
        VLD(y0, yd + 2 * i); VLD(y1, yd + 2 * i + VW);
        vd p0 = x0 * ce + y0 * cf, p1 = x1 * ce + y1 * cf;
        vd q0 = x0 * cg + y0 * ck, q1 = x1 * cg + y1 * ck;
        VLD(dv, d + i);
        VLD(vv, v + i);
        dv += __builtin_shuffle(p0, p1, ev) + __builtin_shuffle(p0, p1, od);
        vv += __builtin_shuffle(q0, q1, ev) + __builtin_shuffle(q0, q1, od);
        VST(d + i, dv);
        VST(v + i, vv);
    }
    for (; i + VW / 2 <= n; i += VW / 2) {   /* VW / 2 rows: one vector of each array */
        vd x0, y0;
        VLD(x0, xd + 2 * i);
        VLD(y0, yd + 2 * i);
        vd p0 = x0 * ce + y0 * cf, q0 = x0 * cg + y0 * ck;
        for (int l = 0; l < VW / 2; ++l) {
            d[i + l] += p0[2 * l] + p0[2 * l + 1];
            v[i + l] += q0[2 * l] + q0[2 * l + 1];
        }
    }
#endif
    for (; i < n; ++i) {
        d[i] += creal(x[i] * e + y[i] * f);
        v[i] += creal(x[i] * g + y[i] * k);
    }
}

/* Steady-state rows at (W, a, th): disp *dp = Re(X0 e^{i th}) (nrow),
 * vel *vp = Re((i W X0 + a X0_W) e^{i th}); cubic Hermite in W with exact derivatives.  The
 * rows are kept for the last two (W, a, th) asked (a step's end is the next one's start) and
 * stay valid until the second call after this one. */
static int steady_rows(rs_instance *in, double W, double a, double th, const double **dp,
                       const double **vp) {
    int nrow = in->nrow;
    int r = in->m->r, nod = in->nod;
    cplx *X0c = in->cX, *X0Wc = in->cX + nrow, *G1c = X0Wc + nrow, *G2c = G1c + nod;
    for (int s = 0; s < 2; ++s)
        if (W == in->sdW[s] && a == in->sdA[s] && th == in->sdT[s]) {
            *dp = in->sdv + 2 * (size_t)s * in->nrowp;
            *vp = *dp + in->nrowp;
            in->sdn = 1 - s;   /* keep this one while the other is filled */
            return RS_OK;
        }
    int s = in->sdn;
    double *d = in->sdv + 2 * (size_t)s * in->nrowp, *v = d + in->nrowp;
    in->sdW[s] = NAN;   /* being filled */
    if (W != in->cW) {   /* interpolate once per speed (the next step starts at this speed) */
        const cplx *A, *B;
        hw_t hw;
        if (hermite_at(in, W, &A, &B, &hw) != RS_OK) return RS_ERROR;
        /* X0 (derivative X0_W; pole order 1) and X0_W (derivative X0_WW; order 2) */
        interp_rows(A, B, (size_t)nrow, &hw, 1, nrow, X0c);
        interp_rows(A + nrow, B + nrow, (size_t)nrow, &hw, 2, nrow, X0Wc);
        /* the high-mode rows of the sweep load (a and a^2 terms, orders 2 and 3), their
         * derivatives 2 nod further */
        size_t o = hi_off(in);
        interp_rows(A + o, B + o, 2 * (size_t)nod, &hw, 2, nod, G1c);
        interp_rows(A + o + nod, B + o + nod, 2 * (size_t)nod, &hw, 3, nod, G2c);
        in->cW = W;
    }
    cplx e = expi(in, th), iwe = I * W * e, ae = a * e;
    re_rows(X0c, X0Wc, e, iwe, ae, nrow, d, v);
    if (a != 0.0)   /* static high-mode response to the sweep load -a G1 - a^2 G2, output rows */
        re_rows_add(G1c, G2c, -a * e, -a * a * e, -a * iwe, -a * a * iwe, nod, d + r, v + r);
    in->sdW[s] = W;
    in->sdA[s] = a;
    in->sdT[s] = th;
    in->sdn = 1 - s;
    *dp = d;
    *vp = v;
    return RS_OK;
}

/* Modal load envelope c(W) = -a Q1(W) - a^2 Phi^T M X0_WW(W) (r complex; cubic Hermite). */
static int modal_load(rs_instance *in, double W, double a, cplx *c) {
    int r = in->m->r, nrow = in->nrow;
    cplx *q1 = in->mlq, *q2 = q1 + r;
    if (W != in->mlW) {   /* Q1 and Q2 kept for the last speed (a step's end is the next's start) */
        const cplx *A, *B;
        hw_t hw;
        if (hermite_at(in, W, &A, &B, &hw) != RS_OK) return RS_ERROR;
        size_t oq = 4 * (size_t)nrow, o2 = 2 * (size_t)nrow;
        interp_rows(A + oq, B + oq, (size_t)r, &hw, 2, r, q1);      /* Q1 (Q1_W), order 2 */
        interp_rows(A + o2, B + o2, (size_t)nrow, &hw, 3, r, q2);   /* Phi^T M X0_WW, order 3 */
        in->mlW = W;
    }
    /* c = -a q1 - a^2 q2 on the doubles (real factors; vectorised) */
    const double *restrict u1 = (const double *)q1, *restrict u2 = (const double *)q2;
    double *restrict cd = (double *)c, a2 = a * a;
    for (int k = 0; k < 2 * r; ++k) cd[k] = -a * u1[k] - a2 * u2[k];
    return RS_OK;
}

/* The sweep series' particular solution P(W) = -a T1 - a^2 T2 (2r complex, state form;
 * sweep_entry) at speed W for the speed derivative a, cubic Hermite of tau1, tau1_W and tau2
 * with their derivatives, where its bound |a|^3 max(b3 at the interval's ends) is within
 * SERIES_TOL; else *P = NULL (not interpolated).  Cached for two (W, a) (a step's end is
 * the next one's start). */
static int sweep_series(rs_instance *in, double W, double a, const cplx **P) {
    for (int s = 0; s < 2; ++s)
        if (in->sW[s] == W && in->sA[s] == a) {
            *P = in->sP + (size_t)s * 2 * in->m->r;
            in->snext = 1 - s;   /* keep it while the other speed is filled */
            return RS_OK;
        }
    int r = in->m->r, sl = in->snext;
    const cplx *A, *B;
    hw_t hw;
    if (hermite_at(in, W, &A, &B, &hw) != RS_OK) return RS_ERROR;
    size_t o = series_off(in);
    const cplx *sa = A + o, *sb = B + o;
    double a2 = a * a, ba = creal(sa[5 * r]), bb = creal(sb[5 * r]);
    if (!(fabs(a) * a2 * (ba > bb ? ba : bb) <= SERIES_TOL)) {
        *P = NULL;
        return RS_OK;
    }
    cplx *p = in->sP + (size_t)sl * 2 * r;
    cplx *t1 = in->wsq, *t1w = t1 + r, *t2 = t1 + 2 * r;
    /* tau1 = R Q1 (pole order 3), tau1_W (4), tau2 (4, see POLE_NEAR); each derivative r
     * further */
    interp_rows(sa, sb, (size_t)r, &hw, 3, r, t1);
    interp_rows(sa + r, sb + r, (size_t)r, &hw, 4, r, t1w);
    interp_rows(sa + 3 * r, sb + 3 * r, (size_t)r, &hw, 4, r, t2);
    {   /* p = -a t1 - a^2 t2, p[r..] = i W p - a^2 t1_W, on the doubles (vectorised) */
        const double *restrict u1 = (const double *)t1, *restrict u2 = (const double *)t2,
                     *restrict uw = (const double *)t1w;
        double *restrict pd = (double *)p, *restrict qd = (double *)(p + r);
        for (int k = 0; k < 2 * r; ++k) pd[k] = -a * u1[k] - a2 * u2[k];
        for (int k = 0; k < 2 * r; k += 2) {
            qd[k] = -W * pd[k + 1] - a2 * uw[k];
            qd[k + 1] = W * pd[k] - a2 * uw[k + 1];
        }
    }
    in->sW[sl] = W;
    in->sA[sl] = a;
    in->snext = 1 - sl;
    *P = p;
    return RS_OK;
}

/* Reduced resolvent at W (cubic Hermite of R with R_W), into Rout (2 r^2 doubles, split as
 * the tables store it: to_split). */
static int resolvent(rs_instance *in, double W, double *Rout) {
    int r = in->m->r, nrow = in->nrow;
    const cplx *A, *B;
    hw_t hw;
    if (hermite_at(in, W, &A, &B, &hw) != RS_OK) return RS_ERROR;
    size_t o = 4 * (size_t)nrow + 2 * (size_t)r, rr = (size_t)r * r, rr2 = 2 * rr;
    const double *a0 = (const double *)(A + o), *b0 = (const double *)(B + o);
    split_rows(a0, a0 + rr2, b0, b0 + rr2, rr, &hw, Rout);
    return RS_OK;
}

/* Split layout of an r x r complex matrix A (the reduced resolvent in the tables and in a
 * step): the real parts, then the imaginary parts, each transposed (entry (a, b) at b r + a),
 * so that products run down contiguous columns (vectorised). */
static void to_split(const cplx *A, int r, double *out) {
    size_t rr = (size_t)r * r;
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b) {
            out[(size_t)b * r + a] = creal(A[(size_t)a * r + b]);
            out[rr + (size_t)b * r + a] = cimag(A[(size_t)a * r + b]);
        }
}

/* x = (i w - A)^-1 u for A = [[0, I], [-Kr, -Ct]] (Ct = Cr + W Gr), via the reduced dynamic
 * stiffness: x1 = R (u2 + (i w + Ct) u1), x2 = i w x1 - u1, R applied by solving with the LU
 * of reduced_lu (lu, lc, piv).  u, x: 2r complex; CtT = Ct transposed; tmp: 6 r doubles.
 * The window's solved steps (advance); the others form R in split real arithmetic there. */
static void apply_resolvent(const rs_instance *in, const cplx *lu, const cplx *lc,
                            const int *piv, double w, const double *CtT, const cplx *u, cplx *x,
                            double *tmp) {
    int r = in->m->r;
    double *restrict tre = tmp, *restrict tim = tmp + r, *restrict ur = tmp + 2 * r,
           *restrict ui = tmp + 3 * r, *restrict cr = tmp + 4 * r, *restrict ci = tmp + 5 * r;
    int u1zero = 1;
    for (int a = 0; a < r && u1zero; ++a) if (u[a] != 0.0) u1zero = 0;
    for (int a = 0; a < r; ++a) {
        tre[a] = creal(u[r + a]) - w * cimag(u[a]);
        tim[a] = cimag(u[r + a]) + w * creal(u[a]);
    }
    if (!u1zero) {   /* + Ct u (CtT: Ct by columns) */
        for (int b = 0; b < r; ++b) { ur[b] = creal(u[b]); ui[b] = cimag(u[b]); }
        col_mv_pair(CtT, in->rp, r, r, ur, ui, cr, ci);
        for (int a = 0; a < r; ++a) { tre[a] += cr[a]; tim[a] += ci[a]; }
    }
    for (int a = 0; a < r; ++a) x[a] = tre[a] + I * tim[a];
    band_solve(lu, r, r - 1 > 0 ? r - 1 : 1, piv, lc, x);
    for (int a = 0; a < r; ++a) x[r + a] = I * w * x[a] - u[a];
}

static int in_window(const rs_instance *in, double lo, double hi) {
    const rs_model *m = in->m;
    double d = WINDOW_SPACINGS * m->dW;
    for (int k = 0; k < m->nw; ++k) {
        double c = m->wins[k];
        if (hi >= c - d && lo <= c + d) return 1;
        if (hi >= -c - d && lo <= -c + d) return 1;
    }
    return 0;
}

/* Window split: q_1X = Re(Rf F e^{i th}), F = (W^2 - i a) Fu + K_shaft B (the reduced model's
 * own 1X response is in the transient; Rf: the static high-mode part). */
static void steady_window(rs_instance *in, double W, double a, double th, double *d,
                          double *v) {
    int nrow = in->nrow;
    const cplx *pu = in->wq, *pb = in->wq + nrow;
    cplx e = expi(in, th), f = W * W - I * a;
    for (int k = 0; k < nrow; ++k) {
        cplx q = f * pu[k] + pb[k];
        d[k] = creal(q * e);
        v[k] = creal((I * W * q + 2.0 * W * a * pu[k]) * e);
    }
}

/* Steady rows at (W, a, th): *dp, *vp are steady_rows' (valid until its second call after
 * this one), or, in a window of an unresolved critical, steady_window's filled into d, v. */
static inline int ss_rows_at(rs_instance *in, int win, double W, double a, double th, double *d,
                      double *v, const double **dp, const double **vp) {
    if (win) {
        steady_window(in, W, a, th, d, v);
        *dp = d;
        *vp = v;
        return RS_OK;
    }
    return steady_rows(in, W, a, th, dp, vp);
}

/* LU (full: band_lu with kl = r - 1) of the reduced dynamic stiffness
 * Kr - w^2 + i w (Cr + Wg Gr) at frequency w and gyroscopic speed Wg, into Dr (r x r). */
static int reduced_lu(rs_instance *in, double w, double Wg, cplx *Dr, int *piv, cplx *lc) {
    int r = in->m->r;
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b)
            Dr[a * r + b] = in->Kr[a * r + b] + I * w * (in->Cr[a * r + b] + Wg * in->Gr[a * r + b]);
    for (int a = 0; a < r; ++a) Dr[a * r + a] -= w * w;
    if (band_lu(Dr, r, r - 1 > 0 ? r - 1 : 1, piv, lc))
        return fail(in, "speed %.6g rad/s: the reduced dynamic stiffness is singular", w);
    return RS_OK;
}

/* Reduced resolvent R = (Kr - w^2 + i w (Cr + Wg Gr))^-1 (r x r, row-major complex) by LU at
 * frequency w and gyroscopic speed Wg; work: wRc. */
static int reduced_resolvent(rs_instance *in, double w, double Wg, cplx *R) {
    int r = in->m->r, kl = r - 1 > 0 ? r - 1 : 1;
    cplx *Dr = in->wRc, *col = in->wx;
    if (reduced_lu(in, w, Wg, Dr, in->piv, in->rLc) != RS_OK) return RS_ERROR;
    for (int c = 0; c < r; ++c) {
        for (int a = 0; a < r; ++a) col[a] = a == c ? 1.0 : 0.0;
        band_solve(Dr, r, kl, in->piv, in->rLc, col);
        for (int a = 0; a < r; ++a) R[a * r + c] = col[a];
    }
    return RS_OK;
}

/* Propagator E = expm(A(W) h) of y = [eta; eta'] at propagator grid point j. */
/* E = expm(A(W) h) of y = [eta; eta'] into e (balanced coordinates inside). */
static int propagator(rs_instance *in, double W, double h, double *e) {
    const rs_model *m = in->m;
    int r = m->r, n = 2 * r;
    double *a = in->wA;
    size_t nn = (size_t)n * n;
    for (size_t i = 0; i < nn; ++i) a[i] = 0.0;
    const double *wk = in->wk;
    for (int i = 0; i < r; ++i) {
        a[(size_t)i * n + r + i] = wk[i] * h;
        for (int k = 0; k < r; ++k) {
            a[(size_t)(r + i) * n + k] = -in->Kr[i * r + k] / wk[i] * h;
            a[(size_t)(r + i) * n + r + k] = -(in->Cr[i * r + k] + W * in->Gr[i * r + k]) * wk[k] / wk[i] * h;
        }
    }
    if (expm(a, n, e, in->wB, in->wC, in->wE, in->wF, in->piv))
        return fail(in, "propagator at %.6g rad/s, step %.6g s: singular Pade denominator", W, h);
    for (int i = 0; i < n; ++i) {
        double si = i < r ? 1.0 : wk[i - r];
        for (int k = 0; k < n; ++k) {
            double sk = k < r ? 1.0 : wk[k - r];
            e[(size_t)i * n + k] *= si / sk;
        }
    }
    return RS_OK;
}

/* Grid points per exponential for step h (1, 2, 4 or P_FILL_MAX): the largest F whose
 * cubic fill is estimated to err by at most 1 % of the step's linear interpolation between
 * grid points.  The speed enters the reduced system only through W Gr, so with q = dWe h
 * ||Gr||_2 the k-th speed derivative of e^{A(W) h} scales like q^k per grid spacing: the
 * linear interpolation errs by about q^2 / 8, the cubic through four points F spacings
 * apart by (F q)^4 * 0.5625 / 24 (the largest |(x + 1) x (x - 1) (x - 2)| / 4! on the
 * middle interval).  Measured (scipy's expm, default rotor, 1 ms: F = 8) the fill errs by
 * 3.5e-11 of the largest entry against the linear interpolation's 8.6e-8
 * (tests/test_step_core.py). */
static int fill_factor(const rs_instance *in, double h) {
    if (!in->pfill) return 1;
    double q = in->m->dWe * h * in->gnorm, e1 = q * q / 8.0;
    for (int F = P_FILL_MAX; F >= 2; F /= 2) {
        double x = F * q;
        if (0.0234375 * x * x * x * x <= 0.01 * e1) return F;
    }
    return 1;
}

/* Propagator at propagator grid point j for the slot's step (built once), stored
 * transposed (entry (i, k) at k n + i): the step applies it column by column (axpy form,
 * vectorised; a row-by-row dot product is one dependent chain of adds per row).  At every
 * hs->fill-th grid speed (W = 0 among them) the exponential, between them the cubic
 * (Lagrange) through the exponentials at the four nearest (fill_factor). */
static const double *E_at(rs_instance *in, hslot_t *hs, int j) {
    if (hs->E[j]) return hs->E[j];
    int n = 2 * in->m->r, F = hs->fill, k = j - in->Je;
    size_t nn = (size_t)n * n;
    if (F > 1 && k % F != 0) {
        int c = (k >= 0 ? k : k - F + 1) / F, j0 = in->Je + (c - 1) * F;   /* floor(k / F) */
        double x = (double)(k - c * F) / F;
        const double *P[4];
        for (int q = 0; q < 4; ++q) {
            int jq = j0 + q * F;
            if (jq < 0 || jq > 2 * in->Je) {
                fail(in, "propagator grid point %d out of range", jq);
                return NULL;
            }
            if (!(P[q] = E_at(in, hs, jq))) return NULL;
        }
        double L[4] = {-x * (x - 1.0) * (x - 2.0) / 6.0, (x + 1.0) * (x - 1.0) * (x - 2.0) / 2.0,
                       -(x + 1.0) * x * (x - 2.0) / 2.0, (x + 1.0) * x * (x - 1.0) / 6.0};
        double *e = rs_alloc(nn * sizeof(double));
        if (!e) { fail(in, "out of memory"); return NULL; }
        for (size_t i = 0; i < nn; ++i)
            e[i] = L[0] * P[0][i] + L[1] * P[1][i] + L[2] * P[2][i] + L[3] * P[3][i];
        hs->E[j] = e;
        return e;
    }
    double *rows = rs_alloc(nn * sizeof(double)), *e = rs_alloc(nn * sizeof(double));
    if (!rows || !e) { rs_dealloc(rows); rs_dealloc(e); fail(in, "out of memory"); return NULL; }
    in->nexp++;
    if (propagator(in, (j - in->Je) * in->m->dWe, hs->h, rows) != RS_OK) {
        rs_dealloc(rows);
        rs_dealloc(e);
        return NULL;
    }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) e[(size_t)k * n + i] = rows[(size_t)i * n + k];
    rs_dealloc(rows);
    hs->E[j] = e;
    return e;
}

static hslot_t *slot_for(rs_instance *in, double h) {
    for (int s = 0; s < N_HSLOTS; ++s)
        if (in->hs[s].E && in->hs[s].h == h) return &in->hs[s];
    hslot_t *hs = &in->hs[in->hnext];
    in->hnext = (in->hnext + 1) % N_HSLOTS;
    in->eW = in->eh = NAN;
    if (hs->E) {
        for (int j = 0; j <= 2 * in->Je; ++j) rs_dealloc(hs->E[j]);
        rs_dealloc(hs->E);
    }
    hs->E = rs_zalloc((size_t)2 * in->Je + 1, sizeof(double *));
    hs->h = h;
    hs->fill = fill_factor(in, h);
    if (!hs->E) { fail(in, "out of memory"); return NULL; }
    return hs;
}

/* ------------------------------------------------------------------ init */
static void add_problem(char *msg, size_t cap, size_t *len, const char *fmt, ...) {
    if (*len + 3 >= cap) return;
    if (*len) { msg[(*len)++] = ';'; msg[(*len)++] = ' '; msg[*len] = 0; }
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(msg + *len, cap - *len, fmt, ap);
    va_end(ap);
    if (k > 0) *len += (size_t)k < cap - *len ? (size_t)k : cap - *len - 1;
}

static int setup(rs_instance *in) {
    const rs_model *m = in->m;
    int nd = m->nd, r = m->r, nb = m->nb, np = m->np, nu = m->nu;
    const double *par = in->par;
    /* parameter checks: every problem in one message */
    char msg[ERRLEN] = "";
    size_t len = 0;
#define PROB(...) add_problem(msg, sizeof msg, &len, __VA_ARGS__)
    if (par[24] < 0) PROB("probe_noise: expected >= 0 m, got %g", par[24]);
    if (par[25] < 0 || par[25] != floor(par[25])) PROB("noise_seed: expected an integer >= 0, got %g", par[25]);
    if (par[26] != 0 && par[26] != 1) PROB("start_steady: expected 0 or 1, got %g", par[26]);
    for (int j = 0; j < nu; ++j) {
        double node = par[N_FIXED_PAR + 3 * j];
        if (node != floor(node) || node < 0 || node > m->nn)
            PROB("unbalance%d_node: expected a node in 1..%d (or 0 for none), got %g", j + 1, m->nn, node);
    }
    for (int k = 0; k < nb; ++k) {
        double d = par[N_FIXED_PAR + 3 * nu + k];
        if (d != 0 && d != 1) PROB("bearing%d_detached: expected 0 or 1, got %g", k + 1, d);
    }
#undef PROB
    if (len) return fail(in, "%s", msg);
    /* same parameters as the last set-up: keep the tables (rs_init again, FMI reset) */
    if (in->X && in->par_setup &&
        memcmp(in->par_setup, in->par, (size_t)in->lay.n_par * sizeof(double)) == 0)
        return RS_OK;

    free_derived(in);
    if (!in->par_setup) in->par_setup = rs_alloc((size_t)in->lay.n_par * sizeof(double));
    if (!in->par_setup) return fail(in, "out of memory");
    in->nod = 2 * np + 2 * nb;
    in->nrow = r + in->nod;
    in->nrowp = (in->nrow + 3) / 4 * 4;
    in->r2 = 2 * r;
    /* one pass of col_mv_pair (whole vectors) over padded columns */
    in->nodp = (in->nod + 3) / 4 * 4;
    in->rp = (r + 3) / 4 * 4;
    int nrow = in->nrow, n2 = 2 * r, nf = 2 * nb;
    size_t nn = (size_t)nd * nd, n2n2 = (size_t)n2 * n2;
    in->od = rs_alloc((size_t)(in->nod ? in->nod : 1) * sizeof(int));
    in->PhT = rs_zalloc((size_t)r * (in->nodp ? in->nodp : 1), sizeof(double));
    in->Kb = rs_zalloc((size_t)4 * (nb ? nb : 1), sizeof(double));
    in->Cb = rs_zalloc((size_t)4 * (nb ? nb : 1), sizeof(double));
    in->Fu = rs_zalloc((size_t)nd, sizeof(cplx));
    in->Bw = rs_zalloc((size_t)nd, sizeof(cplx));
    in->Kt = rs_alloc(nn * sizeof(double));
    in->Ct = rs_alloc(nn * sizeof(double));
    in->Kr = rs_zalloc((size_t)r * r, sizeof(double));
    in->Cr = rs_zalloc((size_t)r * r, sizeof(double));
    in->Gr = rs_zalloc((size_t)r * r, sizeof(double));
    in->Krinv = rs_zalloc((size_t)r * r, sizeof(double));
    in->wk = rs_zalloc((size_t)r, sizeof(double));
    in->Srow = rs_zalloc((size_t)nrow * (nf ? nf : 1), sizeof(double));
    in->PCS = rs_zalloc((size_t)r * (nf ? nf : 1), sizeof(double));
    in->PGS = rs_zalloc((size_t)r * (nf ? nf : 1), sizeof(double));
    in->wD = rs_alloc(nn * sizeof(cplx));
    in->wv = rs_alloc((size_t)6 * nd * sizeof(cplx));
    in->wRc = rs_alloc(((size_t)4 * r * r + 22 * (size_t)r) * sizeof(cplx));
    in->cX = rs_alloc(((size_t)2 * nrow + 2 * (size_t)in->nod) * sizeof(cplx));
    in->sdv = rs_alloc(4 * (size_t)in->nrowp * sizeof(double));
    in->wbp = rs_alloc((size_t)16 * nd * sizeof(cplx));
    in->Bwp = rs_alloc((size_t)4 * nd * sizeof(cplx));
    in->wsd = rs_alloc((size_t)4 * in->nrowp * sizeof(double));
    in->wsf = rs_alloc((size_t)(3 * nf + 5 * n2 + in->lay.n_in + 1) * sizeof(double));
    in->wsc = rs_alloc(15 * (size_t)r * sizeof(cplx));   /* cm, c0, cp, u, P2, P1, P0, tmp (6 r doubles) */
    {
        size_t blk = P_HDR + (size_t)n2, nin = (size_t)in->lay.n_in;
        in->wstep = rs_alloc((2 * blk + 2 * nin + (size_t)in->lay.n_out + 16 * (size_t)nb) *
                           sizeof(double));   /* c1, c2, slope, scr, out, 2 x base cubics */
        in->wsub = rs_alloc((2 * blk + nin) * sizeof(double));
        in->wbase = rs_alloc((2 * blk + 2 * nin) * sizeof(double));
    }
    in->wq = rs_zalloc((size_t)2 * nrow + 2 * (size_t)r, sizeof(cplx));
    in->KLU = rs_alloc(nn * sizeof(cplx));
    in->KLc = rs_alloc((size_t)nd * (m->kl > 0 ? m->kl : 1) * sizeof(cplx));
    in->wLc = rs_alloc((size_t)nd * (m->kl > 0 ? m->kl : 1) * sizeof(cplx));
    in->rLc = rs_alloc((size_t)r * (r > 1 ? r - 1 : 1) * sizeof(cplx));
    in->wLUc = rs_alloc((size_t)r * (r > 1 ? r - 1 : 1) * sizeof(cplx));
    in->Kpiv = rs_alloc((size_t)nd * sizeof(int));
    in->wCt = rs_zalloc((size_t)r * in->rp, sizeof(double));
    in->CrT = rs_zalloc((size_t)r * in->rp, sizeof(double));
    in->GrT = rs_zalloc((size_t)r * in->rp, sizeof(double));
    in->wRs = rs_alloc(2 * (size_t)r * r * sizeof(double));
    in->wLU = rs_alloc((size_t)r * r * sizeof(cplx));
    in->wpiv = rs_alloc((size_t)r * sizeof(int));
    in->Ecur = rs_alloc(n2n2 * sizeof(double));
    in->cW = in->eW = in->eh = in->sdW[0] = in->sdW[1] = NAN;
    in->sdn = 0;
    in->sP = rs_alloc((size_t)4 * n2 * sizeof(cplx));
    in->wsq = rs_alloc((size_t)3 * r * sizeof(cplx));
    in->wsv = rs_zalloc(16 * (size_t)in->rp, sizeof(double));
    in->wpt = rs_alloc((2 * (size_t)nd + 2 * (size_t)r + 2 * (size_t)in->nodp) * sizeof(double));
    in->KiT = rs_zalloc((size_t)nd * in->nodp, sizeof(double));
    in->mlq = rs_alloc((size_t)2 * r * sizeof(cplx));
    {
        size_t nchk = (size_t)r * r;
        if ((size_t)nrow > nchk) nchk = (size_t)nrow;
        if (2 * (size_t)in->nod > nchk) nchk = 2 * (size_t)in->nod;
        in->wchk = rs_alloc(nchk * sizeof(cplx));
    }
    in->mlW = NAN;
    {   /* the poles belong to the matrices with every bearing attached */
        int attached = 1;
        for (int k = 0; k < nb; ++k) if (par[N_FIXED_PAR + 3 * nu + k] != 0) attached = 0;
        in->npl = attached ? m->npole : 0;
        in->pl = rs_alloc((size_t)(in->npl ? in->npl : 1) * sizeof(cplx));
        for (int k = 0; k < in->npl && in->pl; ++k)
            in->pl[k] = m->poles[2 * k] + I * m->poles[2 * k + 1];
    }
    in->eth[0] = in->eth[1] = NAN;
    in->ethn = 0;
    in->sW[0] = in->sW[1] = NAN;
    in->snext = 0;
    in->wx = rs_alloc((size_t)(nd > n2 ? nd : n2) * 2 * sizeof(cplx));
    in->wy = rs_alloc((size_t)(nd > n2 ? nd : n2) * 2 * sizeof(cplx));
    in->piv = rs_alloc((size_t)(nd > n2 ? nd : n2) * sizeof(int));
    in->wA = rs_alloc(n2n2 * sizeof(double)); in->wB = rs_alloc(n2n2 * sizeof(double));
    in->wC = rs_alloc(n2n2 * sizeof(double)); in->wE = rs_alloc(n2n2 * sizeof(double));
    in->wF = rs_alloc(n2n2 * sizeof(double));
    size_t ng = (size_t)2 * in->nodp + 2 * r;
    in->wG = rs_alloc((ng > n2n2 ? ng : n2n2) * sizeof(double));
    {   /* 2 J a whole number of cells */
        int half = 1 << (X_LMAX - 1), J = (int)ceil(m->Wmax / m->dW) + 2;
        in->J = (J + half - 1) / half * half;
    }
    {   /* the fill's outer points (2 P_FILL_MAX beyond the last grid speed used) in range */
        int Je = (int)ceil(m->Wmax / m->dWe) + 2 + 2 * P_FILL_MAX;
        in->Je = (Je + P_FILL_MAX - 1) / P_FILL_MAX * P_FILL_MAX;
    }
    in->X = rs_zalloc((size_t)2 * in->J + 1, sizeof(cplx *));
    size_t ncell = (size_t)(2 * in->J) >> X_LMAX;
    in->Xlev = rs_alloc(ncell);
    if (in->Xlev) memset(in->Xlev, -1, ncell);
    if (!in->od || !in->PhT || !in->Kb || !in->Cb || !in->Fu || !in->Bw || !in->Kt || !in->Ct || !in->Kr ||
        !in->Cr || !in->Gr || !in->Krinv || !in->wk || !in->Srow || !in->PCS || !in->PGS ||
        !in->wD || !in->wv || !in->wRc || !in->cX || !in->sdv || !in->wbp || !in->Bwp || !in->Ecur || !in->wsd || !in->wsf ||
        !in->wsc || !in->wstep || !in->wsq || !in->wsv || !in->wpt || !in->KiT || !in->mlq || !in->wchk || !in->pl || !in->wsub || !in->wbase || !in->wq || !in->KLU || !in->KLc || !in->wLc || !in->rLc || !in->wLUc || !in->Kpiv || !in->wCt || !in->CrT || !in->GrT || !in->wRs || !in->wLU || !in->wpiv || !in->wx || !in->wy || !in->piv || !in->wA || !in->wB || !in->wC ||
        !in->wE || !in->wF || !in->wG || !in->X || !in->Xlev || !in->sP)
        return fail(in, "out of memory");
    for (int p = 0; p < np; ++p) {
        in->od[2 * p] = 4 * (m->pnode[p] - 1);
        in->od[2 * p + 1] = 4 * (m->pnode[p] - 1) + 1;
    }
    for (int k = 0; k < nb; ++k) {
        in->od[2 * np + 2 * k] = 4 * (m->bnode[k] - 1);
        in->od[2 * np + 2 * k + 1] = 4 * (m->bnode[k] - 1) + 1;
    }
    for (int k = 0; k < r; ++k)
        for (int o = 0; o < in->nod; ++o) in->PhT[(size_t)k * in->nodp + o] = m->phi[(size_t)in->od[o] * r + k];
    /* active bearings, total K and C */
    memcpy(in->Kt, m->Ksh, nn * sizeof(double));
    memcpy(in->Ct, m->Csh, nn * sizeof(double));
    for (int k = 0; k < nb; ++k) {
        if (par[N_FIXED_PAR + 3 * nu + k] != 0) continue;
        memcpy(in->Kb + 4 * k, m->bK + 4 * k, 4 * sizeof(double));
        memcpy(in->Cb + 4 * k, m->bC + 4 * k, 4 * sizeof(double));
        int d0 = 4 * (m->bnode[k] - 1);
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) {
                in->Kt[(size_t)(d0 + a) * nd + d0 + b] += m->bK[4 * k + 2 * a + b];
                in->Ct[(size_t)(d0 + a) * nd + d0 + b] += m->bC[4 * k + 2 * a + b];
            }
    }
    /* loads: Fu = f0 - i f90, Bw = b0 - i b90 */
    for (int i = 0; i < RS_N_POLY; ++i) {
        double ex = par[i], ey = par[6 + i], bx = par[12 + i], by = par[18 + i];
        for (int d = 0; d < nd; ++d) {
            size_t o = (size_t)i * nd + d;
            double f0 = ex * m->shp[0][o] + ey * m->shp[2][o];
            double f90 = ex * m->shp[1][o] + ey * m->shp[3][o];
            double b0 = bx * m->shp[4][o] + by * m->shp[6][o];
            double b90 = bx * m->shp[5][o] + by * m->shp[7][o];
            in->Fu[d] += f0 - I * f90;
            in->Bw[d] += b0 - I * b90;
        }
    }
    for (int j = 0; j < nu; ++j) {
        int node = (int)par[N_FIXED_PAR + 3 * j];
        double me = par[N_FIXED_PAR + 3 * j + 1], ang = par[N_FIXED_PAR + 3 * j + 2];
        if (node <= 0 || me == 0.0) continue;
        int d0 = 4 * (node - 1);
        double c = cos(ang), s = sin(ang);
        in->Fu[d0] += me * c - I * (-me * s);
        in->Fu[d0 + 1] += me * s - I * (me * c);
    }
    /* the bow's products for build_X: (K_shaft - Kt) Bw, M Bw, Ct Bw, G Bw */
    in->bow = 0;
    for (int d = 0; d < nd; ++d) if (in->Bw[d] != 0.0) in->bow = 1;
    if (in->bow) {
        cplx *bp[4] = {in->Bwp, in->Bwp + nd, in->Bwp + 2 * (size_t)nd, in->Bwp + 3 * (size_t)nd};
        const double *bm[4] = {m->Ksh, m->M, in->Ct, m->G}, *bk[1] = {in->Kt};
        cplx *kt[1] = {in->wv};
        band_prods(bm, 4, nd, m->kl, in->Bw, bp);
        band_prods(bk, 1, nd, m->kl, in->Bw, kt);
        for (int d = 0; d < nd; ++d) bp[0][d] -= in->wv[d];
    }
    /* reduced matrices */
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b) {
            double sk = 0, sc = 0, sg = 0;
            for (int i = 0; i < nd; ++i) {
                double pa = m->phi[(size_t)i * r + a];
                if (pa == 0.0) continue;
                int j0 = i - m->kl > 0 ? i - m->kl : 0, j1 = i + m->kl < nd - 1 ? i + m->kl : nd - 1;
                double tk = 0, tc = 0, tg = 0;
                for (int j = j0; j <= j1; ++j) {
                    double pb = m->phi[(size_t)j * r + b];
                    tk += in->Kt[(size_t)i * nd + j] * pb;
                    tc += in->Ct[(size_t)i * nd + j] * pb;
                    tg += m->G[(size_t)i * nd + j] * pb;
                }
                sk += pa * tk; sc += pa * tc; sg += pa * tg;
            }
            in->Kr[a * r + b] = sk; in->Cr[a * r + b] = sc; in->Gr[a * r + b] = sg;
        }
    /* Phi are the undamped modes of the attached rotor: Phi^T K Phi = diag(omega^2) exactly;
     * the product above carries rounding of the stiff shaft terms (cond K ~1e10) into the
     * small entries.  Use the eigenvalues, minus the detached bearings' share. */
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b) {
            double v = a == b ? m->omega[a] * m->omega[a] : 0.0;
            for (int k = 0; k < nb; ++k) {
                if (par[N_FIXED_PAR + 3 * nu + k] == 0) continue;
                int d0 = 4 * (m->bnode[k] - 1);
                for (int i = 0; i < 2; ++i)
                    for (int j = 0; j < 2; ++j)
                        v -= m->phi[(size_t)(d0 + i) * r + a] * m->bK[4 * k + 2 * i + j] *
                             m->phi[(size_t)(d0 + j) * r + b];
            }
            in->Kr[a * r + b] = v;
        }
    for (int a = 0; a < r; ++a) {
        double d = fabs(in->Kr[a * r + a]);
        in->wk[a] = sqrt(d > 1.0 ? d : 1.0);
    }
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b) {
            in->CrT[b * in->rp + a] = in->Cr[a * r + b];
            in->GrT[b * in->rp + a] = in->Gr[a * r + b];
        }
    {   /* ||Gr||_2 by power iteration on Gr^T Gr (fill_factor) */
        double *v = in->wA, *w = v + r, lam = 0.0;
        for (int a = 0; a < r; ++a) v[a] = 1.0 + 0.37 * a;
        for (int it = 0; it < 200; ++it) {
            double nv = 0.0;
            for (int a = 0; a < r; ++a) {
                double t = 0.0;
                for (int b = 0; b < r; ++b) t += in->Gr[a * r + b] * v[b];
                w[a] = t;
            }
            for (int b = 0; b < r; ++b) {
                double t = 0.0;
                for (int a = 0; a < r; ++a) t += in->Gr[a * r + b] * w[a];
                v[b] = t;
                nv += t * t;
            }
            nv = sqrt(nv);
            if (!(nv > 0.0)) { lam = 0.0; break; }
            lam = nv;   /* |Gr^T Gr v| for |v| = 1 */
            for (int b = 0; b < r; ++b) v[b] /= nv;
        }
        in->gnorm = sqrt(lam);
    }
    {
        double *t = in->wA;
        memcpy(t, in->Kr, (size_t)r * r * sizeof(double));
        for (int a = 0; a < r * r; ++a) in->Krinv[a] = 0;
        for (int a = 0; a < r; ++a) in->Krinv[a * r + a] = 1;
        if (lu_real(t, r, in->piv))
            return fail(in, "reduced stiffness singular: the rotor is not supported (every "
                        "bearing detached?)");
        lu_real_solve(t, r, in->piv, in->Krinv, r);
    }
    /* static response S = K^-1 B to unit forces at the bearing dofs (complex band LU, W=0) */
    {
        cplx *D = in->wD;
        int kl = m->kl;
        for (int i = 0; i < nd; ++i) {
            int j0 = i - kl > 0 ? i - kl : 0, j1 = i + 2 * kl < nd - 1 ? i + 2 * kl : nd - 1;
            for (int j = j0; j <= j1; ++j)
                D[(size_t)i * nd + j] = j - i > kl ? 0 : in->Kt[(size_t)i * nd + j];
        }
        int sing = band_lu(D, nd, kl, in->piv, in->KLc);
        memcpy(in->KLU, D, (size_t)nd * nd * sizeof(cplx));
        memcpy(in->Kpiv, in->piv, (size_t)nd * sizeof(int));
        double pmin = INFINITY, pmax = 0;
        for (int i = 0; i < nd && !sing; ++i) {
            double v = cabs(D[(size_t)i * nd + i]);
            if (v < pmin) pmin = v;
            if (v > pmax) pmax = v;
        }
        if (sing || pmin < 1e-13 * pmax)
            return fail(in, "stiffness singular (pivot ratio %.1e): with the detached bearings the "
                        "rotor is not supported statically; keep enough internal bearings to "
                        "hold it (an external bearing model alone is not supported yet)",
                        sing ? 0.0 : pmin / pmax);
        cplx *x = in->wv, *y = in->wv + nd;
        {   /* rows of K^-1 at the output dofs: solves with K^T (the bearings' K need not be
             * symmetric), its band LU in D (K's is kept in KLU) */
            for (int i = 0; i < nd; ++i) {
                int j0 = i - kl > 0 ? i - kl : 0, j1 = i + 2 * kl < nd - 1 ? i + 2 * kl : nd - 1;
                for (int j = j0; j <= j1; ++j)
                    D[(size_t)i * nd + j] = j - i > kl ? 0 : in->Kt[(size_t)j * nd + i];
            }
            if (band_lu(D, nd, kl, in->piv, in->wLc))
                return fail(in, "stiffness singular: the rotor is not supported statically");
            for (int o = 0; o < in->nod; ++o) {
                for (int i = 0; i < nd; ++i) x[i] = 0;
                x[in->od[o]] = 1.0;
                band_solve(D, nd, kl, in->piv, in->wLc, x);
                for (int j = 0; j < nd; ++j) in->KiT[(size_t)j * in->nodp + o] = creal(x[j]);
            }
            memcpy(D, in->KLU, (size_t)nd * nd * sizeof(cplx));   /* K's LU again */
            memcpy(in->piv, in->Kpiv, (size_t)nd * sizeof(int));
        }
        for (int f = 0; f < nf; ++f) {
            for (int i = 0; i < nd; ++i) x[i] = 0;
            x[4 * (m->bnode[f / 2] - 1) + (f % 2)] = 1.0;
            band_solve(D, nd, kl, in->piv, in->KLc, x);
            for (int k = 0; k < r; ++k) {
                double s = 0;
                for (int j = 0; j < nd; ++j) s += m->phitm[(size_t)k * nd + j] * creal(x[j]);
                in->Srow[(size_t)k * nf + f] = s;
            }
            for (int o = 0; o < in->nod; ++o) in->Srow[(size_t)(r + o) * nf + f] = creal(x[in->od[o]]);
            /* Phi^T C S, Phi^T G S */
            const double *cg[2] = {in->Ct, m->G};
            cplx *cgx[2] = {y, y + nd};
            band_prods(cg, 2, nd, kl, x, cgx);
            for (int k = 0; k < r; ++k) {
                double sc = 0, sg = 0;
                for (int j = 0; j < nd; ++j) {
                    sc += m->phi[(size_t)j * r + k] * creal(y[j]);
                    sg += m->phi[(size_t)j * r + k] * creal(y[nd + j]);
                }
                in->PCS[(size_t)k * nf + f] = sc;
                in->PGS[(size_t)k * nf + f] = sg;
            }
        }
    }
    /* window split rows: Rf x for x = Fu and K_shaft B (K's LU is in wD) */
    {
        cplx *x = in->wv, *y = in->wv + nd, *kb = in->wv + 2 * nd;
        int kl = m->kl;
        const double *ksh[1] = {m->Ksh};
        band_prods(ksh, 1, nd, kl, in->Bw, &kb);
        for (int q = 0; q < 2; ++q) {
            const cplx *src = q == 0 ? in->Fu : kb;
            cplx *rows = in->wq + (size_t)q * nrow, *g = in->wq + 2 * (size_t)nrow + (size_t)q * r;
            memcpy(x, src, (size_t)nd * sizeof(cplx));
            band_solve(in->wD, nd, kl, in->piv, in->KLc, x);  /* K^-1 x */
            phit_mv(in, m->phi, src, g);                      /* Phi^T x */
            for (int k = 0; k < r; ++k) {                     /* Kr^-1 Phi^T x */
                cplx s = 0;
                for (int l = 0; l < r; ++l) s += in->Krinv[k * r + l] * g[l];
                y[k] = s;
            }
            for (int j = 0; j < nd; ++j) {                    /* - Phi Kr^-1 Phi^T x */
                cplx s = 0;
                for (int k = 0; k < r; ++k) s += m->phi[(size_t)j * r + k] * y[k];
                x[j] -= s;
            }
            phit_mv(in, m->mphi, x, rows);                    /* Phi^T M Rf x */
            for (int o = 0; o < in->nod; ++o) rows[r + o] = x[in->od[o]];
        }
    }
    memcpy(in->par_setup, in->par, (size_t)in->lay.n_par * sizeof(double));
    return RS_OK;
}

/* ------------------------------------------------------------------ stepping */
static uint64_t rng_next(uint64_t *s) { /* splitmix64 */
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double rng_normal(uint64_t *s) {
    double u1 = ((double)(rng_next(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    double u2 = (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
    return sqrt(-2.0 * log(u1)) * cos(TWO_PI * u2);
}

/* Effective bearing-dof forces F = u + Kb xb + Cb vb (and dF) from inputs / slopes. */
static void eff_force(const rs_instance *in, const double *inp, double *F) {
    int nb = in->m->nb;
    for (int k = 0; k < nb; ++k) {
        const double *b = inp + 1 + 6 * k, *K = in->Kb + 4 * k, *C = in->Cb + 4 * k;
        for (int a = 0; a < 2; ++a)
            F[2 * k + a] = b[a] + K[2 * a] * b[2] + K[2 * a + 1] * b[3] + C[2 * a] * b[4] + C[2 * a + 1] * b[5];
    }
}

/* o = a + s b over n doubles (o may be a or b), VW at a time: short vectors (the step's
 * 2r, nin, 2nb), where the auto-vectoriser's alias checks and peeling cost more than the
 * loop. */
static void vaxpy(double *o, const double *a, double s, const double *b, int n) {
    int i = 0;
#if COL_VEC
    for (; i + VW <= n; i += VW) {
        vd x, y;
        VLD(x, a + i);
        VLD(y, b + i);
        x += s * y;
        VST(o + i, x);
    }
#endif
    for (; i < n; ++i) o[i] = a[i] + s * b[i];
}

/* 1 when x[0..n) are all zero (the static force terms are then skipped: adding exact zeros). */
static int all_zero(const double *x, int n) {
    for (int i = 0; i < n; ++i) if (x[i] != 0.0) return 0;
    return 1;
}

/* Outputs at the end state: z (2r), steady rows d, v at (W, a, th), forces F, dF, inputs at
 * the end (for base motion), transient y (2r); fz: F and dF all zero (all_zero). */
static void make_outputs(rs_instance *in, const double *d, const double *v, const double *F,
                         const double *dF, int fz, const double *y, const double *inp_end,
                         double *out, double th, double kp, double rev) {
    const rs_model *m = in->m;
    int r = m->r, nf = 2 * m->nb, np = m->np;
    double *restrict q = in->wG, *restrict qd = in->wG + in->nodp;
    int nod = in->nod;
    /* Phi_od y (PhT: columns; nodp rows, the last nodp - nod zero) */
    col_mv_pair(in->PhT, in->nodp, in->nodp, r, y, y + r, q, qd);
    if (fz)
        for (int o = 0; o < nod; ++o) {
            q[o] += d[r + o];
            qd[o] += v[r + o];
        }
    else
        for (int o = 0; o < nod; ++o) {
            double s = d[r + o], sv = v[r + o];
            const double *srow = in->Srow + (size_t)(r + o) * nf;
            for (int f = 0; f < nf; ++f) { s += srow[f] * F[f]; sv += srow[f] * dF[f]; }
            q[o] += s;
            qd[o] += sv;
        }
    for (int p = 0; p < 2 * np; ++p) out[p] = q[p];
    for (int k = 0; k < m->nb; ++k) {
        const double *b = inp_end + 1 + 6 * k, *K = in->Kb + 4 * k, *C = in->Cb + 4 * k;
        double jx = q[2 * np + 2 * k], jy = q[2 * np + 2 * k + 1];
        double vx = qd[2 * np + 2 * k], vy = qd[2 * np + 2 * k + 1];
        double rx = jx - b[2], ry = jy - b[3], rvx = vx - b[4], rvy = vy - b[5];
        double *o = out + 2 * np + 6 * k;
        o[0] = K[0] * rx + K[1] * ry + C[0] * rvx + C[1] * rvy;
        o[1] = K[2] * rx + K[3] * ry + C[2] * rvx + C[3] * rvy;
        o[2] = jx; o[3] = jy; o[4] = vx; o[5] = vy;
    }
    double *tail = out + 2 * np + 6 * m->nb;
    tail[0] = th; tail[1] = kp; tail[2] = rev;
}

/* Advance one interval of length h from block src (time point + z) with inputs inp and
 * slopes din, writing block dst and outputs out.  Does not touch the instance state on
 * failure (dst/out may be scratch). */
static int advance(rs_instance *in, const double *src, double h, const double *inp,
                   const double *din, double *dst, double *out) {
    const rs_model *m = in->m;
    int r = m->r, n2 = 2 * r, nf = 2 * m->nb, nrow = in->nrow, nin = in->lay.n_in;
    double W0 = inp[0], a = din[0], W1 = W0 + a * h, Wm = W0 + 0.5 * a * h;
    if (fabs(W1) > m->Wmax || fabs(W0) > m->Wmax)
        return fail(in, "speed: expected |W| <= max_speed = %.6g rad/s (export option) within "
                    "the step, got %.9g .. %.9g", m->Wmax, W0, W1);
    double *F0 = in->wsf;
    const double *d, *v, *d1, *v1;   /* steady rows at the step's start and end (ss_rows_at) */
    double *dF = F0 + nf, *F1 = F0 + 2 * nf, *y = F0 + 3 * nf, *y1 = y + n2, *iend = y1 + n2,
           *ypend = iend + nin;
    int rc = RS_ERROR;
    double th0 = src[P_TH];
    int win = in_window(in, W0 < W1 ? W0 : W1, W0 < W1 ? W1 : W0);
    if (ss_rows_at(in, win, W0, a, th0, in->wsd, in->wsd + in->nrowp, &d, &v) != RS_OK) goto done;
    eff_force(in, inp, F0);
    eff_force(in, din, dF);   /* slopes: the same linear map (speed slot unused) */
    vaxpy(F1, F0, h, dF, nf);
    vaxpy(iend, inp, h, din, nin);
    int ramp = !all_zero(dF, nf), fz = !ramp && all_zero(F0, nf);   /* fz: F1 = 0 too */
    /* transient at the start */
    const double *z0 = src + P_HDR;
    if (fz) {
        vaxpy(y, z0, -1.0, d, r);
        vaxpy(y + r, z0 + r, -1.0, v, r);
    } else
        for (int k = 0; k < r; ++k) {
            double sd = d[k], sv = v[k];
            const double *srow = in->Srow + (size_t)k * nf;
            for (int f = 0; f < nf; ++f) { sd += srow[f] * F0[f]; sv += srow[f] * dF[f]; }
            y[k] = z0[k] - sd;
            y[r + k] = z0[r + k] - sv;
        }
    /* particular solution of the force ramp: Kr p = -(Phi^T C S + Wm Phi^T G S) dF */
    double *p = in->wG + 2 * in->nodp;  /* r (after make_outputs' q, qd) */
    if (ramp) {
        double *c = p + r;
        for (int k = 0; k < r; ++k) {
            double s = 0;
            for (int f = 0; f < nf; ++f) s -= (in->PCS[(size_t)k * nf + f] + Wm * in->PGS[(size_t)k * nf + f]) * dF[f];
            c[k] = s;
        }
        for (int k = 0; k < r; ++k) {
            double s = 0;
            for (int l = 0; l < r; ++l) s += in->Krinv[k * r + l] * c[l];
            p[k] = s;
        }
        for (int k = 0; k < r; ++k) y[k] -= p[k];
    }
    /* the modal load of the moving steady state (only when the speed changes): a particular
     * solution for its quadratic envelope about mid-step on the carrier e^{i Wm s'},
     * th(s') = th_m + Wm s' + a s'^2 / 2, s' in [-h/2, h/2] */
    int series = 0;
    if (a != 0.0 && !win && in->series) {
        /* the sweep series where its next term is negligible (sweep_series) */
        const cplx *Pa, *Pb = NULL;
        if (sweep_series(in, W0, a, &Pa) != RS_OK ||
            (Pa && sweep_series(in, W1, a, &Pb) != RS_OK))
            goto done;
        if (Pa && Pb) {
            double th1 = th0 + W0 * h + 0.5 * a * h * h;
            cplx e0 = expi(in, th0), e1 = expi(in, th1);
            re_mul(Pa, -e0, n2, 1, y);       /* y -= Re(Pa e0) */
            re_mul(Pb, e1, n2, 0, ypend);    /* ypend = Re(Pb e1) */
            series = 1;
            in->nseries++;
        }
    }
    if ((a != 0.0 || win) && !series) {
        cplx *cm = in->wsc, *c0 = cm + r, *cp = c0 + r, *u = cp + r, *P2 = u + n2,
             *P1 = P2 + n2, *P0 = P1 + n2;
        double *tmp = (double *)(P0 + n2), *R = in->wRs;
        const cplx *lu = NULL;
        /* carrier: Wm; near a nearly undamped critical shifted by 0.05 / h, so that the
         * particular solution stays of the size of the response (no cancellation against
         * the homogeneous part); the envelope takes e^{-i (wc - Wm) s'} */
        double wc = win ? Wm + 0.05 / h : Wm, dl = wc - Wm;
        if (win) {   /* the whole 1X force on the modes; the resolvent exactly */
            for (int k = 0; k < r; ++k) {
                cplx gu = in->wq[2 * (size_t)nrow + k], gb = in->wq[2 * (size_t)nrow + r + k];
                cm[k] = (W0 * W0 - I * a) * gu + gb;
                c0[k] = (Wm * Wm - I * a) * gu + gb;
                cp[k] = (W1 * W1 - I * a) * gu + gb;
            }
            /* the resolvent exactly at the shifted carrier: applied by solves (3 of them)
             * with one LU, not formed */
            if (reduced_lu(in, wc, Wm, in->wLU, in->wpiv, in->wLUc) != RS_OK) goto done;
            lu = in->wLU;
        } else if (modal_load(in, W0, a, cm) != RS_OK || modal_load(in, Wm, a, c0) != RS_OK ||
                   resolvent(in, Wm, R) != RS_OK || modal_load(in, W1, a, cp) != RS_OK)
            goto done;
        double thm = th0 + 0.5 * W0 * h + 0.125 * a * h * h, ch = 0.125 * a * h * h;
        cplx em = cos(thm) + I * sin(thm), ec = (cos(ch) + I * sin(ch)) * em;
        cplx sm = cos(0.5 * dl * h) + I * sin(0.5 * dl * h);   /* e^{-i dl s'} at s' = -h/2 */
        if (lu)   /* the window: complex b0, b1, b2 in cm, c0, cp; else split, below */
            for (int k = 0; k < r; ++k) {
                cplx bm = cm[k] * ec * sm, b0 = c0[k] * em, bp = cp[k] * ec * conj(sm);
                cm[k] = b0;                                /* b0 */
                c0[k] = (bp - bm) / h;                     /* b1 */
                cp[k] = 2.0 * (bp - 2.0 * b0 + bm) / (h * h); /* b2 */
            }
        double *Ct = in->wCt;   /* transposed */
        for (int k = 0; k < r * in->rp; ++k) Ct[k] = in->CrT[k] + Wm * in->GrT[k];
        double sh = 0.5 * h;
        cplx eb = cos(wc * sh) - I * sin(wc * sh), ef = conj(eb);
        if (lu) {   /* the window: the resolvent applied by solves (apply_resolvent) */
            for (int k = 0; k < r; ++k) { u[k] = 0; u[r + k] = cp[k]; }
            apply_resolvent(in, lu, in->wLUc, in->wpiv, wc, Ct, u, P2, tmp);
            for (int k = 0; k < n2; ++k) u[k] = -2.0 * P2[k];
            for (int k = 0; k < r; ++k) u[r + k] += c0[k];
            apply_resolvent(in, lu, in->wLUc, in->wpiv, wc, Ct, u, P1, tmp);
            for (int k = 0; k < n2; ++k) u[k] = -P1[k];
            for (int k = 0; k < r; ++k) u[r + k] += cm[k];
            apply_resolvent(in, lu, in->wLUc, in->wpiv, wc, Ct, u, P0, tmp);
            for (int k = 0; k < n2; ++k) {
                y[k] -= creal((P0[k] - P1[k] * sh + P2[k] * sh * sh) * eb);
                ypend[k] = creal((P0[k] + P1[k] * sh + P2[k] * sh * sh) * ef);
            }
        } else {
            /* The same particular solution in split real arithmetic (R split by columns, Ct
             * transposed), its displacement part x0 + x1 s' + x2 s'^2 from
             *     x2 = R b2,  x1 = R (b1 - 4 i w x2 - 2 Ct x2),
             *     x0 = R (b0 - 2 i w x1 - 2 x2 - Ct x1),
             * and its velocity part i w (x0 + x1 s' + x2 s'^2) + x1 + 2 x2 s' (what
             * apply_resolvent's state form gives for these right-hand sides). */
            /* split vectors of rp rows (wsv; rows r .. rp stay zero: only whole vectors of
             * zeros are ever written there), VW rows at a time where whole vectors fit */
            int rp = in->rp, k = 0;
            double *q = in->wsv;
            double *tr = q, *ti = q + rp, *x2r = q + 2 * rp, *x2i = q + 3 * rp, *x1r = q + 4 * rp,
                   *x1i = q + 5 * rp, *x0r = q + 6 * rp, *x0i = q + 7 * rp, *b0r = q + 8 * rp,
                   *b0i = q + 9 * rp, *b1r = q + 10 * rp, *b1i = q + 11 * rp, *b2r = q + 12 * rp,
                   *b2i = q + 13 * rp, *cr = q + 14 * rp, *ci = q + 15 * rp;
            const double *Rr = R, *Ri = R + (size_t)r * r;
            double w = wc, hi = 1.0 / h, h2i = 2.0 / (h * h);
            double emr = creal(em), emi = cimag(em), ecr = creal(ec), eci = cimag(ec);
            /* b0 = c(Wm) em, b1 = (bp - bm) / h, b2 = 2 (bp - 2 b0 + bm) / h^2 with bm = c(W0) ec,
             * bp = c(W1) ec (the carrier is Wm here: sm = 1); T a double or a vector of rows */
#define SOLVED_B(T, ST, mr, mi, zr, zi, pr, pi, k)                                          \
            do {                                                                            \
                T bmr = mr * ecr - mi * eci, bmi = mr * eci + mi * ecr;                     \
                T b0r_ = zr * emr - zi * emi, b0i_ = zr * emi + zi * emr;                   \
                T bpr = pr * ecr - pi * eci, bpi = pr * eci + pi * ecr;                     \
                T b1r_ = (bpr - bmr) * hi, b1i_ = (bpi - bmi) * hi;                         \
                T b2r_ = (bpr - 2.0 * b0r_ + bmr) * h2i, b2i_ = (bpi - 2.0 * b0i_ + bmi) * h2i; \
                ST(b0r + (k), b0r_); ST(b0i + (k), b0i_); ST(b1r + (k), b1r_);              \
                ST(b1i + (k), b1i_); ST(b2r + (k), b2r_); ST(b2i + (k), b2i_);              \
            } while (0)
#define ST_D(p, x) (*(p) = (x))
#if COL_VEC
            const vlong ev = EVEN_LANES, od = ODD_LANES;
            for (; k + VW <= r; k += VW) {   /* de-interleave VW complex numbers: 2 vectors */
                const double *pm = (const double *)(cm + k), *p0 = (const double *)(c0 + k),
                             *pp = (const double *)(cp + k);
                vd a0, a1, mr, mi, zr, zi, pr, pi;
                VLD(a0, pm); VLD(a1, pm + VW);
                mr = __builtin_shuffle(a0, a1, ev); mi = __builtin_shuffle(a0, a1, od);
                VLD(a0, p0); VLD(a1, p0 + VW);
                zr = __builtin_shuffle(a0, a1, ev); zi = __builtin_shuffle(a0, a1, od);
                VLD(a0, pp); VLD(a1, pp + VW);
                pr = __builtin_shuffle(a0, a1, ev); pi = __builtin_shuffle(a0, a1, od);
                SOLVED_B(vd, VST, mr, mi, zr, zi, pr, pi, k);
            }
#endif
            for (; k < r; ++k)
                SOLVED_B(double, ST_D, creal(cm[k]), cimag(cm[k]), creal(c0[k]), cimag(c0[k]),
                         creal(cp[k]), cimag(cp[k]), k);
#undef SOLVED_B
            /* t = b1 + 4 i w x2 - 2 Ct x2 and t = b0 + 2 i w x1 - 2 x2 - Ct x1 over all rp rows
             * (the pads: zeros); SV_T a vector of rows (or a row without GNU C vectors) */
#if COL_VEC
#define SV_T vd
#define SV_W VW
#define SV_LD(x, p) VLD(x, p)
#define SV_ST(p, x) VST(p, x)
#else
#define SV_T double
#define SV_W 1
#define SV_LD(x, p) ((x) = *(p))
#define SV_ST(p, x) (*(p) = (x))
#endif
            col_cmv(Rr, Ri, r, b2r, b2i, x2r, x2i);
            col_mv_pair(Ct, rp, rp, r, x2r, x2i, cr, ci);
            for (int j = 0; j < rp; j += SV_W) {
                SV_T br, bi, xr, xi, gr, gi;
                SV_LD(br, b1r + j); SV_LD(bi, b1i + j); SV_LD(xr, x2r + j); SV_LD(xi, x2i + j);
                SV_LD(gr, cr + j); SV_LD(gi, ci + j);
                SV_T t_r = br + 4.0 * w * xi - 2.0 * gr, t_i = bi - 4.0 * w * xr - 2.0 * gi;
                SV_ST(tr + j, t_r);
                SV_ST(ti + j, t_i);
            }
            col_cmv(Rr, Ri, r, tr, ti, x1r, x1i);
            col_mv_pair(Ct, rp, rp, r, x1r, x1i, cr, ci);
            for (int j = 0; j < rp; j += SV_W) {
                SV_T br, bi, xr, xi, zr, zi, gr, gi;
                SV_LD(br, b0r + j); SV_LD(bi, b0i + j); SV_LD(xr, x1r + j); SV_LD(xi, x1i + j);
                SV_LD(zr, x2r + j); SV_LD(zi, x2i + j); SV_LD(gr, cr + j); SV_LD(gi, ci + j);
                SV_T t_r = br + 2.0 * w * xi - 2.0 * zr - gr, t_i = bi - 2.0 * w * xr - 2.0 * zi - gi;
                SV_ST(tr + j, t_r);
                SV_ST(ti + j, t_i);
            }
#undef SV_T
#undef SV_W
#undef SV_LD
#undef SV_ST
            col_cmv(Rr, Ri, r, tr, ti, x0r, x0i);
            double ebr = creal(eb), ebi = cimag(eb), sh2 = sh * sh;
            /* the particular solution at s' = -sh (the step's start, e^{-i w sh}) taken off y,
             * and at s' = +sh (its end, e^{i w sh}) into ypend */
#define SOLVED_END(T, LD, ST, k)                                                            \
            do {                                                                            \
                T a0r, a0i, a1r, a1i, a2r, a2i, yd, yv;                                     \
                LD(a0r, x0r + (k)); LD(a0i, x0i + (k)); LD(a1r, x1r + (k));                 \
                LD(a1i, x1i + (k)); LD(a2r, x2r + (k)); LD(a2i, x2i + (k));                 \
                T dmr = a0r - a1r * sh + a2r * sh2, dmi = a0i - a1i * sh + a2i * sh2;       \
                T dpr = a0r + a1r * sh + a2r * sh2, dpi = a0i + a1i * sh + a2i * sh2;       \
                T vmr = -w * dmi + a1r - 2.0 * a2r * sh, vmi = w * dmr + a1i - 2.0 * a2i * sh; \
                T vpr = -w * dpi + a1r + 2.0 * a2r * sh, vpi = w * dpr + a1i + 2.0 * a2i * sh; \
                LD(yd, y + (k)); LD(yv, y + r + (k));                                       \
                yd -= dmr * ebr - dmi * ebi;                                                \
                yv -= vmr * ebr - vmi * ebi;                                                \
                ST(y + (k), yd); ST(y + r + (k), yv);                                       \
                T ed = dpr * ebr + dpi * ebi, ev_ = vpr * ebr + vpi * ebi; /* ef = conj(eb) */ \
                ST(ypend + (k), ed); ST(ypend + r + (k), ev_);                              \
            } while (0)
#define LD_D(x, p) ((x) = *(p))
            k = 0;
#if COL_VEC
            for (; k + VW <= r; k += VW) SOLVED_END(vd, VLD, VST, k);
#endif
            for (; k < r; ++k) SOLVED_END(double, LD_D, ST_D, k);
#undef SOLVED_END
#undef LD_D
#undef ST_D
        }
    }
    /* propagate with E at the mid-step speed, linear between propagator grid points */
    {
        hslot_t *hs = slot_for(in, h);
        if (!hs) goto done;
        double xe = Wm / m->dWe;
        int je = (int)floor(xe);
        double ue = xe - je;
        je += in->Je;
        /* near a nearly undamped critical too: with the carrier shifted there the particular
         * solution stays of the size of the response, so the interpolated E is consistent
         * enough with the exact resolvent (measured against E computed exactly at Wm: the
         * 5e6..5e8 N/m rows agree to 4 digits, at a fifth of the cost with 30 modes) */
        if (a != 0.0) {   /* the speed moves: (1 - ue) E_j y + ue E_j+1 y, E not formed */
            const double *Ea = E_at(in, hs, je), *Eb = Ea ? E_at(in, hs, je + 1) : NULL;
            if (!Eb) goto done;
            col_mv(Ea, Eb, 1.0 - ue, ue, n2, n2, n2, y, y1);   /* transposed (E_at): columns */
        } else {
            if (Wm != in->eW || h != in->eh) {   /* E(Wm) = (1 - ue) E_j + ue E_j+1, kept */
                const double *Ea = E_at(in, hs, je), *Eb = Ea ? E_at(in, hs, je + 1) : NULL;
                if (!Eb) goto done;
                size_t nn2 = (size_t)n2 * n2;
                for (size_t i = 0; i < nn2; ++i) in->Ecur[i] = Ea[i] + ue * (Eb[i] - Ea[i]);
                in->eW = Wm;
                in->eh = h;
            }
            col_mv(in->Ecur, NULL, 1.0, 0.0, n2, n2, n2, y, y1);   /* Ecur transposed (E_at) */
        }
    }
    if (ramp) for (int k = 0; k < r; ++k) y1[k] += p[k];
    if (a != 0.0 || win) vaxpy(y1, y1, 1.0, ypend, n2);
    /* angle, revolutions, keyphasor */
    double dth = W0 * h + 0.5 * a * h * h, th1 = th0 + dth;
    double rev = src[P_REV], kp = src[P_KP], t0 = src[P_T];
    if (th1 >= TWO_PI || th1 < 0.0) {
        double turns = floor(th1 / TWO_PI);
        double mark = TWO_PI * (turns > 0 ? turns : turns + 1);
        /* last crossing of th(s) = mark in (0, h]: 0.5 a s^2 + W0 s + (th0 - mark) = 0 */
        double s = NAN, c0 = th0 - mark;
        if (fabs(a) * h > 1e-12 * (fabs(W0) + 1e-300)) {
            double disc = W0 * W0 - 2.0 * a * c0;
            if (disc < 0) disc = 0;
            double sq = sqrt(disc), r1 = (-W0 + sq) / a, r2 = (-W0 - sq) / a;
            double best = -1;
            if (r1 >= -1e-15 * h && r1 <= h * (1 + 1e-12) && r1 > best) best = r1;
            if (r2 >= -1e-15 * h && r2 <= h * (1 + 1e-12) && r2 > best) best = r2;
            if (best >= 0) s = best;
        }
        if (!(s == s)) s = W0 != 0 ? -c0 / W0 : h;
        kp = t0 + s;
        rev += turns;
        th1 -= TWO_PI * turns;
        if (th1 >= TWO_PI || th1 < 0) th1 = 0.0;
    }
    if (ss_rows_at(in, win, W1, a, th1, in->wsd + 2 * (size_t)in->nrowp, in->wsd + 3 * (size_t)in->nrowp,
                   &d1, &v1) != RS_OK)
        goto done;
    double *z1 = dst + P_HDR;
    if (fz) {
        vaxpy(z1, y1, 1.0, d1, r);
        vaxpy(z1 + r, y1 + r, 1.0, v1, r);
    } else
        for (int k = 0; k < r; ++k) {
            double sd = d1[k], sv = v1[k];
            const double *srow = in->Srow + (size_t)k * nf;
            for (int f = 0; f < nf; ++f) { sd += srow[f] * F1[f]; sv += srow[f] * dF[f]; }
            z1[k] = y1[k] + sd;
            z1[r + k] = y1[r + k] + sv;
        }
    dst[P_T] = t0 + h;
    dst[P_TH] = th1;
    dst[P_REV] = rev;
    dst[P_KP] = kp;
    dst[P_W] = W1;
    dst[P_A] = a;
    make_outputs(in, d1, v1, F1, dF, fz, y1, iend, out, th1, kp, rev);
    rc = RS_OK;
done:
    return rc;
}

/* End of a step taken in pieces: the last piece's block (time point + z) becomes dst, at the
 * step's end time src + h. */
static int pieces_done(int rc, const double *last, const double *src, double h, size_t blk,
                       double *dst) {
    if (rc == RS_OK) {
        memcpy(dst, last, blk * sizeof(double));
        dst[P_T] = src[P_T] + h;
    }
    return rc;
}

/* advance() in n equal sub-steps when the speed changes by more than two table spacings in
 * the step (the quadratic envelope of the modal load then stays accurate near criticals). */
static int advance_sub(rs_instance *in, const double *src, double h, const double *inp,
                       const double *din, double *dst, double *out) {
    /* two spacings of the export's (finest) speed grid: measured, the local (adaptive)
     * spacing is not enough where nearly undamped criticals sit (5e8 N/m bearings, 30
     * modes: 0.62 % instead of 0.10 % through them at 100 Hz/s) */
    double dWmax = 2.0 * in->m->dW, dW = fabs(din[0]) * h, W1 = inp[0] + din[0] * h;
    double nsd = dW > dWmax ? ceil(dW / dWmax) : 1.0;
    if (din[0] != 0.0 && in_window(in, inp[0] < W1 ? inp[0] : W1, inp[0] < W1 ? W1 : inp[0])) {
        /* near a nearly undamped critical: keep the envelope's cubic term a h^2 / 8 below
         * 1e-6 (the resolvent there amplifies it by 1 / half-width) */
        double hs = sqrt(8e-6 / fabs(din[0]));
        if (h / hs > nsd) nsd = ceil(h / hs);
    }
    if (nsd <= 1.0) return advance(in, src, h, inp, din, dst, out);
    if (nsd > 100000) return fail(in, "speed derivative %g rad/s^2: a change of %g rad/s in one "
                                  "step is too fast to resolve", din[0], dW);
    int n = (int)nsd, nin = in->lay.n_in;
    size_t blk = P_HDR + 2 * (size_t)in->m->r;
    double hs = h / n;
    double *buf = in->wsub;
    double *a = buf, *b = buf + blk, *u = buf + 2 * blk;
    memcpy(a, src, blk * sizeof(double));
    int rc = RS_OK;
    for (int k = 0; k < n && rc == RS_OK; ++k) {
        for (int i = 0; i < nin; ++i) u[i] = inp[i] + din[i] * (k * hs);
        rc = advance(in, a, hs, u, din, b, out);
        double *t = a; a = b; b = t;
    }
    return pieces_done(rc, a, src, h, blk, dst);
}

/* ---- base motion without input derivatives: cubic Hermite of the (x, v) samples ----
 * A master that gives no derivatives samples the bearing bases (a pedestal's x and v) once
 * per step; held or linear between samples, the base displacement is off by ~h^2 x'' / 12
 * on average, which the stiff bearing turns into a force error ~k h^2 / (12 m_journal) of
 * the journal's inertia force (14 % for 5e6 N/m under ~3 kg at 1 ms).  With v the
 * derivative of x, the samples at both ends of a step define a cubic Hermite x(s) and its
 * derivative v(s): the re-done step follows it, the prediction continues it.  advance()
 * takes inputs linear within a step, so the cubic is followed by BASE_PIECES linear pieces
 * through its values (the input's mean error of (h / 8)^2 x'' / 12). */
enum { BASE_PIECES = 8 };

static int base_moving(const rs_instance *in, const double *u) {
    for (int k = 0; k < in->m->nb; ++k)
        for (int i = 2; i < 6; ++i)
            if (u[1 + 6 * k + i] != 0.0) return 1;
    return 0;
}

/* Cubic coefficients c[4 (2 k + a) + j] of the base displacement, axis a of bearing k, on
 * [0, dt] from the samples u0 (at 0) and u1 (at dt); u1 NULL: x0 + v0 s. */
static void base_hermite(const rs_instance *in, const double *u0, const double *u1, double dt,
                         double *c) {
    for (int k = 0; k < in->m->nb; ++k)
        for (int a = 0; a < 2; ++a) {
            const double x0 = u0[1 + 6 * k + 2 + a], v0 = u0[1 + 6 * k + 4 + a];
            double *q = c + 4 * (2 * k + a);
            q[0] = x0;
            q[1] = v0;
            q[2] = q[3] = 0.0;
            if (u1) {
                const double x1 = u1[1 + 6 * k + 2 + a], v1 = u1[1 + 6 * k + 4 + a];
                q[2] = (3.0 * (x1 - x0) / dt - 2.0 * v0 - v1) / dt;
                q[3] = (2.0 * (x0 - x1) / dt + v0 + v1) / (dt * dt);
            }
        }
}

/* The same cubics about s = dt (the prediction continues the last interval's cubic). */
static void base_shift(const rs_instance *in, const double *c, double dt, double *out) {
    for (int j = 0; j < 2 * in->m->nb; ++j) {
        const double *q = c + 4 * j;
        double *o = out + 4 * j;
        o[0] = q[0] + dt * (q[1] + dt * (q[2] + dt * q[3]));
        o[1] = q[1] + dt * (2.0 * q[2] + 3.0 * dt * q[3]);
        o[2] = q[2] + 3.0 * dt * q[3];
        o[3] = q[3];
    }
}

/* advance_sub over [0, h] with the speed and forces linear (inp + din s) and each base
 * displacement the cubic c (velocity its derivative), in BASE_PIECES linear pieces. */
static int advance_base(rs_instance *in, const double *src, double h, const double *inp,
                        const double *din, const double *c, double *dst, double *out) {
    int nin = in->lay.n_in, nb = in->m->nb;
    size_t blk = P_HDR + 2 * (size_t)in->m->r;
    double hs = h / BASE_PIECES;
    double *buf = in->wbase;
    double *a = buf, *b = buf + blk, *u = buf + 2 * blk, *du = u + nin;
    memcpy(a, src, blk * sizeof(double));
    int rc = RS_OK;
    for (int p = 0; p < BASE_PIECES && rc == RS_OK; ++p) {
        double s0 = p * hs, s1 = (p + 1) * hs;
        for (int i = 0; i < nin; ++i) { u[i] = inp[i] + din[i] * s0; du[i] = din[i]; }
        for (int k = 0; k < nb; ++k)
            for (int ax = 0; ax < 2; ++ax) {
                const double *q = c + 4 * (2 * k + ax);
                double x0 = q[0] + s0 * (q[1] + s0 * (q[2] + s0 * q[3]));
                double x1 = q[0] + s1 * (q[1] + s1 * (q[2] + s1 * q[3]));
                double v0 = q[1] + s0 * (2.0 * q[2] + 3.0 * s0 * q[3]);
                double v1 = q[1] + s1 * (2.0 * q[2] + 3.0 * s1 * q[3]);
                int ix = 1 + 6 * k + 2 + ax, iv = ix + 2;
                u[ix] = x0; du[ix] = (x1 - x0) / hs;
                u[iv] = v0; du[iv] = (v1 - v0) / hs;
            }
        rc = advance_sub(in, a, hs, u, du, b, out);
        double *t = a; a = b; b = t;
    }
    return pieces_done(rc, a, src, h, blk, dst);
}

static void add_noise(rs_instance *in, double *out) {
    double rms = in->par[24];
    if (rms <= 0) return;
    uint64_t s;
    memcpy(&s, in->st + F_RNG, sizeof s);
    for (int p = 0; p < 2 * in->m->np; ++p) out[p] += rms * rng_normal(&s);
    memcpy(in->st + F_RNG, &s, sizeof s);
}

static int check_inputs(rs_instance *in, const double *inputs, const double *dinputs) {
    int nin = in->lay.n_in;
    if (!inputs) return fail(in, "inputs: expected %d values, got none", nin);
    /* x * 0 is 0 for finite x and NaN for NaN and infinities: one test for all of them
     * (the loop below names the first that is not finite) */
    double z = 0.0;
    int i0 = 0;
#if COL_VEC
    {
        vd zv = {0}, x;
        for (; i0 + VW <= nin; i0 += VW) {
            VLD(x, inputs + i0);
            zv += x * 0.0;
            if (dinputs) {
                VLD(x, dinputs + i0);
                zv += x * 0.0;
            }
        }
        for (int l = 0; l < VW; ++l) z += zv[l];
    }
#endif
    for (int i = i0; i < nin; ++i) z += inputs[i] * 0.0 + (dinputs ? dinputs[i] * 0.0 : 0.0);
    if (z == 0.0) return RS_OK;
    for (int i = 0; i < nin; ++i) {
        if (!isfinite(inputs[i])) return fail(in, "input %d: expected a finite value, got %g", i, inputs[i]);
        if (dinputs && !isfinite(dinputs[i]))
            return fail(in, "input derivative %d: expected a finite value, got %g", i, dinputs[i]);
    }
    return RS_OK;
}

int rs_init(rs_instance *in, double t0, const double *inputs, const double *dinputs) {
#ifdef RS_AVX2_COPY
    if (use_avx2()) return rs_avx2_init(in, t0, inputs, dinputs);
#endif
    in->initialized = 0;
    if (!isfinite(t0)) return fail(in, "t0: expected a finite time, got %g", t0);
    if (check_inputs(in, inputs, dinputs) != RS_OK) return RS_ERROR;
    if (setup(in) != RS_OK) { free_derived(in); return RS_ERROR; }
    in->nseries = 0;
    const rs_model *m = in->m;
    int r = m->r, nf = 2 * m->nb, nin = in->lay.n_in;
    double *cur = in->st + in->o_cur;
    memset(in->st, 0, in->nst * sizeof(double));
    uint64_t seed = (uint64_t)in->par[25] * 0x2545F4914F6CDD1Dull + 12345u;
    memcpy(in->st + F_RNG, &seed, sizeof seed);
    /* the synchronous steady state at the initial speed (no acceleration term) */
    double a = 0.0;
    int steady_start = in->par[26] != 0;
    const double *d, *v;   /* steady rows (steady_rows; in a window filled into wsd) */
    double *F = rs_alloc((size_t)(2 * nf + 2 * r + 1) * sizeof(double));
    if (!F) return fail(in, "out of memory");
    double *dF = F + nf, *y = F + 2 * nf;
    eff_force(in, inputs, F);
    if (dinputs) eff_force(in, dinputs, dF); else for (int f = 0; f < nf; ++f) dF[f] = 0;
    int rc = RS_ERROR;
    /* the full model's steady state (also inside a window of an unresolved critical, where
     * the steps carry it in the modes) */
    double Ws = steady_start ? inputs[0] : 0.0;
    if (steady_rows(in, Ws, 0.0, 0.0, &d, &v) != RS_OK) goto out;
    cur[P_T] = t0; cur[P_TH] = 0; cur[P_REV] = 0; cur[P_KP] = t0; cur[P_W] = inputs[0]; cur[P_A] = a;
    double *z = cur + P_HDR;
    for (int k = 0; k < r; ++k) {
        double sd = d[k], sv = steady_start ? v[k] : 0.0;
        const double *srow = in->Srow + (size_t)k * nf;
        for (int f = 0; f < nf; ++f) sd += srow[f] * F[f];   /* static, at rest */
        z[k] = sd;
        z[r + k] = sv;
    }
    /* outputs: transient y = z - steady(W0, a, 0) - static */
    if (ss_rows_at(in, in_window(in, inputs[0], inputs[0]), inputs[0], a, 0.0, in->wsd,
                   in->wsd + in->nrowp, &d, &v) != RS_OK)
        goto out;
    for (int k = 0; k < r; ++k) {
        double sd = d[k], sv = v[k];
        const double *srow = in->Srow + (size_t)k * nf;
        for (int f = 0; f < nf; ++f) { sd += srow[f] * F[f]; sv += srow[f] * dF[f]; }
        y[k] = z[k] - sd;
        y[r + k] = z[r + k] - sv;
    }
    make_outputs(in, d, v, F, dF, all_zero(F, nf) && all_zero(dF, nf), y, inputs,
                 in->st + in->o_out, 0.0, t0, 0.0);
    memcpy(in->st + in->o_inb, inputs, (size_t)nin * sizeof(double));
    if (dinputs) memcpy(in->st + in->o_slb, dinputs, (size_t)nin * sizeof(double));
    in->st[F_PENDING] = 0;
    add_noise(in, in->st + in->o_out);
    in->initialized = 1;
    rc = RS_OK;
out:
    rs_dealloc(F);
    return rc;
}

int rs_step(rs_instance *in, double t, double h, const double *inputs, const double *dinputs) {
#ifdef RS_AVX2_COPY
    if (use_avx2()) return rs_avx2_step(in, t, h, inputs, dinputs);
#endif
    if (!in->initialized) return fail(in, "rs_step: call rs_init first");
    if (!(h > 0 && isfinite(h))) return fail(in, "step: expected a finite step > 0 s, got %g", h);
    if (!isfinite(t)) return fail(in, "t: expected a finite time, got %g", t);
    if (check_inputs(in, inputs, dinputs) != RS_OK) return RS_ERROR;
    int r = in->m->r, nin = in->lay.n_in, nout = in->lay.n_out;
    size_t blk = P_HDR + 2 * r;
    double *cur = in->st + in->o_cur, *base = in->st + in->o_base;
    double *inb = in->st + in->o_inb, *slb = in->st + in->o_slb;
    double tc = cur[P_T];
    if (fabs(t - tc) > 1e-9 * (fabs(tc) + h))
        return fail(in, "t: expected the current time %.17g s, got %.17g", tc, t);
    /* scratch copies: the state changes only when everything succeeded */
    size_t ncub = 8 * (size_t)in->m->nb;   /* base cubics: 4 coefficients per axis */
    double *tmp = in->wstep;
    double *c1 = tmp, *c2 = tmp + blk, *slope = tmp + 2 * blk, *scr = slope + nin,
           *out = scr + nin, *cub = out + nout, *cubp = cub + ncub;
    memcpy(c1, cur, blk * sizeof(double));
    int rc = RS_ERROR;
    int pending = in->st[F_PENDING] != 0;
    /* base motion without derivatives: cubic Hermite of the samples (base_hermite) */
    int redo_moving = pending && (base_moving(in, inputs) || base_moving(in, inb));
    int moving = !dinputs && (redo_moving || base_moving(in, inputs));
    if (pending) {
        /* the previous step was a prediction from base: correct it now that the sample at
         * its end is known (inputs linear between the samples: the angle is the
         * trapezoidal integral of the speed samples; a moving base: the cubic Hermite of
         * its displacement and velocity samples) */
        double dt = tc - base[P_T];
        int same = !redo_moving;
        for (int i = 0; i < nin; ++i) {
            slope[i] = (inputs[i] - inb[i]) / dt;
            double pred = inb[i] + slb[i] * dt;
            if (fabs(inputs[i] - pred) > 1e-12 * (fabs(inputs[i]) + fabs(pred)) + 1e-300) same = 0;
        }
        if (redo_moving) {
            base_hermite(in, inb, inputs, dt, cub);
            base_shift(in, cub, dt, cubp);
        }
        if (!same) {
            if ((redo_moving ? advance_base(in, base, dt, inb, slope, cub, c1, out)
                             : advance_sub(in, base, dt, inb, slope, c1, out)) != RS_OK)
                goto done;
            c1[P_T] = tc;
            /* a mark already published stays as published (hosts read a changed keyphasor
             * time as a new mark); the correction moves it by at most its angle change over
             * the speed, a fraction of a microsecond */
            if (c1[P_REV] == cur[P_REV]) c1[P_KP] = cur[P_KP];
        } else
            memcpy(slope, slb, (size_t)nin * sizeof(double));
    } else
        memcpy(slope, slb, (size_t)nin * sizeof(double));
    const double *use = dinputs ? dinputs : slope;
    /* A continuous speed (a ramp given with its derivative, or samples): the speed at this
     * step's start is the last step's end speed up to the master's rounding of its samples;
     * take that one, so that the rows computed at the last step's end serve again (steady,
     * sweep_series, modal_load).  The speed then follows the state's running sum of the ramp,
     * never more than 4 eps from the samples (a sample further off is taken as given).  The
     * choice depends on the state and the inputs only, so replays from a saved state repeat. */
    double w_end = c1[P_W];   /* the last step's end speed, as advanced (or re-done above) */
    if (fabs(inputs[0] - w_end) <= 4.0 * DBL_EPSILON * fabs(inputs[0]) && inputs[0] != w_end) {
        memcpy(scr, inputs, (size_t)nin * sizeof(double));
        scr[0] = w_end;
        inputs = scr;
    }
    if (moving) {
        if (!pending) base_hermite(in, inputs, NULL, h, cubp);
        if (advance_base(in, c1, h, inputs, use, cubp, c2, out) != RS_OK) goto done;
    } else if (advance_sub(in, c1, h, inputs, use, c2, out) != RS_OK) goto done;
    /* commit */
    if (dinputs) {
        in->st[F_PENDING] = 0;
        vaxpy(inb, inputs, h, dinputs, nin);
        memcpy(slb, dinputs, (size_t)nin * sizeof(double));
    } else {
        in->st[F_PENDING] = 1;
        memcpy(base, c1, blk * sizeof(double));
        memcpy(inb, inputs, (size_t)nin * sizeof(double));
        memcpy(slb, slope, (size_t)nin * sizeof(double));
    }
    memcpy(cur, c2, blk * sizeof(double));
    memcpy(in->st + in->o_out, out, (size_t)nout * sizeof(double));
    add_noise(in, in->st + in->o_out);
    rc = RS_OK;
done:
    return rc;
}

const double *rs_outputs(const rs_instance *in) { return in->st + in->o_out; }

int rs_table_entries(const rs_instance *in) {
    int n = 0;
    if (in && in->X)
        for (int j = 0; j <= 2 * in->J; ++j) n += in->X[j] != NULL;
    return n;
}

long rs_sweep_series_steps(const rs_instance *in) { return in ? in->nseries : 0; }

int rs_set_sweep_series(rs_instance *in, int on) {
    if (!in) return RS_ERROR;
    in->series = on != 0;
    return RS_OK;
}

long rs_propagator_exps(const rs_instance *in) { return in ? in->nexp : 0; }

int rs_propagator_fill(const rs_instance *in, double h) {
    return in && in->Gr && h > 0.0 ? fill_factor(in, h) : 0;
}

int rs_set_propagator_fill(rs_instance *in, int on) {
    if (!in) return RS_ERROR;
    if ((on != 0) != in->pfill)   /* the propagators built so far belong to the other rule */
        free_propagators(in);
    in->pfill = on != 0;
    return RS_OK;
}

double rs_time(const rs_instance *in) { return in->st[in->o_cur + P_T]; }

/* State bytes: magic, size, model hash (16 chars), initialized flag, then the doubles. */
size_t rs_state_size(const rs_instance *in) { return 4 + 4 + 16 + 8 + in->nst * sizeof(double); }

int rs_get_state(const rs_instance *in, void *buf, size_t size) {
    if (size < rs_state_size(in)) {
        snprintf(((rs_instance *)in)->err, ERRLEN, "get_state: buffer of %zu bytes, expected %zu",
                 size, rs_state_size(in));
        return RS_ERROR;
    }
    unsigned char *p = buf;
    uint32_t magic = STATE_MAGIC, n = (uint32_t)in->nst;
    double init = in->initialized;
    memcpy(p, &magic, 4);
    memcpy(p + 4, &n, 4);
    memcpy(p + 8, in->m->hash, 16);
    memcpy(p + 24, &init, 8);
    memcpy(p + 32, in->st, in->nst * sizeof(double));
    return RS_OK;
}

int rs_set_state(rs_instance *in, const void *buf, size_t size) {
    const unsigned char *p = buf;
    uint32_t magic, n;
    if (size != rs_state_size(in))
        return fail(in, "set_state: %zu bytes, expected %zu", size, rs_state_size(in));
    memcpy(&magic, p, 4);
    memcpy(&n, p + 4, 4);
    if (magic != STATE_MAGIC || n != in->nst || memcmp(p + 8, in->m->hash, 16) != 0)
        return fail(in, "set_state: the state belongs to another model or is not a rotorstep state");
    double init;
    memcpy(&init, p + 24, 8);
    if (init != 0 && !in->initialized)
        return fail(in, "set_state: call rs_init on this instance first (the tables depend on its parameters)");
    memcpy(in->st, p + 32, in->nst * sizeof(double));
    return RS_OK;
}
