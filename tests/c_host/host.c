/*
 * A plain C co-simulation master for the RotorBearing FMU (test program).
 *
 *   host <unzipped fmu dir> <n_steps> <step_s> <speed_rad_s> [settings...]
 *
 * settings:  r<vr>=<value>   set a Real before initialisation
 *            i<vr>=<value>   set an Integer before initialisation
 *            o<vr>           a Real output printed after every step
 *            n<vr>           an Integer output printed after every step
 *
 * It dlopens binaries/linux64/RotorBearing.so (nothing preloaded, no environment set up),
 * runs instantiate, setupExperiment, enter/exitInitializationMode, n_steps doSteps with
 * the speed input (value reference 'speed' given as r-setting "s<vr>" is not needed: the
 * speed input is the first Real set with prefix 'S'), then
 *   - saves the FMU state half way and, at the end, restores it and replays the second
 *     half, reporting the largest difference ("replay_max_diff");
 *   - sets the speed to NaN and reports the status ("nan_status");
 *   - terminates and frees, reporting the statuses.
 * Output: "step,<t>,<values...>" lines, then "key=value" lines.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String,
                   ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    char buf[16384];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("log,%s,%d,%s,%s\n", name, (int)status, category ? category : "", buf);
}

#define MAXV 64
static fmi2ValueReference out_r[MAXV], out_i[MAXV];
static int n_out_r = 0, n_out_i = 0;

typedef fmi2Status (*GetR)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*GetI)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
typedef fmi2Status (*SetR)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*SetI)(fmi2Component, const fmi2ValueReference *, size_t,
                           const fmi2Integer *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "missing %s\n", name);
        exit(2);
    }
    return p;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: host dir n_steps step speed [settings]\n");
        return 2;
    }
    const char *dir = argv[1];
    int n_steps = atoi(argv[2]);
    double h = atof(argv[3]);
    double speed = atof(argv[4]);
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/RotorBearing.so", dir);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean) =
        sym(lib, "fmi2Instantiate");
    fmi2Status (*setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                        fmi2Real) = sym(lib, "fmi2SetupExperiment");
    fmi2Status (*enter)(fmi2Component) = sym(lib, "fmi2EnterInitializationMode");
    fmi2Status (*exit_)(fmi2Component) = sym(lib, "fmi2ExitInitializationMode");
    fmi2Status (*terminate)(fmi2Component) = sym(lib, "fmi2Terminate");
    void (*free_)(fmi2Component) = sym(lib, "fmi2FreeInstance");
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *) = sym(lib, "fmi2GetFMUstate");
    fmi2Status (*set_state)(fmi2Component, fmi2FMUstate) = sym(lib, "fmi2SetFMUstate");
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *) = sym(lib, "fmi2FreeFMUstate");
    GetR get_r = sym(lib, "fmi2GetReal");
    GetI get_i = sym(lib, "fmi2GetInteger");
    SetR set_r = sym(lib, "fmi2SetReal");
    SetI set_i = sym(lib, "fmi2SetInteger");
    DoStep do_step = sym(lib, "fmi2DoStep");
    const char *(*version)(void) = sym(lib, "fmi2GetVersion");
    printf("version=%s\n", version());

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("chost", fmi2CoSimulation, "", uri, &cb, 0, 0);
    if (!c) {
        printf("instantiate=failed\n");
        return 1;
    }
    fmi2ValueReference vr_speed = 0;
    int have_speed = 0;
    printf("setup_status=%d\n", setup(c, 0, 0.0, 0.0, 0, 0.0));
    printf("enter_status=%d\n", enter(c));
    for (int a = 5; a < argc; a++) {
        char kind = argv[a][0];
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[a] + 1, NULL, 10);
        const char *eq = strchr(argv[a], '=');
        if (kind == 'r' && eq) {
            fmi2Real v = atof(eq + 1);
            set_r(c, &vr, 1, &v);
        } else if (kind == 'i' && eq) {
            fmi2Integer v = atoi(eq + 1);
            set_i(c, &vr, 1, &v);
        } else if (kind == 'S') {
            vr_speed = vr;
            have_speed = 1;
        } else if (kind == 'o' && n_out_r < MAXV) {
            out_r[n_out_r++] = vr;
        } else if (kind == 'n' && n_out_i < MAXV) {
            out_i[n_out_i++] = vr;
        }
    }
    if (!have_speed) {
        fprintf(stderr, "no S<vr> setting for the speed input\n");
        return 2;
    }
    set_r(c, &vr_speed, 1, &speed);
    printf("exit_status=%d\n", exit_(c));

    int half = n_steps / 2;
    fmi2FMUstate state = NULL;
    double *first = calloc((size_t)(n_steps + 1) * (size_t)(n_out_r + 1), sizeof(double));
    int step_errors = 0;
    fmi2Real vals[MAXV];
    fmi2Integer ivals[MAXV];
    for (int k = 0; k < n_steps; k++) {
        if (k == half && get_state(c, &state) != fmi2OK) printf("get_state=failed\n");
        set_r(c, &vr_speed, 1, &speed);
        if (do_step(c, k * h, h, 1) != fmi2OK) step_errors++;
        get_r(c, out_r, (size_t)n_out_r, vals);
        get_i(c, out_i, (size_t)n_out_i, ivals);
        printf("step,%.17g", (k + 1) * h);
        for (int j = 0; j < n_out_r; j++) {
            printf(",%.17g", vals[j]);
            first[(size_t)k * (size_t)n_out_r + (size_t)j] = vals[j];
        }
        for (int j = 0; j < n_out_i; j++) printf(",%d", ivals[j]);
        printf("\n");
    }
    printf("step_errors=%d\n", step_errors);
    /* Replay the second half from the saved state. */
    double max_diff = -1.0;
    if (state && set_state(c, state) == fmi2OK) {
        max_diff = 0.0;
        for (int k = half; k < n_steps; k++) {
            set_r(c, &vr_speed, 1, &speed);
            do_step(c, k * h, h, 1);
            get_r(c, out_r, (size_t)n_out_r, vals);
            for (int j = 0; j < n_out_r; j++) {
                double d = fabs(vals[j] - first[(size_t)k * (size_t)n_out_r + (size_t)j]);
                if (d > max_diff) max_diff = d;
            }
        }
        free_state(c, &state);
    }
    printf("replay_max_diff=%.17g\n", max_diff);
    fmi2Real bad = NAN;
    printf("nan_status=%d\n", set_r(c, &vr_speed, 1, &bad));
    printf("terminate_status=%d\n", terminate(c));
    free_(c);
    printf("freed=1\n");
    free(first);
    return 0;
}
