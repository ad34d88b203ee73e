/* The firmware guide's C program (docs/firmware-guide.md shows this file): the observer +
 * hybrid SRWNN + sliding-mode controller through the C ABI, as C firmware uses it. Built and
 * run on the host by `make ffi` (crates/slidercrank-ffi/check.sh); on a board, your start-up
 * code calls guide_main (or your own loop) instead of the host's main.
 *
 * The measurements come from the reference itself (a stand-in for your encoders), with one
 * corrupted sample to show the fault status. Uses no C library. */
#include "slidercrank.h"

/* [guide:state] */
/* The controller's state: caller-owned, static, of the size and alignment the header gives.
 * No heap, nothing else to allocate. */
static _Alignas(SC_HYBRID_STATE_ALIGN) unsigned char controller[SC_HYBRID_STATE_SIZE];
/* [guide:state-end] */

/* Returns 0 when every call returned what it should. */
int guide_main(void) {
    int bad = 0;
    ScReference r = { 0 };
    ScOutput out = { 0 };
    float q[4];
    const float zero[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
    const float dt = 0.001f; /* 1 kHz */

    /* [guide:init] */
    /* Before init, a step is refused (the state is all zeros). */
    bad |= sc_hybrid_step(controller, zero, &r, dt, &out) != SC_STATUS_NOT_INITIALIZED;
    /* Build the controller with a 40 N actuator limit; a bad argument is refused. */
    bad |= sc_hybrid_init(controller, sizeof controller, -1.0f) != SC_STATUS_INVALID_ARGUMENT;
    bad |= sc_hybrid_init(controller, sizeof controller, 40.0f) != SC_STATUS_OK;
    /* At start-up: the observer starts from the measured positions, at rest. */
    bad |= sc_sine_reference(0.0f, &r) != SC_STATUS_OK;
    bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK;
    bad |= sc_hybrid_reset(controller, q, zero) != SC_STATUS_OK;
    /* [guide:init-end] */

    for (int k = 0; k < 1000; k++) {
        /* [guide:step] */
        /* Every sample (your timer interrupt): positions q = (theta1, theta2, theta3, a) in
         * rad and m, the reference now, one step. */
        bad |= sc_sine_reference((float)k * dt, &r) != SC_STATUS_OK;
        bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK; /* your encoders */
        if (k == 500) {
            q[3] = __builtin_nanf(""); /* a corrupted reading */
        }
        ScStatus s = sc_hybrid_step(controller, q, &r, dt, &out);
        if (s == SC_STATUS_OK) {
            /* out.force_n: the force to hold until the next sample, within +-40 N. */
        } else if (s == SC_STATUS_FAULT_NON_FINITE_INPUT || s == SC_STATUS_FAULT_NON_FINITE_OUTPUT) {
            /* A fault: out.force_n is the last good force; count it, keep going. */
            bad |= k != 500;
        } else {
            bad = 1; /* a programming error: null pointer, misaligned or uninitialised state */
        }
        bad |= !(out.force_n <= 40.0f && out.force_n >= -40.0f);
        /* [guide:step-end] */
    }
    return bad;
}

#ifdef SC_GUIDE_HOST
int main(void) { return guide_main(); }
#endif
