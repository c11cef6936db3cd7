#!/usr/bin/env bash
# Plays the `string` example for SECONDS (default 60) through Bevy's audio into ALSA's null
# device (no sound card needed: a temporary HOME whose .asoundrc routes `default` there), under
# Xvfb, and prints the audio thread's counts as JSON: samples, blocks of 512, underruns (blocks
# that took longer to render than they last) and the worst load. The null device takes samples
# as fast as they come, so the world renders flat out: the count is of blocks slower than real
# time under full load, which a device with a 512-frame buffer would hear as underruns.
#
#   scripts/audio_underruns.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/bevy_mass_spring/target}"
export CARGO_MANIFEST_DIR="$PWD"
cargo build --workspace --example string --features audio --quiet
home="$(mktemp -d)"
trap 'rm -rf "$home"' EXIT
printf 'pcm.!default {\n    type null\n}\n' >"$home/.asoundrc"
HOME="$home" timeout $((seconds + 60)) xvfb-run -a -s "-screen 0 1280x720x24" \
    "$CARGO_TARGET_DIR/debug/examples/string" --exit-after "$seconds" 2>/dev/null | grep '^{'
