#!/usr/bin/env bash
# Builds AVE twice from a clean configuration — release and ASan+UBSan, warnings as errors —
# and runs the whole CTest suite under each. Used by the README's test command and by CI.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)

# Reference tools the tests compare against (glTF validator from the npm registry).
tools/setup_node_tools.sh

for preset in ci-release ci-asan; do
  echo "=== ${preset}: configure and build"
  cmake --preset "${preset}" >/dev/null
  cmake --build --preset "${preset}" -j "${jobs}"
  echo "=== ${preset}: test"
  ctest --preset "${preset}" -j "${jobs}" --timeout 900
done

# Every parser of untrusted input (photo metadata, HID descriptors, the device protocol, MCAP
# logs): fuzz each for a bounded time.
if command -v clang++ >/dev/null 2>&1; then
  tests/fuzz/run_fuzzers.sh "${AVE_FUZZ_SECONDS:-45}"
fi
