/* fmu_core: see fmu_core.h. */
#include "fmu_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#else
#include <pthread.h>
#endif

/* ---- registry ------------------------------------------------------------------------ */
#if defined(_WIN32)
static SRWLOCK reg_lock = SRWLOCK_INIT;
#define LOCK() AcquireSRWLockExclusive(&reg_lock)
#define UNLOCK() ReleaseSRWLockExclusive(&reg_lock)
#else
static pthread_mutex_t reg_lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK() pthread_mutex_lock(&reg_lock)
#define UNLOCK() pthread_mutex_unlock(&reg_lock)
#endif
static void **reg = NULL;
static size_t reg_n = 0, reg_cap = 0;

void fc_register(void *p) {
    LOCK();
    if (reg_n == reg_cap) {
        size_t cap = reg_cap ? 2 * reg_cap : 16;
        void **r = realloc(reg, cap * sizeof *r);
        if (r) {
            reg = r;
            reg_cap = cap;
        }
    }
    if (reg_n < reg_cap) reg[reg_n++] = p;
    UNLOCK();
}

int fc_unregister(void *p) {
    int found = 0;
    LOCK();
    for (size_t i = 0; i < reg_n; i++)
        if (reg[i] == p) {
            reg[i] = reg[--reg_n];
            found = 1;
            break;
        }
    if (reg_n == 0) {          /* nothing left: give the table back (clean exit) */
        free(reg);
        reg = NULL;
        reg_cap = 0;
    }
    UNLOCK();
    return found;
}

int fc_registered(const void *p) {
    int found = 0;
    LOCK();
    for (size_t i = 0; i < reg_n && !found; i++) found = reg[i] == p;
    UNLOCK();
    return found;
}

/* ---- logging ------------------------------------------------------------------------- */
void fc_logf(fmu_core *c, int status, const char *category, const char *fmt, ...) {
    if (!c || !c->log) return;
    if (status < FC_WARNING && !c->logging_on) return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->log(c, status, category, msg);
}

#define ERR(c, ...) fc_logf((c), FC_ERROR, "logStatusError", __VA_ARGS__)

/* ---- resources ----------------------------------------------------------------------- */
static int hexval(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

int fc_resource_path(const char *location, int is_uri, char *out, size_t outlen) {
    if (!location || !out || outlen == 0) return 1;
    const char *p = location;
    size_t k = 0;
    if (is_uri) {
        if (strncmp(p, "file:", 5) != 0) return 1;
        p += 5;
        if (strncmp(p, "//", 2) == 0) {        /* authority: empty or localhost */
            p += 2;
            if (*p != '/') {
                const char *slash = strchr(p, '/');
                if (!slash || !((slash - p == 9) && strncmp(p, "localhost", 9) == 0))
                    return 1;
                p = slash;
            }
        }
#if defined(_WIN32)
        /* "/C:/dir" -> "C:/dir" */
        if (p[0] == '/' && p[1] && p[2] == ':') p++;
#endif
        for (; *p; p++) {
            char ch = *p;
            if (ch == '%') {
                int hi = hexval(p[1]), lo = hi >= 0 ? hexval(p[2]) : -1;
                if (hi < 0 || lo < 0) return 1;
                ch = (char)(hi * 16 + lo);
                p += 2;
            }
            if (k + 1 >= outlen) return 1;
            out[k++] = ch;
        }
    } else {
        size_t n = strlen(p);
        if (n + 1 > outlen) return 1;
        memcpy(out, p, n);
        k = n;
    }
    while (k > 1 && (out[k - 1] == '/' || out[k - 1] == '\\')) k--;
    out[k] = '\0';
    return 0;
}

/* Read a whole file whose name is UTF-8 (wide API on Windows). */
static void *read_file(const char *path, size_t *size) {
    FILE *f = NULL;
#if defined(_WIN32)
    int nw = MultiByteToWideChar(CP_UTF8, 0, path, -1, NULL, 0);
    if (nw <= 0) return NULL;
    wchar_t *w = malloc((size_t)nw * sizeof *w);
    if (!w) return NULL;
    MultiByteToWideChar(CP_UTF8, 0, path, -1, w, nw);
    f = _wfopen(w, L"rb");
    free(w);
#else
    f = fopen(path, "rb");
#endif
    if (!f) return NULL;
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap) break;
        char *b = realloc(buf, 2 * cap);
        if (!b) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = b;
        cap *= 2;
    }
    fclose(f);
    *size = n;
    return buf;
}

/* ---- set-up -------------------------------------------------------------------------- */
static int max_index(char kind) {
    int n = 0;
    for (int i = 0; i < fmu_n_vars; i++)
        if (fmu_vars[i].kind == kind && fmu_vars[i].index + 1 > n) n = fmu_vars[i].index + 1;
    return n;
}

static int apply_starts(fmu_core *c, char *err, size_t errlen) {
    for (int i = 0; i < c->n_in; i++) c->in[i] = c->din[i] = 0.0;
    c->have_din = 0;
    for (int i = 0; i < fmu_n_vars; i++) {
        const fmu_var *v = &fmu_vars[i];
        if (v->kind == 'i') c->in[v->index] = v->start;
        if (v->kind == 'p') {
            if (model_set_param(c->m, v->index, v->start) != 0) {
                snprintf(err, errlen, "start value of %s: %s", v->name, model_error(c->m));
                return FC_ERROR;
            }
            c->par[v->index] = v->start;
        }
    }
    return FC_OK;
}

typedef struct {
    void *data;
    size_t size;
} blob;

int fc_setup(fmu_core *c, const char *instance_name, const char *token, const char *location,
             int is_uri, char *err, size_t errlen) {
    blob *b = calloc(1, sizeof *b);
    c->instance_name = NULL;
    c->m = NULL;
    c->in = c->din = c->par = NULL;
    if (!b) goto oom;
    c->instance_name = malloc(strlen(instance_name ? instance_name : "") + 1);
    if (!c->instance_name) goto oom;
    strcpy(c->instance_name, instance_name ? instance_name : "");
    if (!token || strcmp(token, fmu_token) != 0) {
        snprintf(err, errlen, "%s %s given, this FMU (%s) is %s", is_uri ? "GUID" :
                 "instantiationToken", token ? token : "(null)", fmu_model_identifier,
                 fmu_token);
        goto fail;
    }
    if (fmu_resource_file[0]) {
        char dir[4096], path[4200];
        if (!location || fc_resource_path(location, is_uri, dir, sizeof dir) != 0) {
            snprintf(err, errlen, "resource location %s: expected a %s", location ?
                     location : "(null)", is_uri ? "file URI (file:///...)" : "path");
            goto fail;
        }
        snprintf(path, sizeof path, "%s/%s", dir, fmu_resource_file);
        b->data = read_file(path, &b->size);
        if (!b->data) {
            snprintf(err, errlen, "cannot read the model data %s (from resource location "
                     "%s)", path, location);
            goto fail;
        }
    }
    c->m = model_new(b->data, b->size, err, errlen);
    if (!c->m) goto fail;
    int n_in, n_out, n_par;
    model_sizes(c->m, &n_in, &n_out, &n_par);
    c->n_in = max_index('i');
    c->n_out = max_index('o');
    c->n_par = max_index('p');
    if (n_in != c->n_in || n_out != c->n_out || n_par != c->n_par) {
        snprintf(err, errlen, "the model data has %d inputs, %d outputs, %d parameters; the "
                 "FMU interface %d, %d, %d: build the FMU from this model", n_in, n_out,
                 n_par, c->n_in, c->n_out, c->n_par);
        goto fail;
    }
    c->in = calloc((size_t)n_in + 1, sizeof(double));
    c->din = calloc((size_t)n_in + 1, sizeof(double));
    c->par = calloc((size_t)n_par + 1, sizeof(double));
    if (!c->in || !c->din || !c->par) goto oom;
    if (apply_starts(c, err, errlen) != FC_OK) goto fail;
    c->glue_blob = b;
    c->initialized = c->dirty = c->stepping = 0;
    c->t0 = c->time = c->last_successful = 0.0;
    return FC_OK;
oom:
    snprintf(err, errlen, "out of memory");
fail:
    if (b) free(b->data);
    free(b);
    c->glue_blob = NULL;
    fc_teardown(c);
    return FC_ERROR;
}

void fc_teardown(fmu_core *c) {
    if (!c) return;
    if (c->m) model_free(c->m);
    c->m = NULL;
    blob *b = c->glue_blob;
    if (b) {
        free(b->data);
        free(b);
    }
    c->glue_blob = NULL;
    free(c->in);
    free(c->din);
    free(c->par);
    free(c->instance_name);
    c->in = c->din = c->par = NULL;
    c->instance_name = NULL;
}

int fc_reset(fmu_core *c) {
    blob *b = c->glue_blob;
    char err[512];
    model *m = model_new(b ? b->data : NULL, b ? b->size : 0, err, sizeof err);
    if (!m) {
        ERR(c, "fmiReset: %s", err);
        return FC_ERROR;
    }
    model_free(c->m);
    c->m = m;
    if (apply_starts(c, err, sizeof err) != FC_OK) {
        ERR(c, "fmiReset: %s", err);
        return FC_ERROR;
    }
    c->initialized = c->dirty = c->stepping = 0;
    c->t0 = c->time = c->last_successful = 0.0;
    return FC_OK;
}

/* ---- variables ----------------------------------------------------------------------- */
const fmu_var *fc_var(fmu_core *c, unsigned vr, const char *call) {
    if (vr < (unsigned)fmu_n_vars && fmu_vars[vr].vr == vr) return &fmu_vars[vr];
    for (int i = 0; i < fmu_n_vars; i++)
        if (fmu_vars[i].vr == vr) return &fmu_vars[i];
    ERR(c, "%s: value reference %u: no such variable in %s", call, vr, fmu_model_identifier);
    return NULL;
}

static const char *type_name(char t) {
    return t == 'R' ? "Real" : t == 'I' ? "Integer" : t == 'B' ? "Boolean" : "?";
}

static int ensure_outputs(fmu_core *c, const char *call) {
    if (c->stepping || (c->initialized && !c->dirty)) return FC_OK;
    if (model_init(c->m, c->t0, c->in, c->have_din ? c->din : NULL) != 0) {
        ERR(c, "%s: initialisation failed: %s", call, model_error(c->m));
        return FC_ERROR;
    }
    c->initialized = 1;
    c->dirty = 0;
    return FC_OK;
}

int fc_get(fmu_core *c, const char *call, char type, const unsigned *vr, size_t n,
           double *values) {
    if (n == 0) return FC_OK;
    if (!vr || !values) {
        ERR(c, "%s: NULL value reference or value array for %zu values", call, n);
        return FC_ERROR;
    }
    const double *out = NULL;
    if (c->stepping && type == 'R') {
        /* the usual call, a master reading Real outputs after a step: one pass, and the
         * general path below (with its messages) for anything else */
        size_t i = 0;
        const fmu_var *vars = fmu_vars;
        const unsigned nv = (unsigned)fmu_n_vars;
        out = model_outputs(c->m);
        for (; i < n; i++) {
            unsigned r = vr[i];
            if (r >= nv) break;
            const fmu_var *v = vars + r;
            if (v->vr != r || v->kind != 'o' || v->type != 'R') break;
            values[i] = out[v->index];
        }
        if (i == n) return FC_OK;
    }
    for (size_t i = 0; i < n; i++) {
        const fmu_var *v = fc_var(c, vr[i], call);
        if (!v) return FC_ERROR;
        if (v->type != type) {
            ERR(c, "%s: %s (value reference %u) is a%s %s variable", call, v->name, vr[i],
                v->type == 'I' ? "n" : "", type_name(v->type));
            return FC_ERROR;
        }
        switch (v->kind) {
        case 'o':
            if (!out) {
                if (ensure_outputs(c, call) != FC_OK) return FC_ERROR;
                out = model_outputs(c->m);
            }
            values[i] = out[v->index];
            break;
        case 'i': values[i] = c->in[v->index]; break;
        case 'd': values[i] = c->din[v->index]; break;
        case 't': values[i] = c->time; break;
        default: values[i] = c->par[v->index]; break;
        }
    }
    return FC_OK;
}

int fc_set(fmu_core *c, const char *call, char type, const unsigned *vr, size_t n,
           const double *values) {
    const int stepping = c->stepping;
    if (n == 0) return FC_OK;
    if (!vr || !values) {
        ERR(c, "%s: NULL value reference or value array for %zu values", call, n);
        return FC_ERROR;
    }
    /* check everything first: a refused call changes nothing */
    for (size_t i = 0; i < n; i++) {
        const fmu_var *v = fc_var(c, vr[i], call);
        double x = values[i];
        if (!v) return FC_ERROR;
        if (v->type != type) {
            ERR(c, "%s: %s (value reference %u) is a%s %s variable", call, v->name, vr[i],
                v->type == 'I' ? "n" : "", type_name(v->type));
            return FC_ERROR;
        }
        if (v->kind == 'o' || v->kind == 't') {
            ERR(c, "%s: %s is an %s: it cannot be set", call, v->name,
                v->kind == 'o' ? "output" : "independent variable");
            return FC_ERROR;
        }
        if (v->kind == 'p' && stepping) {
            ERR(c, "%s: %s is a fixed parameter: set it before the end of initialization "
                "mode", call, v->name);
            return FC_ERROR;
        }
        if (!isfinite(x)) {
            ERR(c, "%s: %s: expected a finite value, got %g", call, v->name, x);
            return FC_ERROR;
        }
        if (x < v->min || x > v->max) {
            ERR(c, "%s: %s = %.17g: expected a value in [%g, %g]", call, v->name, x, v->min,
                v->max);
            return FC_ERROR;
        }
    }
    for (size_t i = 0; i < n; i++) {
        const fmu_var *v = fc_var(c, vr[i], call);
        double x = values[i];
        if (v->kind == 'p') {
            if (model_set_param(c->m, v->index, x) != 0) {
                ERR(c, "%s: %s: %s", call, v->name, model_error(c->m));
                return FC_ERROR;
            }
            c->par[v->index] = x;
        } else if (v->kind == 'd') {
            c->din[v->index] = x;
            c->have_din = 1;
        } else {
            c->in[v->index] = x;
        }
        if (!stepping) c->dirty = 1;
    }
    return FC_OK;
}

int fc_set_input_derivatives(fmu_core *c, const char *call, const unsigned *vr, size_t n,
                             const int *order, const double *values) {
    if (n == 0) return FC_OK;
    if (!vr || !order || !values) {
        ERR(c, "%s: NULL argument for %zu values", call, n);
        return FC_ERROR;
    }
    for (size_t i = 0; i < n; i++) {
        const fmu_var *v = fc_var(c, vr[i], call);
        if (!v) return FC_ERROR;
        if (v->kind != 'i' || v->type != 'R') {
            ERR(c, "%s: %s is not a Real input", call, v->name);
            return FC_ERROR;
        }
        if (order[i] != 1) {
            ERR(c, "%s: %s: derivative order %d given, this FMU takes order 1 "
                "(maxOutputDerivativeOrder / canInterpolateInputs)", call, v->name, order[i]);
            return FC_ERROR;
        }
        if (!isfinite(values[i])) {
            ERR(c, "%s: derivative of %s: expected a finite value, got %g", call, v->name,
                values[i]);
            return FC_ERROR;
        }
    }
    for (size_t i = 0; i < n; i++) {
        c->din[fc_var(c, vr[i], call)->index] = values[i];
        c->have_din = 1;
    }
    if (!c->stepping) c->dirty = 1;
    return FC_OK;
}

/* ---- initialisation and steps -------------------------------------------------------- */
int fc_enter_init(fmu_core *c, double t0) {
    c->t0 = c->time = c->last_successful = t0;
    c->dirty = 1;
    return FC_OK;
}

static void clear_derivatives(fmu_core *c) {
    if (!c->have_din) return;
    for (int i = 0; i < c->n_in; i++) c->din[i] = 0.0;
    c->have_din = 0;
}

int fc_exit_init(fmu_core *c) {
    if (ensure_outputs(c, "ExitInitializationMode") != FC_OK) return FC_ERROR;
    clear_derivatives(c);
    c->stepping = 1;
    return FC_OK;
}

int fc_do_step(fmu_core *c, double t, double h) {
    if (!isfinite(h) || h <= 0.0) {
        ERR(c, "DoStep: communicationStepSize = %g: expected a finite value > 0", h);
        return FC_ERROR;
    }
    if (!isfinite(t) || fabs(t - c->time) > 1e-9 * (1.0 + fabs(c->time))) {
        ERR(c, "DoStep: currentCommunicationPoint = %.17g: expected the FMU's time %.17g",
            t, c->time);
        return FC_ERROR;
    }
    if (model_step(c->m, c->time, h, c->in, c->have_din ? c->din : NULL) != 0) {
        /* the model state is unchanged (model.h): the master learns it as Discard
         * (FMI 2 StepFailed, FMI 3 StepDiscarded), lastSuccessfulTime = t, outputs of t */
        fc_logf(c, FC_DISCARD, "logStatusDiscard", "DoStep at t = %.17g s, step %g s: %s; "
                "the step was not taken (lastSuccessfulTime %.17g s)", c->time, h,
                model_error(c->m), c->time);
        c->last_successful = c->time;
        return FC_DISCARD;
    }
    c->time = t + h;
    c->last_successful = c->time;
    clear_derivatives(c);
    return FC_OK;
}

/* ---- snapshots ----------------------------------------------------------------------- */
#define SNAP_MAGIC 0x52425331u   /* "RBS1" */
typedef struct {
    uint32_t magic, n_in, n_out, n_par;
    int32_t fmi_state, initialized, dirty, have_din, stepping, pad;
    double t0, time, last_successful;
    uint64_t model_size;
} snap_head;

size_t fc_snapshot_size(const fmu_core *c) {
    return sizeof(snap_head) + (2 * (size_t)c->n_in + (size_t)c->n_par) * sizeof(double) +
           model_state_size(c->m);
}

int fc_snapshot_write(const fmu_core *c, void *buf, size_t size) {
    if (size != fc_snapshot_size(c)) return FC_ERROR;
    snap_head h = {SNAP_MAGIC, (uint32_t)c->n_in, (uint32_t)c->n_out, (uint32_t)c->n_par,
                   c->fmi_state, c->initialized, c->dirty, c->have_din, c->stepping, 0,
                   c->t0, c->time,
                   c->last_successful, model_state_size(c->m)};
    char *p = buf;
    memcpy(p, &h, sizeof h);
    p += sizeof h;
    memcpy(p, c->in, (size_t)c->n_in * sizeof(double));
    p += (size_t)c->n_in * sizeof(double);
    memcpy(p, c->din, (size_t)c->n_in * sizeof(double));
    p += (size_t)c->n_in * sizeof(double);
    memcpy(p, c->par, (size_t)c->n_par * sizeof(double));
    p += (size_t)c->n_par * sizeof(double);
    return model_get_state(c->m, p, (size_t)h.model_size) == 0 ? FC_OK : FC_ERROR;
}

int fc_snapshot_read(fmu_core *c, const void *buf, size_t size) {
    snap_head h;
    if (!buf || size < sizeof h) {
        ERR(c, "FMU state of %zu bytes: expected at least %zu", size, sizeof h);
        return FC_ERROR;
    }
    memcpy(&h, buf, sizeof h);
    if (h.magic != SNAP_MAGIC || h.n_in != (uint32_t)c->n_in ||
        h.n_out != (uint32_t)c->n_out || h.n_par != (uint32_t)c->n_par ||
        size != fc_snapshot_size(c) || h.model_size != model_state_size(c->m)) {
        ERR(c, "FMU state of %zu bytes does not belong to this FMU (%s, expected %zu bytes)",
            size, fmu_model_identifier, fc_snapshot_size(c));
        return FC_ERROR;
    }
    const char *p = (const char *)buf + sizeof h;
    const char *ms = p + (2 * (size_t)c->n_in + (size_t)c->n_par) * sizeof(double);
    if (model_set_state(c->m, ms, (size_t)h.model_size) != 0) {
        ERR(c, "FMU state: %s", model_error(c->m));
        return FC_ERROR;
    }
    memcpy(c->in, p, (size_t)c->n_in * sizeof(double));
    p += (size_t)c->n_in * sizeof(double);
    memcpy(c->din, p, (size_t)c->n_in * sizeof(double));
    p += (size_t)c->n_in * sizeof(double);
    memcpy(c->par, p, (size_t)c->n_par * sizeof(double));
    c->fmi_state = h.fmi_state;
    c->initialized = h.initialized;
    c->dirty = h.dirty;
    c->have_din = h.have_din;
    c->stepping = h.stepping;
    c->t0 = h.t0;
    c->time = h.time;
    c->last_successful = h.last_successful;
    return FC_OK;
}

/* ---- FMU state objects --------------------------------------------------------------- */
typedef struct {
    size_t size;
    unsigned char data[];
} snapshot;

int fc_state_get(fmu_core *c, const char *call, void **state) {
    if (!state) {
        ERR(c, "%s: the FMU state pointer is NULL", call);
        return FC_ERROR;
    }
    size_t size = fc_snapshot_size(c);
    snapshot *snap = *state;
    if (!snap || snap->size != size) {     /* a given state is overwritten in place */
        snapshot *fresh = malloc(sizeof *fresh + size);
        if (!fresh) {
            ERR(c, "%s: out of memory", call);
            return FC_ERROR;
        }
        free(snap);
        *state = snap = fresh;
        snap->size = size;
    }
    if (fc_snapshot_write(c, snap->data, size) != FC_OK) {
        ERR(c, "%s: %s", call, model_error(c->m));
        return FC_ERROR;
    }
    return FC_OK;
}

int fc_state_set(fmu_core *c, const char *call, void *state) {
    snapshot *snap = state;
    if (!snap) {
        ERR(c, "%s: the FMU state is NULL", call);
        return FC_ERROR;
    }
    return fc_snapshot_read(c, snap->data, snap->size);
}

void fc_state_free(void **state) {
    if (state) {
        free(*state);
        *state = NULL;
    }
}

int fc_state_size(fmu_core *c, const char *call, void *state, size_t *size) {
    snapshot *snap = state;
    if (!snap || !size) {
        ERR(c, "%s: NULL FMU state or size pointer", call);
        return FC_ERROR;
    }
    *size = snap->size;
    return FC_OK;
}

int fc_state_serialize(fmu_core *c, const char *call, void *state, void *buf, size_t size) {
    snapshot *snap = state;
    if (!snap || !buf || size < snap->size) {
        ERR(c, "%s: need a buffer of %zu bytes, got %zu", call, snap ? snap->size : 0, size);
        return FC_ERROR;
    }
    memcpy(buf, snap->data, snap->size);
    return FC_OK;
}

int fc_state_deserialize(fmu_core *c, const char *call, const void *buf, size_t size,
                         void **state) {
    if (!buf || !state || size != fc_snapshot_size(c)) {
        ERR(c, "%s: %zu bytes given, a state of this FMU has %zu", call, size,
            fc_snapshot_size(c));
        return FC_ERROR;
    }
    snapshot *snap = malloc(sizeof *snap + size);
    if (!snap) {
        ERR(c, "%s: out of memory", call);
        return FC_ERROR;
    }
    snap->size = size;
    memcpy(snap->data, buf, size);
    free(*state);
    *state = snap;
    return FC_OK;
}
