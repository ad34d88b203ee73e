#!/usr/bin/env bash
# The wheel and the sdist (run by `make wheel` and `make test`):
#   1. the wheel is abi3 and manylinux_2_28 or older (its file name and its WHEEL tags);
#   2. LICENSE-MIT and LICENSE-APACHE are in the wheel and in the sdist;
#   3. the wheel installs into a clean venv and the Python test suite passes against it, with
#      no Rust toolchain on the PATH (and the package imported from that venv, not python/);
#   4. the sdist builds a wheel (the Rust crates compiled from the sdist alone, in the dev
#      profile to keep it cheap, reusing the dependencies the earlier steps compiled:
#      CARGO_TARGET_DIR is the workspace's target/) that installs into a second clean venv
#      and runs a closed loop.
# Usage: tests/wheel/check.sh DIST_DIR BUILD_PYTHON
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
DIST=$(cd "$1" && pwd)
BUILD_PY=$2
say() { echo "wheel: $*"; }
fail() {
    echo "wheel: FAIL: $*" >&2
    exit 1
}
t0=$SECONDS

shopt -s nullglob
wheels=("$DIST"/slidercrank-*.whl)
sdists=("$DIST"/slidercrank-*.tar.gz)
[[ ${#wheels[@]} -eq 1 ]] || fail "expected one wheel in $DIST, found ${#wheels[@]}"
[[ ${#sdists[@]} -eq 1 ]] || fail "expected one sdist in $DIST, found ${#sdists[@]}"
whl=${wheels[0]}
sdist=${sdists[0]}
name=$(basename "$whl")

# --- 1. Tags ------------------------------------------------------------------------------------
# slidercrank-0.1.0-cp311-abi3-manylinux_2_28_x86_64[.manylinux...].whl
tags=${name%.whl}
tags=${tags#*-*-}
[[ $tags == cp311-abi3-* ]] || fail "$name is not an abi3 wheel for CPython >= 3.11"
plat=${tags#cp311-abi3-}
ok=0
IFS=. read -ra plats <<<"$plat"
for p in "${plats[@]}"; do
    if [[ $p =~ ^manylinux_2_([0-9]+)_x86_64$ ]] && ((BASH_REMATCH[1] <= 28)); then ok=1; fi
    if [[ $p =~ ^manylinux(1|2010|2014)_x86_64$ ]]; then ok=1; fi
done
((ok)) || fail "$name: platform tag $plat is newer than manylinux_2_28"
wheel_meta=$("$BUILD_PY" -m zipfile -l "$whl")
wheel_tags=$("$BUILD_PY" - "$whl" <<'PY'
import sys, zipfile
z = zipfile.ZipFile(sys.argv[1])
w = next(n for n in z.namelist() if n.endswith(".dist-info/WHEEL"))
print(" ".join(l.split(": ", 1)[1] for l in z.read(w).decode().splitlines() if l.startswith("Tag: ")))
PY
)
[[ $wheel_tags == *cp311-abi3-manylinux_2_* || $wheel_tags == *cp311-abi3-manylinux2014* ]] ||
    fail "the WHEEL file's tags ($wheel_tags) do not match the file name"
size_kib=$(($(stat -c %s "$whl") / 1024))
say "$name: $size_kib KiB, tags $wheel_tags"

# --- 2. Licences --------------------------------------------------------------------------------
sdist_files=$(tar -tzf "$sdist")
for f in LICENSE-MIT LICENSE-APACHE; do
    grep -q "dist-info/licenses/$f\|dist-info/$f" <<<"$wheel_meta" || fail "$f is not in the wheel"
    grep -q "^[^/]*/$f$" <<<"$sdist_files" || fail "$f is not in the sdist"
done
say "LICENSE-MIT and LICENSE-APACHE are in the wheel and in the sdist"

# --- 3. The wheel in a clean venv, no Rust on the PATH ------------------------------------------
venv=$ROOT/target/wheel-venv
rm -rf "$venv"
"$BUILD_PY" -m venv "$venv"
# Nothing of Rust: only the venv and the system's directories.
clean_path="$venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
for tool in cargo rustc maturin; do
    if PATH=$clean_path command -v "$tool" >/dev/null; then fail "$tool is on the clean PATH"; fi
done
PATH=$clean_path "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    "$whl[dev,cluster,control,sweep]"
where=$(cd /tmp && PATH=$clean_path "$venv/bin/python" -c 'import slidercrank, sys; print(slidercrank.__file__)')
[[ $where == "$venv"/* ]] || fail "slidercrank was imported from $where, not from the wheel's venv"
lic=$(PATH=$clean_path "$venv/bin/python" - <<'PY'
from importlib.metadata import distribution
d = distribution("slidercrank")
print(" ".join(sorted(str(f).rsplit("/", 1)[-1] for f in d.files or () if "LICENSE" in str(f))))
PY
)
[[ $lic == "LICENSE-APACHE LICENSE-MIT" ]] || fail "the installed wheel's licences: '$lic'"
say "installed into a clean venv without cargo/rustc on the PATH; running the Python tests"
# -p no:cacheprovider: nothing written into the source tree's .pytest_cache.
(PATH=$clean_path "$venv/bin/python" -m pytest -q -p no:cacheprovider tests) ||
    fail "the Python tests fail against the installed wheel"

# --- 4. The sdist builds a working install --------------------------------------------------------
work=$ROOT/target/sdist-check
rm -rf "$work" && mkdir -p "$work"
CARGO_TARGET_DIR=$ROOT/target MATURIN_PEP517_ARGS="--profile dev" "$BUILD_PY" -m pip wheel --quiet --disable-pip-version-check \
    --no-deps -w "$work" "$sdist" || fail "the sdist does not build"
svenv=$work/venv
"$BUILD_PY" -m venv "$svenv"
PATH="$svenv/bin:/usr/bin:/bin" "$svenv/bin/python" -m pip install --quiet \
    --disable-pip-version-check "$work"/slidercrank-*.whl
(cd /tmp && PATH="$svenv/bin:/usr/bin:/bin" "$svenv/bin/python" -c '
import slidercrank as sc
r = sc.simulate("hybrid", t_final=0.5)
assert r.completed and r.metrics["rms_e4"] < 1e-3, r
print("wheel: the sdist build runs the hybrid: RMS e4 %.4f mm" % (1e3 * r.metrics["rms_e4"]))
')
say "OK ($((SECONDS - t0)) s): $name ($size_kib KiB), tests pass against it, the sdist installs"
