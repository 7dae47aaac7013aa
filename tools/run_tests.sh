#!/usr/bin/env bash
# Builds AVE twice from a clean configuration and runs every test under each, then fuzzes every
# parser of untrusted input for a bounded time. Used by the README's test command and by CI.
#   ci-release  GCC, Release, warnings as errors, benchmarks built (not run)
#   ci-asan     clang, -O1 -gline-tables-only, ASan + UBSan + LeakSanitizer, warnings as errors,
#               the libFuzzer targets built in the same tree (OSS-Fuzz's way: two builds, not three)
# Prints a table of stage times at the end, also when a stage fails.
#   AVE_FUZZ_SECONDS   seconds per fuzz target (default 30)
#   AVE_CI_PRESETS     presets to build and test (default "ci-release ci-asan")
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
run_start=$SECONDS

stage_names=()
stage_seconds=()
stage_status=()
# tools/setup.sh leaves its own duration here when it ran just before (the README's command).
if [ -f build/.setup-seconds ]; then
  stage_names+=("set-up: Debian packages (tools/setup.sh)")
  stage_seconds+=("$(cat build/.setup-seconds)")
  stage_status+=(ok)
  rm -f build/.setup-seconds
fi

print_table() {
  local rc=$?
  echo
  echo "=== stage times (s)"
  printf '%-58s %7s  %s\n' "stage" "seconds" "result"
  local i
  for i in "${!stage_names[@]}"; do
    printf '%-58s %7s  %s\n' "${stage_names[$i]}" "${stage_seconds[$i]}" "${stage_status[$i]}"
  done
  printf '%-58s %7s\n' "total (this script)" "$((SECONDS - run_start))"
  return $rc
}
trap print_table EXIT

# stage NAME COMMAND...: runs COMMAND, records its wall time; a failure ends the run (set -e).
stage() {
  local name="$1"
  shift
  local t0=$SECONDS
  echo "=== ${name}"
  if "$@"; then
    stage_names+=("$name"); stage_seconds+=("$((SECONDS - t0))"); stage_status+=(ok)
  else
    local rc=$?
    stage_names+=("$name"); stage_seconds+=("$((SECONDS - t0))"); stage_status+=("FAILED ($rc)")
    return $rc
  fi
}

configure_and_build() {
  cmake --preset "$1" >/dev/null
  cmake --build --preset "$1" -j "${jobs}"
}

# Reference tools the tests compare against (glTF validator and @mcap/core from the npm registry).
stage "set-up: npm reference tools" tools/setup_node_tools.sh

for preset in ${AVE_CI_PRESETS:-ci-release ci-asan}; do
  stage "${preset}: configure + build" configure_and_build "${preset}"
  stage "${preset}: test" ctest --preset "${preset}" -j "${jobs}" --timeout 900
done

# Every parser of untrusted input (photo metadata, HID descriptors, the device protocol, MCAP
# logs): fuzz each for a bounded time, with the fuzzers the sanitizer tree built.
if [ -x build/ci-asan/tests/fuzz/mcap_fuzz ]; then
  stage "fuzz: every target, ${AVE_FUZZ_SECONDS:-30} s each" \
    env AVE_FUZZ_BUILD_DIR="$PWD/build/ci-asan" tests/fuzz/run_fuzzers.sh "${AVE_FUZZ_SECONDS:-30}"
elif [ -n "${CI:-}" ]; then
  echo "=== fuzz: build/ci-asan has no fuzz targets (clang missing?): failing, as CI must fuzz"
  exit 1
fi
