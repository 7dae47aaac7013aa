#include "compression.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace ave::ingest::recording::detail {
namespace {

struct ZstdDCtxFree {
  void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};
struct Lz4DCtxFree {
  void operator()(LZ4F_dctx* c) const { LZ4F_freeDecompressionContext(c); }
};
using ZstdDCtx = std::unique_ptr<ZSTD_DCtx, ZstdDCtxFree>;
using Lz4DCtx = std::unique_ptr<LZ4F_dctx, Lz4DCtxFree>;

Lz4DCtx make_lz4_dctx() {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) throw std::runtime_error("LZ4F: no memory");
  return Lz4DCtx(raw);
}

// Streams `size` input bytes through LZ4F into `out` (capacity out.size()); returns bytes produced
// and whether the frame ended; sets why on a format error.
std::size_t lz4_stream(const std::uint8_t* data, std::size_t size, std::vector<std::uint8_t>& out, bool& frame_end,
                       std::string& why) {
  Lz4DCtx ctx = make_lz4_dctx();
  std::size_t in_pos = 0, out_pos = 0;
  frame_end = false;
  LZ4F_decompressOptions_t opts{};
  while (in_pos < size) {
    std::size_t in_n = size - in_pos;
    std::size_t out_n = out.size() - out_pos;
    const std::size_t hint = LZ4F_decompress(ctx.get(), out.data() + out_pos, &out_n, data + in_pos, &in_n, &opts);
    if (LZ4F_isError(hint)) {
      why = std::string("lz4: ") + LZ4F_getErrorName(hint);
      return out_pos;
    }
    in_pos += in_n;
    out_pos += out_n;
    if (hint == 0) {
      frame_end = true;
      return out_pos;
    }
    if (in_n == 0 && out_n == 0) {  // output full (more data than declared) or no progress
      why = "lz4: frame holds more data than the declared uncompressed size";
      return out_pos;
    }
  }
  return out_pos;
}

} // namespace

std::vector<std::uint8_t> compress(Compression c, int level, const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> out;
  switch (c) {
    case Compression::none:
      out.assign(data, data + size);
      return out;
    case Compression::zstd: {
      out.resize(ZSTD_compressBound(size));
      const std::size_t n = ZSTD_compress(out.data(), out.size(), data, size, level == 0 ? ZSTD_CLEVEL_DEFAULT : level);
      if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
      out.resize(n);
      return out;
    }
    case Compression::lz4: {
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.contentSize = size;
      prefs.frameInfo.contentChecksumFlag = LZ4F_noContentChecksum;  // the chunk CRC covers it
      prefs.compressionLevel = level;
      out.resize(LZ4F_compressFrameBound(size, &prefs));
      const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), data, size, &prefs);
      if (LZ4F_isError(n)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
      out.resize(n);
      return out;
    }
  }
  throw std::logic_error("unknown compression");
}

std::optional<std::vector<std::uint8_t>> decompress(Compression c, const std::uint8_t* data, std::size_t size,
                                                    std::size_t uncompressed_size, std::string& why) {
  std::vector<std::uint8_t> out(uncompressed_size);
  switch (c) {
    case Compression::none:
      if (size != uncompressed_size) {
        why = "uncompressed chunk size differs from its records length";
        return std::nullopt;
      }
      if (size > 0) std::memcpy(out.data(), data, size);
      return out;
    case Compression::zstd: {
      // Frame content size, when the frame states it, must agree with the chunk's.
      const unsigned long long declared = ZSTD_getFrameContentSize(data, size);
      if (declared == ZSTD_CONTENTSIZE_ERROR) {
        why = "zstd: not a Zstandard frame";
        return std::nullopt;
      }
      if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != uncompressed_size) {
        why = "zstd: frame content size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      ZstdDCtx ctx(ZSTD_createDCtx());
      if (!ctx) throw std::runtime_error("zstd: no memory");
      const std::size_t n = ZSTD_decompressDCtx(ctx.get(), out.data(), out.size(), data, size);
      if (ZSTD_isError(n)) {
        why = std::string("zstd: ") + ZSTD_getErrorName(n);
        return std::nullopt;
      }
      if (n != uncompressed_size) {
        why = "zstd: decompressed size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      return out;
    }
    case Compression::lz4: {
      bool frame_end = false;
      const std::size_t n = lz4_stream(data, size, out, frame_end, why);
      if (!why.empty()) return std::nullopt;
      if (!frame_end || n != uncompressed_size) {
        why = "lz4: frame is incomplete or its size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      return out;
    }
  }
  why = "unknown compression";
  return std::nullopt;
}

std::vector<std::uint8_t> decompress_prefix(Compression c, const std::uint8_t* data, std::size_t size,
                                            std::size_t max_size) {
  std::vector<std::uint8_t> out;
  switch (c) {
    case Compression::none:
      out.assign(data, data + std::min(size, max_size));
      return out;
    case Compression::zstd: {
      ZstdDCtx ctx(ZSTD_createDCtx());
      if (!ctx) return out;
      out.resize(max_size);
      ZSTD_inBuffer in{data, size, 0};
      ZSTD_outBuffer ob{out.data(), out.size(), 0};
      while (in.pos < in.size && ob.pos < ob.size) {
        const std::size_t before_in = in.pos, before_out = ob.pos;
        const std::size_t r = ZSTD_decompressStream(ctx.get(), &ob, &in);
        if (ZSTD_isError(r) || r == 0 || (in.pos == before_in && ob.pos == before_out)) break;
      }
      // Flush what the decoder holds for the input given so far.
      for (int i = 0; i < 64 && ob.pos < ob.size; ++i) {
        const std::size_t before_out = ob.pos;
        const std::size_t r = ZSTD_decompressStream(ctx.get(), &ob, &in);
        if (ZSTD_isError(r) || ob.pos == before_out) break;
      }
      out.resize(ob.pos);
      return out;
    }
    case Compression::lz4: {
      out.resize(max_size);
      bool frame_end = false;
      std::string why;
      out.resize(lz4_stream(data, size, out, frame_end, why));
      return out;
    }
  }
  return out;
}

} // namespace ave::ingest::recording::detail

namespace ave::ingest::recording {

std::string_view compression_name(Compression compression) {
  switch (compression) {
    case Compression::none: return "";
    case Compression::zstd: return "zstd";
    case Compression::lz4: return "lz4";
  }
  return "";
}

std::optional<Compression> parse_compression(std::string_view name) {
  if (name.empty() || name == "none") return Compression::none;
  if (name == "zstd") return Compression::zstd;
  if (name == "lz4") return Compression::lz4;
  return std::nullopt;
}

} // namespace ave::ingest::recording
