/* A designed controller from C: the SC_DESIGN of a `slidercrank design` run's design.h
 * (here the fixture tests/design/design.h) built with sc_design_init and run in the 1 kHz
 * loop of closed_loop.c (the paper's reference with a +-10 mrad sawtooth on the crank angle).
 * The forces' bit patterns go into an FNV-1a hash; examples/design_loop.rs runs the same
 * design from the generated design.rs with the Rust API and must print the same line
 * (crates/slidercrank-ffi/check.sh). Build: cc -I include -I tests/design design_loop.c
 * libslidercrank_ffi.a -lm (-DSC_DESIGN_HOST for the printing main). */
#include "slidercrank.h"
#include "design.h"

#define STEPS 2000

static uint64_t fnv_word(uint64_t h, uint32_t w) {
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

static _Alignas(SC_DESIGN_STATE_ALIGN) unsigned char design_state[SC_DESIGN_STATE_SIZE];

/* Runs the loop; returns 0 if every call returned SC_STATUS_OK or, for a step, a fault status
 * (step done: the stream is no closed loop, so the observer's gates may reject a sample of it;
 * the faults are counted in *faults and hashed with the forces). */
int sc_design_demo_run(uint64_t *hash, uint32_t *last, float *peak, uint32_t *faults) {
    const float dt = 0.001f;
    const float zero[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
    ScReference r;
    float q[4];
    ScOutput out;
    int bad = 0;
    *hash = 0xcbf29ce484222325ULL;
    *peak = 0.0f;
    *faults = 0;
    bad |= sc_design_check(&SC_DESIGN) != SC_STATUS_OK;
    bad |= sc_design_init(design_state, sizeof design_state, &SC_DESIGN) != SC_STATUS_OK;
    bad |= sc_sine_reference(0.0, &r) != SC_STATUS_OK;
    bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK;
    bad |= sc_design_reset(design_state, sizeof design_state, q, zero) != SC_STATUS_OK;
    for (int k = 0; k < STEPS; k++) {
        const double t = (double)k * 0.001;
        const float disturbance = 0.02f * ((float)(k % 200) / 200.0f - 0.5f);
        bad |= sc_sine_reference(t, &r) != SC_STATUS_OK;
        bad |= sc_kinematics(r.theta1_rad + disturbance, q) != SC_STATUS_OK;
        const ScStatus st = sc_design_step(design_state, sizeof design_state, q, &r, dt, &out);
        bad |= st != SC_STATUS_OK && st != SC_STATUS_FAULT_NON_FINITE_INPUT &&
               st != SC_STATUS_FAULT_NON_FINITE_OUTPUT && st != SC_STATUS_FAULT_MEASUREMENT_REJECTED;
        *faults += st != SC_STATUS_OK;
        bad |= out.samples != (uint64_t)k + 1;
        *hash = fnv_word(*hash, bits(out.force_n));
        *hash = fnv_word(*hash, (uint32_t)st);
        *last = bits(out.force_n);
        if (out.force_n > *peak) *peak = out.force_n;
        if (-out.force_n > *peak) *peak = -out.force_n;
    }
    /* The force limit is the design's. */
    bad |= *peak > SC_DESIGN.force_limit_n;
    return bad;
}

#ifdef SC_DESIGN_HOST
#include <inttypes.h>
#include <stdio.h>

int main(void) {
    uint64_t hash = 0;
    uint32_t last = 0;
    float peak = 0.0f;
    uint32_t faults = 0;
    int bad = sc_design_demo_run(&hash, &last, &peak, &faults);
    printf("design hash=%#018" PRIx64 " last=%#010" PRIx32 " faults=%" PRIu32 "\n", hash, last,
           faults);
    fprintf(stderr, "design: peak |force| %.3f N of %.1f N\n", (double)peak,
            (double)SC_DESIGN.force_limit_n);
    return bad ? 1 : 0;
}
#endif
