#!/usr/bin/env bash
# The command's memory per mass and per link (docs/benchmarks.md): peak resident memory of
# `mass-spring run SCENE --steps 10` over ropes (one link a mass) and 2D lattices (four links
# a mass) of growing size, fitted by least squares to `base + a masses + b links`.
#
#   bash scripts/memory.sh [path/to/mass-spring]
set -euo pipefail
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/mass-spring}"
dir="$(mktemp -d)"
rows=()
for n in 100000 400000 1000000; do
    echo "(dimension: 1, sample_rate: 1000.0, masses: [], links: [], builders: [Rope(name: \"r\", from: (0.0), to: ($n.0), segments: $((n - 1)), law: (stiffness: 100.0, damping: 0.1))])" >"$dir/rope_$n.ron"
done
for s in 300 600; do
    echo "(dimension: 2, sample_rate: 1000.0, masses: [], links: [], builders: [Lattice(name: \"l\", origin: (0.0, 0.0), counts: [$s, $s], spacing: 0.1, law: (stiffness: 100.0, damping: 0.1))])" >"$dir/lattice_$s.ron"
done
for f in "$dir"/*.ron; do
    peak=$({ /usr/bin/time -f "%M" "$bin" run "$f" --steps 10 --summary >"$dir/summary.json"; } 2>&1 | tail -1)
    rows+=("$(python3 -c "import json; d = json.load(open('$dir/summary.json')); print(d['masses'], d['links'], $peak)")")
done
printf '%s\n' "${rows[@]}" | python3 -c '
import sys
rows = [tuple(map(float, l.split())) for l in sys.stdin if l.strip()]
print("| masses | links | peak resident memory (kB) |")
print("| ---: | ---: | ---: |")
for m, l, r in rows:
    print(f"| {m:.0f} | {l:.0f} | {r:.0f} |")
# Normal equations of the fit r = c + a m + b l, by elimination.
x = [(1.0, m, l) for m, l, _ in rows]
A = [[sum(p[i] * p[j] for p in x) for j in range(3)] + [sum(p[i] * r[2] for p, r in zip(x, rows))] for i in range(3)]
for i in range(3):
    A[i] = [v / A[i][i] for v in A[i]]
    for k in range(3):
        if k != i:
            A[k] = [vk - A[k][i] * vi for vk, vi in zip(A[k], A[i])]
c, a, b = (A[i][3] for i in range(3))
print(f"\nfit: {c / 1024:.1f} MB + {a * 1024:.0f} bytes a mass + {b * 1024:.0f} bytes a link")
'
rm -rf "$dir"
