/* Host entry of the C example: runs the loops and prints the hashes (compared with
 * examples/closed_loop.rs by crates/slidercrank-ffi/check.sh). */
#include <inttypes.h>
#include <stdio.h>

int sc_demo_run(uint64_t hash[3], uint32_t last[3]);

int main(void) {
    static const char *const names[3] = { "hybrid", "smc", "tuned" };
    uint64_t hash[3] = { 0 };
    uint32_t last[3] = { 0 };
    int bad = sc_demo_run(hash, last);
    for (int i = 0; i < 3; i++) {
        printf("%s hash=%#018" PRIx64 " last=%#010" PRIx32 "\n", names[i], hash[i], last[i]);
    }
    return bad ? 1 : 0;
}
