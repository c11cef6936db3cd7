#!/usr/bin/env bash
# Regenerates docs/perf/step.md (the table), docs/perf/step.csv and docs/perf/step.png (the
# chart: ns per link-step against links, one curve per variant) from one run of the step
# benchmark at seven cloth sizes. Takes a few minutes; ratios are within the run.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -p bevy_mass_spring --no-default-features --bench step -- \
    16 32 64 128 181 256 316 --csv docs/perf/step.csv | tee docs/perf/step.md
cargo run -q -p mass_spring_lab -- --perf-csv docs/perf/step.csv
