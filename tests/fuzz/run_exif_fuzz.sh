#!/usr/bin/env bash
# Fuzzes ave::photo::read_photo_metadata with libFuzzer for a bounded time.
#   tests/fuzz/run_exif_fuzz.sh [SECONDS=60]
# Builds build/fuzz with clang (address,undefined sanitizers everywhere, -fsanitize=fuzzer on
# the target), seeds a temporary corpus with the shared photos (never copied into the tree),
# and exits non-zero when the fuzzer finds a crash, leak, timeout or out-of-memory input; the
# reproducer is left in build/fuzz/artifacts/.
set -euo pipefail
seconds="${1:-60}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="$root/build/fuzz"
shared="${AVE_SHARED_DIR:-$root/../shared}"

CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DAVE_BUILD_FUZZERS=ON -DAVE_BUILD_TESTS=OFF -DAVE_BUILD_BENCH=OFF \
  -DAVE_SANITIZERS=address,undefined >/dev/null
cmake --build "$build" --target exif_fuzz -j1

corpus="$(mktemp -d)"
trap 'rm -rf "$corpus"' EXIT
if [ -d "$shared/data/photos" ]; then
  # Seeds: the first 64 KiB of each photo holds all of its metadata; small seeds fuzz faster.
  find "$shared/data/photos" -type f \( -iname '*.jpg' -o -iname '*.jpeg' -o -iname '*.heic' -o -iname '*.png' -o -iname '*.tif' \) -print0 |
    while IFS= read -r -d '' f; do head -c 65536 "$f" >"$corpus/$(echo "$f" | md5sum | cut -c1-16)"; done
fi
mkdir -p "$build/artifacts"
"$build/tests/fuzz/exif_fuzz" "$corpus" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
  -max_len=131072 -artifact_prefix="$build/artifacts/" -print_final_stats=1
