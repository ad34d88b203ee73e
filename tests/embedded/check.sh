#!/usr/bin/env bash
# The no_std / no-alloc check of slidercrank-control (run by `make test`).
#
# 1. Builds the firmware-like consumer in this folder (#![no_std], #![no_main], panic = "abort",
#    no allocator) in release mode, links it for the host and runs it: it exits 0 only if the
#    model's results are finite and consistent.
# 2. Proves the check can fail: the same build with `extern crate alloc;` or `extern crate std;`
#    added must be rejected by the compiler with the expected error.
set -euo pipefail
cd "$(dirname "$0")"

rustfmt --edition 2021 --check src/main.rs
cargo clippy --release --quiet -- -D warnings
cargo run --release --quiet
echo "embedded: the no_std consumer of slidercrank-control linked and ran (exit status 0)"

expect_failure() {
    local feature=$1 pattern=$2 out
    if out=$(cargo build --release --quiet --features "$feature" 2>&1); then
        echo "embedded: FAIL: the build with '$feature' succeeded, the check would miss it" >&2
        exit 1
    fi
    if ! grep -q -- "$pattern" <<<"$out"; then
        echo "embedded: FAIL: the build with '$feature' failed for another reason:" >&2
        echo "$out" >&2
        exit 1
    fi
    echo "embedded: a build that links ${feature#selftest-} is rejected ($pattern)"
}
expect_failure selftest-alloc "no global memory allocator found"
expect_failure selftest-std "duplicate lang item"
