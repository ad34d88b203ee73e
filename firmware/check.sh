#!/usr/bin/env bash
# The firmware check (run by `make firmware` and `make test`).
#
# For thumbv7em-none-eabihf (Cortex-M4F, QEMU mps2-an386) and thumbv6m-none-eabi (Cortex-M0,
# QEMU microbit):
#   1. builds the firmware binaries (closed-loop, panic-never, step-probe; full and f32-only);
#   2. the panic-never build links only if no panic path survives optimisation;
#   3. runs closed-loop under QEMU and compares its report with the host's, byte for byte
#      (every force is hashed by its bit pattern);
#   4. fails if the f32-only build links any software double-precision routine (and checks that
#      the same scan finds them in the f64 build, so the scan itself works);
#   5. counts the instructions of each controller step under QEMU (-singlestep -d exec) and
#      writes them, with sizes and stack peaks, to target/budget-<target>.txt;
#   5b. (M4F) the `design` binary, built from a design's generated design.rs (the fixture
#      crates/slidercrank-ffi/tests/design), prints the same forces' hash under QEMU as the
#      host's f32 run of the same configuration (`host design`);
#   6. (M4F) processor in the loop: the `pil` binary under QEMU controls the simulated plant
#      over the emulated UART; its forces must equal the host's f32 run bit for bit and a
#      changed gain must be refused at the handshake (crates/slidercrank-sim/tests/pil.rs,
#      SLIDERCRANK_PIL_SECONDS long, default 10).
# Ends with one summary line. Where neither the tools nor a way to build for the targets can be
# had, prints one SKIPPED line and exits 0, except under CI=true, where that is a failure.
#
# How the targets are built, in order of preference: an installed rustup target; `rustup
# target add`; `cargo -Zbuild-std=core` with the library sources from ../shared/toolchain
# (beside the repository, as CI lays it out), unpacked under firmware/target. Set
# SLIDERCRANK_FW_BUILD=build-std to force the last one.
set -euo pipefail
cd "$(dirname "$0")"
FW=$PWD
ROOT=$(cd .. && pwd)
OUT=$FW/target
mkdir -p "$OUT"
TARGETS=(thumbv7em-none-eabihf thumbv6m-none-eabi)
t_start=$SECONDS

say() { echo "firmware: $*"; }
fail() {
    echo "firmware: FAIL: $*" >&2
    exit 1
}
skip() {
    if [[ "${CI:-}" == "true" ]]; then
        fail "cannot run the firmware check under CI: $*"
    fi
    echo "firmware: SKIPPED: $*"
    exit 0
}

cargo fmt --check || { echo "firmware: FAIL: cargo fmt --check (run cargo fmt in firmware/)" >&2; exit 1; }

# --- 1. Debian packages -----------------------------------------------------------------------
need_tools() {
    local missing=()
    command -v arm-none-eabi-nm >/dev/null || missing+=(binutils-arm-none-eabi)
    command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
    command -v arm-none-eabi-gcc >/dev/null || missing+=(gcc-arm-none-eabi)
    echo "${missing[@]}"
}
missing=$(need_tools)
if [[ -n "$missing" ]]; then
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
        say "installing the Debian packages $missing (apt-get)"
        export DEBIAN_FRONTEND=noninteractive
        # shellcheck disable=SC2086
        { apt-get update -qq && apt-get install -y -qq --no-install-recommends $missing; } \
            >"$OUT/apt.log" 2>&1 || skip "apt-get could not install $missing (see $OUT/apt.log)"
    else
        skip "install the Debian packages $missing (needs root and apt-get)"
    fi
    missing=$(need_tools)
    [[ -z "$missing" ]] || skip "still missing after apt-get: $missing"
fi

# --- 2. A way to build for each target ----------------------------------------------------------
# Prints "installed" or "build-std"; unpacks the library sources for build-std once.
LIB_SRC=""
build_mode() {
    local target=$1
    if [[ "${SLIDERCRANK_FW_BUILD:-}" != "build-std" ]] && command -v rustup >/dev/null; then
        if rustup target list --installed 2>/dev/null | grep -x "$target" >/dev/null; then
            echo installed
            return
        fi
        if timeout 120 rustup target add "$target" >"$OUT/rustup-$target.log" 2>&1; then
            echo installed
            return
        fi
    fi
    if [[ -z "$LIB_SRC" ]]; then
        local ver tarball
        ver=$(rustc -V | awk '{print $2}')
        tarball=$ROOT/../shared/toolchain/rust-$ver-library-core-min.tar.xz
        [[ -f "$tarball" ]] || return 1
        if [[ ! -f "$OUT/toolchain/$ver.stamp" ]]; then
            rm -rf "$OUT/toolchain" && mkdir -p "$OUT/toolchain"
            tar -C "$OUT/toolchain" -xJf "$tarball"
            touch "$OUT/toolchain/$ver.stamp"
        fi
        LIB_SRC=$OUT/toolchain/library
    fi
    echo build-std
}

# cargo for the firmware crate and a target, the way build_mode chose.
fw_cargo() {
    local mode=$1 target=$2
    shift 2
    if [[ "$mode" == build-std ]]; then
        RUSTC_BOOTSTRAP=1 __CARGO_TESTS_ONLY_SRC_ROOT="$LIB_SRC" \
            cargo "$@" -Zbuild-std=core --target "$target"
    else
        cargo "$@" --target "$target"
    fi
}

declare -A MODE
for t in "${TARGETS[@]}"; do
    m=$(build_mode "$t") || skip "no way to build for $t: no rustup target, \`rustup target add $t\` failed, and no ../shared/toolchain/rust-$(rustc -V | awk '{print $2}')-library-core-min.tar.xz for -Zbuild-std=core"
    MODE[$t]=$m
    say "$t: building with the $m core library"
done

# --- 3. The host's binary (it prints, per target, what that target's closed-loop prints) ---------
cargo build --release --quiet --bin host
# The host binary also checks that firmware_config() is (HybridConfig::tuned(), ObserverConfig::tuned()) (status 2 if not).
host_any=$(target/release/host) || fail "the host binary failed (see its message above)"
STEPS_RUN=$(sed -n '1s/.*steps=\([0-9]*\).*/\1/p' <<<"$host_any")

qemu_run() {
    local target=$1 elf=$2
    shift 2
    local machine
    case $target in
        thumbv7em-*) machine=(-machine mps2-an386 -cpu cortex-m4) ;;
        thumbv6m-*) machine=(-machine microbit) ;;
    esac
    timeout 600 qemu-system-arm "${machine[@]}" -nographic \
        -semihosting-config enable=on,target=native "$@" -kernel "$elf"
}

SOFT_DOUBLE='__aeabi_d[a-z0-9]*|__aeabi_[fiul]+2d|__(add|sub|mul|div|neg|eq|ne|lt|le|gt|ge|un|cmp)df[23]|__(extendsf|truncdf)[a-z0-9]*|__float[a-z]*df|__fix[a-z]*df[a-z]*'
# A symbol that is one of them, plain or as the tail of a mangled name (with target rustflags
# the installed compiler_builtins' routines can come out v0-mangled: `..._8___adddf3`).
SOFT_DOUBLE_SYM="(^|[0-9_])($SOFT_DOUBLE)\$"

summary=()
for t in "${TARGETS[@]}"; do
    mode=${MODE[$t]}
    rel=$OUT/$t/release
    keep=$OUT/$t/checked
    mkdir -p "$keep"
    # --- 4. Builds: f32-only first (kept aside), then the full set ------------------------------
    fw_cargo "$mode" "$t" build --release --quiet --features rt,f32-only \
        --bin closed-loop --bin panic-never ||
        fail "$t: the f32-only build failed (a panic-never link error means a panic path survived)"
    cp "$rel/closed-loop" "$keep/closed-loop-f32"
    cp "$rel/panic-never" "$keep/panic-never-f32"
    fw_cargo "$mode" "$t" build --release --quiet --features rt \
        --bin closed-loop --bin panic-never --bin step-probe --bin guide ||
        fail "$t: the build failed (a panic-never link error means a panic path survived)"
    for b in closed-loop panic-never step-probe guide; do cp "$rel/$b" "$keep/$b"; done
    if [[ $t == thumbv7em-* ]]; then
        fw_cargo "$mode" "$t" build --release --quiet --features rt --bin pil --bin design ||
            fail "$t: the processor-in-the-loop or design binary failed to build"
        cp "$rel/pil" "$keep/pil"
        cp "$rel/design" "$keep/design"
    fi
    say "$t: panic-never links (f32 + f64 and f32-only): no panic path survives"

    # --- 5. Under QEMU, against the host ----------------------------------------------------------
    host=$(target/release/host "$t") || fail "the host binary failed for $t"
    host_f32=$(grep '^f32 ' <<<"$host")
    [[ -n "$host_f32" ]] || fail "the host printed no f32 line"
    got=$(qemu_run "$t" "$keep/closed-loop") || fail "$t: closed-loop exited non-zero: $got"
    [[ "$got" == "$host" ]] || fail "$t: the forces differ from the host's:
host:
$host
$t:
$got"
    got32=$(qemu_run "$t" "$keep/closed-loop-f32") || fail "$t: closed-loop (f32-only) exited non-zero"
    [[ "$got32" == "$host_f32" ]] || fail "$t: the f32-only forces differ from the host's:
$host_f32
$got32"
    qemu_run "$t" "$keep/panic-never" >/dev/null || fail "$t: panic-never exited non-zero"
    # The firmware guide's program (docs/firmware-guide.md), on the board that holds it.
    if [[ $t == thumbv7em-* ]]; then
        guide=$(qemu_run "$t" "$keep/guide") || fail "$t: the guide's program failed: $guide"
        say "$t: $guide"
        # A design's controller: the generated design.rs of the fixture
        # crates/slidercrank-ffi/tests/design, on the board and in the host's f32 run.
        d_start=$SECONDS
        want=$(target/release/host design) || fail "the host binary failed for the design"
        got_d=$(qemu_run "$t" "$keep/design") || fail "$t: the design binary failed: $got_d"
        [[ "$got_d" == "$want" ]] || fail "$t: the design's forces differ from the host's f32 run:
host: $want
$t: $got_d"
        say "$t: a design's controller (design.rs of crates/slidercrank-ffi/tests/design) matches the host's f32 run bit for bit ($STEPS_RUN samples, $((SECONDS - d_start)) s)"
    fi
    ran=$(grep -v does-not-fit <<<"$host" | awk '{print $1 " " $2}' | paste -sd, - | sed 's/,/, /g')
    say "$t: QEMU matches the host bit for bit ($ran, $STEPS_RUN samples each)"
    if grep -q does-not-fit <<<"$host"; then
        say "$t: the tuned 5x8 hybrid does not fit this board; it runs the paper-size 2x2 instead"
    fi

    # --- 6. No software double in the f32-only firmware ---------------------------------------------
    for b in closed-loop panic-never; do
        found=$(arm-none-eabi-nm "$keep/$b-f32" | awk '{print $NF}' | grep -E "$SOFT_DOUBLE_SYM" | tr '\n' ' ' || true)
        [[ -z "$found" ]] || fail "$t: the f32-only $b links software double routines: $found"
    done
    # (No `grep -q`: it would stop reading early and, under pipefail, fail the pipeline.)
    if ! arm-none-eabi-nm "$keep/closed-loop" | awk '{print $NF}' | grep -E "$SOFT_DOUBLE_SYM" >/dev/null; then
        fail "$t: the scan finds no software double even in the f64 build: the pattern is broken"
    fi
    say "$t: the f32-only firmware links no software double routine"

    # --- 7. Step cost, sizes, stack ------------------------------------------------------------------
    bash "$FW/step_count.sh" "$t" "$keep" >"$OUT/budget-$t.txt" || fail "$t: step count failed"
    sed "s/^/firmware: $t: /" "$OUT/budget-$t.txt"
    # --- 8. Processor in the loop (M4F): the host's plant, the firmware's controller -------------
    if [[ $t == thumbv7em-* ]]; then
        # The reproduction-length run, 10 s at 1 kHz (10,000 samples): measured 495-762 s wall
        # on the shared 2-vCPU guest at load 11-17, 50-76 ms a sample (docs/pil.md, "Speed");
        # SLIDERCRANK_PIL_SECONDS=1 for a quick check.
        pil_s=${SLIDERCRANK_PIL_SECONDS:-10}
        say "$t: processor in the loop ($pil_s s at 1 kHz under QEMU, cargo test --test pil)"
        pil_start=$SECONDS
        (cd "$ROOT" && SLIDERCRANK_PIL_ELF="$keep/pil" SLIDERCRANK_PIL_SECONDS="$pil_s" \
            cargo test --quiet -p slidercrank-sim \
            --test pil -- --nocapture --test-threads 1) >"$OUT/pil-$t.txt" 2>&1 ||
            fail "$t: the processor-in-the-loop test failed (see $OUT/pil-$t.txt)"
        grep '^PIL' "$OUT/pil-$t.txt" | sed "s/^/firmware: $t: /"
        say "$t: processor in the loop: forces equal the host's f32 run bit for bit, a changed gain is refused ($((SECONDS - pil_start)) s)"
    fi
    summary+=("$t ok")
done

# --- 9. Targets on the M4F ---------------------------------------------------------------------------
# The targets: the 2x2 f32 step within 3,500 instructions; the 5x8 f32 step within a 10 kHz
# period at 168 MHz with 30% headroom (11,760 estimated cycles), reported for the ordinary step
# and for the step whose projection acts (the worst case of the adaptation). A step above the
# regression bounds (4,500 instructions; 33,600 cycles, 20% of a 1 kHz period) fails the check;
# the targets are reported either way.
m4=$OUT/budget-thumbv7em-none-eabihf.txt
f32_2x2=$(awk '$1 == "step" && $2 == "f32-hybrid-2x2" {print $5}' "$m4")
f32_5x8_cycles=$(awk '$1 == "step" && $2 == "f32-hybrid-5x8" {print $9}' "$m4")
f32_5x8_proj=$(awk '$1 == "step" && $2 == "f32-hybrid-5x8-projecting" {print $9}' "$m4")
verdict() { if [[ "$1" -le "$2" ]]; then echo "met"; else echo "missed by $(($1 - $2))"; fi; }
say "M4F f32 2x2 step: max $f32_2x2 instructions (target 3500: $(verdict "$f32_2x2" 3500)); f32 5x8 step: max ~$f32_5x8_cycles cycles (target 11760: $(verdict "$f32_5x8_cycles" 11760)), ~$f32_5x8_proj when the projection acts ($(verdict "$f32_5x8_proj" 11760))"
[[ "$f32_5x8_proj" -le 33600 ]] || fail "the M4F f32 5x8 step with the projection takes ~$f32_5x8_proj cycles, above 33600"
[[ "$f32_2x2" -le 4500 ]] || fail "the M4F f32 2x2 step takes $f32_2x2 instructions, above the 4500 regression bound"
[[ "$f32_5x8_cycles" -le 33600 ]] || fail "the M4F f32 5x8 step takes ~$f32_5x8_cycles cycles, above 33600 (20% of 1 ms at 168 MHz)"

echo "firmware: OK: ${#TARGETS[@]} targets built, panic-never linked, QEMU == host bit for bit, f32-only without soft double, M4F f32 step max $f32_2x2 instructions (2x2) / ~$f32_5x8_cycles cycles (5x8), $((SECONDS - t_start)) s"
