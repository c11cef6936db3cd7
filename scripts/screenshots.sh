#!/usr/bin/env bash
# Runs every windowed example in a real window under Xvfb, with Mesa's software Vulkan driver
# (Debian packages `xvfb` and `mesa-vulkan-drivers`), saves one PNG each and checks them.
#
#   scripts/screenshots.sh [OUT_DIR]      (default: docs/screenshots, the README's images)
#
# Each example runs N frames of exactly one fixed timestep (1/64 s of simulated time) each,
# checks that its model is in view and its image is not blank, and exits; then
# scripts/check_png.py checks the saved files again, independently. Exits 1 on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/screenshots}"
mkdir -p "$out"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/bevy_mass_spring/target}"
# The examples find assets/ through this when run outside `cargo run`.
export CARGO_MANIFEST_DIR="$PWD"

for tool in xvfb-run python3; do
    command -v "$tool" >/dev/null || { echo "screenshots: $tool not found" >&2; exit 1; }
done

# `--workspace` both times: bevy with the features `cargo test --workspace` built it with, so
# the examples reuse that build (the root package alone would build bevy again, ≈ 15 min from
# nothing). The next lines add the examples of the `avian`, `audio` and `inspector` features.
cargo build --workspace --examples --quiet
cargo build --workspace --example trampoline --example crane --features avian --quiet
cargo build --workspace --example string --example membrane --features audio --quiet
cargo build --workspace --example inspector --features inspector --quiet

failed=0
# shot FILE FRAMES EXAMPLE [ARGS...]: frames are fixed steps of 1/64 s of simulated time.
shot() {
    local file="$1" frames="$2" example="$3"
    shift 3
    local log="$out/$file.log" start
    start=$(date +%s)
    if timeout 600 xvfb-run -a -s "-screen 0 1280x720x24" \
        "$CARGO_TARGET_DIR/debug/examples/$example" "$@" \
        --screenshot "$out/$file.png" --frames "$frames" >"$log" 2>&1; then
        echo "ran  $example $* ($frames frames, $(( $(date +%s) - start )) s)"
        rm -f "$log"
    else
        echo "FAIL $example $*: see $log" >&2
        grep -E "ERROR|panicked" "$log" | tail -3 >&2 || true
        failed=1
    fi
}

shot rope        120 rope --dim 2
shot rope_1d      90 rope --dim 1
shot rope_3d     120 rope --dim 3
shot flag        256 flag
shot particles   256 particles
shot ropes       120 ropes
shot fracture     40 fracture
shot jelly        28 jelly
shot drape       300 drape
shot trampoline  200 trampoline
shot crane       200 crane
shot stability    90 stability
shot stability_fe 90 stability --two-fe
shot integration 120 integration
shot string       40 string
shot membrane     20 membrane
shot inspector   200 inspector

python3 scripts/check_png.py "$out"/*.png || failed=1
exit "$failed"
