/* The C ABI's answers to malformed states and arguments, tried from C the way firmware could
 * get them wrong: a short buffer (exactly as long as the caller says, so that valgrind or
 * AddressSanitizer sees any read past it), a misaligned one, one never initialised (zeroed,
 * random, or with a copied tag or header over garbage), one initialised but not reset, one
 * written by another layout version, and absurd sample times. Every call must return the
 * documented status; crates/slidercrank-ffi/check.sh runs this under valgrind (or a
 * sanitizer). Exit status 0 if every check passed. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slidercrank.h"

static int failures;

#define EXPECT(call, want)                                                                   \
    do {                                                                                     \
        ScStatus got_ = (call);                                                              \
        if (got_ != (want)) {                                                                \
            fprintf(stderr, "%s:%d: %s returned %d, expected %d (%s)\n", __FILE__, __LINE__, \
                    #call, (int)got_, (int)(want), #want);                                   \
            failures++;                                                                      \
        }                                                                                    \
    } while (0)

typedef ScStatus (*init_fn)(void *, size_t, float);
typedef ScStatus (*reset_fn)(void *, size_t, const float *, const float *);
typedef ScStatus (*step_fn)(void *, size_t, const float *, const ScReference *, float,
                            ScOutput *);

struct kind {
    const char *name;
    size_t size, align;
    float limit;
    init_fn init;
    reset_fn reset;
    step_fn step;
    /* What a non-finite measurement gives: the paper observer (no gates) holds the force and
     * reports the input; the tuned observer's gates reject it and predict. */
    ScStatus nan_status;
};

/* An exactly sized block (rounded up to the alignment, as aligned_alloc requires). */
static unsigned char *block(size_t size, size_t align) {
    size_t n = (size + align - 1) / align * align;
    unsigned char *p = aligned_alloc(align, n);
    if (p == NULL) {
        perror("aligned_alloc");
        exit(2);
    }
    memset(p, 0, n);
    return p;
}

static uint32_t lcg(uint32_t *s) {
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

static void check_kind(const struct kind *k) {
    const float zero[4] = { 0 };
    float q[4];
    ScReference r;
    ScOutput out;
    uint32_t seed = 12345;
    EXPECT(sc_sine_reference(0.0, &r), SC_STATUS_OK);
    EXPECT(sc_kinematics(r.theta1_rad, q), SC_STATUS_OK);

    /* Null. */
    EXPECT(k->init(NULL, k->size, k->limit), SC_STATUS_NULL_POINTER);
    EXPECT(k->reset(NULL, k->size, q, zero), SC_STATUS_NULL_POINTER);
    EXPECT(k->step(NULL, k->size, q, &r, 0.001f, &out), SC_STATUS_NULL_POINTER);

    /* Short: a 4-byte block holding version 1's tag ("SCS1"/"SCH1"), and a block one byte
     * short of the constant. Nothing may be read (valgrind would see it). */
    unsigned char *tiny = block(4, 4);
    memcpy(tiny, "1SCS", 4);
    EXPECT(k->init(tiny, 4, k->limit), SC_STATUS_BUFFER_TOO_SMALL);
    EXPECT(k->reset(tiny, 4, q, zero), SC_STATUS_BUFFER_TOO_SMALL);
    EXPECT(k->step(tiny, 4, q, &r, 0.001f, &out), SC_STATUS_BUFFER_TOO_SMALL);
    free(tiny);
    unsigned char *shorter = block(k->size - 1, 1);
    EXPECT(k->init(shorter, k->size - 1, k->limit), SC_STATUS_BUFFER_TOO_SMALL);
    EXPECT(k->step(shorter, k->size - 1, q, &r, 0.001f, &out), SC_STATUS_BUFFER_TOO_SMALL);
    free(shorter);

    /* Misaligned: 4 bytes into an aligned block (the header documents align 8). */
    unsigned char *big = block(k->size + k->align, k->align);
    EXPECT(k->init(big + 4, k->size, k->limit), SC_STATUS_MISALIGNED);
    EXPECT(k->reset(big + 4, k->size, q, zero), SC_STATUS_MISALIGNED);
    EXPECT(k->step(big + 4, k->size, q, &r, 0.001f, &out), SC_STATUS_MISALIGNED);
    free(big);

    unsigned char *s = block(k->size, k->align);
    /* Never initialised: zeroed, then random bytes. */
    EXPECT(k->reset(s, k->size, q, zero), SC_STATUS_NOT_INITIALIZED);
    EXPECT(k->step(s, k->size, q, &r, 0.001f, &out), SC_STATUS_NOT_INITIALIZED);
    for (size_t i = 0; i < k->size; i++) {
        s[i] = (unsigned char)lcg(&seed);
    }
    EXPECT(k->reset(s, k->size, q, zero), SC_STATUS_NOT_INITIALIZED);
    EXPECT(k->step(s, k->size, q, &r, 0.001f, &out), SC_STATUS_NOT_INITIALIZED);

    /* Initialised but not reset. */
    EXPECT(k->init(s, k->size, k->limit), SC_STATUS_OK);
    EXPECT(k->step(s, k->size, q, &r, 0.001f, &out), SC_STATUS_NOT_RESET);
    EXPECT(k->reset(s, k->size, q, zero), SC_STATUS_OK);
    EXPECT(k->step(s, k->size, q, &r, 0.001f, &out), SC_STATUS_OK);

    /* A copy of a working state elsewhere works (the state holds no pointers). */
    unsigned char *copy = block(k->size, k->align);
    memcpy(copy, s, k->size);
    EXPECT(k->step(copy, k->size, q, &r, 0.001f, &out), SC_STATUS_OK);

    /* The right 4-byte tag on garbage: refused by the checksum. */
    for (size_t i = 4; i < k->size; i++) {
        copy[i] = (unsigned char)lcg(&seed);
    }
    EXPECT(k->step(copy, k->size, q, &r, 0.001f, &out), SC_STATUS_CORRUPTED);
    /* A whole valid header (copied) on garbage: refused by the field checks; a reset
     * rebuilds the controller without reading it. */
    memcpy(copy, s, 32);
    for (size_t i = 32; i < k->size; i++) {
        copy[i] = (unsigned char)(0xa5 ^ (lcg(&seed) & 0x10));
    }
    EXPECT(k->step(copy, k->size, q, &r, 0.001f, &out), SC_STATUS_CORRUPTED);
    EXPECT(k->reset(copy, k->size, q, zero), SC_STATUS_OK);
    EXPECT(k->step(copy, k->size, q, &r, 0.001f, &out), SC_STATUS_OK);
    /* Another layout version in the tag (its low byte): another build's state. */
    copy[0] ^= 0x7f;
    EXPECT(k->step(copy, k->size, q, &r, 0.001f, &out), SC_STATUS_LAYOUT_MISMATCH);
    EXPECT(k->reset(copy, k->size, q, zero), SC_STATUS_LAYOUT_MISMATCH);
    free(copy);

    /* Absurd sample times: argument errors, nothing done. */
    const float bad_dt[] = { 0.0f, -0.001f, NAN, INFINITY, 1e-9f, 0.5f, 1e30f };
    for (size_t i = 0; i < sizeof bad_dt / sizeof bad_dt[0]; i++) {
        EXPECT(k->step(s, k->size, q, &r, bad_dt[i], &out), SC_STATUS_INVALID_ARGUMENT);
    }
    /* Non-finite measurements are faults, then it goes on. */
    const float nan_q[4] = { NAN, 0, 0, 0.3f };
    EXPECT(k->step(s, k->size, nan_q, &r, 0.001f, &out), k->nan_status);
    EXPECT(k->step(s, k->size, q, &r, 0.001f, &out), SC_STATUS_OK);
    if (out.samples != 3) {
        fprintf(stderr, "%s: %llu samples counted, expected 3\n", k->name,
                (unsigned long long)out.samples);
        failures++;
    }
    /* A state of another kind is not this one. */
    free(s);
}

int main(void) {
    const struct kind kinds[] = {
        { "hybrid", SC_HYBRID_STATE_SIZE, SC_HYBRID_STATE_ALIGN, INFINITY, sc_hybrid_init,
          sc_hybrid_reset, sc_hybrid_step, SC_STATUS_FAULT_NON_FINITE_INPUT },
        { "tuned", SC_TUNED_STATE_SIZE, SC_TUNED_STATE_ALIGN, SC_TUNED_FORCE_LIMIT_N,
          sc_tuned_init, sc_tuned_reset, sc_tuned_step, SC_STATUS_FAULT_MEASUREMENT_REJECTED },
        { "smc", SC_SMC_STATE_SIZE, SC_SMC_STATE_ALIGN, 40.0f, sc_smc_init, sc_smc_reset,
          sc_smc_step, SC_STATUS_FAULT_NON_FINITE_INPUT },
    };
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++) {
        check_kind(&kinds[i]);
    }
    /* Kinds are told apart. */
    unsigned char *s = block(SC_TUNED_STATE_SIZE, 8);
    float q[4];
    const float zero[4] = { 0 };
    ScReference r;
    ScOutput out;
    EXPECT(sc_sine_reference(0.0, &r), SC_STATUS_OK);
    EXPECT(sc_kinematics(r.theta1_rad, q), SC_STATUS_OK);
    EXPECT(sc_smc_init(s, SC_SMC_STATE_SIZE, 40.0f), SC_STATUS_OK);
    EXPECT(sc_hybrid_reset(s, SC_HYBRID_STATE_SIZE, q, zero), SC_STATUS_NOT_INITIALIZED);
    EXPECT(sc_tuned_step(s, SC_TUNED_STATE_SIZE, q, &r, 0.001f, &out), SC_STATUS_NOT_INITIALIZED);
    free(s);
    /* The reference's time is a double: 1 ms steps after 4.5 h stay 1 ms apart. */
    ScReference a, b;
    EXPECT(sc_sine_reference(16384.0, &a), SC_STATUS_OK);
    EXPECT(sc_sine_reference(16384.001, &b), SC_STATUS_OK);
    const double da = (double)b.a_m - (double)a.a_m, want = 0.001 * (double)a.da_m_s;
    if (fabs(da - want) > 2e-6) {
        fprintf(stderr, "reference at 4.5 h: a step of %g m over 1 ms, expected %g m\n", da,
                want);
        failures++;
    }
    EXPECT(sc_sine_reference(NAN, &a), SC_STATUS_INVALID_ARGUMENT);
    if (failures != 0) {
        fprintf(stderr, "states: %d checks FAILED\n", failures);
        return 1;
    }
    printf("states: every malformed state and argument returned its status\n");
    return 0;
}
