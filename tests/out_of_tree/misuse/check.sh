#!/bin/sh
# The ABI's misuse cases: each param_*.c must fail to compile with the message on its
# `expect:` line, and correct_rows.c, their control, must compile and pass. Usage:
# check.sh CC INCLUDE_DIR WORK_DIR
set -eu
cc=$1
inc=$2
work=$3
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
flags="-std=c11 -Wall -Wextra -Werror -I$inc"
# shellcheck disable=SC2086
$cc $flags "$here/correct_rows.c" -o "$work/correct_rows"
"$work/correct_rows"
status=0
for f in "$here"/param_*.c; do
  name=$(basename "$f" .c)
  want=$(sed -n 's/^ *expect: \(.*\) \*\/$/\1/p' "$f")
  # shellcheck disable=SC2086
  if $cc $flags -fsyntax-only "$f" >"$work/$name.log" 2>&1; then
    echo "$name: compiled, but must not"
    status=1
  elif ! grep -qF "$want" "$work/$name.log"; then
    echo "$name: refused without the message '$want':"
    cat "$work/$name.log"
    status=1
  fi
done
[ $status -eq 0 ] && echo "every misuse refused with its message; the control compiles and passes"
exit $status
