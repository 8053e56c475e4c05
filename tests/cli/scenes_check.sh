#!/bin/sh
# Every example scene passes `cardiosph check`, and every sweep design loads its scene in each
# of its runs (`cardiosph sweep --design D --check`).
set -eu
cli=$1
src=$2
status=0
for scene in "$src"/scenes/*.yaml; do
  if ! out=$(env -u CARDIOSPH_PLUGIN_PATH "$cli" check "$scene" --quiet 2>&1); then
    echo "$scene fails check:"
    echo "$out"
    status=1
  fi
done
for design in "$src"/scenes/designs/*.yaml; do
  if ! out=$(env -u CARDIOSPH_PLUGIN_PATH "$cli" sweep --design "$design" --check 2>&1); then
    echo "$design fails its check:"
    echo "$out"
    status=1
  fi
done
exit $status
