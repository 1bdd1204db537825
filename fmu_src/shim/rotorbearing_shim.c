/*
 * RotorBearing FMU binary: a small FMI 2.0 co-simulation front end for the pythonfmu export
 * library (shipped next to it as RotorBearing_pythonfmu.so).
 *
 * Why it exists (pythonfmu 0.7 alone):
 *   - its library does not link libpython, so a plain C/C++ host had to preload libpython
 *     with RTLD_GLOBAL and set PYTHONHOME;
 *   - a Python exception becomes fmi2Fatal and destroys the Python instance, and messages are
 *     dropped unless the host enabled debug logging, so a bad input could not give fmi2Error.
 * This front end
 *   - loads libpython (RTLD_GLOBAL) when the host process has none, from the path recorded in
 *     resources/python_env.txt at build time or from $ROTORBEARING_LIBPYTHON, and sets
 *     PYTHONHOME from the same file when the host has not set it;
 *   - always passes messages with status warning or worse to the host (others only when the
 *     host enabled logging), and returns fmi2Error from any call during which the slave
 *     logged an error;
 *   - serves fmi2GetReal/fmi2GetInteger, and fmi2SetReal of finite input values, straight
 *     from the slave's value arrays (numpy arrays indexed by value reference, whose
 *     addresses the slave announces in a log message of category "rotorbearing.buffers"):
 *     this saves a Python call per get/set; anything else (other variables, a non-finite
 *     input, which the slave then rejects with a message) goes to the slave;
 *   - forwards everything else unchanged.
 * No FMI headers needed: the few FMI 2.0 types are declared below.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
#define fmi2True 1
#define EXPORT __attribute__((visibility("default")))

#define INNER_NAME "RotorBearing_pythonfmu.so"
#define LIBPYTHON_FALLBACK "libpython3.11.so.1.0"

/* ---- the inner (pythonfmu) library ---------------------------------------------------- */
typedef fmi2Component (*Instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*Free_t)(fmi2Component);
typedef fmi2Status (*Debug_t)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
typedef fmi2Status (*Setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*Plain_t)(fmi2Component);
typedef fmi2Status (*GetR_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status (*GetI_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
typedef fmi2Status (*GetB_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
typedef fmi2Status (*GetS_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
typedef fmi2Status (*SetR_t)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Real[]);
typedef fmi2Status (*SetI_t)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Integer[]);
typedef fmi2Status (*SetB_t)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Boolean[]);
typedef fmi2Status (*SetS_t)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2String[]);
typedef fmi2Status (*GetState_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetState_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*StateSize_t)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*Serialize_t)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
typedef fmi2Status (*Deserialize_t)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
typedef fmi2Status (*DirDer_t)(fmi2Component, const fmi2ValueReference[], size_t,
                               const fmi2ValueReference[], size_t, const fmi2Real[],
                               fmi2Real[]);
typedef fmi2Status (*InDer_t)(fmi2Component, const fmi2ValueReference[], size_t,
                              const fmi2Integer[], const fmi2Real[]);
typedef fmi2Status (*OutDer_t)(fmi2Component, const fmi2ValueReference[], size_t,
                               const fmi2Integer[], fmi2Real[]);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*Status_t)(fmi2Component, const fmi2StatusKind, fmi2Status *);
typedef fmi2Status (*RStatus_t)(fmi2Component, const fmi2StatusKind, fmi2Real *);
typedef fmi2Status (*IStatus_t)(fmi2Component, const fmi2StatusKind, fmi2Integer *);
typedef fmi2Status (*BStatus_t)(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
typedef fmi2Status (*SStatus_t)(fmi2Component, const fmi2StatusKind, fmi2String *);

static struct {
    Instantiate_t Instantiate;
    Free_t FreeInstance;
    Debug_t SetDebugLogging;
    Setup_t SetupExperiment;
    Plain_t EnterInitializationMode, ExitInitializationMode, Terminate, Reset, CancelStep;
    GetR_t GetReal;
    GetI_t GetInteger;
    GetB_t GetBoolean;
    GetS_t GetString;
    SetR_t SetReal;
    SetI_t SetInteger;
    SetB_t SetBoolean;
    SetS_t SetString;
    GetState_t GetFMUstate;
    SetState_t SetFMUstate;
    GetState_t FreeFMUstate;
    StateSize_t SerializedFMUstateSize;
    Serialize_t SerializeFMUstate;
    Deserialize_t DeSerializeFMUstate;
    DirDer_t GetDirectionalDerivative;
    InDer_t SetRealInputDerivatives;
    OutDer_t GetRealOutputDerivatives;
    DoStep_t DoStep;
    Status_t GetStatus;
    RStatus_t GetRealStatus;
    IStatus_t GetIntegerStatus;
    BStatus_t GetBooleanStatus;
    SStatus_t GetStringStatus;
} F;
static void *inner_lib = NULL;
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;

/* ---- one instance ------------------------------------------------------------------- */
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;   /* the host's callbacks */
    fmi2CallbackFunctions mine;   /* given to the inner library: our logger, env = this */
    int error;                    /* an error was logged during the current call */
    int fatal;                    /* the inner instance failed fatally */
    int log_on;                   /* the host asked for debug logging */
    size_t n_categories;
    char **categories;
    /* the slave's value arrays (see RotorBearing.py), NULL until announced */
    double *rvals;
    int *ivals;
    const unsigned char *kinds;
    size_t nvars;
} Shim;

enum { KIND_REAL = 1, KIND_INTEGER = 2, KIND_REAL_INPUT = 3 };
#define BUFFERS_CATEGORY "rotorbearing.buffers"

static int category_wanted(const Shim *s, fmi2String category) {
    if (!s->log_on) return 0;
    if (s->n_categories == 0) return 1;
    for (size_t i = 0; i < s->n_categories; i++)
        if (category && strcmp(category, s->categories[i]) == 0) return 1;
    return 0;
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    char buf[16384];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "", ap);
    va_end(ap);
    if (category && strcmp(category, BUFFERS_CATEGORY) == 0) {
        unsigned long long r = 0, i = 0, k = 0;
        size_t nv = 0;
        if (sscanf(buf, "buffers r=%llx i=%llx k=%llx n=%zu", &r, &i, &k, &nv) == 4 && r && i
            && k && nv) {
            s->rvals = (double *)(uintptr_t)r;
            s->ivals = (int *)(uintptr_t)i;
            s->kinds = (const unsigned char *)(uintptr_t)k;
            s->nvars = nv;
        }
        return;   /* internal: not for the host */
    }
    if (status >= fmi2Error) s->error = 1;
    if (s->host.logger && (status != fmi2OK || category_wanted(s, category)))
        s->host.logger(s->host.componentEnvironment, name, status, category, "%s", buf);
}

static void host_log(const fmi2CallbackFunctions *fn, fmi2String name, fmi2Status status,
                     const char *msg) {
    if (fn && fn->logger) fn->logger(fn->componentEnvironment, name, status, "logStatusError",
                                     "%s", msg);
    else fprintf(stderr, "RotorBearing: %s\n", msg);
}

/* ---- loading ------------------------------------------------------------------------ */
static void resource_dir(fmi2String uri, char *out, size_t n) {
    const char *p = uri ? uri : "";
    if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    if (strncmp(p, "localhost/", 10) == 0) p += 9;
    size_t k = 0;
    for (; *p && k + 1 < n; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[k++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            out[k++] = *p;
        }
    }
    out[k] = 0;
    while (k > 1 && out[k - 1] == '/') out[--k] = 0;
}

/* Value of "key=..." in resources/python_env.txt, or "" */
static void env_value(const char *resources, const char *key, char *out, size_t n) {
    char path[4096], line[4096];
    out[0] = 0;
    snprintf(path, sizeof path, "%s/python_env.txt", resources);
    FILE *fh = fopen(path, "r");
    if (!fh) return;
    size_t klen = strlen(key);
    while (fgets(line, sizeof line, fh)) {
        if (strncmp(line, key, klen) == 0 && line[klen] == '=') {
            line[strcspn(line, "\r\n")] = 0;
            snprintf(out, n, "%s", line + klen + 1);
            break;
        }
    }
    fclose(fh);
}

#define RESOLVE(field, name)                                                      \
    do {                                                                          \
        *(void **)(&F.field) = dlsym(lib, name);                                  \
        if (!F.field) {                                                           \
            snprintf(err, n, "%s: missing symbol %s", inner, name);               \
            return -1;                                                            \
        }                                                                         \
    } while (0)

static int load_inner_locked(const char *resources, char *err, size_t n) {
    if (inner_lib) return 0;
    /* libpython: present already in a Python host; otherwise load it globally. */
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        char lib[4096], home[4096];
        const char *forced = getenv("ROTORBEARING_LIBPYTHON");
        if (forced && *forced) snprintf(lib, sizeof lib, "%s", forced);
        else env_value(resources, "libpython", lib, sizeof lib);
        void *py = lib[0] ? dlopen(lib, RTLD_NOW | RTLD_GLOBAL) : NULL;
        if (!py) py = dlopen(LIBPYTHON_FALLBACK, RTLD_NOW | RTLD_GLOBAL);
        if (!py) {
            snprintf(err, n, "cannot load libpython (tried '%s' and '%s'): %s; set "
                     "ROTORBEARING_LIBPYTHON to the libpython3.11 shared library", lib,
                     LIBPYTHON_FALLBACK, dlerror());
            return -1;
        }
        env_value(resources, "home", home, sizeof home);
        if (home[0] && !getenv("PYTHONHOME")) setenv("PYTHONHOME", home, 0);
    }
    Dl_info info;
    char inner[4096];
    if (!dladdr((void *)&load_inner_locked, &info) || !info.dli_fname) {
        snprintf(err, n, "cannot locate the RotorBearing binary");
        return -1;
    }
    snprintf(inner, sizeof inner, "%s", info.dli_fname);
    char *slash = strrchr(inner, '/');
    if (slash) slash[1] = 0; else inner[0] = 0;
    strncat(inner, INNER_NAME, sizeof inner - strlen(inner) - 1);
    void *lib = dlopen(inner, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(err, n, "cannot load %s: %s", inner, dlerror());
        return -1;
    }
    RESOLVE(Instantiate, "fmi2Instantiate");
    RESOLVE(FreeInstance, "fmi2FreeInstance");
    RESOLVE(SetDebugLogging, "fmi2SetDebugLogging");
    RESOLVE(SetupExperiment, "fmi2SetupExperiment");
    RESOLVE(EnterInitializationMode, "fmi2EnterInitializationMode");
    RESOLVE(ExitInitializationMode, "fmi2ExitInitializationMode");
    RESOLVE(Terminate, "fmi2Terminate");
    RESOLVE(Reset, "fmi2Reset");
    RESOLVE(CancelStep, "fmi2CancelStep");
    RESOLVE(GetReal, "fmi2GetReal");
    RESOLVE(GetInteger, "fmi2GetInteger");
    RESOLVE(GetBoolean, "fmi2GetBoolean");
    RESOLVE(GetString, "fmi2GetString");
    RESOLVE(SetReal, "fmi2SetReal");
    RESOLVE(SetInteger, "fmi2SetInteger");
    RESOLVE(SetBoolean, "fmi2SetBoolean");
    RESOLVE(SetString, "fmi2SetString");
    RESOLVE(GetFMUstate, "fmi2GetFMUstate");
    RESOLVE(SetFMUstate, "fmi2SetFMUstate");
    RESOLVE(FreeFMUstate, "fmi2FreeFMUstate");
    RESOLVE(SerializedFMUstateSize, "fmi2SerializedFMUstateSize");
    RESOLVE(SerializeFMUstate, "fmi2SerializeFMUstate");
    RESOLVE(DeSerializeFMUstate, "fmi2DeSerializeFMUstate");
    RESOLVE(GetDirectionalDerivative, "fmi2GetDirectionalDerivative");
    RESOLVE(SetRealInputDerivatives, "fmi2SetRealInputDerivatives");
    RESOLVE(GetRealOutputDerivatives, "fmi2GetRealOutputDerivatives");
    RESOLVE(DoStep, "fmi2DoStep");
    RESOLVE(GetStatus, "fmi2GetStatus");
    RESOLVE(GetRealStatus, "fmi2GetRealStatus");
    RESOLVE(GetIntegerStatus, "fmi2GetIntegerStatus");
    RESOLVE(GetBooleanStatus, "fmi2GetBooleanStatus");
    RESOLVE(GetStringStatus, "fmi2GetStringStatus");
    inner_lib = lib;
    return 0;
}

/* ---- forwarding --------------------------------------------------------------------- */
#define S ((Shim *)c)
#define FORWARD(call)                                                             \
    do {                                                                          \
        if (!c) return fmi2Error;                                                 \
        if (S->fatal) return fmi2Fatal;                                           \
        S->error = 0;                                                             \
        fmi2Status st_ = (call);                                                  \
        if (st_ == fmi2Fatal) S->fatal = 1;                                       \
        else if (S->error && st_ < fmi2Error) st_ = fmi2Error;                    \
        return st_;                                                               \
    } while (0)

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *fn,
                                     fmi2Boolean visible, fmi2Boolean logging_on) {
    char err[8192], dir[4096];
    resource_dir(resources, dir, sizeof dir);
    pthread_mutex_lock(&load_lock);
    int bad = load_inner_locked(dir, err, sizeof err);
    pthread_mutex_unlock(&load_lock);
    if (bad) {
        host_log(fn, name, fmi2Fatal, err);
        return NULL;
    }
    Shim *s = (Shim *)calloc(1, sizeof *s);
    if (!s) return NULL;
    if (fn) s->host = *fn;
    s->mine = s->host;
    s->mine.logger = shim_logger;
    s->mine.componentEnvironment = s;
    if (!s->mine.allocateMemory || !s->mine.freeMemory) {
        s->mine.allocateMemory = calloc;
        s->mine.freeMemory = free;
    }
    s->log_on = logging_on;
    s->inner = F.Instantiate(name, type, guid, resources, &s->mine, visible, fmi2True);
    if (!s->inner) {
        free(s);
        return NULL;
    }
    return s;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    if (!S->fatal) F.FreeInstance(S->inner);   /* after a fatal error the inner is unusable */
    for (size_t i = 0; i < S->n_categories; i++) free(S->categories[i]);
    free(S->categories);
    free(S);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String categories[]) {
    if (!c) return fmi2Error;
    for (size_t i = 0; i < S->n_categories; i++) free(S->categories[i]);
    free(S->categories);
    S->categories = NULL;
    S->n_categories = 0;
    if (n && categories) {
        S->categories = (char **)calloc(n, sizeof(char *));
        for (size_t i = 0; i < n; i++)
            if (categories[i]) S->categories[S->n_categories++] = strdup(categories[i]);
    }
    S->log_on = on;
    /* The inner library always logs everything to us; we filter for the host. */
    FORWARD(F.SetDebugLogging(S->inner, fmi2True, 0, NULL));
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    FORWARD(F.SetupExperiment(S->inner, tol_defined, tol, start, stop_defined, stop));
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FORWARD(F.EnterInitializationMode(S->inner));
}
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    FORWARD(F.ExitInitializationMode(S->inner));
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(F.Terminate(S->inner)); }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    if (c) S->rvals = NULL;   /* the slave object is replaced; it announces its new arrays */
    FORWARD(F.Reset(S->inner));
}
/* 1 when every vr is in the arrays and of one of the two kinds */
static int all_kind(const Shim *s, const fmi2ValueReference vr[], size_t n, unsigned char a,
                    unsigned char b) {
    if (!s->rvals || s->fatal || (n && !vr)) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= s->nvars || (s->kinds[vr[i]] != a && s->kinds[vr[i]] != b)) return 0;
    return 1;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              fmi2Real v[]) {
    if (c && all_kind(S, vr, n, KIND_REAL, KIND_REAL_INPUT)) {
        for (size_t i = 0; i < n; i++) v[i] = S->rvals[vr[i]];
        return fmi2OK;
    }
    FORWARD(F.GetReal(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[]) {
    if (c && all_kind(S, vr, n, KIND_INTEGER, KIND_INTEGER)) {
        for (size_t i = 0; i < n; i++) v[i] = S->ivals[vr[i]];
        return fmi2OK;
    }
    FORWARD(F.GetInteger(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[]) {
    FORWARD(F.GetBoolean(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[]) {
    FORWARD(F.GetString(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[]) {
    if (c && all_kind(S, vr, n, KIND_REAL_INPUT, KIND_REAL_INPUT)) {
        int finite = 1;
        for (size_t i = 0; i < n; i++)
            if (!(v[i] - v[i] == 0.0)) finite = 0;   /* NaN or infinite: the slave rejects it */
        if (finite) {
            for (size_t i = 0; i < n; i++) S->rvals[vr[i]] = v[i];
            return fmi2OK;
        }
    }
    FORWARD(F.SetReal(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) {
    FORWARD(F.SetInteger(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    FORWARD(F.SetBoolean(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[]) {
    FORWARD(F.SetString(S->inner, vr, n, v));
}
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    FORWARD(F.GetFMUstate(S->inner, state));
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    FORWARD(F.SetFMUstate(S->inner, state));
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    FORWARD(F.FreeFMUstate(S->inner, state));
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state,
                                             size_t *size) {
    FORWARD(F.SerializedFMUstateSize(S->inner, state, size));
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                        size_t size) {
    FORWARD(F.SerializeFMUstate(S->inner, state, bytes, size));
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    FORWARD(F.DeSerializeFMUstate(S->inner, bytes, size, state));
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                               const fmi2ValueReference vu[], size_t nu,
                                               const fmi2ValueReference vk[], size_t nk,
                                               const fmi2Real dv[], fmi2Real df[]) {
    FORWARD(F.GetDirectionalDerivative(S->inner, vu, nu, vk, nk, dv, df));
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer order[],
                                              const fmi2Real v[]) {
    FORWARD(F.SetRealInputDerivatives(S->inner, vr, n, order, v));
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer order[],
                                               fmi2Real v[]) {
    FORWARD(F.GetRealOutputDerivatives(S->inner, vr, n, order, v));
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    FORWARD(F.DoStep(S->inner, t, h, no_prior));
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD(F.CancelStep(S->inner)); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    FORWARD(F.GetStatus(S->inner, k, v));
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    FORWARD(F.GetRealStatus(S->inner, k, v));
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,
                                       fmi2Integer *v) {
    FORWARD(F.GetIntegerStatus(S->inner, k, v));
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,
                                       fmi2Boolean *v) {
    FORWARD(F.GetBooleanStatus(S->inner, k, v));
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    FORWARD(F.GetStringStatus(S->inner, k, v));
}
