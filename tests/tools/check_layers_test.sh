#!/usr/bin/env bash
# The layering check on a project made to break it: a clean fixture passes; an upward link, an
# include peek, and a module whose target, header and namespace are not named after its folder
# are each reported by name, and make the check fail.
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
  local rc=0 configure=(--configure "${FIXTURE:-$fixture}")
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
expect upward 1 "-DADD_UPWARD_EDGE=ON" "up-edge   ave_low (layer 0, low/) -> ave_high (layer 1, high/)"
expect peek 1 "-DADD_PEEK=ON" "peek      ave_high (high/) includes low/include/ of ave_low without linking it"
# A copy of the fixture whose high/ module is misnamed three ways; its forward declaration of
# low's type in low's namespace is allowed.
misnamed="$work/misnamed-src"
cp -r "$fixture" "$misnamed"
sed -i 's/ave_high/high_lib/' "$misnamed/high/CMakeLists.txt" "$misnamed/CMakeLists.txt"
mkdir -p "$misnamed/high/include"
printf '#pragma once\nnamespace ave::low {\nstruct Thing;\n}\nnamespace ave::other {\nint x();\n}\n' \
  >"$misnamed/high/include/stray.hpp"
FIXTURE="$misnamed" expect misnamed 1 "" \
  "name      high_lib (high/) must be called ave_high" \
  "header    high/include/stray.hpp of high_lib is not under high/include/high/" \
  "namespace high/include/stray.hpp of high_lib opens ave::other, not ave::high"
if grep -q "opens ave::low" "$work/misnamed.out"; then echo "FAIL: misnamed: a forward declaration was reported"; exit 1; fi
# A tree that was never configured is bad input (exit 2), named.
expect missing 2 "" "$work/missing"
echo "5 passed, 0 failed"
