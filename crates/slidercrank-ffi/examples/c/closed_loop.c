/* The C ABI in a 1 kHz loop: the paper's hybrid controller and the sliding-mode baseline,
 * each behind the observer, on a measurement stream made from the paper's reference with a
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

/* Runs both loops; returns 0 if every call returned SC_STATUS_OK. */
int sc_demo_run(uint64_t *hash_hybrid, uint64_t *hash_smc, uint32_t *last_hybrid,
                uint32_t *last_smc) {
    const float dt = 0.001f;
    const float zero[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
    ScReference r;
    float q[4];
    ScOutput out;
    int bad = 0;
    uint64_t hh = 0xcbf29ce484222325ULL, hs = 0xcbf29ce484222325ULL;

    bad |= sc_hybrid_init(hybrid_state, sizeof hybrid_state, __builtin_inff()) != SC_STATUS_OK;
    bad |= sc_smc_init(smc_state, sizeof smc_state, __builtin_inff()) != SC_STATUS_OK;
    bad |= sc_sine_reference(0.0f, &r) != SC_STATUS_OK;
    bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK;
    bad |= sc_hybrid_reset(hybrid_state, q, zero) != SC_STATUS_OK;
    bad |= sc_smc_reset(smc_state, q, zero) != SC_STATUS_OK;
    for (int k = 0; k < STEPS; k++) {
        const float t = (float)k * dt;
        const float disturbance = 0.02f * ((float)(k % 200) / 200.0f - 0.5f);
        bad |= sc_sine_reference(t, &r) != SC_STATUS_OK;
        bad |= sc_kinematics(r.theta1_rad + disturbance, q) != SC_STATUS_OK;
        bad |= sc_hybrid_step(hybrid_state, q, &r, dt, &out) != SC_STATUS_OK;
        hh = fnv_word(hh, bits(out.force_n));
        *last_hybrid = bits(out.force_n);
        bad |= sc_smc_step(smc_state, q, &r, dt, &out) != SC_STATUS_OK;
        hs = fnv_word(hs, bits(out.force_n));
        *last_smc = bits(out.force_n);
    }
    *hash_hybrid = hh;
    *hash_smc = hs;
    return bad;
}
