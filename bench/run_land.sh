#!/bin/sh
# Time to the static state of two Land et al. 2015 benchmarks, with 2 threads:
# problem 1 at 4544 particles (7 divisions, the thesis' third resolution) and problem 3 at
# about 18,000 particles (0.6 mm). Targets (issue 3): under 20 s and under 2 minutes.
#   bench/run_land.sh [BUILD_DIR]
set -eu
build=${1:-build}
cli="$build/bin/cardiosph"
out=$(mktemp -d)
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores; 2 threads"
echo
echo "| case | particles | steps | wall seconds | result |"
echo "|---|---|---|---|---|"
run() { # name scene probe overrides...
  name=$1
  scene=$2
  probe=$3
  shift 3
  "$cli" run "$scene" "$@" --threads 2 --quiet --out "$out/$name" >/dev/null
  s="$out/$name/summary.json"
  p=$(sed -n 's/.*"particles": \([0-9]*\).*/\1/p' "$s")
  st=$(sed -n 's/.*"steps": \([0-9]*\).*/\1/p' "$s")
  w=$(sed -n 's/.*"wall_seconds": \([0-9.e+-]*\).*/\1/p' "$s")
  z=$(sed -n "s/.*\"$probe\": {\"reference\".*\"final\": {\"x\": \[[^,]*, [^,]*, \([^]]*\)\].*/\1/p" "$s")
  printf '| %s | %s | %s | %.1f | %s z = %.4f mm |\n' "$name" "$p" "$st" "$w" "$probe" "$(awk -v z="$z" 'BEGIN { print z * 1000 }')"
}
run "P1, 7 divisions" scenes/land_p1_beam.yaml tip --set geometry.divisions=7
run "P3, 0.6 mm" scenes/land_p3_contraction.yaml endo_apex --set geometry.resolution=0.6mm
rm -rf "$out"
