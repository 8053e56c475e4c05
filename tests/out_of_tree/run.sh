#!/bin/sh
# Installs cardiosph from the build tree into a scratch prefix, builds the out-of-tree
# plug-in against the installed package, and runs a scene with the installed command.
set -eu
build=$1
src=$2
work=$3
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
cmake -S "$src/tests/out_of_tree" -B "$work/oot" -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log"
cmake --build "$work/oot" >"$work/build.log"
env -u CARDIOSPH_PLUGIN_PATH "$work/prefix/bin/cardiosph" run "$src/tests/out_of_tree/scene.yaml" \
  --plugin-dir "$work/oot/plugins" --out "$work/out" --quiet
# 8 mm^3 of box times weight 3
total=$(sed -n 's/.*"sum.total": \([^,]*\),*/\1/p' "$work/out/summary.json")
awk -v v="$total" 'BEGIN { d = v - 2.4e-8; exit !(d < 1e-20 && d > -1e-20) }' || {
  echo "unexpected summary:"
  cat "$work/out/summary.json"
  exit 1
}
# The out-of-tree law, picked by name by the installed mechanics solver.
env -u CARDIOSPH_PLUGIN_PATH "$work/prefix/bin/cardiosph" run "$src/tests/out_of_tree/law_scene.yaml" \
  --plugin-dir "$work/oot/plugins" --out "$work/law" --quiet
if ! grep -q '"plugin": "mech/law_mooney_rivlin"' "$work/law/summary.json" ||
  ! grep -q '"status": "ok"' "$work/law/summary.json" ||
  ! awk '/"mech.residual"/ { gsub(/[,"]/, "", $2); exit !($2 + 0 < 1e-5) }' "$work/law/summary.json"; then
  echo "the out-of-tree law did not run to equilibrium:"
  cat "$work/law/summary.json"
  exit 1
fi
# The middle of the pulled bar moved along x by about half the pull (0.1 mm).
ux=$(sed -n 's/.*"middle": {.*"final": {"x": \[\([^,]*\),.*/\1/p' "$work/law/summary.json")
awk -v x="$ux" 'BEGIN { u = x - 0.002; exit !(u > 0.07e-3 && u < 0.13e-3) }' || {
  echo "unexpected displacement of the middle: x = $ux"
  exit 1
}
echo "out-of-tree plug-ins built against the installed package and run: ok"
