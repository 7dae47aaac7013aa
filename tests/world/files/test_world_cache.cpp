#include "ave/world/files/world_cache.hpp"

#include "ave/base/core/error.hpp"
#include "synthetic_world.hpp"
#include "test_support.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <sys/stat.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace ave::world {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using Bytes = std::vector<unsigned char>;

// ---- exact comparison: doubles and floats bit for bit -------------------------------------

::testing::AssertionResult same_bits(double a, double b) {
  if (std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " != " << b;
}
::testing::AssertionResult same_bits(float a, float b) {
  if (std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " != " << b;
}

void expect_same_mesh(const model::Mesh& a, const model::Mesh& b) {
  ASSERT_EQ(a.positions_m.size(), b.positions_m.size());
  for (std::size_t i = 0; i < a.positions_m.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(a.positions_m[i][k], b.positions_m[i][k]));
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (std::size_t i = 0; i < a.normals.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(a.normals[i][k], b.normals[i][k]));
  ASSERT_EQ(a.uvs_m.size(), b.uvs_m.size());
  for (std::size_t i = 0; i < a.uvs_m.size(); ++i)
    for (int k = 0; k < 2; ++k) EXPECT_TRUE(same_bits(a.uvs_m[i][k], b.uvs_m[i][k]));
  EXPECT_EQ(a.indices, b.indices);
}

void expect_same_shape(const model::BuildingShape& a, const model::BuildingShape& b) {
  EXPECT_TRUE(same_bits(a.min_height_m, b.min_height_m));
  EXPECT_TRUE(same_bits(a.height_m, b.height_m));
  EXPECT_TRUE(same_bits(a.roof_height_m, b.roof_height_m));
  EXPECT_EQ(a.roof_shape, b.roof_shape);
  ASSERT_EQ(a.roof_direction_rad.has_value(), b.roof_direction_rad.has_value());
  if (a.roof_direction_rad) {
    EXPECT_TRUE(same_bits(*a.roof_direction_rad, *b.roof_direction_rad));
  }
  EXPECT_EQ(a.roof_orientation, b.roof_orientation);
  EXPECT_EQ(a.height_source, b.height_source);
  EXPECT_EQ(a.building_colour, b.building_colour);
  EXPECT_EQ(a.roof_colour, b.roof_colour);
  EXPECT_EQ(a.building_material, b.building_material);
  EXPECT_EQ(a.roof_material, b.roof_material);
  EXPECT_EQ(a.warnings, b.warnings);
}

void expect_same_world(const model::WorldModel& a, const model::WorldModel& b) {
  EXPECT_TRUE(same_bits(a.anchor.lat_deg, b.anchor.lat_deg));
  EXPECT_TRUE(same_bits(a.anchor.lon_deg, b.anchor.lon_deg));
  EXPECT_EQ(a.anchor.utm_zone, b.anchor.utm_zone);
  EXPECT_EQ(a.anchor.northern_hemisphere, b.anchor.northern_hemisphere);
  EXPECT_TRUE(same_bits(a.anchor.easting_m, b.anchor.easting_m));
  EXPECT_TRUE(same_bits(a.anchor.northing_m, b.anchor.northing_m));
  EXPECT_EQ(a.attribution, b.attribution);
  ASSERT_EQ(a.buildings.size(), b.buildings.size());
  for (std::size_t i = 0; i < a.buildings.size(); ++i) {
    const model::BuiltBuilding& x = a.buildings[i];
    const model::BuiltBuilding& y = b.buildings[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.tags, y.tags);
    EXPECT_TRUE(same_bits(x.base_z_m, y.base_z_m));
    ASSERT_EQ(x.volumes.size(), y.volumes.size());
    for (std::size_t v = 0; v < x.volumes.size(); ++v) {
      EXPECT_EQ(x.volumes[v].id, y.volumes[v].id);
      expect_same_shape(x.volumes[v].shape, y.volumes[v].shape);
      expect_same_mesh(x.volumes[v].mesh, y.volumes[v].mesh);
    }
  }
  ASSERT_EQ(a.terrain.has_value(), b.terrain.has_value());
  if (a.terrain) expect_same_mesh(*a.terrain, *b.terrain);
}

// The synthetic world plus every odd value the format must carry unchanged.
model::WorldModel awkward_world() {
  model::WorldModel w = test::synthetic_world();
  w.anchor.utm_zone = 0;  // UPS
  w.anchor.northern_hemisphere = false;
  w.anchor.lat_deg = -0.0;
  model::BuiltBuilding odd;
  odd.id = {model::OsmType::node, std::numeric_limits<std::int64_t>::max()};
  odd.tags = {{"", ""}, {"name", "Straße \xE2\x80\x94 \"quoted\"\n"}, {std::string("nul\0key", 7), "v"}};
  odd.base_z_m = std::numeric_limits<double>::denorm_min();
  model::BuiltVolume v;
  v.id = {model::OsmType::relation, -5};
  v.shape.roof_shape = model::RoofShape::cone;
  v.shape.roof_direction_rad = std::nan("0x5a5");  // a NaN with a payload survives too
  v.shape.roof_orientation = model::RoofOrientation::across;
  v.shape.height_source = model::HeightSource::default_for_type;
  v.shape.roof_colour = model::Rgb8{0, 255, 1};
  v.shape.building_material = "brick";
  v.shape.roof_material = "roof_tiles";
  v.shape.warnings = {"height=tall: not a number", ""};
  v.mesh.positions_m = {{1e300, -1e-300, std::numeric_limits<double>::infinity()}};
  v.mesh.indices = {0, 0, 0};  // arrays that disagree in size are kept as they are
  odd.volumes.push_back(v);
  odd.volumes.emplace_back();  // an empty volume
  w.buildings.push_back(odd);
  w.buildings.emplace_back();  // a building without anything
  return w;
}

// awkward_world() with every mesh cut to one triangle: every kind of field in ~1.5 kB, so the
// byte-by-byte sweeps below stay quick.
model::WorldModel compact_world() {
  model::WorldModel w = awkward_world();
  auto cut = [](model::Mesh& m) {
    if (m.positions_m.size() < 3) return;
    m.positions_m.resize(3);
    if (!m.normals.empty()) m.normals.resize(3);
    if (!m.uvs_m.empty()) m.uvs_m.resize(3);
    m.indices = {0, 1, 2};
  };
  for (model::BuiltBuilding& b : w.buildings)
    for (model::BuiltVolume& v : b.volumes) cut(v.mesh);
  cut(*w.terrain);
  return w;
}

Bytes read_bytes(const fs::path& p) {
  Bytes b(static_cast<std::size_t>(fs::file_size(p)));
  std::ifstream in(p, std::ios::binary);
  in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  EXPECT_TRUE(in.good()) << p;
  return b;
}

void write_bytes(const fs::path& p, const Bytes& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Expects reading `file` to fail with an InputError that names it; returns its message.
std::string expect_input_error(const fs::path& file) {
  try {
    files::read_world_cache(file);
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), file.string());
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << "reading " << file << " succeeded";
  return "";
}

// ---- an independent writer of the documented container, for section-level cases ----------

std::uint64_t get_le(const Bytes& b, std::size_t at, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(b.at(at + i)) << (8 * i);
  return v;
}
void put_le(Bytes& b, std::uint64_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) b.push_back(static_cast<unsigned char>(v >> (8 * i)));
}
void set_le(Bytes& b, std::size_t at, std::uint64_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) b.at(at + i) = static_cast<unsigned char>(v >> (8 * i));
}
std::uint32_t crc(const unsigned char* p, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), p, n));
}

struct Section {
  std::string tag;
  Bytes bytes;
};

std::vector<Section> split(const Bytes& file) {
  std::vector<Section> out;
  const auto count = static_cast<std::size_t>(get_le(file, 12, 4));
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t entry = 24 + 24 * i;
    Section s;
    for (std::size_t k = 0; k < 4; ++k) s.tag.push_back(static_cast<char>(file.at(entry + k)));
    const auto offset = static_cast<std::size_t>(get_le(file, entry + 8, 8));
    const auto size = static_cast<std::size_t>(get_le(file, entry + 16, 8));
    s.bytes.assign(file.begin() + static_cast<std::ptrdiff_t>(offset),
                   file.begin() + static_cast<std::ptrdiff_t>(offset + size));
    out.push_back(std::move(s));
  }
  return out;
}

Bytes assemble(const std::vector<Section>& sections, std::uint32_t version = 1) {
  Bytes out{'A', 'V', 'E', 'W', 'O', 'R', 'L', 'D'};
  put_le(out, version, 4);
  put_le(out, sections.size(), 4);
  std::size_t total = 28 + 24 * sections.size();
  for (const Section& s : sections) total += s.bytes.size();
  put_le(out, total, 8);
  std::size_t offset = 28 + 24 * sections.size();
  for (const Section& s : sections) {
    for (char c : s.tag) out.push_back(static_cast<unsigned char>(c));
    put_le(out, crc(s.bytes.data(), s.bytes.size()), 4);
    put_le(out, offset, 8);
    put_le(out, s.bytes.size(), 8);
    offset += s.bytes.size();
  }
  put_le(out, crc(out.data(), out.size()), 4);
  for (const Section& s : sections) out.insert(out.end(), s.bytes.begin(), s.bytes.end());
  return out;
}

Section& section(std::vector<Section>& sections, const std::string& tag) {
  for (Section& s : sections)
    if (s.tag == tag) return s;
  throw std::logic_error("no section " + tag);
}

// ---- tests ----------------------------------------------------------------------------------

TEST(WorldCache, RoundTripIsExact) {
  ave::test::ScratchDir dir;
  const fs::path file = dir / "world.avew";
  for (const model::WorldModel& world : {awkward_world(), compact_world()}) {
    files::write_world_cache(world, file);
    expect_same_world(world, files::read_world_cache(file));
  }
}

TEST(WorldCache, RoundTripWithoutTerrainAndEmpty) {
  ave::test::ScratchDir dir;
  model::WorldModel world = test::synthetic_world();
  world.terrain.reset();
  files::write_world_cache(world, dir / "a.avew");
  expect_same_world(world, files::read_world_cache(dir / "a.avew"));

  const model::WorldModel empty;
  files::write_world_cache(empty, dir / "b.avew");
  expect_same_world(empty, files::read_world_cache(dir / "b.avew"));
}

TEST(WorldCache, WritingIsDeterministic) {
  ave::test::ScratchDir dir;
  files::write_world_cache(awkward_world(), dir / "a.avew");
  files::write_world_cache(files::read_world_cache(dir / "a.avew"), dir / "b.avew");
  EXPECT_EQ(read_bytes(dir / "a.avew"), read_bytes(dir / "b.avew"));
}

TEST(WorldCache, EveryTruncationIsAnInputError) {
  ave::test::ScratchDir dir;
  const fs::path good = dir / "world.avew";
  files::write_world_cache(compact_world(), good);
  const Bytes bytes = read_bytes(good);
  const fs::path bad = dir / "cut.avew";
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    write_bytes(bad, Bytes(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)));
    SCOPED_TRACE("truncated to " + std::to_string(n) + " bytes");
    expect_input_error(bad);
  }
  Bytes longer = bytes;
  longer.push_back(0);
  write_bytes(bad, longer);
  EXPECT_THAT(expect_input_error(bad), HasSubstr("header says"));
}

TEST(WorldCache, EveryChangedByteIsAnInputError) {
  ave::test::ScratchDir dir;
  const fs::path good = dir / "world.avew";
  files::write_world_cache(compact_world(), good);
  const Bytes bytes = read_bytes(good);
  const fs::path bad = dir / "flipped.avew";
  // CRC-32 detects every change confined to one byte, so every offset must fail, whatever the mask.
  for (std::size_t i = 0; i < bytes.size(); ++i)
    for (const unsigned mask : {0x01u, 0xFFu}) {
      Bytes b = bytes;
      b[i] = static_cast<unsigned char>(b[i] ^ mask);
      write_bytes(bad, b);
      SCOPED_TRACE("byte " + std::to_string(i) + " ^ " + std::to_string(mask));
      expect_input_error(bad);
    }
}

TEST(WorldCache, HugeCountsWithValidChecksumsDoNotAllocate) {
  ave::test::ScratchDir dir;
  const fs::path good = dir / "world.avew";
  files::write_world_cache(test::synthetic_world(), good);
  const std::vector<Section> sections = split(read_bytes(good));
  const fs::path bad = dir / "hostile.avew";

  {  // 2^62 buildings
    auto s = sections;
    set_le(section(s, "BLDG").bytes, 0, std::uint64_t{1} << 62, 8);
    write_bytes(bad, assemble(s));
    EXPECT_THAT(expect_input_error(bad), HasSubstr("building count"));
  }
  {  // a 4 GiB attribution: its length sits after 2 f64, i32, u8, 2 f64
    auto s = sections;
    set_le(section(s, "META").bytes, 37, 0xFFFFFFFFu, 4);
    write_bytes(bad, assemble(s));
    EXPECT_THAT(expect_input_error(bad), HasSubstr("attribution"));
  }
  {  // a terrain claiming 2^61 positions
    auto s = sections;
    set_le(section(s, "TERR").bytes, 1, std::uint64_t{1} << 61, 8);
    write_bytes(bad, assemble(s));
    EXPECT_THAT(expect_input_error(bad), HasSubstr("position count"));
  }
  {  // an out-of-range enumeration: the first building's OSM type
    auto s = sections;
    section(s, "BLDG").bytes.at(8) = 3;
    write_bytes(bad, assemble(s));
    EXPECT_THAT(expect_input_error(bad), HasSubstr("OSM type 3"));
  }
}

// Past the checksums the parser itself must hold: every changed or cut section, re-sealed with
// valid CRCs, either parses or is an InputError naming the file; never a crash (ASan/UBSan
// builds check) or another exception.
TEST(WorldCache, ParserSurvivesDamageBehindValidChecksums) {
  ave::test::ScratchDir dir;
  const fs::path good = dir / "world.avew";
  files::write_world_cache(compact_world(), good);
  const std::vector<Section> sections = split(read_bytes(good));
  const fs::path bad = dir / "resealed.avew";
  auto try_read = [&](const std::vector<Section>& s) {
    write_bytes(bad, assemble(s));
    try {
      files::read_world_cache(bad);
    } catch (const base::core::InputError& e) {
      EXPECT_EQ(e.input(), bad.string());
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
    }
  };
  std::size_t cases = 0;
  for (std::size_t k = 0; k < sections.size(); ++k) {
    for (std::size_t i = 0; i < sections[k].bytes.size(); ++i) {
      for (const unsigned mask : {0x01u, 0xFFu}) {
        auto s = sections;
        s[k].bytes[i] = static_cast<unsigned char>(s[k].bytes[i] ^ mask);
        SCOPED_TRACE(sections[k].tag + " byte " + std::to_string(i) + " ^ " + std::to_string(mask));
        try_read(s);
        ++cases;
      }
      auto s = sections;
      s[k].bytes.resize(i);
      SCOPED_TRACE(sections[k].tag + " cut to " + std::to_string(i));
      EXPECT_THROW(files::read_world_cache((write_bytes(bad, assemble(s)), bad)), base::core::InputError);
      ++cases;
    }
  }
  EXPECT_GT(cases, 1000u);
}

TEST(WorldCache, SectionTable) {
  ave::test::ScratchDir dir;
  const fs::path good = dir / "world.avew";
  const model::WorldModel world = test::synthetic_world();
  files::write_world_cache(world, good);
  const std::vector<Section> sections = split(read_bytes(good));
  ASSERT_EQ(sections.size(), 3u);
  const fs::path other = dir / "other.avew";

  // The independent writer reproduces the file byte for byte: the format is as documented.
  EXPECT_EQ(assemble(sections), read_bytes(good));

  {  // a section from a later writer is skipped
    auto s = sections;
    s.insert(s.begin() + 1, Section{"XTRA", {1, 2, 3, 4, 5}});
    write_bytes(other, assemble(s));
    expect_same_world(world, files::read_world_cache(other));
  }
  {
    auto s = sections;
    s.push_back(sections[0]);
    write_bytes(other, assemble(s));
    EXPECT_THAT(expect_input_error(other), HasSubstr("appears twice"));
  }
  {
    auto s = sections;
    s.erase(s.begin() + 2);
    write_bytes(other, assemble(s));
    EXPECT_THAT(expect_input_error(other), HasSubstr("missing section TERR"));
  }
  {
    auto s = sections;
    section(s, "META").bytes.push_back(0);
    write_bytes(other, assemble(s));
    EXPECT_THAT(expect_input_error(other), HasSubstr("unexpected bytes"));
  }
  write_bytes(other, assemble(sections, 2));
  EXPECT_THAT(expect_input_error(other), HasSubstr("version 2"));
  write_bytes(other, assemble({}));
  EXPECT_THAT(expect_input_error(other), HasSubstr("0 sections"));
}

TEST(WorldCache, UnreadableInputsNameTheFile) {
  ave::test::ScratchDir dir;
  EXPECT_THAT(expect_input_error(dir / "missing.avew"), HasSubstr("no such file"));
  EXPECT_THAT(expect_input_error(dir.path()), HasSubstr("not a regular file"));
  // Issue 14, case 7 (`ave render --world FIFO`): refused at once, never waited on.
  ASSERT_EQ(::mkfifo((dir / "world.fifo").c_str(), 0600), 0);
  EXPECT_THAT(expect_input_error(dir / "world.fifo"), HasSubstr("a FIFO"));
  write_bytes(dir / "text.avew", Bytes{'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', ' ', 't', 'h', 'i',
                                       's', ' ', 'i', 's', ' ', 'n', 'o', 't', ' ', 'a', ' ', 'c', 'a', 'c', 'h', 'e'});
  EXPECT_THAT(expect_input_error(dir / "text.avew"), HasSubstr("AVEWORLD magic"));
}

TEST(WorldCache, WriteFailuresAreOutputErrors) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "missing/world.avew";
  try {
    files::write_world_cache(test::synthetic_world(), out);
    FAIL() << "expected OutputError";
  } catch (const base::core::OutputError& e) {
    EXPECT_EQ(e.output(), out.string());
  }
  EXPECT_FALSE(fs::exists(out));

  EXPECT_THROW(files::write_world_cache(test::synthetic_world(), "/dev/full"), base::core::OutputError);
  struct stat st {};
  ASSERT_EQ(::stat("/dev/full", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));

  EXPECT_THROW(files::write_world_cache(test::synthetic_world(), dir.path()), base::core::OutputError);  // a directory
  EXPECT_TRUE(fs::is_directory(dir.path()));
}

TEST(WorldCache, ReplacesAnExistingCacheWhole) {
  ave::test::ScratchDir dir;
  const fs::path file = dir / "world.avew";
  files::write_world_cache(awkward_world(), file);
  const model::WorldModel small = test::synthetic_world();
  files::write_world_cache(small, file);
  expect_same_world(small, files::read_world_cache(file));
  EXPECT_EQ((fs::status(file).permissions() & fs::perms::others_read), fs::perms::others_read);
}

} // namespace
} // namespace ave::world
