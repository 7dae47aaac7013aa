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
// Output grows as the data really decompresses, up to `limit`: a chunk that only claims a huge
// uncompressed size (a hostile or damaged log) costs what it holds, never what it claims.
std::size_t initial_output_bytes(std::size_t compressed, std::size_t limit) {
  return std::min<std::size_t>(limit, 4 * compressed + (64 << 10));
}

std::size_t lz4_stream(const std::uint8_t* data, std::size_t size, std::vector<std::uint8_t>& out, std::size_t limit,
                       bool& frame_end, std::string& why) {
  Lz4DCtx ctx = make_lz4_dctx();
  std::size_t in_pos = 0, out_pos = 0;
  frame_end = false;
  LZ4F_decompressOptions_t opts{};
  out.resize(initial_output_bytes(size, limit));
  while (in_pos < size) {
    if (out_pos == out.size() && out.size() < limit) out.resize(std::min(limit, 2 * out.size()));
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
    if (in_n == 0 && out_n == 0 && (out_pos < out.size() || out.size() >= limit)) {  // no progress, or more than declared
      why = "lz4: frame holds more data than the declared uncompressed size";
      return out_pos;
    }
  }
  return out_pos;
}

std::size_t zstd_stream(const std::uint8_t* data, std::size_t size, std::vector<std::uint8_t>& out, std::size_t limit,
                        std::string& why) {
  std::unique_ptr<ZSTD_DStream, decltype(&ZSTD_freeDStream)> ds(ZSTD_createDStream(), &ZSTD_freeDStream);
  if (!ds) throw std::runtime_error("zstd: no memory");
  out.resize(initial_output_bytes(size, limit));
  ZSTD_inBuffer in{data, size, 0};
  ZSTD_outBuffer o{out.data(), out.size(), 0};
  for (;;) {
    const std::size_t r = ZSTD_decompressStream(ds.get(), &o, &in);
    if (ZSTD_isError(r)) {
      why = std::string("zstd: ") + ZSTD_getErrorName(r);
      return o.pos;
    }
    if (r == 0) return o.pos;  // frame complete
    if (o.pos == o.size) {
      if (out.size() >= limit) {
        why = "zstd: frame holds more data than the chunk's uncompressed size";
        return o.pos;
      }
      out.resize(std::min(limit, 2 * out.size()));
      o.dst = out.data();
      o.size = out.size();
    } else if (in.pos == in.size) {
      why = "zstd: frame is incomplete";
      return o.pos;
    }
  }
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
  std::vector<std::uint8_t> out;
  switch (c) {
    case Compression::none:
      if (size != uncompressed_size) {
        why = "uncompressed chunk size differs from its records length";
        return std::nullopt;
      }
      out.assign(data, data + size);
      return out;
    case Compression::zstd: {
      // Frame content size, when the frame states it, must agree with the chunk's, and is then
      // what is allocated; a frame that states none grows its output as it decompresses.
      const unsigned long long declared = ZSTD_getFrameContentSize(data, size);
      if (declared == ZSTD_CONTENTSIZE_ERROR) {
        why = "zstd: not a Zstandard frame";
        return std::nullopt;
      }
      if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != uncompressed_size) {
        why = "zstd: frame content size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      const std::size_t n = zstd_stream(data, size, out, uncompressed_size, why);
      if (!why.empty()) return std::nullopt;
      if (n != uncompressed_size) {
        why = "zstd: decompressed size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      out.resize(n);
      return out;
    }
    case Compression::lz4: {
      bool frame_end = false;
      const std::size_t n = lz4_stream(data, size, out, uncompressed_size, frame_end, why);
      if (!why.empty()) return std::nullopt;
      if (!frame_end || n != uncompressed_size) {
        why = "lz4: frame is incomplete or its size differs from the chunk's uncompressed size";
        return std::nullopt;
      }
      out.resize(n);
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
      out.resize(initial_output_bytes(size, max_size));
      ZSTD_inBuffer in{data, size, 0};
      ZSTD_outBuffer ob{out.data(), out.size(), 0};
      const auto grow = [&] {  // as the data decompresses, never past max_size
        if (ob.pos < ob.size || out.size() >= max_size) return false;
        out.resize(std::min(max_size, 2 * out.size()));
        ob.dst = out.data();
        ob.size = out.size();
        return true;
      };
      while (in.pos < in.size && (ob.pos < ob.size || grow())) {
        const std::size_t before_in = in.pos, before_out = ob.pos;
        const std::size_t r = ZSTD_decompressStream(ctx.get(), &ob, &in);
        if (ZSTD_isError(r) || r == 0 || (in.pos == before_in && ob.pos == before_out)) break;
      }
      // Flush what the decoder holds for the input given so far.
      for (int i = 0; i < 64 && (ob.pos < ob.size || grow()); ++i) {
        const std::size_t before_out = ob.pos;
        const std::size_t r = ZSTD_decompressStream(ctx.get(), &ob, &in);
        if (ZSTD_isError(r) || ob.pos == before_out) break;
      }
      out.resize(ob.pos);
      return out;
    }
    case Compression::lz4: {
      bool frame_end = false;
      std::string why;
      out.resize(lz4_stream(data, size, out, max_size, frame_end, why));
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
