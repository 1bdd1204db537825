/*
 * rotorstep: the rotor-bearing time step as a small C library.  No FMI, no Python.
 *
 * CONTRACT v0 (issue 8).  The step owner may extend it; changing a signature or an index
 * layout below must be announced in the commit message, since the pythonfmu slave, the
 * native FMI glue (fmu_src/fmi/) and rotorfe/interface.py are written against it.
 *
 * Data: a model file written by rotorfe.export (everything the step needs: reduced basis,
 * matrices, load shapes, output rows, speed tables of speed-dependent bearings, counts).
 * One rs_model may serve many rs_instance (read-only after load; thread-safe to share).
 *
 * Index spaces (fixed order; rotorfe/interface.py gives them FMI names, units and value
 * references; a test compares interface.py with rs_layout()):
 *
 *   inputs  (n_in = 1 + 6 * n_bearings):
 *     [0]                    speed W (rad/s)
 *     per bearing k (0-based), base = 1 + 6 k:
 *       base+0, base+1       external force on the shaft at bearing k, x and y (N)
 *       base+2, base+3       displacement of the bearing's base (pedestal), x and y (m)
 *       base+4, base+5       velocity of the bearing's base, x and y (m/s)
 *     Each input may come with its first time derivative (rs_step's `dinputs`, per second):
 *     within the step the input is then u(t0 + s) = u + du * s (FMI canInterpolateInputs).
 *
 *   outputs (n_out = 2 n_probes + 6 n_bearings + 3):
 *     per probe p:           x, y shaft-centre displacement, bow runout included (m)
 *     per bearing k:         force_x, force_y the shaft exerts on bearing k (N);
 *                            x, y journal displacement relative to the fixed frame, no bow
 *                            runout (m); vx, vy journal velocity (m/s)
 *     then                   angle in [0, 2 pi) (rad), keyphasor_time (s), revolutions (-)
 *
 *   parameters (n_par = 27 + 3 n_unbalance + n_bearings), set before rs_init:
 *     [0..5]   ecc_x_i    mass eccentricity coefficient of z^i, x (m / m^i)
 *     [6..11]  ecc_y_i
 *     [12..17] bow_x_i    shaft bow coefficient of z^i (m / m^i)
 *     [18..23] bow_y_i
 *     [24]     probe_noise  rms white noise on every probe output (m)
 *     [25]     noise_seed   (integer valued)
 *     [26]     start_steady (0 or 1): start from the synchronous steady state at the initial
 *              speed, else at rest in static equilibrium
 *     [27 + 3 j + 0]  unbalance j node (1-based, 0 for none; integer valued)
 *     [27 + 3 j + 1]  unbalance j mass x radius (kg m)
 *     [27 + 3 j + 2]  unbalance j angle from the keyphasor mark, direction of rotation (rad)
 *     [27 + 3 n_unbalance + k]  bearing k detached (0 or 1): the internal bearing k exerts no
 *              force; an external bearing model closes the loop through the journal outputs
 *              and the force inputs
 *
 * Errors: functions return RS_OK or RS_ERROR; after RS_ERROR, rs_error() tells what (one
 * line naming the input/parameter/value and what was expected).  After an error in rs_step
 * the instance state is unchanged (the step can be retried with other inputs).
 *
 * Inputs within a step (v1): with dinputs, u(t + s) = u + du s exactly (speed, forces, base
 * motion).  Without dinputs the step predicts with the slope of the last two samples and,
 * when the next sample arrives, re-does the previous step with the inputs linear between
 * the samples (a corrector): the state is then that of the piecewise-linear interpolation of
 * the samples (the angle is the trapezoidal integral of the speed samples), and only the
 * outputs of the latest step are a prediction.  Base motion without dinputs (while any base
 * input is nonzero): the displacement is the cubic Hermite of the displacement and velocity
 * samples at the step's ends (velocity = its derivative), the prediction continues it.  rs_step must be called with t = rs_time().
 * start_steady = 1 starts from the synchronous steady state at the initial speed (no
 * acceleration term) plus the static response to the initial forces; 0 from rest in static
 * equilibrium (bow and forces).  rs_init with the same parameters as before keeps the speed
 * tables.  rs_model_hash: FNV-1a 64 of the model file bytes (16 hex digits).
 * The state bytes (rs_get_state) hold the time, angle, revolutions, keyphasor time, speed,
 * acceleration, reduced state, the corrector's base state and inputs, the outputs and the
 * noise generator; rs_set_state needs an instance of the same model, initialised (the
 * tables depend on the parameters).
 */
#ifndef ROTORSTEP_H
#define ROTORSTEP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#ifndef RS_API   /* rotorstep_avx2.c defines it (its copy's names stay inside the library) */
#  if defined(_WIN32)
#    define RS_API
#  else
#    define RS_API __attribute__((visibility("default")))
#  endif
#endif

#define RS_OK 0
#define RS_ERROR 1

#define RS_N_POLY 6

typedef struct rs_model rs_model;
typedef struct rs_instance rs_instance;

typedef struct {
    int n_probes;
    int n_bearings;
    int n_unbalance;   /* point-unbalance slots */
    int n_nodes;
    int n_in;
    int n_out;
    int n_par;
} rs_layout_t;

/* Load model data written by rotorfe.export.  On failure returns NULL and writes a message
 * into err (if errlen > 0). */
RS_API rs_model *rs_model_load(const char *path, char *err, size_t errlen);
RS_API rs_model *rs_model_from_memory(const void *data, size_t size, char *err, size_t errlen);
RS_API void rs_model_free(rs_model *model);
RS_API rs_layout_t rs_layout(const rs_model *model);
/* Hash of the model data (hex, NUL-terminated, static storage of the model). */
RS_API const char *rs_model_hash(const rs_model *model);

/* A new instance with every parameter at its default (zero unbalance: a balanced rotor). */
RS_API rs_instance *rs_new(const rs_model *model, char *err, size_t errlen);
RS_API void rs_free(rs_instance *inst);
RS_API const char *rs_error(const rs_instance *inst);

RS_API int rs_set_param(rs_instance *inst, int index, double value);
RS_API int rs_get_param(const rs_instance *inst, int index, double *value);

/* Initial state at time t0 with the given inputs (n_in values; dinputs may be NULL). */
RS_API int rs_init(rs_instance *inst, double t0, const double *inputs, const double *dinputs);

/* Advance from t to t + h (h > 0) with inputs at t (n_in values) and optionally their time
 * derivatives (n_in values, NULL for none: the step then reconstructs them as README says). */
RS_API int rs_step(rs_instance *inst, double t, double h, const double *inputs,
                   const double *dinputs);

/* Outputs at the current time (n_out values; valid until the next call on the instance). */
RS_API const double *rs_outputs(const rs_instance *inst);
RS_API double rs_time(const rs_instance *inst);

/* Diagnostics: speed-table entries (full-model synchronous response, reduced resolvent)
 * built so far by the instance; they are built lazily as the speed visits the grid. */
RS_API int rs_table_entries(const rs_instance *inst);

/* Speed changes: where the sweep series' next term is negligible (|a|^3 b3 <= 1e-6 of the
 * modal steady state at both ends of the step, README "The C time step") a step takes the
 * moving steady state's particular solution from the series' tables instead of solving for
 * it (the same physics; on by default).  rs_set_sweep_series(inst, 0) turns it off (every
 * such step solves); rs_sweep_series_steps counts the steps that took it since rs_init. */
RS_API int rs_set_sweep_series(rs_instance *inst, int on);
RS_API long rs_sweep_series_steps(const rs_instance *inst);

/* Propagators (the transient's exponentials, per step size on a speed grid, README "The C
 * time step"): the exponential is taken at every F-th grid speed, F = 8 where the cubic
 * through four of them is estimated to err by under 1 % of the step's own linear
 * interpolation between grid speeds (fewer for long steps, 1 if none qualifies), and the
 * grid points between are that cubic (on by default).  rs_set_propagator_fill(inst, 0)
 * takes the exponential at every grid point (the propagators built so far are dropped when
 * the setting changes); rs_propagator_exps counts the exponentials the instance has taken;
 * rs_propagator_fill gives the F it uses for a step size. */
RS_API int rs_set_propagator_fill(rs_instance *inst, int on);
RS_API long rs_propagator_exps(const rs_instance *inst);
/* F for step h (after rs_init; 0 before, or for h <= 0). */
RS_API int rs_propagator_fill(const rs_instance *inst, double h);

/* The instruction set the step runs with in this process: "avx2+fma" where the library
 * holds its AVX2 copy (x86-64 builds by gcc and mingw-w64, rotorstep_avx2.c) and the CPU and operating
 * system support AVX2 and FMA, else "baseline" (x86-64 SSE2); ROTORSTEP_ISA=baseline in the
 * environment forces the baseline.  Decided at the first rs_init/rs_step of the process. */
RS_API const char *rs_isa(void);

/* Complete state (for FMI get/set/serialize FMU state): a flat byte copy. */
RS_API size_t rs_state_size(const rs_instance *inst);
RS_API int rs_get_state(const rs_instance *inst, void *buf, size_t size);
RS_API int rs_set_state(rs_instance *inst, const void *buf, size_t size);

#ifdef __cplusplus
}
#endif
#endif
