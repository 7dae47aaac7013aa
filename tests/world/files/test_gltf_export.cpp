#include "ave/world/files/gltf_export.hpp"

#include "ave/base/core/error.hpp"
#include "synthetic_world.hpp"
#include "test_support.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#pragma GCC diagnostic ignored "-Wpedantic"
#include <tiny_gltf.h>
#pragma GCC diagnostic pop

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>

#include <csignal>
#include <cmath>
#include <cstring>
#include <fstream>
#include <algorithm>
#include <map>
#include <set>

namespace ave::world {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// The whole file (istreambuf_iterator trips GCC 12's -Wnull-dereference at -O3).
std::string slurp(const fs::path& file) {
  std::string bytes(static_cast<std::size_t>(fs::file_size(file)), '\0');
  std::ifstream in(file, std::ios::binary);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  EXPECT_TRUE(in.good()) << file;
  return bytes;
}

tinygltf::Model load_glb(const fs::path& file) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err;
  std::string warn;
  const bool ok = loader.LoadBinaryFromFile(&model, &err, &warn, file.string());
  EXPECT_TRUE(ok) << err;
  EXPECT_EQ(warn, "");
  return model;
}

const tinygltf::Node* child_named(const tinygltf::Model& m, const tinygltf::Node& parent, const std::string& name) {
  for (int c : parent.children)
    if (m.nodes.at(static_cast<std::size_t>(c)).name == name) return &m.nodes[static_cast<std::size_t>(c)];
  return nullptr;
}

// Reads accessor `index` as floats (any component count), following its buffer view's stride.
std::vector<std::vector<float>> read_floats(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& acc = m.accessors.at(static_cast<std::size_t>(index));
  EXPECT_EQ(acc.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tinygltf::BufferView& view = m.bufferViews.at(static_cast<std::size_t>(acc.bufferView));
  const auto components = static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(acc.type)));
  const std::size_t stride = view.byteStride != 0 ? view.byteStride : components * sizeof(float);
  const auto& data = m.buffers.at(static_cast<std::size_t>(view.buffer)).data;
  std::vector<std::vector<float>> out(acc.count, std::vector<float>(components));
  for (std::size_t i = 0; i < acc.count; ++i) {
    const std::size_t at = view.byteOffset + acc.byteOffset + i * stride;
    EXPECT_LE(at + components * sizeof(float), view.byteOffset + view.byteLength);
    std::memcpy(out[i].data(), data.data() + at, components * sizeof(float));
  }
  return out;
}

std::vector<std::uint32_t> read_indices(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& acc = m.accessors.at(static_cast<std::size_t>(index));
  const tinygltf::BufferView& view = m.bufferViews.at(static_cast<std::size_t>(acc.bufferView));
  const auto& data = m.buffers.at(static_cast<std::size_t>(view.buffer)).data;
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < acc.count; ++i) {
    if (acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      std::uint16_t v = 0;
      std::memcpy(&v, data.data() + view.byteOffset + acc.byteOffset + 2 * i, 2);
      out.push_back(v);
    } else {
      EXPECT_EQ(acc.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
      std::uint32_t v = 0;
      std::memcpy(&v, data.data() + view.byteOffset + acc.byteOffset + 4 * i, 4);
      out.push_back(v);
    }
  }
  return out;
}

std::size_t mesh_triangles(const tinygltf::Model& m, const tinygltf::Node& node) {
  if (node.mesh < 0) return 0;
  std::size_t n = 0;
  for (const auto& p : m.meshes.at(static_cast<std::size_t>(node.mesh)).primitives)
    n += m.accessors.at(static_cast<std::size_t>(p.indices)).count / 3;
  return n;
}

// The node's vertices in W: glTF (x, y, z) + translation -> W (x, -z, y).
std::vector<Eigen::Vector3d> world_positions(const tinygltf::Model& m, const tinygltf::Node& node) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  if (!node.translation.empty()) t = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : m.meshes.at(static_cast<std::size_t>(node.mesh)).primitives)
    for (const auto& v : read_floats(m, p.attributes.at("POSITION"))) {
      const Eigen::Vector3d g = Eigen::Vector3d(v[0], v[1], v[2]) + t;
      out.emplace_back(g.x(), -g.z(), g.y());
    }
  return out;
}

std::string str_extra(const tinygltf::Value& v, const std::string& key) {
  EXPECT_TRUE(v.Has(key)) << key;
  return v.Get(key).Get<std::string>();
}

double num_extra(const tinygltf::Value& v, const std::string& key) {
  EXPECT_TRUE(v.Has(key)) << key;
  EXPECT_TRUE(v.Get(key).IsNumber()) << key;
  return v.Get(key).GetNumberAsDouble();
}

TEST(GltfExport, StructureNamesAndExtras) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  const model::WorldModel world = test::synthetic_world();
  const files::GlbWriteStats stats = files::write_glb(world, out);

  EXPECT_EQ(stats.nodes, 5u);   // world, buildings, w100, r200, terrain
  EXPECT_EQ(stats.meshes, 3u);  // two buildings, terrain
  EXPECT_EQ(stats.triangles, test::kSyntheticBuildingTriangles + test::kSyntheticTerrainTriangles);
  EXPECT_EQ(stats.bytes, fs::file_size(out));

  const tinygltf::Model m = load_glb(out);
  EXPECT_EQ(m.asset.version, "2.0");
  EXPECT_EQ(m.asset.copyright, world.attribution);
  ASSERT_EQ(m.scenes.size(), 1u);
  ASSERT_EQ(m.scenes[0].nodes.size(), 1u);
  const tinygltf::Node& root = m.nodes.at(static_cast<std::size_t>(m.scenes[0].nodes[0]));
  EXPECT_EQ(root.name, "world");
  EXPECT_EQ(m.nodes.size(), stats.nodes);
  EXPECT_EQ(m.meshes.size(), stats.meshes);

  const tinygltf::Value& anchor = root.extras.Get("anchor");
  EXPECT_DOUBLE_EQ(num_extra(anchor, "lat_deg"), world.anchor.lat_deg);
  EXPECT_DOUBLE_EQ(num_extra(anchor, "lon_deg"), world.anchor.lon_deg);
  EXPECT_EQ(num_extra(anchor, "utm_zone"), 33.0);
  EXPECT_TRUE(anchor.Get("northern").Get<bool>());
  EXPECT_DOUBLE_EQ(num_extra(anchor, "easting_m"), world.anchor.easting_m);
  EXPECT_DOUBLE_EQ(num_extra(anchor, "northing_m"), world.anchor.northing_m);
  EXPECT_EQ(str_extra(root.extras, "frame"), "ENU on UTM grid, metres, z = orthometric height");
  EXPECT_EQ(str_extra(root.extras, "attribution"), world.attribution);

  const tinygltf::Node* buildings = child_named(m, root, "buildings");
  ASSERT_NE(buildings, nullptr);
  ASSERT_EQ(buildings->children.size(), 2u);
  const tinygltf::Node* w100 = child_named(m, *buildings, "w100");
  const tinygltf::Node* r200 = child_named(m, *buildings, "r200");
  ASSERT_NE(w100, nullptr);
  ASSERT_NE(r200, nullptr);
  EXPECT_EQ(str_extra(w100->extras, "osm_id"), "w100");
  EXPECT_EQ(str_extra(w100->extras.Get("tags"), "building:levels"), "3");
  EXPECT_EQ(num_extra(w100->extras, "base_z_m"), 50.0);
  EXPECT_EQ(str_extra(r200->extras, "osm_id"), "r200");
  EXPECT_EQ(str_extra(r200->extras.Get("tags"), "name"), "Turm am Platz");
  EXPECT_EQ(r200->extras.Get("tags").Keys().size(), 3u);
  EXPECT_EQ(num_extra(r200->extras, "base_z_m"), 52.0);
  const tinygltf::Value& parts = r200->extras.Get("parts");
  ASSERT_TRUE(parts.IsArray());
  ASSERT_EQ(parts.ArrayLen(), 2u);
  EXPECT_EQ(str_extra(parts.Get(0), "osm_id"), "w201");
  EXPECT_EQ(str_extra(parts.Get(1), "osm_id"), "w202");
  EXPECT_EQ(str_extra(parts.Get(1), "roof_shape"), "pyramidal");
  EXPECT_EQ(num_extra(parts.Get(1), "height_m"), 28.0);

  EXPECT_EQ(mesh_triangles(m, *w100), 12u);
  EXPECT_EQ(mesh_triangles(m, *r200), 26u);
  const tinygltf::Node* terrain = child_named(m, root, "terrain");
  ASSERT_NE(terrain, nullptr);
  EXPECT_EQ(mesh_triangles(m, *terrain), test::kSyntheticTerrainTriangles);
}

TEST(GltfExport, RoofsAndWallsGetTheirOwnColours) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  files::write_glb(test::synthetic_world(), out);
  const tinygltf::Model m = load_glb(out);

  // Distinct colours: default walls, default roof, red walls, dark roof, blue walls; and terrain.
  std::set<std::string> names;
  for (const auto& mat : m.materials) {
    names.insert(mat.name);
    EXPECT_EQ(mat.pbrMetallicRoughness.metallicFactor, 0.0);
    EXPECT_NEAR(mat.pbrMetallicRoughness.roughnessFactor, 0.9, 1e-12);
    EXPECT_FALSE(mat.doubleSided);
  }
  EXPECT_EQ(m.materials.size(), 6u);
  EXPECT_EQ(names, (std::set<std::string>{"#c8c8c8", "#8c8c8c", "#c81e1e", "#323232", "#1e1ec8", "terrain"}));

  // (surface, triangles, material) per primitive of r200, keyed by part.
  std::map<std::string, std::map<std::string, std::pair<std::size_t, std::string>>> by_part;
  const tinygltf::Node* r200 = nullptr;
  for (const auto& n : m.nodes)
    if (n.name == "r200") r200 = &n;
  ASSERT_NE(r200, nullptr);
  for (const auto& p : m.meshes.at(static_cast<std::size_t>(r200->mesh)).primitives) {
    const std::string part = str_extra(p.extras, "osm_id");
    const std::string surface = str_extra(p.extras, "surface");
    by_part[part][surface] = {m.accessors.at(static_cast<std::size_t>(p.indices)).count / 3,
                              m.materials.at(static_cast<std::size_t>(p.material)).name};
    if (surface == "roof") {
      // Walls and roof share the volume's vertices; the roof's indices pick upward ones.
      const auto normals = read_floats(m, p.attributes.at("NORMAL"));
      for (std::uint32_t i : read_indices(m, p.indices)) EXPECT_GT(normals.at(i)[1], 0.5f) << "roofs face glTF +y";
    }
  }
  using Entry = std::pair<std::size_t, std::string>;
  EXPECT_EQ(by_part["w201"]["walls"], (Entry{10, "#c81e1e"}));
  EXPECT_EQ(by_part["w201"]["roof"], (Entry{2, "#323232"}));
  EXPECT_EQ(by_part["w202"]["walls"], (Entry{10, "#1e1ec8"}));
  EXPECT_EQ(by_part["w202"]["roof"], (Entry{4, "#8c8c8c"}));

  // sRGB #c81e1e in linear light.
  for (const auto& mat : m.materials)
    if (mat.name == "#c81e1e") {
      EXPECT_NEAR(mat.pbrMetallicRoughness.baseColorFactor[0], std::pow((200 / 255.0 + 0.055) / 1.055, 2.4), 1e-12);
      EXPECT_NEAR(mat.pbrMetallicRoughness.baseColorFactor[1], std::pow((30 / 255.0 + 0.055) / 1.055, 2.4), 1e-12);
      EXPECT_EQ(mat.pbrMetallicRoughness.baseColorFactor[3], 1.0);
    }
}

TEST(GltfExport, AccessorsAreAlignedBoundedAndYUp) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  files::write_glb(test::synthetic_world(), out);
  const tinygltf::Model m = load_glb(out);

  for (const auto& view : m.bufferViews) {
    EXPECT_EQ(view.byteOffset % 4, 0u);
    EXPECT_EQ(view.byteStride % 4, 0u);
  }
  for (const auto& acc : m.accessors) EXPECT_EQ(acc.byteOffset % 4, 0u);

  for (const auto& mesh : m.meshes)
    for (const auto& p : mesh.primitives) {
      EXPECT_EQ(p.mode, TINYGLTF_MODE_TRIANGLES);
      const int pos = p.attributes.at("POSITION");
      const tinygltf::Accessor& acc = m.accessors.at(static_cast<std::size_t>(pos));
      ASSERT_EQ(acc.minValues.size(), 3u);
      ASSERT_EQ(acc.maxValues.size(), 3u);
      std::array<float, 3> lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
      for (const auto& v : read_floats(m, pos))
        for (std::size_t a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], v[a]);
          hi[a] = std::max(hi[a], v[a]);
        }
      for (std::size_t a = 0; a < 3; ++a) {
        EXPECT_EQ(acc.minValues[a], static_cast<double>(lo[a])) << "min must be exact";
        EXPECT_EQ(acc.maxValues[a], static_cast<double>(hi[a])) << "max must be exact";
      }
      for (const auto& n : read_floats(m, p.attributes.at("NORMAL")))
        EXPECT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-6);
      EXPECT_EQ(read_floats(m, p.attributes.at("TEXCOORD_0")).size(), acc.count);
      for (std::uint32_t i : read_indices(m, p.indices)) EXPECT_LT(i, acc.count);
    }

  // Back in W, building w100 spans exactly its box: translation + float offsets lose nothing here.
  for (const auto& n : m.nodes) {
    if (n.name != "w100") continue;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (const Eigen::Vector3d& p : world_positions(m, n)) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    EXPECT_NEAR((lo - Eigen::Vector3d(10, 30, 50)).norm(), 0.0, 1e-9);
    EXPECT_NEAR((hi - Eigen::Vector3d(20, 45, 60)).norm(), 0.0, 1e-9);
    // The translation is the box centre (15, 37.5, 55) rounded, in glTF axes (x, z, -y).
    EXPECT_EQ(n.translation, (std::vector<double>{15.0, 55.0, -38.0}));
  }
}

TEST(GltfExport, TerrainCanBeLeftOut) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  files::GlbWriteOptions options;
  options.include_terrain = false;
  const files::GlbWriteStats stats = files::write_glb(test::synthetic_world(), out, options);
  EXPECT_EQ(stats.nodes, 4u);
  EXPECT_EQ(stats.meshes, 2u);
  EXPECT_EQ(stats.triangles, test::kSyntheticBuildingTriangles);
  const tinygltf::Model m = load_glb(out);
  for (const auto& n : m.nodes) EXPECT_NE(n.name, "terrain");
  for (const auto& mat : m.materials) EXPECT_NE(mat.name, "terrain");
}

TEST(GltfExport, EmptyWorldIsStillAFile) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "empty.glb";
  model::WorldModel world;
  model::BuiltBuilding no_geometry;
  no_geometry.id = {model::OsmType::way, 7};
  no_geometry.tags = {{"building", "yes"}};
  no_geometry.volumes.emplace_back();  // a volume whose footprint could not be meshed
  world.buildings.push_back(no_geometry);
  const files::GlbWriteStats stats = files::write_glb(world, out);
  EXPECT_EQ(stats.nodes, 3u);
  EXPECT_EQ(stats.meshes, 0u);
  EXPECT_EQ(stats.triangles, 0u);
  const tinygltf::Model m = load_glb(out);
  ASSERT_EQ(m.nodes.size(), 3u);
  EXPECT_EQ(m.nodes[2].name, "w7");
  EXPECT_EQ(m.nodes[2].mesh, -1);
}

fs::path validator_dir() { return ave::test::source_dir() / "tools/gltf-validator"; }

// Why the Khronos glTF-Validator (tools/gltf-validator) cannot run here, or "" when it can.
std::string validator_missing() {
  if (!ave::test::program_available("node")) return "node is not installed (tools/setup.sh)";
  if (!fs::exists(validator_dir() / "node_modules/gltf-validator"))
    return (validator_dir() / "node_modules").string() + " is absent: run npm ci --prefix tools/gltf-validator";
  return "";
}

ave::test::ProcessResult run_validator(const fs::path& file) {
  return ave::test::run_process({"node", (validator_dir() / "validate.mjs").string(), file.string()});
}

void expect_valid(const fs::path& file) {
  const auto r = run_validator(file);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"numErrors\": 0")) << r.out;
  // Warnings too (infos remain: TEXCOORD_0 is written for viewers that tile their own textures).
  EXPECT_THAT(r.out, HasSubstr("\"numWarnings\": 0")) << r.out;
}

TEST(GltfExport, KhronosValidatorFindsNoErrors) {
  if (const std::string why = validator_missing(); !why.empty()) GTEST_SKIP() << why;
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  files::write_glb(test::synthetic_world(), out);
  expect_valid(out);
}

TEST(GltfExport, KhronosValidatorFindsNoErrorsWithoutTerrainOrGeometry) {
  if (const std::string why = validator_missing(); !why.empty()) GTEST_SKIP() << why;
  ave::test::ScratchDir dir;
  model::WorldModel world;
  model::BuiltBuilding b;
  b.id = {model::OsmType::way, 1};
  world.buildings.push_back(b);
  files::write_glb(world, dir / "empty.glb");
  expect_valid(dir / "empty.glb");
}

TEST(GltfExport, ValidatorRejectsACorruptFile) {
  // The validator check above is only worth something if it can fail.
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  files::write_glb(test::synthetic_world(), out);
  std::string bytes = slurp(out);
  bytes.resize(bytes.size() - 100);  // cut into the binary chunk
  const fs::path bad = dir / "bad.glb";
  std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (const std::string why = validator_missing(); !why.empty()) GTEST_SKIP() << why;
  const auto r = run_validator(bad);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, Not(HasSubstr("\"numErrors\": 0"))) << r.out;
}

TEST(GltfExport, MissingDirectoryThrowsOutputErrorAndWritesNothing) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "no/such/dir/world.glb";
  try {
    files::write_glb(test::synthetic_world(), out);
    FAIL() << "expected OutputError";
  } catch (const base::core::OutputError& e) {
    EXPECT_EQ(e.output(), out.string());
    EXPECT_THAT(e.what(), HasSubstr(out.string()));
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST(GltfExport, RefusesToReplaceADevice) {
  // Renaming a temporary file over /dev/full (we run as root) would destroy the device node.
  EXPECT_THROW(files::write_glb(test::synthetic_world(), "/dev/full"), base::core::OutputError);
  struct stat st {};
  ASSERT_EQ(::stat("/dev/full", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

// Limits the size of files this process may write, as a full disk would; restores on exit.
class FileSizeLimit {
public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &saved_);
    // Past the limit write() fails with EFBIG, but only once SIGXFSZ no longer kills us.
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = saved_;
    limit.rlim_cur = bytes;
    ok_ = ::setrlimit(RLIMIT_FSIZE, &limit) == 0;
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, old_handler_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  bool ok() const { return ok_; }

private:
  rlimit saved_{};
  void (*old_handler_)(int) = nullptr;
  bool ok_ = false;
};

TEST(GltfExport, WriteFailureLeavesTheOldFileAndNoTemporary) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  std::ofstream(out) << "previous world";
  {
    FileSizeLimit limit(4096);  // the world is ~13 kB
    ASSERT_TRUE(limit.ok());
    try {
      files::write_glb(test::synthetic_world(), out);
      FAIL() << "expected OutputError";
    } catch (const base::core::OutputError& e) {
      EXPECT_EQ(e.output(), out.string());
      EXPECT_THAT(e.what(), HasSubstr("write failed"));
    }
  }
  EXPECT_EQ(slurp(out), "previous world");
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1u) << "the temporary file must be removed";

  // Without the limit the same call replaces the old file.
  files::write_glb(test::synthetic_world(), out);
  EXPECT_GT(fs::file_size(out), 4096u);
}

TEST(GltfExport, MalformedMeshIsRejectedBeforeWriting) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "world.glb";
  model::WorldModel world = test::synthetic_world();
  world.buildings[1].volumes[1].mesh.indices.back() = 100000;
  try {
    files::write_glb(world, out);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("building r200 volume w202"));
  }
  EXPECT_FALSE(fs::exists(out));

  world = test::synthetic_world();
  world.terrain->normals.pop_back();
  EXPECT_THROW(files::write_glb(world, out), std::invalid_argument);
  world.terrain->normals.clear();  // no normals at all is fine: viewers compute flat ones
  EXPECT_NO_THROW(files::write_glb(world, out));
}

TEST(GltfExport, LargeMeshesUse32BitIndices) {
  ave::test::ScratchDir dir;
  const fs::path out = dir / "big.glb";
  model::WorldModel world;
  world.terrain = test::terrain_grid(300, 1.0);  // 90000 vertices
  const files::GlbWriteStats stats = files::write_glb(world, out);
  EXPECT_EQ(stats.triangles, 2u * 299 * 299);
  const tinygltf::Model m = load_glb(out);
  ASSERT_EQ(m.meshes.size(), 1u);
  const auto& p = m.meshes[0].primitives.at(0);
  EXPECT_EQ(m.accessors.at(static_cast<std::size_t>(p.indices)).componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  const auto indices = read_indices(m, p.indices);
  EXPECT_EQ(*std::max_element(indices.begin(), indices.end()), 89999u);
  if (validator_missing().empty()) expect_valid(out);
}

} // namespace
} // namespace ave::world
