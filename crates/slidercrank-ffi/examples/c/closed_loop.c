/* The C ABI in a 1 kHz loop: the paper's hybrid controller, the project's tuned hybrid and the
 * sliding-mode baseline, each behind its observer, on a measurement stream made from the paper's reference with a
 * sawtooth disturbance of the crank angle (+-10 mrad). Uses no C library, so that the same
 * file links for the host (with host_main.c) and for a Cortex-M4F (with arm_start.c).
 * The forces' bit patterns go into an FNV-1a hash; examples/closed_loop.rs computes the same
 * loop with the Rust API and must print the same hashes. */
#include "slidercrank.h"

#define STEPS 2000

static uint64_t fnv_word(uint64_t h, uint32_t w) {
    /* Eight bytes per word (the Rust side widens f32 bits to u64). */
    uint64_t x = w;
    for (int i = 0; i < 8; i++) {
        h ^= (x >> (8 * i)) & 0xff;
        h *= 0x00000100000001b3ULL;
    }
    return h;
}

static uint32_t bits(float f) {
    union { float f; uint32_t u; } v = { f };
    return v.u;
}

/* Aligned, caller-owned state (the sizes and alignments come from the header). */
static _Alignas(SC_HYBRID_STATE_ALIGN) unsigned char hybrid_state[SC_HYBRID_STATE_SIZE];
static _Alignas(SC_SMC_STATE_ALIGN) unsigned char smc_state[SC_SMC_STATE_SIZE];
static _Alignas(SC_TUNED_STATE_ALIGN) unsigned char tuned_state[SC_TUNED_STATE_SIZE];

/* Runs the three loops; returns 0 if every call returned SC_STATUS_OK. hash[i], last[i]:
 * hybrid, smc, tuned. */
int sc_demo_run(uint64_t hash[3], uint32_t last[3]) {
    const float dt = 0.001f;
    const float zero[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
    ScReference r;
    float q[4];
    ScOutput out;
    int bad = 0;
    for (int i = 0; i < 3; i++) {
        hash[i] = 0xcbf29ce484222325ULL;
    }

    bad |= sc_hybrid_init(hybrid_state, sizeof hybrid_state, __builtin_inff()) != SC_STATUS_OK;
    bad |= sc_smc_init(smc_state, sizeof smc_state, __builtin_inff()) != SC_STATUS_OK;
    bad |= sc_tuned_init(tuned_state, sizeof tuned_state, SC_TUNED_FORCE_LIMIT_N) != SC_STATUS_OK;
    bad |= sc_sine_reference(0.0, &r) != SC_STATUS_OK;
    bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK;
    bad |= sc_hybrid_reset(hybrid_state, sizeof hybrid_state, q, zero) != SC_STATUS_OK;
    bad |= sc_smc_reset(smc_state, sizeof smc_state, q, zero) != SC_STATUS_OK;
    bad |= sc_tuned_reset(tuned_state, sizeof tuned_state, q, zero) != SC_STATUS_OK;
    for (int k = 0; k < STEPS; k++) {
        /* Time as a sample count times the step, in double (exact for centuries). */
        const double t = (double)k * 0.001;
        const float disturbance = 0.02f * ((float)(k % 200) / 200.0f - 0.5f);
        bad |= sc_sine_reference(t, &r) != SC_STATUS_OK;
        bad |= sc_kinematics(r.theta1_rad + disturbance, q) != SC_STATUS_OK;
        bad |= sc_hybrid_step(hybrid_state, sizeof hybrid_state, q, &r, dt, &out) != SC_STATUS_OK;
        hash[0] = fnv_word(hash[0], bits(out.force_n));
        last[0] = bits(out.force_n);
        bad |= sc_smc_step(smc_state, sizeof smc_state, q, &r, dt, &out) != SC_STATUS_OK;
        hash[1] = fnv_word(hash[1], bits(out.force_n));
        last[1] = bits(out.force_n);
        bad |= sc_tuned_step(tuned_state, sizeof tuned_state, q, &r, dt, &out) != SC_STATUS_OK;
        hash[2] = fnv_word(hash[2], bits(out.force_n));
        last[2] = bits(out.force_n);
        bad |= out.samples != (uint64_t)k + 1;
    }
    return bad;
}
