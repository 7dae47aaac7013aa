// libFuzzer target: arbitrary bytes as an MCAP file (and as device message JSON). Anything but
// ave::base::core::InputError escaping, a crash, a leak or a sanitizer report is a bug.
//   build/fuzz/tests/fuzz/mcap_fuzz CORPUS -max_total_time=60 -rss_limit_mb=2048
#include "ave/base/core/error.hpp"
#include "ingest/recording/device_log.hpp"
#include "ingest/recording/mcap_reader.hpp"
#include "ingest/recording/recover.hpp"

#include <spdlog/spdlog.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

namespace {

// Per-process scratch files (the reader takes paths).
struct Scratch {
  std::filesystem::path in, out;
  Scratch() {
    const auto dir = std::filesystem::temp_directory_path();
    in = dir / ("ave_mcap_fuzz_" + std::to_string(::getpid()) + ".mcap");
    out = dir / ("ave_mcap_fuzz_" + std::to_string(::getpid()) + "_fixed.mcap");
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove(in, ec);
    std::filesystem::remove(out, ec);
  }
};

void read_everything(const std::filesystem::path& p, ave::ingest::recording::McapReaderOptions o) {
  try {
    ave::ingest::recording::McapReader r(p, o);
    (void)r.summary();
    while (r.next()) {
    }
    (void)r.metadata();
  } catch (const ave::base::core::InputError&) {
  }
  try {
    ave::ingest::recording::McapReader r(p, o);
    (void)r.scan();
  } catch (const ave::base::core::InputError&) {
  }
}

} // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);  // recover() warns about every cut
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Scratch scratch;
  if (std::FILE* f = std::fopen(scratch.in.c_str(), "wb")) {
    if (size > 0) std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  using ave::ingest::recording::McapReaderOptions;
  using ave::ingest::recording::ReadOrder;
  using ave::ingest::recording::ReadPath;
  McapReaderOptions o;
  // Small limits: every input is at most max_len bytes, and a declared size the limit allows is
  // allocated, so large limits only make each run slow, not the search better.
  o.limits.max_record_bytes = 4 << 20;
  o.limits.max_chunk_uncompressed_bytes = 4 << 20;
  read_everything(scratch.in, o);
  o.path = ReadPath::linear;
  o.tolerate_truncation = true;
  read_everything(scratch.in, o);
  o.path = ReadPath::automatic;
  o.order = ReadOrder::log_time;
  read_everything(scratch.in, o);
  try {
    ave::ingest::recording::DeviceLogReader r;
    McapReaderOptions lo;
    lo.limits = o.limits;
    r.open(scratch.in, lo);
    while (r.next()) {
    }
  } catch (const ave::base::core::InputError&) {
  }
  bool recovered = false;
  try {
    ave::ingest::recording::recover(scratch.in, scratch.out);
    recovered = true;
  } catch (const ave::base::core::InputError&) {
  }
  if (recovered) {
    // Recovery must always produce a valid file: an InputError here escapes and is reported.
    ave::ingest::recording::McapReader fixed(scratch.out);
    while (fixed.next()) {
    }
    (void)fixed.scan();
  }
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (int s = 0; s < ave::ingest::recording::device_stream_count; ++s) {
    try {
      (void)ave::ingest::recording::decode_payload_json(static_cast<ave::ingest::recording::DeviceStream>(s), text, "fuzz");
    } catch (const ave::base::core::InputError&) {
    }
  }
  return 0;
}
