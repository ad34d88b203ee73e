/* The firmware guide's C program (docs/firmware-guide.md shows this file): the project's tuned
 * observer + hybrid SRWNN + sliding-mode controller (the one the README reports) through the C
 * ABI, as C firmware uses it. Built and run on the host by `make ffi`
 * (crates/slidercrank-ffi/check.sh); on a board, your start-up code calls guide_main (or your
 * own loop) instead of the host's main.
 *
 * The measurements come from the reference itself (a stand-in for your encoders), with one
 * corrupted sample to show the fault status. Uses no C library. */
#include "slidercrank.h"

/* [guide:state] */
/* The controller's state: caller-owned, static, of the size and alignment the header gives.
 * No heap, nothing else to allocate. Every call takes the buffer's size. */
static _Alignas(SC_TUNED_STATE_ALIGN) unsigned char controller[SC_TUNED_STATE_SIZE];
/* [guide:state-end] */

/* Returns 0 when every call returned what it should. */
int guide_main(void) {
    int bad = 0;
    ScReference r = { 0 };
    ScOutput out = { 0 };
    float q[4];
    const float zero[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
    const float dt = 0.001f; /* 1 kHz */
    const uintptr_t n = sizeof controller;

    /* [guide:init] */
    /* Before init, a step is refused (the state is all zeros). */
    bad |= sc_tuned_step(controller, n, zero, &r, dt, &out) != SC_STATUS_NOT_INITIALIZED;
    /* Build the controller with its 40 N actuator limit; a bad argument is refused. */
    bad |= sc_tuned_init(controller, n, -1.0f) != SC_STATUS_INVALID_ARGUMENT;
    bad |= sc_tuned_init(controller, n, (float)SC_TUNED_FORCE_LIMIT_N) != SC_STATUS_OK;
    /* A step before the first reset is refused too. */
    bad |= sc_tuned_step(controller, n, zero, &r, dt, &out) != SC_STATUS_NOT_RESET;
    /* At start-up: the observer starts from the measured positions, at rest. */
    bad |= sc_sine_reference(0.0, &r) != SC_STATUS_OK;
    bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK;
    bad |= sc_tuned_reset(controller, n, q, zero) != SC_STATUS_OK;
    /* [guide:init-end] */

    for (int k = 0; k < 1000; k++) {
        /* [guide:step] */
        /* Every sample (your timer interrupt): positions q = (theta1, theta2, theta3, a) in
         * rad and m, the reference now (time in double: no rounding after hours), one step. */
        bad |= sc_sine_reference((double)k * (double)dt, &r) != SC_STATUS_OK;
        bad |= sc_kinematics(r.theta1_rad, q) != SC_STATUS_OK; /* your encoders */
        if (k == 500) {
            q[3] = __builtin_nanf(""); /* a corrupted reading */
        }
        ScStatus s = sc_tuned_step(controller, n, q, &r, dt, &out);
        if (s == SC_STATUS_OK) {
            /* out.force_n: the force to hold until the next sample, within +-40 N. */
        } else if (s == SC_STATUS_FAULT_MEASUREMENT_REJECTED
                   || s == SC_STATUS_FAULT_NON_FINITE_INPUT
                   || s == SC_STATUS_FAULT_NON_FINITE_OUTPUT) {
            /* A fault: the observer's gates rejected the reading (the force comes from its
             * prediction) or the last good force is held; count it, keep going. */
            bad |= k != 500;
        } else {
            /* A programming error or a damaged state (null, misaligned, too small, not
             * initialised, another layout version, corrupted): init and reset again. */
            bad = 1;
        }
        bad |= !(out.force_n <= 40.0f && out.force_n >= -40.0f);
        /* [guide:step-end] */
    }
    return bad;
}

#ifdef SC_GUIDE_HOST
int main(void) { return guide_main(); }
#endif
