#include "jpeg_fixture.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace ave::test {
namespace {

// TIFF field types.
constexpr std::uint16_t t_byte = 1, t_ascii = 2, t_short = 3, t_long = 4, t_rational = 5;

struct Entry {
  std::uint16_t tag, type;
  std::uint32_t count;
  std::vector<std::uint8_t> data;  // little-endian value bytes
};

void put16(std::vector<std::uint8_t>& v, std::uint32_t x) {
  v.push_back(static_cast<std::uint8_t>(x));
  v.push_back(static_cast<std::uint8_t>(x >> 8));
}
void put32(std::vector<std::uint8_t>& v, std::uint32_t x) {
  put16(v, x & 0xffff);
  put16(v, x >> 16);
}

Entry ascii(std::uint16_t tag, const std::string& s) {
  Entry e{tag, t_ascii, static_cast<std::uint32_t>(s.size() + 1), {s.begin(), s.end()}};
  e.data.push_back(0);
  return e;
}
Entry short1(std::uint16_t tag, int v) {
  Entry e{tag, t_short, 1, {}};
  put16(e.data, static_cast<std::uint32_t>(v));
  return e;
}
Entry long1(std::uint16_t tag, std::uint32_t v) {
  Entry e{tag, t_long, 1, {}};
  put32(e.data, v);
  return e;
}
Entry rationals(std::uint16_t tag, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& rs) {
  Entry e{tag, t_rational, static_cast<std::uint32_t>(rs.size()), {}};
  for (auto [n, d] : rs) {
    put32(e.data, n);
    put32(e.data, d);
  }
  return e;
}
Entry bytes(std::uint16_t tag, std::vector<std::uint8_t> b) {
  return Entry{tag, t_byte, static_cast<std::uint32_t>(b.size()), std::move(b)};
}

std::size_t ifd_size(const std::vector<Entry>& ifd) {
  std::size_t n = 2 + 12 * ifd.size() + 4;
  for (const auto& e : ifd)
    if (e.data.size() > 4) n += e.data.size() + (e.data.size() & 1);
  return n;
}

// Writes one IFD at `offset` (relative to the TIFF header), its large values right after it.
void write_ifd(std::vector<std::uint8_t>& tiff, const std::vector<Entry>& ifd, std::uint32_t offset) {
  if (tiff.size() != offset) throw std::logic_error("IFD layout");
  put16(tiff, static_cast<std::uint32_t>(ifd.size()));
  std::uint32_t data_at = offset + static_cast<std::uint32_t>(2 + 12 * ifd.size() + 4);
  std::vector<std::uint8_t> data;
  for (const auto& e : ifd) {
    put16(tiff, e.tag);
    put16(tiff, e.type);
    put32(tiff, e.count);
    if (e.data.size() <= 4) {
      std::vector<std::uint8_t> v = e.data;
      v.resize(4, 0);
      tiff.insert(tiff.end(), v.begin(), v.end());
    } else {
      put32(tiff, data_at + static_cast<std::uint32_t>(data.size()));
      data.insert(data.end(), e.data.begin(), e.data.end());
      if (e.data.size() & 1) data.push_back(0);
    }
  }
  put32(tiff, 0);  // no next IFD
  tiff.insert(tiff.end(), data.begin(), data.end());
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> dms(double deg) {
  deg = std::fabs(deg);
  const auto d = static_cast<std::uint32_t>(deg);
  const double m_full = (deg - d) * 60.0;
  const auto m = static_cast<std::uint32_t>(m_full);
  const auto s_e4 = static_cast<std::uint32_t>(std::llround((m_full - m) * 60.0 * 10000.0));
  return {{d, 1}, {m, 1}, {s_e4, 10000}};
}

void segment(std::vector<std::uint8_t>& out, std::uint8_t marker, const std::vector<std::uint8_t>& payload) {
  if (payload.size() + 2 > 0xffff) throw std::invalid_argument("JPEG segment too large");
  out.push_back(0xff);
  out.push_back(marker);
  out.push_back(static_cast<std::uint8_t>((payload.size() + 2) >> 8));
  out.push_back(static_cast<std::uint8_t>(payload.size() + 2));
  out.insert(out.end(), payload.begin(), payload.end());
}

} // namespace

std::vector<std::uint8_t> make_jpeg(const JpegSpec& spec) {
  // IFDs must list tags in ascending order (TIFF 6.0).
  std::vector<Entry> ifd0{ascii(0x010f, spec.make), ascii(0x0110, spec.model), short1(0x0112, 1)};
  std::vector<Entry> exif{ascii(0x9003, spec.datetime_original)};
  if (spec.offset_time) exif.push_back(ascii(0x9011, *spec.offset_time));
  exif.push_back(rationals(0x920a, {{static_cast<std::uint32_t>(std::llround(spec.focal_length_mm * 100)), 100}}));
  exif.push_back(long1(0xa002, static_cast<std::uint32_t>(spec.pixel_width)));
  exif.push_back(long1(0xa003, static_cast<std::uint32_t>(spec.pixel_height)));
  exif.push_back(short1(0xa405, spec.focal_35mm));
  std::vector<Entry> gps;
  const bool has_gps = spec.lat_deg && spec.lon_deg;
  if (has_gps) {
    gps.push_back(bytes(0x0000, {2, 3, 0, 0}));
    gps.push_back(ascii(0x0001, *spec.lat_deg < 0 ? "S" : "N"));
    gps.push_back(rationals(0x0002, dms(*spec.lat_deg)));
    gps.push_back(ascii(0x0003, *spec.lon_deg < 0 ? "W" : "E"));
    gps.push_back(rationals(0x0004, dms(*spec.lon_deg)));
    if (spec.alt_m) {
      gps.push_back(bytes(0x0005, {static_cast<std::uint8_t>(*spec.alt_m < 0 ? 1 : 0)}));
      gps.push_back(rationals(0x0006, {{static_cast<std::uint32_t>(std::llround(std::fabs(*spec.alt_m) * 100)), 100}}));
    }
    if (spec.img_direction_deg) {
      gps.push_back(ascii(0x0010, "T"));
      gps.push_back(rationals(0x0011, {{static_cast<std::uint32_t>(std::llround(*spec.img_direction_deg * 100)), 100}}));
    }
  }
  // Pointers to the sub-IFDs (values filled once the layout is known).
  ifd0.push_back(long1(0x8769, 0));
  if (has_gps) ifd0.push_back(long1(0x8825, 0));
  const std::uint32_t ifd0_at = 8;
  const auto exif_at = static_cast<std::uint32_t>(ifd0_at + ifd_size(ifd0));
  const auto gps_at = static_cast<std::uint32_t>(exif_at + ifd_size(exif));
  ifd0[3] = long1(0x8769, exif_at);
  if (has_gps) ifd0[4] = long1(0x8825, gps_at);

  std::vector<std::uint8_t> tiff{'I', 'I', 42, 0};
  put32(tiff, ifd0_at);
  write_ifd(tiff, ifd0, ifd0_at);
  write_ifd(tiff, exif, exif_at);
  if (has_gps) write_ifd(tiff, gps, gps_at);

  std::vector<std::uint8_t> out{0xff, 0xd8};  // SOI
  // Filled byte by byte: GCC 12 -O3 warns falsely (-Warray-bounds, -Wnull-dereference) on the
  // memmove that vector::insert and std::copy use here.
  std::vector<std::uint8_t> app1{'E', 'x', 'i', 'f', 0, 0};
  app1.reserve(6 + tiff.size());
  for (const std::uint8_t b : tiff) app1.push_back(b);
  segment(out, 0xe1, app1);
  std::vector<std::uint8_t> com(spec.comment.begin(), spec.comment.end());
  segment(out, 0xfe, com);
  for (std::size_t left = spec.padding_bytes; left > 0;) {
    const std::size_t n = std::min<std::size_t>(left, 60000);
    std::vector<std::uint8_t> pad(n);
    for (std::size_t i = 0; i < n; ++i) pad[i] = static_cast<std::uint8_t>('a' + (i + spec.comment.size()) % 26);
    segment(out, 0xfe, pad);
    left -= n;
  }
  // An 8x8 one-component baseline image: all-ones quantisation table, one DC code (category 0) and
  // one AC code (EOB), both the single 1-bit code '0'; the scan is DC=0, EOB, padded with 1 bits.
  std::vector<std::uint8_t> dqt{0x00};
  dqt.resize(65, 1);
  segment(out, 0xdb, dqt);
  segment(out, 0xc0, {8, 0, 8, 0, 8, 1, 1, 0x11, 0});
  std::vector<std::uint8_t> dht_dc{0x00, 1};
  dht_dc.resize(17, 0);
  dht_dc.push_back(0x00);
  segment(out, 0xc4, dht_dc);
  std::vector<std::uint8_t> dht_ac{0x10, 1};
  dht_ac.resize(17, 0);
  dht_ac.push_back(0x00);
  segment(out, 0xc4, dht_ac);
  segment(out, 0xda, {1, 1, 0x00, 0, 63, 0});
  out.push_back(0x3f);
  out.push_back(0xff);
  out.push_back(0xd9);  // EOI
  return out;
}

void write_file(const std::filesystem::path& path, const std::vector<std::uint8_t>& data) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size()));
  if (!out) throw std::runtime_error(std::string("cannot write ") + path.string());
}

} // namespace ave::test
