#!/usr/bin/env bash
# Fuzzes every parser of untrusted input with libFuzzer for a bounded time each:
#   tests/fuzz/run_fuzzers.sh [SECONDS_PER_TARGET=60] [TARGET...]
# Targets: exif_fuzz (photo metadata), hid_descriptor_fuzz (HID report descriptors and reports),
# framing_fuzz (the device protocol, docs/PROTOCOL.md), mcap_fuzz (replay logs), publish_fuzz (the
# publish socket, docs/PUBLISH.md), config_fuzz (aved's configuration, docs/CONFIG.md).
# With AVE_FUZZ_BUILD_DIR set (CI: build/ci-asan, the sanitizer tree that builds the fuzzers too)
# the targets are built there; else build/fuzz is configured with clang (address,undefined
# sanitizers everywhere, -fsanitize=fuzzer on the targets). Each target's corpus lives in
# BUILD/fuzz-corpus/TARGET and is kept between runs; it is seeded each run (../shared's photos and
# HID descriptors, never copied into the tree; the project's own replay logs). Exits non-zero when
# a fuzzer finds a crash, leak, timeout or out-of-memory input; the reproducer is left in
# BUILD/artifacts/.
set -euo pipefail
seconds="${1:-60}"
shift || true
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${AVE_FUZZ_BUILD_DIR:-$root/build/fuzz}"
shared="${AVE_SHARED_DIR:-$root/../shared}"
all_targets=(exif_fuzz hid_descriptor_fuzz framing_fuzz mcap_fuzz publish_fuzz config_fuzz)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")

if [ -z "${AVE_FUZZ_BUILD_DIR:-}" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DAVE_BUILD_FUZZERS=ON -DAVE_BUILD_TESTS=OFF -DAVE_BUILD_BENCH=OFF \
    -DAVE_SANITIZERS=address,undefined >/dev/null
fi
cmake --build "$build" --target "${targets[@]}" -j"$(nproc 2>/dev/null || echo 2)"

seed() {  # seed TARGET CORPUS_DIR
  local target="$1" corpus="$2"
  case "$target" in
    exif_fuzz)
      # The first 64 KiB of each photo holds all of its metadata; small seeds fuzz faster.
      [ -d "$shared/data/photos" ] && find "$shared/data/photos" -type f \( -iname '*.jpg' -o -iname '*.jpeg' -o -iname '*.heic' -o -iname '*.png' -o -iname '*.tif' \) -print0 |
        while IFS= read -r -d '' f; do head -c 65536 "$f" >"$corpus/$(echo "$f" | md5sum | cut -c1-16)"; done ;;
    hid_descriptor_fuzz)
      # The target's first byte says how much of the input is a report; 0: all descriptor.
      if [ -d "$shared/data/devices/hid-sensor-descriptors" ]; then
        for f in "$shared"/data/devices/hid-sensor-descriptors/*.rdesc.bin; do
          { printf '\x00'; cat "$f"; } >"$corpus/$(basename "$f")"
        done
      fi ;;
    framing_fuzz)
      # The worked example of docs/PROTOCOL.md §4: one valid packet to mutate from.
      sed -n '/example-packet:begin/,/example-packet:end/p' "$root/docs/PROTOCOL.md" |
        perl -ne 'print pack("H*", join("", split(/ /, $1))) if /^[0-9a-f]{2}: ((?:[0-9a-f]{2} ?)+)\s*\|/' >"$corpus/protocol-example"
      # The target's own records ([type][flags u16][length u16][payload], framed for it): HELLOs of
      # the hostile-input cases (issue 14): a configuration nested 2000 deep, protocol version 2.
      hello() {  # hello VERSION CONFIG
        perl -e 'my ($v, $c) = @ARGV; my $s = sub { pack("v", length $_[0]) . $_[0] };
          my $p = pack("v", $v) . pack("q<", 1) . $s->("phone") . $s->("m") . $s->("x") . $s->("S1") . $s->("android")
                . pack("V", length $c) . $c . $s->("");
          print pack("C v v", 1, 0, length $p) . $p;' "$1" "$2"
      }
      hello 1 "{\"a\":$(printf '[%.0s' $(seq 2000))$(printf ']%.0s' $(seq 2000))}" >"$corpus/hello-deep-config"
      hello 2 '{}' >"$corpus/hello-version-2"
      hello 1 '{}' >"$corpus/hello-valid" ;;
    publish_fuzz)
      # [read size][4-byte length][JSON]...: the messages a subscriber sends, and hostile ones.
      msg() { perl -e 'print pack("V", length $ARGV[0]) . $ARGV[0]' "$1"; }
      { printf '\x07'; msg '{"type":"auth","token":"correct horse"}'; msg '{"type":"subscribe","devices":["a"],"replay":true,"stats":true}'; } >"$corpus/auth-subscribe"
      { printf '\x01'; msg "{\"type\":\"subscribe\",\"devices\":$(printf '[%.0s' $(seq 500))$(printf ']%.0s' $(seq 500))}"; } >"$corpus/deep"
      { printf '\x03'; perl -e 'print pack("V", 0x7fffffff) . "{"'; } >"$corpus/huge-length" ;;
    config_fuzz)
      cp "$root/systemd/aved.example.json" "$corpus/example.json"
      printf '{"queues": {"samples_capacity": 1e400}}' >"$corpus/huge-number"
      printf '{"user": "a", "user": "b"}' >"$corpus/duplicate-key"
      printf '{"sources": {"tcp": {"enabled": true, "bind": "::1", "port": 7461}}}' >"$corpus/ipv6-bind" ;;
    mcap_fuzz)
      # Small complete logs fuzz fast: a 2 s simulated phone from a built `ave`, when there is
      # one; else the first 256 KiB of the bundled replay logs.
      ave_bin=""
      for b in "$root/build/ci-release/ave/app/cli/ave" "$root/build/release/ave/app/cli/ave"; do
        [ -x "$b" ] && { ave_bin="$b"; break; }
      done
      if ! { [ -n "$ave_bin" ] && "$ave_bin" --log-level warn log synth --duration-s 2 --convergence-s 0.2 \
               --photo-interval-s 0.5 --width 16 --height 12 --out "$corpus/small.mcap" >/dev/null 2>&1; }; then
        for f in "$root"/replay_logs/*.mcap; do head -c 262144 "$f" >"$corpus/$(basename "$f")"; done
      fi ;;
  esac
  return 0
}

mkdir -p "$build/artifacts"
status=0
for target in "${targets[@]}"; do
  corpus="$build/fuzz-corpus/$target"
  mkdir -p "$corpus"
  seed "$target" "$corpus"
  echo "=== fuzz: $target, $seconds s, corpus of $(find "$corpus" -type f | wc -l) inputs ($corpus)"
  if ! "$build/tests/fuzz/$target" "$corpus" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
      -max_len=262144 -artifact_prefix="$build/artifacts/$target-" -print_final_stats=1; then
    echo "=== fuzz: $target FAILED (reproducer in $build/artifacts/)"
    status=1
  fi
done
exit $status
