/*
 * A plain C co-simulation master for the native FMUs, FMI 2.0 and 3.0, Linux and Windows
 * (test program; cross-compiled with mingw-w64 and run under Wine for win64).
 *
 *   native_host <2|3> <unzipped fmu dir> <model identifier> <token> <n_steps> <h> [settings]
 *
 * settings:  r<vr>=<v>          set a Float64/Real before initialisation
 *            i<vr>=<v>          set an Int32/Integer before initialisation
 *            b<vr>=<v>          set a Boolean before initialisation
 *            u<vr>=<v0>,<slope> a Real input, set to v0 + slope t before every step
 *            d<vr>=<dvr>        ... and its derivative `slope` given too (FMI 2:
 *                               fmi2SetRealInputDerivatives; FMI 3: the der() input dvr)
 *            o<vr>              a Real output printed after every step
 *            n<vr>              an Integer output printed after every step
 *            q                  quiet: outputs read after every step but not printed
 *
 * It loads binaries/<platform>/<id>.so|.dll (nothing preloaded), instantiates with the
 * token (FMI 2: resource URI with %XX escapes; FMI 3: resource path), initialises, runs
 * n_steps steps reading every listed output after each, then checks what FMI promises:
 *   replay_max_diff     FMU state saved half way, restored at the end, second half replayed
 *   serial_max_diff     the same through serialize / deserialize
 *   bad_token           instantiation with a wrong token (expected: null)
 *   nan_status          setting the first input to NaN (expected 3 = Error)
 *   step_after_error    doStep after that error (expected 3: refused)
 *   recover_status      restoring the saved state after the error (0), then
 *   step_after_recover  doStep (0)
 *   last_ok_after_run   lastSuccessfulTime after the last step of the run
 *   bad_step_status     a doStep with h = -1 (expected 3), then
 *   last_successful     lastSuccessfulTime reported by it (FMI 3; FMI 2 allows no query in
 *                       state Error: nan)
 *   step_after_term     doStep after terminate (expected 3)
 *   double_free=ok      the instance freed twice
 *   wall_s, cpu_s       wall and process CPU time of the n_steps loop (s)
 * Output: "step,<t>,<values...>" lines, then "key=value" lines.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if defined(_WIN32)
#include <windows.h>
#include <shellapi.h>
#else
#include <dlfcn.h>
#endif

#include "fmi2Functions.h"
#undef FMI2_Export
#include "fmi3Functions.h"

#define MAXV 256

static double now_s(void) {
#if defined(_WIN32)
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
#endif
}

static void *lib;
/* FMI functions by name, each looked up in the library once (as hosts resolve them at load;
 * a dlsym per call cost ~2k instructions per step of the benchmark's run-up), then found
 * again by the address of the name's literal (open addressing: a scan of the names cost
 * ~50 instructions per call). */
#define NSYM 128
static struct { const char *name; void *p; } syms[NSYM];
static void *sym(const char *name) {
    size_t k = ((size_t)name >> 3) % NSYM;
    while (syms[k].name && syms[k].name != name) k = (k + 1) % NSYM;
    if (syms[k].name) return syms[k].p;
#if defined(_WIN32)
    void *p = (void *)GetProcAddress((HMODULE)lib, name);
#else
    void *p = dlsym(lib, name);
#endif
    if (!p) {
        fprintf(stderr, "missing %s\n", name);
        exit(2);
    }
    syms[k].name = name;     /* 39 names used: the table never fills */
    syms[k].p = p;
    return p;
}

static int load(const char *path) {
    memset(syms, 0, sizeof syms);
#if defined(_WIN32)
    int nw = MultiByteToWideChar(CP_UTF8, 0, path, -1, NULL, 0);
    wchar_t *w = malloc((size_t)nw * sizeof *w);
    MultiByteToWideChar(CP_UTF8, 0, path, -1, w, nw);
    lib = (void *)LoadLibraryW(w);
    free(w);
    if (!lib) fprintf(stderr, "LoadLibrary %s failed: %lu\n", path, GetLastError());
#else
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) fprintf(stderr, "dlopen: %s\n", dlerror());
#endif
    return lib != NULL;
}

/* ---- loggers ------------------------------------------------------------------------- */
static void log2cb(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    char buf[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("log,%s,%d,%s,%s\n", name ? name : "", (int)status, category ? category : "",
           buf);
}

static void log3cb(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    printf("log,,%d,%s,%s\n", (int)status, category ? category : "", message);
}

/* ---- a version-independent view of the FMU ------------------------------------------- */
typedef struct {
    int v;
    void *c;
    /* FMI 2 */
    fmi2CallbackFunctions cb;
} host;

static int vr_r[MAXV], n_r, vr_i[MAXV], n_i, vr_b[MAXV], n_b, vr_u[MAXV], vr_du[MAXV],
    has_du[MAXV], n_u, out_r[MAXV], n_or, out_n[MAXV], n_on;
static double val_r[MAXV], u0[MAXV], slope[MAXV];
static int val_i[MAXV], val_b[MAXV];

static int set_real(host *H, unsigned vr, double v) {
    if (H->v == 2) return ((fmi2SetRealTYPE *)sym("fmi2SetReal"))(H->c, &vr, 1, &v);
    return ((fmi3SetFloat64TYPE *)sym("fmi3SetFloat64"))(H->c, &vr, 1, &v, 1);
}

static int get_reals(host *H, const unsigned *vr, size_t n, double *v) {
    if (H->v == 2) return ((fmi2GetRealTYPE *)sym("fmi2GetReal"))(H->c, vr, n, v);
    return ((fmi3GetFloat64TYPE *)sym("fmi3GetFloat64"))(H->c, vr, n, v, n);
}

static int get_ints(host *H, const unsigned *vr, size_t n, int *v) {
    if (H->v == 2) return ((fmi2GetIntegerTYPE *)sym("fmi2GetInteger"))(H->c, vr, n, v);
    return ((fmi3GetInt32TYPE *)sym("fmi3GetInt32"))(H->c, vr, n, v, n);
}

static void *instantiate(host *H, const char *dir, const char *id, const char *token) {
    char res[8192];
    if (H->v == 2) {
        /* file URI with every byte outside the unreserved set %-escaped */
        const char *hex = "0123456789ABCDEF";
        size_t k = (size_t)snprintf(res, sizeof res, "file://");
        if (dir[0] != '/') res[k++] = '/';      /* file:///C:/... */
        for (const unsigned char *p = (const unsigned char *)dir; *p && k + 4 < sizeof res;
             p++) {
            unsigned char ch = *p == '\\' ? '/' : *p;
            if ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                (ch >= '0' && ch <= '9') || strchr("-._~/:", ch)) {
                res[k++] = (char)ch;
            } else {
                res[k++] = '%';
                res[k++] = hex[ch >> 4];
                res[k++] = hex[ch & 15];
            }
        }
        snprintf(res + k, sizeof res - k, "/resources");
        H->cb.logger = log2cb;
        H->cb.allocateMemory = calloc;
        H->cb.freeMemory = free;
        return ((fmi2InstantiateTYPE *)sym("fmi2Instantiate"))(id, fmi2CoSimulation, token,
                                                                res, &H->cb, 0, 0);
    }
    snprintf(res, sizeof res, "%s/resources/", dir);
    return ((fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation"))(
        id, token, res, 0, 0, 0, 0, NULL, 0, NULL, log3cb, NULL);
}

static void free_instance(host *H) {
    if (H->v == 2) ((fmi2FreeInstanceTYPE *)sym("fmi2FreeInstance"))(H->c);
    else ((fmi3FreeInstanceTYPE *)sym("fmi3FreeInstance"))(H->c);
}

static int initialise(host *H) {
    int st = 0, s;
    if (H->v == 2) {
        s = ((fmi2SetupExperimentTYPE *)sym("fmi2SetupExperiment"))(H->c, 0, 0.0, 0.0, 0, 0.0);
        st = s > st ? s : st;
        s = ((fmi2EnterInitializationModeTYPE *)sym("fmi2EnterInitializationMode"))(H->c);
    } else {
        s = ((fmi3EnterInitializationModeTYPE *)sym("fmi3EnterInitializationMode"))(
            H->c, 0, 0.0, 0.0, 0, 0.0);
    }
    st = s > st ? s : st;
    for (int j = 0; j < n_r; j++) {
        s = set_real(H, (unsigned)vr_r[j], val_r[j]);
        st = s > st ? s : st;
    }
    for (int j = 0; j < n_i; j++) {
        unsigned vr = (unsigned)vr_i[j];
        s = H->v == 2 ? ((fmi2SetIntegerTYPE *)sym("fmi2SetInteger"))(H->c, &vr, 1, &val_i[j])
                      : ((fmi3SetInt32TYPE *)sym("fmi3SetInt32"))(H->c, &vr, 1, &val_i[j], 1);
        st = s > st ? s : st;
    }
    for (int j = 0; j < n_b; j++) {
        unsigned vr = (unsigned)vr_b[j];
        if (H->v == 2) {
            fmi2Boolean b = val_b[j];
            s = ((fmi2SetBooleanTYPE *)sym("fmi2SetBoolean"))(H->c, &vr, 1, &b);
        } else {
            fmi3Boolean b = val_b[j] != 0;
            s = ((fmi3SetBooleanTYPE *)sym("fmi3SetBoolean"))(H->c, &vr, 1, &b, 1);
        }
        st = s > st ? s : st;
    }
    for (int j = 0; j < n_u; j++) {
        s = set_real(H, (unsigned)vr_u[j], u0[j]);
        st = s > st ? s : st;
    }
    s = H->v == 2 ? ((fmi2ExitInitializationModeTYPE *)sym("fmi2ExitInitializationMode"))(H->c)
                  : ((fmi3ExitInitializationModeTYPE *)sym("fmi3ExitInitializationMode"))(H->c);
    return s > st ? s : st;
}

/* inputs at t (and derivatives), then one step */
static int step(host *H, double t, double h, double *last_ok) {
    for (int j = 0; j < n_u; j++) {
        set_real(H, (unsigned)vr_u[j], u0[j] + slope[j] * t);
        if (has_du[j]) {
            if (H->v == 2) {
                unsigned vr = (unsigned)vr_u[j];
                fmi2Integer order = 1;
                ((fmi2SetRealInputDerivativesTYPE *)sym("fmi2SetRealInputDerivatives"))(
                    H->c, &vr, 1, &order, &slope[j]);
            } else {
                set_real(H, (unsigned)vr_du[j], slope[j]);
            }
        }
    }
    if (H->v == 2) {
        int s = ((fmi2DoStepTYPE *)sym("fmi2DoStep"))(H->c, t, h, 1);
        if (last_ok)
            ((fmi2GetRealStatusTYPE *)sym("fmi2GetRealStatus"))(H->c, fmi2LastSuccessfulTime,
                                                                last_ok);
        return s;
    }
    fmi3Boolean ev, term, early;
    double lst = NAN;
    int s = ((fmi3DoStepTYPE *)sym("fmi3DoStep"))(H->c, t, h, 1, &ev, &term, &early, &lst);
    if (last_ok) *last_ok = lst;
    return s;
}

static int get_state(host *H, void **state) {
    return H->v == 2 ? ((fmi2GetFMUstateTYPE *)sym("fmi2GetFMUstate"))(H->c, state)
                     : ((fmi3GetFMUStateTYPE *)sym("fmi3GetFMUState"))(H->c, state);
}
static int set_state(host *H, void *state) {
    return H->v == 2 ? ((fmi2SetFMUstateTYPE *)sym("fmi2SetFMUstate"))(H->c, state)
                     : ((fmi3SetFMUStateTYPE *)sym("fmi3SetFMUState"))(H->c, state);
}
static void free_state(host *H, void **state) {
    if (H->v == 2) ((fmi2FreeFMUstateTYPE *)sym("fmi2FreeFMUstate"))(H->c, state);
    else ((fmi3FreeFMUStateTYPE *)sym("fmi3FreeFMUState"))(H->c, state);
}
/* serialize, then deserialize into a new state object */
static void *round_trip(host *H, void *state) {
    size_t size = 0;
    void *copy = NULL;
    if (H->v == 2) {
        ((fmi2SerializedFMUstateSizeTYPE *)sym("fmi2SerializedFMUstateSize"))(H->c, state, &size);
        char *buf = malloc(size);
        ((fmi2SerializeFMUstateTYPE *)sym("fmi2SerializeFMUstate"))(H->c, state, buf, size);
        ((fmi2DeSerializeFMUstateTYPE *)sym("fmi2DeSerializeFMUstate"))(H->c, buf, size, &copy);
        free(buf);
    } else {
        ((fmi3SerializedFMUStateSizeTYPE *)sym("fmi3SerializedFMUStateSize"))(H->c, state, &size);
        unsigned char *buf = malloc(size);
        ((fmi3SerializeFMUStateTYPE *)sym("fmi3SerializeFMUState"))(H->c, state, buf, size);
        ((fmi3DeserializeFMUStateTYPE *)sym("fmi3DeserializeFMUState"))(H->c, buf, size, &copy);
        free(buf);
    }
    return copy;
}

static double replay(host *H, void *state, int from, int n_steps, double h, const double *first) {
    double max_diff = -1.0, vals[MAXV];
    if (!state || set_state(H, state) != 0) return max_diff;
    max_diff = 0.0;
    for (int k = from; k < n_steps; k++) {
        step(H, k * h, h, NULL);
        get_reals(H, (const unsigned *)out_r, (size_t)n_or, vals);
        for (int j = 0; j < n_or; j++) {
            double d = fabs(vals[j] - first[(size_t)k * (size_t)n_or + (size_t)j]);
            if (d > max_diff) max_diff = d;
        }
    }
    return max_diff;
}

static int run(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: native_host 2|3 dir id token n_steps h [settings]\n");
        return 2;
    }
    host H = {0};
    int quiet = 0;
    H.v = atoi(argv[1]);
    const char *dir = argv[2], *id = argv[3], *token = argv[4];
    int n_steps = atoi(argv[5]);
    double h = atof(argv[6]);
    for (int a = 7; a < argc; a++) {
        char kind = argv[a][0];
        int vr = atoi(argv[a] + 1);
        const char *eq = strchr(argv[a], '=');
        if (kind == 'r' && eq && n_r < MAXV) vr_r[n_r] = vr, val_r[n_r++] = atof(eq + 1);
        else if (kind == 'i' && eq && n_i < MAXV) vr_i[n_i] = vr, val_i[n_i++] = atoi(eq + 1);
        else if (kind == 'b' && eq && n_b < MAXV) vr_b[n_b] = vr, val_b[n_b++] = atoi(eq + 1);
        else if (kind == 'u' && eq && n_u < MAXV) {
            vr_u[n_u] = vr;
            u0[n_u] = atof(eq + 1);
            const char *comma = strchr(eq, ',');
            slope[n_u++] = comma ? atof(comma + 1) : 0.0;
        } else if (kind == 'd' && eq) {
            for (int j = 0; j < n_u; j++)
                if (vr_u[j] == vr) has_du[j] = 1, vr_du[j] = atoi(eq + 1);
        } else if (kind == 'o' && n_or < MAXV) out_r[n_or++] = vr;
        else if (kind == 'n' && n_on < MAXV) out_n[n_on++] = vr;
        else if (kind == 'q') quiet = 1;
    }
    char path[8192];
    const char *platform = H.v == 2 ?
#if defined(_WIN32)
        "win64" : "x86_64-windows";
    snprintf(path, sizeof path, "%s/binaries/%s/%s.dll", dir, platform, id);
#else
        "linux64" : "x86_64-linux";
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", dir, platform, id);
#endif
    if (!load(path)) return 2;
    printf("version=%s\n", H.v == 2 ? ((fmi2GetVersionTYPE *)sym("fmi2GetVersion"))()
                                     : ((fmi3GetVersionTYPE *)sym("fmi3GetVersion"))());
    H.c = instantiate(&H, dir, id, "{00000000-0000-0000-0000-000000000000}");
    printf("bad_token=%s\n", H.c ? "accepted" : "null");
    if (H.c) free_instance(&H);
    H.c = instantiate(&H, dir, id, token);
    if (!H.c) {
        printf("instantiate=failed\n");
        return 1;
    }
    printf("init_status=%d\n", initialise(&H));
    int half = n_steps / 2, step_errors = 0;
    void *state = NULL;
    double *first = calloc((size_t)(n_steps + 1) * (size_t)(n_or + 1), sizeof(double));
    double vals[MAXV];
    int ivals[MAXV];
    double last_ok = NAN, t0 = now_s();
    clock_t c0 = clock();
    for (int k = 0; k < n_steps; k++) {
        if (k == half && get_state(&H, &state) != 0) printf("get_state=failed\n");
        if (step(&H, k * h, h, &last_ok) != 0) step_errors++;
        get_reals(&H, (const unsigned *)out_r, (size_t)n_or, vals);
        get_ints(&H, (const unsigned *)out_n, (size_t)n_on, ivals);
        memcpy(first + (size_t)k * (size_t)n_or, vals, (size_t)n_or * sizeof(double));
        if (quiet) continue;
        printf("step,%.17g", (k + 1) * h);
        for (int j = 0; j < n_or; j++) printf(",%.17g", vals[j]);
        for (int j = 0; j < n_on; j++) printf(",%d", ivals[j]);
        printf("\n");
    }
    printf("wall_s=%.9g\n", now_s() - t0);
    printf("cpu_s=%.9g\n", (double)(clock() - c0) / CLOCKS_PER_SEC);
    printf("step_errors=%d\n", step_errors);
    printf("last_ok_after_run=%.17g\n", last_ok);
    void *copy = state ? round_trip(&H, state) : NULL;
    printf("replay_max_diff=%.17g\n", replay(&H, state, half, n_steps, h, first));
    printf("serial_max_diff=%.17g\n", replay(&H, copy, half, n_steps, h, first));
    /* errors and recovery */
    last_ok = NAN;
    printf("bad_step_status=%d\n", step(&H, n_steps * h, -1.0, &last_ok));
    printf("last_successful=%.17g\n", last_ok);
    printf("recover_status=%d\n", set_state(&H, state));
    if (n_u > 0) {
        printf("nan_status=%d\n", set_real(&H, (unsigned)vr_u[0], NAN));
        printf("step_after_error=%d\n", step(&H, half * h, h, NULL));
        printf("recover_status=%d\n", set_state(&H, state));
        n_u = 0;     /* no more input sets */
        printf("step_after_recover=%d\n", step(&H, half * h, h, NULL));
    }
    free_state(&H, &state);
    free_state(&H, &copy);
    printf("terminate_status=%d\n",
           H.v == 2 ? ((fmi2TerminateTYPE *)sym("fmi2Terminate"))(H.c)
                    : ((fmi3TerminateTYPE *)sym("fmi3Terminate"))(H.c));
    printf("step_after_term=%d\n", step(&H, (half + 1) * h, h, NULL));
    free_instance(&H);
    free_instance(&H);
    printf("double_free=ok\n");
    free(first);
    fflush(stdout);
    return 0;
}

#if defined(_WIN32)
int main(void) {
    /* UTF-8 arguments whatever the code page */
    int argc;
    wchar_t **wargv = CommandLineToArgvW(GetCommandLineW(), &argc);
    char **argv = calloc((size_t)argc + 1, sizeof *argv);
    for (int i = 0; i < argc; i++) {
        int n = WideCharToMultiByte(CP_UTF8, 0, wargv[i], -1, NULL, 0, NULL, NULL);
        argv[i] = malloc((size_t)n);
        WideCharToMultiByte(CP_UTF8, 0, wargv[i], -1, argv[i], n, NULL, NULL);
    }
    return run(argc, argv);
}
#else
int main(int argc, char **argv) { return run(argc, argv); }
#endif
