#!/bin/sh
# Every plug-in exports only its entry symbol and needs no kernel symbol at link time.
set -eu
dir=$1
status=0
for so in $(find "$dir" -name '*.so' | sort); do
  exported=$(nm -D --defined-only "$so" | awk '$2 ~ /^[TDBRW]$/ {print $3}' | grep -v '^_' | sort | tr '\n' ' ')
  if [ "$exported" != "csph_plugin_entry " ]; then
    echo "$so exports: $exported(expected only csph_plugin_entry)"
    status=1
  fi
  if nm -D --undefined-only "$so" | grep -q 'csph'; then
    echo "$so needs kernel symbols at link time:"
    nm -D --undefined-only "$so" | grep csph
    status=1
  fi
done
exit $status
