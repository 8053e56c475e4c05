#!/bin/sh
# Throughput of the TL-SPH force evaluation: bench/tlsph_block.yaml (19,440 particles, 400
# velocity-Verlet steps, one force evaluation each) with 1 and 2 threads. Prints a Markdown
# table: wall seconds of the steps, particle-steps and pair interactions per second, and
# the fraction of this machine's memory bandwidth (STREAM triad, bench/stream.c) that the
# estimated traffic reaches. Target (issue 3): 400 steps in under 3 s on 2 threads.
#   bench/run_tlsph.sh [BUILD_DIR]
set -eu
build=${1:-build}
cmake --build "$build" --target bench_stream >/dev/null
cli="$build/bin/cardiosph"
scene=bench/tlsph_block.yaml
out=$(mktemp -d)
pairs=$("$cli" check "$scene" --quiet | sed -n 's/.* \([0-9]*\) pairs$/\1/p')
n=$("$cli" check "$scene" --quiet | sed -n 's/^particles *//p')
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
echo "problem: $n particles, $pairs neighbour pairs, 400 steps; best of 3 runs"
# Bytes per step, estimated: per pair and pass (2 passes: F, forces) the index (4) and
# V_j gradW_ij (24) streamed; per particle x, v, a (3 x 3 doubles), F, P, A (3 x 9) and L (9)
# read or written once or twice: about 2 x 45 doubles.
bytes=$(awk -v p="$pairs" -v n="$n" 'BEGIN { printf "%.0f", p * 2 * 28 + n * 90 * 8 }')
echo "estimated traffic: $((bytes / 1000000)) MB per step"
echo
echo "| threads | seconds (400 steps) | particle-steps/s | pair interactions/s | GB/s estimated | STREAM GB/s | fraction |"
echo "|---|---|---|---|---|---|---|"
for t in 1 2; do
  best=""
  for _ in 1 2 3; do
    "$cli" run "$scene" --threads "$t" --quiet --out "$out" >/dev/null
    s=$(sed -n 's/.*"step_seconds": \([0-9.e+-]*\).*/\1/p' "$out/summary.json")
    best=$(awk -v a="$s" -v b="${best:-1e30}" 'BEGIN { print (a < b) ? a : b }')
  done
  stream=$(OMP_NUM_THREADS=$t "$build/bench/bench_stream")
  awk -v s="$best" -v n="$n" -v p="$pairs" -v by="$bytes" -v st="$stream" -v t="$t" 'BEGIN {
    gbs = 400 * by / s / 1e9
    printf "| %d | %.3f | %.3g | %.3g | %.1f | %.1f | %.0f%% |\n", t, s, 400 * n / s, 400 * p / s, gbs, st, 100 * gbs / st }'
done
rm -rf "$out"
