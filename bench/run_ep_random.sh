#!/bin/sh
# The thin-front slab on a uniform random cloud (issue 23, part 4): scenes/ep_slab.yaml with
# d_f = 1e-4 m^2/s, ar = 0.16, the corner cube stimulated at 0.5/ms for 2 ms, until 120 ms, on
# geometry/box's random fill with Shepard volumes, at 0.15 mm (124,444 particles), 2 threads,
# one run each:
#   before: scheme split (the explicit step of the closest pair), widen 1, correction positive
#           at 2 spacings;
#   after:  the defaults (scheme auto, which takes imex here; widen 2), the same operator, and
#           correction entropic at 2.5 spacings.
# Prints a Markdown table: wall seconds, steps, the step, the implicit solve's seconds and
# iterations, and P8 - P1 and P9 - P1 (ms; the reference, tools/ep_grid at 0.05 mm, is in
# docs/VERIFICATION.md). Target (issue 23): under 60 s; before, 362 s.
#   bench/run_ep_random.sh [BUILD_DIR] [SPACING_MM]
set -eu
build=${1:-build}
h=${2:-0.15}
cli="$build/bin/cardiosph"
out=$(mktemp -d)
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores; 2 threads"
echo
echo "| case | particles | wall s | steps | step ms | solve s | iterations per step | P8 - P1 ms | P9 - P1 ms |"
echo "|---|---|---|---|---|---|---|---|---|"
run() {
  label=$1
  shift
  "$cli" run scenes/ep_slab.yaml --threads 2 --quiet --out "$out" \
    --set ep.d_f=1e-4 --set ep.ar=0.16 \
    --set 'ep.stimuli=[{shape: box, min: [0, 0, 0], max: [1.5 mm, 1.5 mm, 1.5 mm], amplitude: 0.5 1/ms, duration: 2 ms}]' \
    --set time.end=120ms --set geometry.spacing=${h}mm --set geometry.fill=random \
    --set sph.volumes=shepard --set 'output.fields=[activation_time]' \
    --set 'probes.p1={at: [0 mm, 0 mm, 0 mm], sample: mls}' \
    --set 'probes.p8={at: [20 mm, 7 mm, 3 mm], sample: mls}' \
    --set 'probes.p9={at: [10 mm, 3.5 mm, 1.5 mm], sample: mls}' "$@" >/dev/null
  /usr/bin/python3 - "$out/summary.json" "$label" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
m, p = s["metrics"], s["probes"]
t = lambda k: p[k]["final"]["activation_time"]
print("| %s | %d | %.1f | %d | %.3g | %.1f | %s | %.2f | %.2f |" % (
    sys.argv[2], s["particles"], s["wall_seconds"], s["steps"], 1e3 * s["dt"],
    m.get("ep.implicit_seconds", 0.0),
    "%.2f" % m["ep.implicit_iterations_mean"] if "ep.implicit_iterations_mean" in m else "-",
    1e3 * (t("p8") - t("p1")), 1e3 * (t("p9") - t("p1"))))
PY
}
r=$(awk -v h="$h" 'BEGIN { print 2 * h }')
r25=$(awk -v h="$h" 'BEGIN { print 2.5 * h }')
run "before: split, widen 1, positive, 2 spacings" --set sph.support_radius=${r}mm \
  --set ep.correction=positive --set ep.scheme=split --set ep.widen=1
run "after: auto (imex), widen 2, positive, 2 spacings" --set sph.support_radius=${r}mm \
  --set ep.correction=positive
run "after: auto (imex), widen 2, entropic, 2.5 spacings" --set sph.support_radius=${r25}mm \
  --set ep.correction=entropic
rm -rf "$out"
