/* One absurd reading must cost only the samples it spans plus the re-acquisition (issue 17):
 * two twins of each controller run on the same 1 kHz measurement stream (the paper's reference
 * with a +-10 mrad sawtooth on the crank angle); at t = 1 s one of them is given a single
 * sample with the slider reading q[3] = X. After it, that twin's statuses must be OK again and
 * its force within 0.5 N of the other twin's for good, within 500 samples (0.5 s).
 *
 * Prints, per controller and X, the samples in fault after the reading and the samples until
 * the force is back for good. Exit status 1 if the tuned controller (the one the README
 * reports, whose observer has the plausibility gates) misses the bound in any case. The paper's
 * controllers run behind the paper's observer, which has no gates (the paper's design,
 * docs/faults.md): their cost is printed, not enforced. check.sh runs it. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "slidercrank.h"

#define BEFORE 1000
#define AFTER 4000
#define BOUND 500

typedef ScStatus (*init_fn)(void *, size_t, float);
typedef ScStatus (*reset_fn)(void *, size_t, const float *, const float *);
typedef ScStatus (*step_fn)(void *, size_t, const float *, const ScReference *, float,
                            ScOutput *);

static _Alignas(8) unsigned char twin_a[SC_TUNED_STATE_SIZE];
static _Alignas(8) unsigned char twin_b[SC_TUNED_STATE_SIZE];

/* Returns 1 if the case meets the bound. */
static int run(const char *name, size_t size, float limit, init_fn init, reset_fn reset,
               step_fn step, float x) {
    const float zero[4] = { 0 };
    ScReference r;
    float q[4];
    ScOutput oa, ob;
    if (sc_sine_reference(0.0, &r) != SC_STATUS_OK || sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK ||
        init(twin_a, size, limit) != SC_STATUS_OK || init(twin_b, size, limit) != SC_STATUS_OK ||
        reset(twin_a, size, q, zero) != SC_STATUS_OK || reset(twin_b, size, q, zero) != SC_STATUS_OK) {
        printf("%s: setup failed\n", name);
        return 0;
    }
    long faults = 0, last_off = -1;
    for (int k = 0; k < BEFORE + AFTER; k++) {
        const float disturbance = 0.02f * ((float)(k % 200) / 200.0f - 0.5f);
        if (sc_sine_reference((double)k * 0.001, &r) != SC_STATUS_OK ||
            sc_kinematics(r.theta1_rad + disturbance, q) != SC_STATUS_OK) {
            return 0;
        }
        float qa[4] = { q[0], q[1], q[2], q[3] };
        if (k == BEFORE) {
            qa[3] = x;
        }
        ScStatus sa = step(twin_a, size, qa, &r, 0.001f, &oa);
        ScStatus sb = step(twin_b, size, q, &r, 0.001f, &ob);
        if (sb != SC_STATUS_OK) {
            printf("%s: the undisturbed twin returned %d\n", name, (int)sb);
            return 0;
        }
        if (k > BEFORE && sa != SC_STATUS_OK) {
            faults++;
        }
        if (k >= BEFORE && (sa != SC_STATUS_OK || !(fabsf(oa.force_n - ob.force_n) <= 0.5f))) {
            last_off = k;
        }
    }
    const long back = last_off < 0 ? 0 : last_off - BEFORE + 1;
    const int ok = back <= 1 + BOUND;
    printf("absurd reading: %-6s q[3] = %-6g: %5ld samples in fault after it, force back for good "
           "after %5ld samples%s (bound %d)\n",
           name, (double)x, faults, back, back >= AFTER ? " (never)" : "", 1 + BOUND);
    return ok;
}

int main(void) {
    const float xs[] = { 1e20f, 1e30f, 9.18e35f };
    int ok = 1;
    for (size_t i = 0; i < sizeof xs / sizeof xs[0]; i++) {
        (void)run("hybrid", SC_HYBRID_STATE_SIZE, 40.0f, sc_hybrid_init, sc_hybrid_reset,
                  sc_hybrid_step, xs[i]);
        ok &= run("tuned", SC_TUNED_STATE_SIZE, SC_TUNED_FORCE_LIMIT_N, sc_tuned_init,
                  sc_tuned_reset, sc_tuned_step, xs[i]);
        (void)run("smc", SC_SMC_STATE_SIZE, 40.0f, sc_smc_init, sc_smc_reset, sc_smc_step,
                  xs[i]);
    }
    return ok ? 0 : 1;
}
