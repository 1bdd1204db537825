/*
 * rotorstep_avx2.c: the C step (rotorstep.c) compiled a second time, for x86-64 CPUs with
 * AVX2 and FMA.  rotorstep.c hands rs_init and rs_step of its own models and instances to
 * this copy (the same source, hence the same structures) where the CPU and the operating
 * system support both (rs_isa); elsewhere its baseline code (SSE2) runs.  Its public names
 * are renamed below and hidden in the library; a public function added to rotorstep.c
 * needs a line here (the link fails on the duplicate otherwise).
 * Built by gcc-compatible compilers for x86-64.  On Windows, mingw-w64's gcc does not keep
 * the stack 32-byte aligned for AVX spills (gcc bug 54412): win64 builds assemble with
 * -muse-unaligned-vector-move (step.WIN64_FLAGS), which makes every vector move an
 * unaligned one.
 */
#if defined(__GNUC__) && defined(__x86_64__)
#pragma GCC target("avx2,fma")
#pragma GCC optimize("fp-contract=fast")
#define RS_ISA_COPY 1
#if defined(_WIN32)
#define RS_API
#else
#define RS_API __attribute__((visibility("hidden")))
#endif
#define rs_error rs_avx2_error
#define rs_free rs_avx2_free
#define rs_get_param rs_avx2_get_param
#define rs_get_state rs_avx2_get_state
#define rs_init rs_avx2_init
#define rs_layout rs_avx2_layout
#define rs_model_free rs_avx2_model_free
#define rs_model_from_memory rs_avx2_model_from_memory
#define rs_model_hash rs_avx2_model_hash
#define rs_model_load rs_avx2_model_load
#define rs_new rs_avx2_new
#define rs_outputs rs_avx2_outputs
#define rs_propagator_exps rs_avx2_propagator_exps
#define rs_propagator_fill rs_avx2_propagator_fill
#define rs_set_param rs_avx2_set_param
#define rs_set_propagator_fill rs_avx2_set_propagator_fill
#define rs_set_state rs_avx2_set_state
#define rs_set_sweep_series rs_avx2_set_sweep_series
#define rs_state_size rs_avx2_state_size
#define rs_step rs_avx2_step
#define rs_sweep_series_steps rs_avx2_sweep_series_steps
#define rs_table_entries rs_avx2_table_entries
#define rs_time rs_avx2_time
#define rs_isa rs_avx2_isa
#include "rotorstep.c"
#else
typedef int rs_avx2_copy_absent;   /* ISO C: a translation unit is not empty */
#endif
