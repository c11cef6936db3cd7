#!/usr/bin/env bash
# Regenerates docs/perf/: for each scene (cloth, rope, lattice, particles, and the peers' cloth and
# rope) the benchmark's table (SCENE.md), the rows behind its chart (SCENE.csv) and the chart
# (SCENE.png: ns per link-step against links, log-log, one curve per variant). Each benchmark is
# one run: its ratios are within the run. Takes ten minutes or so; the peers' crate (avian,
# Rapier) builds on its first run. MASS_SPRING_PEERS=0 leaves the peers out.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="$(mktemp -d)"
bench() { cargo bench -q -p bevy_mass_spring --no-default-features --bench "$@"; }
bench step -- --scene cloth 16 32 64 128 181 256 316 --csv "$runs/cloth.csv" | tee docs/perf/cloth.md
bench step -- --scene rope 100 1000 10000 100000 1000000 --csv "$runs/rope.csv" | tee docs/perf/rope.md
bench step -- --scene lattice 5 8 12 18 26 38 --csv "$runs/lattice.csv" | tee docs/perf/lattice.md
bench contacts -- 1000 10000 100000 1000000 --csv "$runs/particles.csv" | tee docs/perf/particles.md
if [ "${MASS_SPRING_PEERS:-1}" = 1 ]; then
    cargo bench -q --manifest-path crates/mass_spring_peers/Cargo.toml --bench peers -- \
        --cloth 32,64,128 --rope 1000,10000 --csv "$runs/peers.csv" | tee docs/perf/peers.md
fi
cargo run -q -p mass_spring_lab -- --out docs/perf --perf-csv "$runs"/*.csv
