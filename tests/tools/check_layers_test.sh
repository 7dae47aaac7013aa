#!/usr/bin/env bash
# The layering check on a project made to break it: a clean fixture passes; an upward link and an
# include peek are each reported by name, and make the check fail.
#   check_layers_test.sh SOURCE_DIR WORK_DIR
set -euo pipefail
src="$1"
work="$2"
check="$src/tools/check_layers.py"
fixture="$src/tests/tools/layers_fixture"
rm -rf "$work"
mkdir -p "$work"

expect() {  # expect NAME STATUS CONFIGURE-OPTIONS [LINE-FRAGMENT...]
  local name="$1" status="$2" options="$3"
  shift 3
  local rc=0 configure=(--configure "$fixture")
  [ "$name" = missing ] && configure=()
  # shellcheck disable=SC2086
  python3 "$check" "$work/$name" --layers "$fixture/layers.txt" "${configure[@]}" $options >"$work/$name.out" 2>&1 || rc=$?
  cat "$work/$name.out"
  if [ "$rc" -ne "$status" ]; then
    echo "FAIL: $name: exit $rc, expected $status"
    exit 1
  fi
  local fragment
  for fragment in "$@"; do
    grep -qF -- "$fragment" "$work/$name.out" || { echo "FAIL: $name: no line with '$fragment'"; exit 1; }
  done
  echo "ok: $name"
}

expect clean 0 "" "runs downward"
expect upward 1 "-DADD_UPWARD_EDGE=ON" "up-edge   low (layer 0, low/) -> high (layer 1, high/)"
expect peek 1 "-DADD_PEEK=ON" "peek      high (high/) includes low/include/ of low without linking it"
# A tree that was never configured is bad input (exit 2), named.
expect missing 2 "" "$work/missing"
echo "4 passed, 0 failed"
