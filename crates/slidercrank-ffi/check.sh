#!/usr/bin/env bash
# The C ABI check (run by `make ffi` and `make test`):
#   1. include/slidercrank.h is what cbindgen generates from src/lib.rs now (installs the
#      pinned cbindgen into target/tools from crates.io if missing);
#   2. the C example (examples/c) built with the host's gcc against the host static library
#      prints the same hashes of every force as examples/closed_loop.rs (the Rust API); so does
#      examples/c/design_loop.c (a design's design.h through sc_design_init, the fixture
#      tests/design) against examples/design_loop.rs (the same design's design.rs);
#   3. tests/c/states.c tries forged, short, misaligned and uninitialised states and absurd
#      arguments and checks every status, under valgrind (installed with apt-get if missing
#      and root, as under CI; otherwise AddressSanitizer + UBSan); tests/c/absurd_reading.c
#      reports what one absurd reading costs each controller (enforced for the tuned one,
#      whose observer has the plausibility gates);
#   4. the same C file links with arm-none-eabi-gcc against the thumbv7em-none-eabihf static
#      library (link only). Needs the target (rustup, or the library sources firmware/check.sh
#      unpacks) and arm-none-eabi-gcc; without them that step prints SKIPPED (a failure under
#      CI=true, where firmware/check.sh has installed them first).
set -euo pipefail
cd "$(dirname "$0")"
FFI=$PWD
ROOT=$(cd ../.. && pwd)
OUT=$ROOT/target/ffi
mkdir -p "$OUT"
CBINDGEN_VERSION=0.29.4
say() { echo "ffi: $*"; }
fail() {
    echo "ffi: FAIL: $*" >&2
    exit 1
}

# --- 1. The header ------------------------------------------------------------------------
cbindgen=$ROOT/target/tools/bin/cbindgen
if ! [[ -x "$cbindgen" ]] || [[ "$("$cbindgen" --version)" != "cbindgen $CBINDGEN_VERSION" ]]; then
    say "installing cbindgen $CBINDGEN_VERSION into target/tools (cargo install)"
    cargo install --quiet --locked --version "$CBINDGEN_VERSION" cbindgen --root "$ROOT/target/tools"
fi
"$cbindgen" --quiet --config cbindgen.toml --crate slidercrank-ffi --output "$OUT/slidercrank.h"
if ! diff -u include/slidercrank.h "$OUT/slidercrank.h"; then
    fail "include/slidercrank.h is stale: regenerate it with
  (cd crates/slidercrank-ffi && $cbindgen --config cbindgen.toml --crate slidercrank-ffi --output include/slidercrank.h)"
fi
say "include/slidercrank.h is up to date (cbindgen $CBINDGEN_VERSION)"

# --- 2. Host: C == Rust ---------------------------------------------------------------------
CFLAGS=(-std=c11 -O2 -Wall -Wextra -Werror -ffp-contract=off -I include)
cargo build --release --quiet -p slidercrank-ffi
cc "${CFLAGS[@]}" examples/c/closed_loop.c examples/c/host_main.c \
    "$ROOT/target/release/libslidercrank_ffi.a" -lpthread -ldl -lm -o "$OUT/closed_loop_c"
c_out=$("$OUT/closed_loop_c") || fail "the C example exited non-zero: $c_out"
rust_out=$(cargo run --release --quiet -p slidercrank-ffi --example closed_loop)
[[ "$c_out" == "$rust_out" ]] || fail "the C example differs from the Rust API:
C:
$c_out
Rust:
$rust_out"
say "the C example on the host equals the Rust API bit for bit ($(wc -l <<<"$c_out") controllers x 2000 samples)"
# The firmware guide's C program (docs/firmware-guide.md): init, reset, step, status codes.
cc "${CFLAGS[@]}" -DSC_GUIDE_HOST examples/c/guide.c "$ROOT/target/release/libslidercrank_ffi.a" \
    -lpthread -ldl -lm -o "$OUT/guide_c"
"$OUT/guide_c" || fail "the firmware guide's C program (examples/c/guide.c) failed"
say "the firmware guide's C program runs on the host with the expected status codes"
# A design from C: the fixture's design.h (written by `slidercrank design`, tests/design/mech.toml
# says how) through sc_design_init, against the same design's design.rs through the Rust API.
cc "${CFLAGS[@]}" -DSC_DESIGN_HOST -I tests/design examples/c/design_loop.c \
    "$ROOT/target/release/libslidercrank_ffi.a" -lpthread -ldl -lm -o "$OUT/design_loop_c"
c_design=$("$OUT/design_loop_c" 2>"$OUT/design_loop_c.err") ||
    fail "the C design example exited non-zero: $c_design $(cat "$OUT/design_loop_c.err")"
rust_design=$(cargo run --release --quiet -p slidercrank-ffi --example design_loop)
[[ "$c_design" == "$rust_design" ]] || fail "the designed controller from design.h (C ABI) differs from design.rs (Rust API):
C:    $c_design
Rust: $rust_design"
say "a design's controller from design.h (sc_design_init) equals design.rs's with the Rust API bit for bit (2000 samples, forces and statuses, ${c_design##* }; $(sed 's/^design: //' "$OUT/design_loop_c.err"))"

# --- 3. Malformed states under valgrind -----------------------------------------------------
lib=$ROOT/target/release/libslidercrank_ffi.a
if ! command -v valgrind >/dev/null && [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
    say "installing valgrind (apt-get)"
    apt-get install -y -qq valgrind >/dev/null || { apt-get update -qq && apt-get install -y -qq valgrind >/dev/null; } || true
fi
if command -v valgrind >/dev/null; then
    cc "${CFLAGS[@]}" -g tests/c/states.c "$lib" -lpthread -ldl -lm -o "$OUT/states"
    valgrind --quiet --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
        "$OUT/states" || fail "tests/c/states.c failed under valgrind (status $?)"
    how="under valgrind"
else
    cc "${CFLAGS[@]}" -g -fsanitize=address,undefined -fno-sanitize-recover=all tests/c/states.c \
        "$lib" -lpthread -ldl -lm -o "$OUT/states"
    "$OUT/states" || fail "tests/c/states.c failed under AddressSanitizer/UBSan"
    how="under AddressSanitizer + UBSan (no valgrind)"
fi
say "forged, short, misaligned and uninitialised states each return their status ($how)"
cc "${CFLAGS[@]}" tests/c/absurd_reading.c "$lib" -lpthread -ldl -lm -o "$OUT/absurd_reading"
if "$OUT/absurd_reading"; then
    say "one absurd reading costs the tuned controller at most its sample plus 0.5 s of re-acquisition (the paper's, without gates, printed above)"
else
    fail "one absurd reading costs the tuned controller more than its sample plus 0.5 s (tests/c/absurd_reading.c)"
fi

# --- 4. Cortex-M4F link ---------------------------------------------------------------------------
skip_arm() {
    if [[ "${CI:-}" == "true" ]]; then fail "cannot link the C example for the M4F under CI: $*"; fi
    say "SKIPPED the M4F link of the C example: $*"
    exit 0
}
command -v arm-none-eabi-gcc >/dev/null || skip_arm "install gcc-arm-none-eabi (make firmware does)"
T=thumbv7em-none-eabihf
lib_src=$ROOT/firmware/target/toolchain/library
if rustup target list --installed 2>/dev/null | grep -x "$T" >/dev/null; then
    cargo build --release --quiet -p slidercrank-ffi --target "$T"
elif [[ -d "$lib_src" ]]; then
    RUSTC_BOOTSTRAP=1 __CARGO_TESTS_ONLY_SRC_ROOT="$lib_src" \
        cargo build --release --quiet -p slidercrank-ffi --target "$T" -Zbuild-std=core
else
    skip_arm "no $T target (run make firmware first, it provides one)"
fi
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffreestanding \
    -nostdlib "${CFLAGS[@]}" examples/c/closed_loop.c examples/c/arm_start.c \
    "$ROOT/target/$T/release/libslidercrank_ffi.a" -lgcc -o "$OUT/closed_loop_m4f.elf" ||
    fail "the C example does not link for the M4F"
arm-none-eabi-nm "$OUT/closed_loop_m4f.elf" | grep ' T sc_hybrid_step$' >/dev/null || fail "sc_hybrid_step missing from the M4F link"
size=$(arm-none-eabi-size "$OUT/closed_loop_m4f.elf" | awk 'NR == 2 {print $1 + $2 " B flash, " $2 + $3 " B RAM"}')
echo "ffi: OK: header up to date, C == Rust on the host, malformed states refused, C example linked for the M4F ($size)"
