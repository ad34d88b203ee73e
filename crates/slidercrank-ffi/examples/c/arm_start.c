/* Bare-metal entry of the C example for the link check against the thumbv7em static library
 * (link only: no vector table or start-up code, which a real board's SDK provides). */
#include <stdint.h>

int sc_demo_run(uint64_t hash[3], uint32_t last[3]);

volatile uint64_t sc_demo_hashes[3];

void _start(void) {
    uint64_t hash[3];
    uint32_t last[3];
    (void)sc_demo_run(hash, last);
    for (int i = 0; i < 3; i++) {
        sc_demo_hashes[i] = hash[i];
    }
    for (;;) {
    }
}
