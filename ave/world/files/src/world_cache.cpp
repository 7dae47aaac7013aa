#include "ave/world/files/world_cache.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/regular_file.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

// ---------------------------------------------------------------------------------------------
// World cache format, version 1
//
// Every integer is little-endian; f32/f64 are IEEE-754 binary32/binary64, little-endian, stored
// bit for bit (so -0, subnormals and NaN payloads survive). No alignment: fields follow each other.
//
// File:
//   offset        size     field
//   0             8        magic "AVEWORLD"
//   8             4        u32 format version (1)
//   12            4        u32 section count S (1..64)
//   16            8        u64 file size in bytes (detects truncation before anything else)
//   24            24*S     section table, per section:
//                            u32 tag (four ASCII characters, first in the lowest byte)
//                            u32 CRC-32 (zlib / ISO-HDLC polynomial) of the section's bytes
//                            u64 offset of the section from the start of the file
//                            u64 size of the section in bytes
//   24+24*S       4        u32 CRC-32 of bytes [0, 24+24*S)
//   28+24*S       ...      the sections, back to back in table order: the first starts right
//                          after the header, each next one where the previous ends, the last
//                          ends at the file size. So every byte is covered by exactly one CRC.
//
// Sections (each exactly once; a reader skips tags it does not know, so a later writer may add
// sections without a version change; any change to these three bumps the version):
//   "META"  f64 anchor.lat_deg, f64 anchor.lon_deg, i32 anchor.utm_zone,
//           u8 anchor.northern_hemisphere (0/1), f64 anchor.easting_m, f64 anchor.northing_m,
//           str attribution
//   "BLDG"  u64 building count, then per building:
//             osmid id, u64 tag count, tag count × (str key, str value) with keys strictly
//             increasing (std::map order), f64 base_z_m, u64 volume count, then per volume:
//               osmid id, shape, mesh
//   "TERR"  u8 terrain present (0/1), then a mesh when present
//
// Encodings:
//   str     u32 byte length, then the bytes (UTF-8 as in OSM; not checked)
//   osmid   u8 type (0 node, 1 way, 2 relation), i64 id
//   shape   f64 min_height_m, f64 height_m, f64 roof_height_m, u8 roof_shape (RoofShape order,
//           0 flat .. 12 cone), u8 has roof_direction (0/1) [f64 roof_direction_rad],
//           u8 roof_orientation (0 along, 1 across), u8 height_source (0 tagged_height,
//           1 levels, 2 default_for_type), u8 has building_colour (0/1) [u8 r, u8 g, u8 b],
//           u8 has roof_colour (0/1) [u8 r, u8 g, u8 b], str building_material,
//           str roof_material, u64 warning count, warning count × str
//   mesh    u64 n, n × (f64 x, f64 y, f64 z) positions_m;
//           u64 n, n × (f32 x, f32 y, f32 z) normals;
//           u64 n, n × (f32 u, f32 v) uvs_m;
//           u64 n, n × u32 indices
//           (each array carries its own count, so a mesh is kept exactly as it was, even one
//           whose arrays disagree)
//
// Reading: the file is read into memory with one read, the header, the table and every CRC are
// checked, then the sections are parsed. Before any allocation a count is checked against the
// bytes left in its section (count × the smallest encoding of one element), so a corrupt or
// hostile file costs at most a small multiple of its own size in memory.
// ---------------------------------------------------------------------------------------------

namespace ave::world::files {
namespace {

constexpr std::array<char, 8> kMagic{'A', 'V', 'E', 'W', 'O', 'R', 'L', 'D'};
constexpr std::size_t kFixedHeaderBytes = 24;
constexpr std::size_t kSectionEntryBytes = 24;
constexpr std::uint32_t kMaxSections = 64;

constexpr std::uint32_t fourcc(const char (&s)[5]) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(s[0])) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[1])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[2])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[3])) << 24;
}
constexpr std::uint32_t kTagMeta = fourcc("META");
constexpr std::uint32_t kTagBuildings = fourcc("BLDG");
constexpr std::uint32_t kTagTerrain = fourcc("TERR");

// Smallest encodings, in bytes, used to bound counts before allocating.
constexpr std::size_t kMinString = 4;
constexpr std::size_t kMinOsmId = 9;
constexpr std::size_t kMinShape = 3 * 8 + 4 * 1 + 2 * 1 + 2 * kMinString + 8;
constexpr std::size_t kMinMesh = 4 * 8;
constexpr std::size_t kMinVolume = kMinOsmId + kMinShape + kMinMesh;
constexpr std::size_t kMinBuilding = kMinOsmId + 8 + 8 + 8;

std::string tag_name(std::uint32_t tag) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const auto c = static_cast<char>((tag >> (8 * i)) & 0xFF);
    s[static_cast<std::size_t>(i)] = (c >= 0x20 && c < 0x7F) ? c : '?';
  }
  return s;
}

std::uint32_t crc32_of(const unsigned char* p, std::size_t n) {
  uLong crc = crc32_z(0L, Z_NULL, 0);
  crc = crc32_z(crc, p, n);
  return static_cast<std::uint32_t>(crc);
}

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// ---- writing --------------------------------------------------------------------------------

class Encoder {
public:
  explicit Encoder(const std::string& file) : file_(file) {}

  void u8(std::uint8_t v) { bytes_.push_back(v); }
  void u32(std::uint32_t v) { put(v, 4); }
  void u64(std::uint64_t v) { put(v, 8); }
  void i32(std::int32_t v) { put(static_cast<std::uint32_t>(v), 4); }
  void i64(std::int64_t v) { put(static_cast<std::uint64_t>(v), 8); }
  void f32(float v) { put(std::bit_cast<std::uint32_t>(v), 4); }
  void f64(double v) { put(std::bit_cast<std::uint64_t>(v), 8); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void count(std::size_t n) { u64(static_cast<std::uint64_t>(n)); }

  void str(const std::string& s) {
    if (s.size() > std::numeric_limits<std::uint32_t>::max())
      throw base::core::OutputError(file_, "a string of more than 4 GiB cannot be stored");
    u32(static_cast<std::uint32_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }

  void osm_id(const model::OsmId& id) {
    u8(static_cast<std::uint8_t>(id.type));
    i64(id.id);
  }

  void rgb(const std::optional<model::Rgb8>& c) {
    boolean(c.has_value());
    if (c) {
      u8(c->r);
      u8(c->g);
      u8(c->b);
    }
  }

  void shape(const model::BuildingShape& s) {
    f64(s.min_height_m);
    f64(s.height_m);
    f64(s.roof_height_m);
    u8(static_cast<std::uint8_t>(s.roof_shape));
    boolean(s.roof_direction_rad.has_value());
    if (s.roof_direction_rad) f64(*s.roof_direction_rad);
    u8(static_cast<std::uint8_t>(s.roof_orientation));
    u8(static_cast<std::uint8_t>(s.height_source));
    rgb(s.building_colour);
    rgb(s.roof_colour);
    str(s.building_material);
    str(s.roof_material);
    count(s.warnings.size());
    for (const std::string& w : s.warnings) str(w);
  }

  void mesh(const model::Mesh& m) {
    reserve(8 + m.positions_m.size() * 24 + 8 + m.normals.size() * 12 + 8 + m.uvs_m.size() * 8 + 8 +
            m.indices.size() * 4);
    count(m.positions_m.size());
    for (const Eigen::Vector3d& p : m.positions_m) {
      f64(p.x());
      f64(p.y());
      f64(p.z());
    }
    count(m.normals.size());
    for (const Eigen::Vector3f& n : m.normals) {
      f32(n.x());
      f32(n.y());
      f32(n.z());
    }
    count(m.uvs_m.size());
    for (const Eigen::Vector2f& uv : m.uvs_m) {
      f32(uv.x());
      f32(uv.y());
    }
    count(m.indices.size());
    for (std::uint32_t i : m.indices) u32(i);
  }

  const std::vector<unsigned char>& bytes() const { return bytes_; }

private:
  void reserve(std::size_t more) { bytes_.reserve(bytes_.size() + more); }

  void put(std::uint64_t v, std::size_t n) {
    const std::size_t at = bytes_.size();
    bytes_.resize(at + n);
    for (std::size_t i = 0; i < n; ++i) bytes_[at + i] = static_cast<unsigned char>(v >> (8 * i));
  }

  const std::string& file_;
  std::vector<unsigned char> bytes_;
};

// ---- reading --------------------------------------------------------------------------------

// Reads one section; every read is bounds-checked and every failure names the file, the section
// and the byte offset in the file.
class Decoder {
public:
  Decoder(const unsigned char* data, std::size_t size, std::size_t file_offset, const std::string& file,
          std::string section)
      : data_(data), size_(size), base_(file_offset), file_(file), section_(std::move(section)) {}

  std::size_t remaining() const { return size_ - pos_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw base::core::InputError(file_, fmt::format("corrupt world cache: section {} at byte {}: {}", section_, base_ + pos_, what));
  }

  void need(std::size_t n, const char* what) const {
    if (n > remaining()) fail(fmt::format("{} needs {} bytes, {} remain", what, n, remaining()));
  }

  std::uint8_t u8() {
    need(1, "a byte");
    return data_[pos_++];
  }
  std::uint32_t u32() { return static_cast<std::uint32_t>(get(4)); }
  std::uint64_t u64() { return get(8); }
  std::int32_t i32() { return static_cast<std::int32_t>(static_cast<std::uint32_t>(get(4))); }
  std::int64_t i64() { return static_cast<std::int64_t>(get(8)); }
  double f64() { return std::bit_cast<double>(get(8)); }

  bool boolean(const char* what) {
    const std::uint8_t v = u8();
    if (v > 1) fail(fmt::format("{} is {}, not 0 or 1", what, v));
    return v == 1;
  }

  // A count of elements each at least `min_bytes` long, checked against what remains so that a
  // bad count fails here instead of in an allocation.
  std::size_t count(std::size_t min_bytes, const char* what) {
    const std::uint64_t n = u64();
    if (n > remaining() / min_bytes)
      fail(fmt::format("{} count {} cannot fit in the {} bytes left", what, n, remaining()));
    return static_cast<std::size_t>(n);
  }

  std::string str(const char* what) {
    const std::uint32_t n = u32();
    need(n, what);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

  model::OsmId osm_id() {
    model::OsmId id;
    const std::uint8_t type = u8();
    if (type > static_cast<std::uint8_t>(model::OsmType::relation)) fail(fmt::format("OSM type {} is not 0, 1 or 2", type));
    id.type = static_cast<model::OsmType>(type);
    id.id = i64();
    return id;
  }

  std::optional<model::Rgb8> rgb(const char* what) {
    if (!boolean(what)) return std::nullopt;
    model::Rgb8 c;
    c.r = u8();
    c.g = u8();
    c.b = u8();
    return c;
  }

  model::BuildingShape shape() {
    model::BuildingShape s;
    s.min_height_m = f64();
    s.height_m = f64();
    s.roof_height_m = f64();
    s.roof_shape = enumerated<model::RoofShape>(static_cast<std::uint8_t>(model::RoofShape::cone), "roof shape");
    if (boolean("roof direction flag")) s.roof_direction_rad = f64();
    s.roof_orientation = enumerated<model::RoofOrientation>(static_cast<std::uint8_t>(model::RoofOrientation::across), "roof orientation");
    s.height_source = enumerated<model::HeightSource>(static_cast<std::uint8_t>(model::HeightSource::default_for_type), "height source");
    s.building_colour = rgb("building colour flag");
    s.roof_colour = rgb("roof colour flag");
    s.building_material = str("building material");
    s.roof_material = str("roof material");
    const std::size_t warnings = count(kMinString, "warning");
    s.warnings.reserve(warnings);
    for (std::size_t i = 0; i < warnings; ++i) s.warnings.push_back(str("warning"));
    return s;
  }

  model::Mesh mesh() {
    model::Mesh m;
    const std::size_t positions = count(24, "position");
    m.positions_m.resize(positions);
    for (Eigen::Vector3d& p : m.positions_m) {
      p.x() = f64_unchecked();
      p.y() = f64_unchecked();
      p.z() = f64_unchecked();
    }
    const std::size_t normals = count(12, "normal");
    m.normals.resize(normals);
    for (Eigen::Vector3f& n : m.normals) {
      n.x() = f32_unchecked();
      n.y() = f32_unchecked();
      n.z() = f32_unchecked();
    }
    const std::size_t uvs = count(8, "texture coordinate");
    m.uvs_m.resize(uvs);
    for (Eigen::Vector2f& uv : m.uvs_m) {
      uv.x() = f32_unchecked();
      uv.y() = f32_unchecked();
    }
    const std::size_t indices = count(4, "index");
    m.indices.resize(indices);
    for (std::uint32_t& i : m.indices) i = static_cast<std::uint32_t>(get_unchecked(4));
    return m;
  }

  void expect_end() const {
    if (remaining() != 0) fail(fmt::format("{} unexpected bytes after the last record", remaining()));
  }

private:
  template <typename E>
  E enumerated(std::uint8_t max, const char* what) {
    const std::uint8_t v = u8();
    if (v > max) fail(fmt::format("{} {} is out of range (0..{})", what, v, max));
    return static_cast<E>(v);
  }

  std::uint64_t get(std::size_t n) {
    need(n, "a number");
    return get_unchecked(n);
  }

  // Only after count() has checked the whole array against the remaining bytes.
  std::uint64_t get_unchecked(std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(data_[pos_ + i]) << (8 * i);
    pos_ += n;
    return v;
  }
  double f64_unchecked() { return std::bit_cast<double>(get_unchecked(8)); }
  float f32_unchecked() { return std::bit_cast<float>(static_cast<std::uint32_t>(get_unchecked(4))); }

  const unsigned char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::size_t base_;
  const std::string& file_;
  std::string section_;
};

void parse_meta(Decoder& d, model::WorldModel& world) {
  world.anchor.lat_deg = d.f64();
  world.anchor.lon_deg = d.f64();
  world.anchor.utm_zone = d.i32();
  world.anchor.northern_hemisphere = d.boolean("northern hemisphere flag");
  world.anchor.easting_m = d.f64();
  world.anchor.northing_m = d.f64();
  world.attribution = d.str("attribution");
}

void parse_buildings(Decoder& d, model::WorldModel& world) {
  const std::size_t buildings = d.count(kMinBuilding, "building");
  world.buildings.reserve(buildings);
  for (std::size_t b = 0; b < buildings; ++b) {
    model::BuiltBuilding building;
    building.id = d.osm_id();
    const std::size_t tags = d.count(2 * kMinString, "tag");
    for (std::size_t t = 0; t < tags; ++t) {
      std::string key = d.str("tag key");
      std::string value = d.str("tag value");
      // Keys in strictly increasing order, as std::map wrote them: a duplicate or a reordering
      // would otherwise be dropped silently instead of reported.
      if (!building.tags.empty() && !(building.tags.rbegin()->first < key))
        d.fail(fmt::format("tag key '{}' is out of order or repeated", key));
      building.tags.emplace_hint(building.tags.end(), std::move(key), std::move(value));
    }
    building.base_z_m = d.f64();
    const std::size_t volumes = d.count(kMinVolume, "volume");
    building.volumes.reserve(volumes);
    for (std::size_t v = 0; v < volumes; ++v) {
      model::BuiltVolume volume;
      volume.id = d.osm_id();
      volume.shape = d.shape();
      volume.mesh = d.mesh();
      building.volumes.push_back(std::move(volume));
    }
    world.buildings.push_back(std::move(building));
  }
}

void parse_terrain(Decoder& d, model::WorldModel& world) {
  if (d.boolean("terrain flag")) world.terrain = d.mesh();
}

struct FileBytes {
  std::unique_ptr<unsigned char[]> data;
  std::size_t size = 0;
};

// One read of the whole file: the cache is parsed from memory, which is what makes it fast.
FileBytes read_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  const int fd = base::core::open_regular_file(path);  // a FIFO is refused, not waited on
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    throw base::core::InputError(name, fmt::format("cannot stat: {}", errno_text(err)));
  }
  if (!S_ISREG(st.st_mode)) throw base::core::InputError(name, "not a regular file");
  FileBytes out;
  out.size = static_cast<std::size_t>(st.st_size);
  out.data = std::make_unique_for_overwrite<unsigned char[]>(out.size > 0 ? out.size : 1);
  std::size_t done = 0;
  while (done < out.size) {
    const ssize_t n = ::read(fd, out.data.get() + done, out.size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      throw base::core::InputError(name, fmt::format("read failed after {} bytes: {}", done, errno_text(err)));
    }
    if (n == 0) throw base::core::InputError(name, fmt::format("file shrank while reading: {} of {} bytes", done, out.size));
    done += static_cast<std::size_t>(n);
  }
  return out;
}

[[noreturn]] void corrupt(const std::string& file, const std::string& what) { throw base::core::InputError(file, what); }

std::uint64_t le(const unsigned char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

} // namespace

void write_world_cache(const model::WorldModel& world, const std::filesystem::path& path) {
  const std::string name = path.string();
  Encoder meta(name);
  meta.f64(world.anchor.lat_deg);
  meta.f64(world.anchor.lon_deg);
  meta.i32(world.anchor.utm_zone);
  meta.boolean(world.anchor.northern_hemisphere);
  meta.f64(world.anchor.easting_m);
  meta.f64(world.anchor.northing_m);
  meta.str(world.attribution);

  Encoder buildings(name);
  buildings.count(world.buildings.size());
  for (const model::BuiltBuilding& b : world.buildings) {
    buildings.osm_id(b.id);
    buildings.count(b.tags.size());
    for (const auto& [k, v] : b.tags) {
      buildings.str(k);
      buildings.str(v);
    }
    buildings.f64(b.base_z_m);
    buildings.count(b.volumes.size());
    for (const model::BuiltVolume& v : b.volumes) {
      buildings.osm_id(v.id);
      buildings.shape(v.shape);
      buildings.mesh(v.mesh);
    }
  }

  Encoder terrain(name);
  terrain.boolean(world.terrain.has_value());
  if (world.terrain) terrain.mesh(*world.terrain);

  struct Section {
    std::uint32_t tag;
    const std::vector<unsigned char>* bytes;
  };
  const std::array<Section, 3> sections{{{kTagMeta, &meta.bytes()},
                                         {kTagBuildings, &buildings.bytes()},
                                         {kTagTerrain, &terrain.bytes()}}};

  const std::size_t header_bytes = kFixedHeaderBytes + kSectionEntryBytes * sections.size() + 4;
  std::uint64_t file_size = header_bytes;
  for (const Section& s : sections) file_size += s.bytes->size();

  Encoder header(name);
  for (char c : kMagic) header.u8(static_cast<std::uint8_t>(c));
  header.u32(world_cache_version);
  header.u32(static_cast<std::uint32_t>(sections.size()));
  header.u64(file_size);
  std::uint64_t offset = header_bytes;
  for (const Section& s : sections) {
    header.u32(s.tag);
    header.u32(crc32_of(s.bytes->data(), s.bytes->size()));
    header.u64(offset);
    header.u64(s.bytes->size());
    offset += s.bytes->size();
  }
  header.u32(crc32_of(header.bytes().data(), header.bytes().size()));

  base::core::AtomicFile file(path);
  file.write(header.bytes().data(), header.bytes().size());
  for (const Section& s : sections) file.write(s.bytes->data(), s.bytes->size());
  file.commit();
}

model::WorldModel read_world_cache(const std::filesystem::path& path) {
  const std::string name = path.string();
  const FileBytes file = read_file(path);
  const unsigned char* data = file.data.get();
  const std::size_t size = file.size;

  if (size < kFixedHeaderBytes + 4)
    corrupt(name, fmt::format("not an AVE world cache: {} bytes is shorter than the header", size));
  if (std::memcmp(data, kMagic.data(), kMagic.size()) != 0) corrupt(name, "not an AVE world cache (no AVEWORLD magic)");
  const auto version = static_cast<std::uint32_t>(le(data + 8, 4));
  if (version != world_cache_version)
    corrupt(name, fmt::format("world cache format version {}; this build reads version {}", version, world_cache_version));
  const auto section_count = static_cast<std::uint32_t>(le(data + 12, 4));
  const std::uint64_t stated_size = le(data + 16, 8);
  if (stated_size != size)
    corrupt(name, fmt::format("truncated or corrupt world cache: header says {} bytes, file has {}", stated_size, size));
  if (section_count == 0 || section_count > kMaxSections)
    corrupt(name, fmt::format("corrupt world cache: {} sections (1..{} allowed)", section_count, kMaxSections));
  const std::size_t table_end = kFixedHeaderBytes + kSectionEntryBytes * section_count;
  const std::size_t header_bytes = table_end + 4;
  if (size < header_bytes) corrupt(name, fmt::format("truncated world cache: {} bytes hold no full section table", size));
  if (crc32_of(data, table_end) != static_cast<std::uint32_t>(le(data + table_end, 4)))
    corrupt(name, "corrupt world cache: header checksum mismatch");

  model::WorldModel world;
  bool seen_meta = false;
  bool seen_buildings = false;
  bool seen_terrain = false;
  std::uint64_t expected_offset = header_bytes;
  for (std::uint32_t i = 0; i < section_count; ++i) {
    const unsigned char* entry = data + kFixedHeaderBytes + kSectionEntryBytes * i;
    const auto tag = static_cast<std::uint32_t>(le(entry, 4));
    const auto crc = static_cast<std::uint32_t>(le(entry + 4, 4));
    const std::uint64_t offset = le(entry + 8, 8);
    const std::uint64_t length = le(entry + 16, 8);
    const std::string tag_text = tag_name(tag);
    if (offset != expected_offset || length > size - offset)
      corrupt(name, fmt::format("corrupt world cache: section {} at bytes {}+{} is not where the table says it follows ({}) "
                       "or runs past the end ({})",
                       tag_text, offset, length, expected_offset, size));
    expected_offset = offset + length;
    const unsigned char* bytes = data + offset;
    const auto n = static_cast<std::size_t>(length);
    if (crc32_of(bytes, n) != crc) corrupt(name, fmt::format("corrupt world cache: checksum mismatch in section {}", tag_text));

    bool* seen = tag == kTagMeta ? &seen_meta : tag == kTagBuildings ? &seen_buildings : tag == kTagTerrain ? &seen_terrain : nullptr;
    if (seen == nullptr) continue;  // a section from a later writer; see the format notes
    if (*seen) corrupt(name, fmt::format("corrupt world cache: section {} appears twice", tag_text));
    *seen = true;
    Decoder d(bytes, n, static_cast<std::size_t>(offset), name, tag_text);
    if (tag == kTagMeta) parse_meta(d, world);
    else if (tag == kTagBuildings) parse_buildings(d, world);
    else parse_terrain(d, world);
    d.expect_end();
  }
  if (expected_offset != size)
    corrupt(name, fmt::format("corrupt world cache: {} bytes after the last section", size - expected_offset));
  if (!seen_meta || !seen_buildings || !seen_terrain)
    corrupt(name, fmt::format("corrupt world cache: missing section{}{}{}", seen_meta ? "" : " META",
                     seen_buildings ? "" : " BLDG", seen_terrain ? "" : " TERR"));
  return world;
}

} // namespace ave::world::files
