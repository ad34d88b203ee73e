/* Bare-metal entry of the C example for the link check against the thumbv7em static library
 * (link only: no vector table or start-up code, which a real board's SDK provides). */
#include <stdint.h>

int sc_demo_run(uint64_t *hash_hybrid, uint64_t *hash_smc, uint32_t *last_hybrid,
                uint32_t *last_smc);

volatile uint64_t sc_demo_hashes[2];

void _start(void) {
    uint64_t hh, hs;
    uint32_t lh, ls;
    (void)sc_demo_run(&hh, &hs, &lh, &ls);
    sc_demo_hashes[0] = hh;
    sc_demo_hashes[1] = hs;
    for (;;) {
    }
}
