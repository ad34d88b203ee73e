#!/usr/bin/env bash
# The fuzz targets, built with libFuzzer and run briefly (`make fuzz-smoke`, part of
# `make test`): needs a nightly toolchain (`cargo +nightly`), skipped without one. No
# cargo-fuzz: the flags below are the instrumentation cargo-fuzz passes (coverage only, no
# sanitizer: the control crate has no unsafe code). FUZZ_SECONDS per target (default 10).
# A crash leaves its input in fuzz/artifacts/ and fails the check.
set -euo pipefail
cd "$(dirname "$0")"
if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz: SKIPPED (no nightly toolchain; the proptest versions ran in cargo test)"
    exit 0
fi
seconds=${FUZZ_SECONDS:-10}
host=$(rustc +nightly -vV | sed -n 's/^host: //p')
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
# --target: the flags then apply to the targets only, not to build scripts.
cargo +nightly build --release --quiet --target "$host" --bins
mkdir -p artifacts
for t in controller_step recovery blob_loader; do
    mkdir -p "target/corpus/$t"
    "target/$host/release/$t" -max_total_time="$seconds" -seed=1 -print_final_stats=0 \
        -artifact_prefix="artifacts/$t-" "target/corpus/$t" 2>"target/$t.log" || {
        tail -30 "target/$t.log" >&2
        echo "fuzz: FAIL: $t crashed (input in fuzz/artifacts/)" >&2
        exit 1
    }
    echo "fuzz: $t: $(grep -o 'Done [0-9]* runs' "target/$t.log" | tail -1) in ${seconds} s, no crash"
done
