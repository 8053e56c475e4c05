#!/bin/sh
# Throughput of the EP plug-in: bench/ep_lv.yaml (about 51,000 particles, 58 neighbours each,
# 1,500 steps of 0.1 ms: the thesis' 150 ms) with 1 and 2 threads, best of 3. Prints a
# Markdown table: the run's wall seconds (setup and output included) and its steps' seconds;
# the time in the operator's application (the sparse matrix, once per step) and the bandwidth
# its traffic reaches (20 bytes per pair and 24 per particle per application, the plug-in's
# own estimate, metric ep.operator_bytes) against this machine's STREAM triad (bench/stream.c).
# A fraction above 100% means the operator's arrays are partly served from cache.
# Target (issue 4): the whole run under 10 s on 2 threads. The thesis: 4 min 52 s on 4 cores.
#   bench/run_ep.sh [BUILD_DIR]
set -eu
build=${1:-build}
cmake --build "$build" --target bench_stream >/dev/null
cli="$build/bin/cardiosph"
scene=bench/ep_lv.yaml
out=$(mktemp -d)
info=$("$cli" check "$scene" --quiet)
pairs=$(echo "$info" | sed -n 's/.* \([0-9]*\) pairs$/\1/p')
n=$(echo "$info" | sed -n 's/^particles *//p')
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
echo "problem: $n particles, $pairs neighbour pairs ($(awk -v p="$pairs" -v n="$n" 'BEGIN { printf "%.1f", p / n }') per particle), 1500 steps of 0.1 ms; best of 3 runs"
echo
echo "| threads | wall s (run) | s (steps) | s (operator) | operator GB/s | STREAM GB/s | fraction |"
echo "|---|---|---|---|---|---|---|"
field() { sed -n "s/.*\"$1\": \([0-9.e+-]*\).*/\1/p" "$out/summary.json"; }
for t in 1 2; do
  best=1e30
  for _ in 1 2 3; do
    "$cli" run "$scene" --threads "$t" --quiet --out "$out" >/dev/null
    w=$(field wall_seconds)
    if awk -v a="$w" -v b="$best" 'BEGIN { exit !(a < b) }'; then
      best=$w
      steps=$(field step_seconds)
      op=$(field ep.operator_seconds)
      applies=$(field ep.operator_applies)
      bytes=$(field ep.operator_bytes)
    fi
  done
  stream=$(OMP_NUM_THREADS=$t "$build/bench/bench_stream")
  awk -v w="$best" -v s="$steps" -v o="$op" -v k="$applies" -v by="$bytes" -v st="$stream" -v t="$t" 'BEGIN {
    gbs = k * by / o / 1e9
    printf "| %d | %.2f | %.2f | %.2f | %.1f | %.1f | %.0f%% |\n", t, w, s, o, gbs, st, 100 * gbs / st }'
done
rm -rf "$out"
