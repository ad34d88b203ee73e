#!/usr/bin/env bash
# Sizes, controller state, stack peak and per-step instruction counts of the firmware for one
# target, from the binaries check.sh built: `bash firmware/step_count.sh TARGET DIR`.
#
# Output lines (one per item, whitespace-separated):
#   image NAME FLASH_BYTES RAM_BYTES          flash = vectors + text + rodata + data image,
#                                             RAM = data + bss (+ the stack, not included)
#   step NAME STEPS MIN MAX STATE STACK CMIN CMAX
#       instructions executed per observer + controller step (min, max over STEPS samples of
#       the closed loop), controller state bytes (size_of the observed controller), stack
#       peak of a step (painted), and estimated cycles per step (min, max).
#   nofit NAME STATE                          the controller does not fit the board's RAM
#
# Instructions are exact: QEMU runs one instruction per translation block (-singlestep) and
# logs each executed block (-d exec,nochain); a step is counted from an entry of step_once to
# the next entry of stack_used (the probe calls it right after the step returns: the count
# includes the return and that call, 3-5 instructions). Cycles are estimated by weighting each
# executed instruction with the Cortex-M4 (or M0) timing of its mnemonic from the cores'
# technical reference manuals (loads 2, branches 2-3, VDIV/VSQRT 14, LDM/STM/PUSH/POP 1+N,
# ...), with zero flash wait states: about +-30% of real hardware.
set -euo pipefail
target=$1
dir=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

for b in closed-loop closed-loop-f32; do
    arm-none-eabi-size -A "$dir/$b" | awk -v name="$b" '
        $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
        $1 == ".data" { flash += $2; ram += $2 }
        $1 == ".bss" || $1 == ".uninit" { ram += $2 }
        END { printf "image %s %d %d\n", name, flash, ram }'
done

elf=$dir/step-probe
case $target in
    thumbv7em-*)
        machine=(-machine mps2-an386 -cpu cortex-m4)
        core=m4
        ;;
    thumbv6m-*)
        machine=(-machine microbit)
        core=m0
        ;;
esac

# Address -> estimated cycles of the instruction there.
arm-none-eabi-objdump -d --no-show-raw-insn "$elf" | awk -v core="$core" '
    /^ *[0-9a-f]+:\t/ {
        addr = $1; sub(":", "", addr); addr = sprintf("%8s", addr); gsub(/ /, "0", addr)
        m = $2; sub(/\..*$/, "", m)          # drop .w/.n/.f32 suffixes
        line = $0
        nregs = gsub(/,/, ",", line)         # rough register count for lists
        c = 1
        if (m ~ /^(ldr|ldrb|ldrh|ldrsb|ldrsh|ldrex)$/ || m ~ /^ldr(b|h|sb|sh)?(eq|ne|cs|cc|mi|pl|hi|ls|ge|lt|gt|le)?$/) c = 2
        else if (m ~ /^(ldrd|strd)$/) c = 3
        else if (m ~ /^(ldm|ldmia|ldmdb|stm|stmia|stmdb|push|pop|vpush|vpop|vldmia|vstmia|vldmdb|vstmdb)$/) {
            n = 0; if (match($0, /\{[^}]*\}/)) { lst = substr($0, RSTART, RLENGTH); n = gsub(/[a-z0-9]+/, "", lst) }
            c = 1 + n; if ($0 ~ /pc\}/) c += 2
        }
        else if (m ~ /^(vldr|vstr)$/) c = 2
        else if (m ~ /^(bl|blx|bx)$/) c = 3
        else if (m ~ /^(b|beq|bne|bcs|bcc|bmi|bpl|bhi|bls|bge|blt|bgt|ble|bvs|bvc|bhs|blo|cbz|cbnz|tbb|tbh)$/) c = 2
        else if (m ~ /^(sdiv|udiv)$/) c = 7
        else if (m ~ /^(vdiv|vsqrt)$/) c = 14
        else if (m ~ /^(vmla|vmls|vnmla|vnmls|vfma|vfms|vfnma|vfnms)$/) c = 3
        else if (m ~ /^(mla|mls)$/) c = 2
        if (core == "m0") {
            # Cortex-M0: loads/stores 2, branches taken 3, bl 4, multiply 1 (fast multiplier).
            if (m ~ /^(str|strb|strh)$/) c = 2
            if (m == "bl") c = 4
        }
        print addr, c
    }' >"$tmp/cycles"

nm=$(arm-none-eabi-nm "$elf")
begins=$(awk '/step_once/ {printf "%s,", $1}' <<<"$nm")
end=$(awk '/stack_used/ {print $1}' <<<"$nm")
[[ -n "$begins" && -n "$end" ]] || { echo "step_count: markers not found in $elf" >&2; exit 1; }

# QEMU names the symbol of every logged block; a stripped copy (same addresses) saves that.
arm-none-eabi-strip -o "$tmp/probe.elf" "$elf"
mkfifo "$tmp/trace"
awk -v b="$begins" -v e="$end" -v cyc="$tmp/cycles" '
    BEGIN {
        n = split(b, bs, ","); for (i = 1; i <= n; i++) if (bs[i] != "") begin[bs[i]] = 1
        while ((getline line < cyc) > 0) { split(line, f, " "); w[f[1]] = f[2] }
    }
    { split($4, f, "/"); pc = f[2] }
    counting { ni++; nc += (pc in w) ? w[pc] : 1 }
    pc in begin { counting = 1; ni = 0; nc = 0 }
    pc == e && counting { print ni, nc; counting = 0 }
' <"$tmp/trace" >"$tmp/counts" &
awk_pid=$!
timeout 900 qemu-system-arm "${machine[@]}" -nographic -semihosting-config enable=on,target=native \
    -singlestep -d exec,nochain -D "$tmp/trace" -kernel "$tmp/probe.elf" >"$tmp/sections"
wait "$awk_pid"
# Every step's count, for inspection (instructions, estimated cycles; sections in order).
cp "$tmp/counts" "$dir/step-counts.txt"

# Split the per-step counts by the sections the probe reported, in order.
awk -v counts="$tmp/counts" '
    $1 == "section" && $3 == "nofit" { print "nofit", $2, $4; next }
    $1 == "section" {
        name = $2; steps = $3; state = $4; stack = $5
        imin = cmin = 1e18; imax = cmax = 0
        for (k = 0; k < steps; k++) {
            if ((getline line < counts) <= 0) { print "step_count: too few counts" > "/dev/stderr"; exit 1 }
            split(line, f, " ")
            if (f[1] < imin) imin = f[1]; if (f[1] > imax) imax = f[1]
            if (f[2] < cmin) cmin = f[2]; if (f[2] > cmax) cmax = f[2]
        }
        printf "step %s %d %d %d %d %d %d %d\n", name, steps, imin, imax, state, stack, cmin, cmax
    }
    END { if ((getline line < counts) > 0) { print "step_count: more counts than steps" > "/dev/stderr"; exit 1 } }
' "$tmp/sections"
