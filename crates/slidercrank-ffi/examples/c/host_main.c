/* Host entry of the C example: runs the loops and prints the hashes (compared with
 * examples/closed_loop.rs by crates/slidercrank-ffi/check.sh). */
#include <inttypes.h>
#include <stdio.h>

int sc_demo_run(uint64_t *hash_hybrid, uint64_t *hash_smc, uint32_t *last_hybrid,
                uint32_t *last_smc);

int main(void) {
    uint64_t hh = 0, hs = 0;
    uint32_t lh = 0, ls = 0;
    int bad = sc_demo_run(&hh, &hs, &lh, &ls);
    printf("hybrid hash=%#018" PRIx64 " last=%#010" PRIx32 "\n", hh, lh);
    printf("smc hash=%#018" PRIx64 " last=%#010" PRIx32 "\n", hs, ls);
    return bad ? 1 : 0;
}
