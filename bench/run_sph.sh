#!/bin/sh
# Times the SPH services (neighbour lists, corrected gradients) with 1 and 2 threads and
# prints a Markdown table with the machine, the thread count and the problem size.
#   bench/run_sph.sh [BUILD_DIR] [PARTICLES_PER_EDGE]     (defaults: build, 40 -> 64,000)
set -eu
build=${1:-build}
edge=${2:-40}
cmake --build "$build" --target bench_sph >/dev/null
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
echo "problem: $edge^3 = $((edge * edge * edge)) particles, spacing 1 mm, kernel wendland_c2; best of 3"
echo
echo "| case | particles | pairs | threads | seconds | particles/s | pairs/s |"
echo "|---|---|---|---|---|---|---|"
for t in 1 2; do
  OMP_NUM_THREADS=$t "$build/bench/bench_sph" "$build/lib/cardiosph/plugins" "$edge" 3
done
