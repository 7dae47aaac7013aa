#include "ave/world/gltf_export.hpp"

#include "atomic_file.hpp"
#include "ave/core/error.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>

// tinygltf's header is not clean under our warning flags; its implementation lives in Debian's
// libtinygltf.so, so only the declarations are compiled here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#pragma GCC diagnostic ignored "-Wpedantic"
#include <tiny_gltf.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace ave::world {
namespace {

namespace tg = tinygltf;

// sRGB colours for what OSM leaves untagged: light walls, darker roofs, a neutral ground.
constexpr Rgb8 kDefaultWallColour{200, 200, 200};
constexpr Rgb8 kDefaultRoofColour{140, 140, 140};
constexpr Rgb8 kTerrainColour{160, 160, 150};
constexpr double kRoughness = 0.9;  // matte: plaster, brick and tiles have no sharp highlights

// A triangle belongs to the roof when it faces up (slopes below 60 degrees) and lies at or above
// the eaves; walls are vertical and the floor faces down, so this separates the two surfaces
// that building:colour and roof:colour describe. Steeper roof parts (mansard, onion) stay
// with the walls, which is what a renderer of an untextured model can afford to get wrong.
constexpr double kRoofMinNormalUp = 0.5;
constexpr double kEavesToleranceM = 0.05;

constexpr int kArrayBuffer = 34962;         // GL_ARRAY_BUFFER
constexpr int kElementArrayBuffer = 34963;  // GL_ELEMENT_ARRAY_BUFFER

// W (x east, y north, z up) -> glTF (x east, y up, z south). `0.0 - y` rather than `-y` keeps
// a zero from becoming -0 in the JSON.
std::array<double, 3> to_gltf(const Eigen::Vector3d& w) { return {w.x(), w.z(), 0.0 - w.y()}; }

double srgb_to_linear(std::uint8_t c) {
  // glTF's baseColorFactor is linear; OSM colours (CSS names, #rrggbb) are sRGB.
  const double v = c / 255.0;
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

std::string hex(Rgb8 c) { return fmt::format("#{:02x}{:02x}{:02x}", c.r, c.g, c.b); }

bool finite(const Eigen::Vector3d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

// Rejects what would make an invalid glTF rather than writing it; `what` names the mesh.
void check_mesh(const Mesh& mesh, const std::string& what) {
  const std::size_t n = mesh.positions_m.size();
  if (!mesh.normals.empty() && mesh.normals.size() != n)
    throw std::invalid_argument(fmt::format("{}: {} normals for {} positions", what, mesh.normals.size(), n));
  if (!mesh.uvs_m.empty() && mesh.uvs_m.size() != n)
    throw std::invalid_argument(fmt::format("{}: {} texture coordinates for {} positions", what, mesh.uvs_m.size(), n));
  if (mesh.indices.size() % 3 != 0)
    throw std::invalid_argument(fmt::format("{}: {} indices is not a whole number of triangles", what, mesh.indices.size()));
  for (std::uint32_t i : mesh.indices)
    if (i >= n) throw std::invalid_argument(fmt::format("{}: index {} out of range ({} vertices)", what, i, n));
  for (std::size_t i = 0; i < n; ++i)
    if (!finite(mesh.positions_m[i]))
      throw std::invalid_argument(fmt::format("{}: position {} is not finite", what, i));
  for (std::size_t i = 0; i < mesh.normals.size(); ++i) {
    const Eigen::Vector3f& v = mesh.normals[i];
    const float len = v.norm();
    if (!std::isfinite(len) || len < 1e-6f)
      throw std::invalid_argument(fmt::format("{}: normal {} is zero or not finite", what, i));
  }
  for (std::size_t i = 0; i < mesh.uvs_m.size(); ++i)
    if (!std::isfinite(mesh.uvs_m[i].x()) || !std::isfinite(mesh.uvs_m[i].y()))
      throw std::invalid_argument(fmt::format("{}: texture coordinate {} is not finite", what, i));
}

tg::Value string_value(const std::string& s) { return tg::Value(s); }

// The accessors of one mesh's vertices, shared by all primitives drawn from that mesh (a
// volume's walls and roof use the same vertices with different index lists).
struct VertexSet {
  int position = -1;
  int normal = -1;
  int uv = -1;
  std::size_t count = 0;
};

// Collects geometry into a few pools, one per vertex layout and one per index type, each of
// which becomes a single bufferView of the single buffer. One view per accessor would be simpler
// but costs ~100 bytes of JSON per accessor, which for a city is tens of megabytes.
class GlbBuilder {
public:
  GlbBuilder() {
    model_.asset.version = "2.0";
    model_.asset.generator = "AVE world export";
  }

  tg::Model& model() { return model_; }
  std::size_t triangles() const { return triangles_; }

  int colour_material(Rgb8 colour) {
    const auto it = colour_materials_.find(colour);
    if (it != colour_materials_.end()) return it->second;
    const int index = add_material(hex(colour), colour);
    colour_materials_.emplace(colour, index);
    return index;
  }

  int terrain_material() {
    if (terrain_material_ < 0) terrain_material_ = add_material("terrain", kTerrainColour);
    return terrain_material_;
  }

  // Writes all vertices of a checked mesh, relative to `origin_W`, interleaved as
  // POSITION [NORMAL] [TEXCOORD_0].
  VertexSet add_vertices(const Mesh& mesh, const Eigen::Vector3d& origin_W) {
    const bool has_normals = !mesh.normals.empty();
    const bool has_uvs = !mesh.uvs_m.empty();
    const std::size_t floats_per_vertex = 3 + (has_normals ? 3 : 0) + (has_uvs ? 2 : 0);
    const std::size_t n = mesh.positions_m.size();
    std::vector<float> interleaved;
    interleaved.reserve(n * floats_per_vertex);
    std::array<double, 3> min_pos{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                                  std::numeric_limits<double>::infinity()};
    std::array<double, 3> max_pos{-min_pos[0], -min_pos[1], -min_pos[2]};
    for (std::size_t v = 0; v < n; ++v) {
      const std::array<double, 3> p = to_gltf(mesh.positions_m[v] - origin_W);
      for (std::size_t i = 0; i < 3; ++i) {
        const auto f = static_cast<float>(p[i]);
        interleaved.push_back(f);
        // min/max of the float32 values actually stored: the validator compares exactly.
        min_pos[i] = std::min(min_pos[i], static_cast<double>(f));
        max_pos[i] = std::max(max_pos[i], static_cast<double>(f));
      }
      if (has_normals) {
        const Eigen::Vector3f& nv = mesh.normals[v];
        const std::array<double, 3> g{nv.x(), nv.z(), 0.0 - static_cast<double>(nv.y())};
        // Renormalised in double so the float32 result is unit length to within rounding.
        const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        for (double c : g) interleaved.push_back(static_cast<float>(c / len));
      }
      if (has_uvs) {
        interleaved.push_back(mesh.uvs_m[v].x());
        interleaved.push_back(mesh.uvs_m[v].y());
      }
    }

    const std::size_t stride = floats_per_vertex * sizeof(float);
    Pool& pool = vertex_pools_[stride];
    const std::size_t base = append(pool, interleaved.data(), interleaved.size() * sizeof(float));
    VertexSet set;
    set.count = n;
    std::size_t offset = base;
    auto attribute = [&](int type, std::size_t floats) {
      tg::Accessor acc;
      acc.byteOffset = offset;
      acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      acc.type = type;
      acc.count = n;
      offset += floats * sizeof(float);
      return add_accessor(std::move(acc), pool);
    };
    set.position = attribute(TINYGLTF_TYPE_VEC3, 3);
    tg::Accessor& position = model_.accessors[static_cast<std::size_t>(set.position)];
    position.minValues.assign(min_pos.begin(), min_pos.end());
    position.maxValues.assign(max_pos.begin(), max_pos.end());
    if (has_normals) set.normal = attribute(TINYGLTF_TYPE_VEC3, 3);
    if (has_uvs) set.uv = attribute(TINYGLTF_TYPE_VEC2, 2);
    return set;
  }

  // A primitive drawing the triangles `triangles` (indices into mesh.indices / 3) of `mesh`,
  // whose vertices `vertices` holds.
  tg::Primitive add_primitive(const Mesh& mesh, const VertexSet& vertices, const std::vector<std::uint32_t>& triangles,
                              int material) {
    tg::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = material;
    prim.attributes["POSITION"] = vertices.position;
    if (vertices.normal >= 0) prim.attributes["NORMAL"] = vertices.normal;
    if (vertices.uv >= 0) prim.attributes["TEXCOORD_0"] = vertices.uv;

    tg::Accessor idx;
    idx.type = TINYGLTF_TYPE_SCALAR;
    idx.count = triangles.size() * 3;
    // uint16 halves the index data of the many small buildings; 65535 itself is excluded because
    // it is the primitive-restart value, which glTF forbids as an index.
    const bool small = vertices.count < 0xFFFF;
    Pool& pool = small ? index16_pool_ : index32_pool_;
    if (small) {
      std::vector<std::uint16_t> out;
      out.reserve(idx.count);
      for (std::uint32_t t : triangles)
        for (std::size_t k = 0; k < 3; ++k) out.push_back(static_cast<std::uint16_t>(mesh.indices[std::size_t{t} * 3 + k]));
      idx.byteOffset = append(pool, out.data(), out.size() * sizeof(std::uint16_t));
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    } else {
      std::vector<std::uint32_t> out;
      out.reserve(idx.count);
      for (std::uint32_t t : triangles)
        for (std::size_t k = 0; k < 3; ++k) out.push_back(mesh.indices[std::size_t{t} * 3 + k]);
      idx.byteOffset = append(pool, out.data(), out.size() * sizeof(std::uint32_t));
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    }
    prim.indices = add_accessor(std::move(idx), pool);
    triangles_ += triangles.size();
    return prim;
  }

  int add_mesh(tg::Mesh mesh) {
    model_.meshes.push_back(std::move(mesh));
    return static_cast<int>(model_.meshes.size() - 1);
  }

  int add_node(tg::Node node) {
    model_.nodes.push_back(std::move(node));
    return static_cast<int>(model_.nodes.size() - 1);
  }

  tg::Node& node(int index) { return model_.nodes[static_cast<std::size_t>(index)]; }

  std::size_t geometry_bytes() const {
    std::size_t n = index16_pool_.bytes.size() + index32_pool_.bytes.size();
    for (const auto& [stride, pool] : vertex_pools_) n += pool.bytes.size();
    return n;
  }

  // Lays the pools out in the one buffer, one bufferView each, and points the accessors at them.
  void finish() {
    std::vector<unsigned char> buffer;
    buffer.reserve(geometry_bytes());
    auto place = [&](Pool& pool, std::size_t stride, int target) {
      if (pool.bytes.empty()) return;
      tg::BufferView view;
      view.buffer = 0;
      view.byteOffset = buffer.size();  // every pool is a multiple of 4 bytes long
      view.byteLength = pool.bytes.size();
      view.byteStride = stride;
      view.target = target;
      buffer.insert(buffer.end(), pool.bytes.begin(), pool.bytes.end());
      model_.bufferViews.push_back(std::move(view));
      const int index = static_cast<int>(model_.bufferViews.size() - 1);
      for (int a : pool.accessors) model_.accessors[static_cast<std::size_t>(a)].bufferView = index;
      pool = Pool{};
    };
    for (auto& [stride, pool] : vertex_pools_) place(pool, stride, kArrayBuffer);
    place(index16_pool_, 0, kElementArrayBuffer);
    place(index32_pool_, 0, kElementArrayBuffer);
    // An empty buffer is invalid glTF (byteLength >= 1); a world of empty meshes has no buffer.
    if (!buffer.empty()) {
      model_.buffers.emplace_back();
      model_.buffers.back().data = std::move(buffer);
    }
  }

private:
  struct Pool {
    std::vector<unsigned char> bytes;
    std::vector<int> accessors;
  };

  int add_material(const std::string& name, Rgb8 colour) {
    tg::Material m;
    m.name = name;
    m.pbrMetallicRoughness.baseColorFactor = {srgb_to_linear(colour.r), srgb_to_linear(colour.g),
                                              srgb_to_linear(colour.b), 1.0};
    m.pbrMetallicRoughness.metallicFactor = 0.0;
    m.pbrMetallicRoughness.roughnessFactor = kRoughness;
    m.doubleSided = false;
    m.extras = tg::Value(tg::Value::Object{{"srgb", string_value(hex(colour))}});
    model_.materials.push_back(std::move(m));
    return static_cast<int>(model_.materials.size() - 1);
  }

  // Appends at a 4-byte boundary, which every component type needs (float32, uint32) and glTF
  // requires of vertex attributes; uint16 index runs are padded up to it.
  static std::size_t append(Pool& pool, const void* data, std::size_t size) {
    const std::size_t offset = pool.bytes.size();
    pool.bytes.resize(offset + size);
    if (size > 0) std::memcpy(pool.bytes.data() + offset, data, size);
    pool.bytes.resize((pool.bytes.size() + 3) & ~std::size_t{3}, 0);
    return offset;
  }

  int add_accessor(tg::Accessor acc, Pool& pool) {
    model_.accessors.push_back(std::move(acc));
    const int index = static_cast<int>(model_.accessors.size() - 1);
    pool.accessors.push_back(index);
    return index;
  }

  tg::Model model_;
  std::size_t triangles_ = 0;
  std::map<Rgb8, int> colour_materials_;
  int terrain_material_ = -1;
  std::map<std::size_t, Pool> vertex_pools_;  // by byte stride
  Pool index16_pool_;
  Pool index32_pool_;
};

// The centre of the bounding box of the given meshes, rounded to whole metres (exact in JSON and
// easy to read); nullopt when they hold no vertices.
template <typename Meshes>
std::optional<Eigen::Vector3d> rounded_centre(const Meshes& meshes) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  bool any = false;
  for (const Mesh* m : meshes)
    for (const Eigen::Vector3d& p : m->positions_m) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      any = true;
    }
  if (!any) return std::nullopt;
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  return Eigen::Vector3d(std::round(c.x()), std::round(c.y()), std::round(c.z()));
}

void set_translation(tg::Node& node, const Eigen::Vector3d& origin_W) {
  const std::array<double, 3> t = to_gltf(origin_W);
  if (t[0] != 0.0 || t[1] != 0.0 || t[2] != 0.0) node.translation.assign(t.begin(), t.end());
}

tg::Value primitive_extras(const OsmId& id, const char* surface) {
  return tg::Value(tg::Value::Object{{"osm_id", string_value(id.to_string())}, {"surface", string_value(surface)}});
}

void add_volume_primitives(GlbBuilder& builder, const BuiltVolume& volume, const Eigen::Vector3d& origin_W,
                           tg::Mesh& out) {
  const Mesh& mesh = volume.mesh;
  const std::size_t triangle_count = mesh.triangle_count();
  if (triangle_count == 0) return;
  const int wall_material = builder.colour_material(volume.shape.building_colour.value_or(kDefaultWallColour));
  const int roof_material = builder.colour_material(volume.shape.roof_colour.value_or(kDefaultRoofColour));

  const VertexSet vertices = builder.add_vertices(mesh, origin_W);
  std::vector<std::uint32_t> all(triangle_count);
  for (std::size_t t = 0; t < triangle_count; ++t) all[t] = static_cast<std::uint32_t>(t);
  if (wall_material == roof_material) {
    out.primitives.push_back(builder.add_primitive(mesh, vertices, all, wall_material));
    out.primitives.back().extras = primitive_extras(volume.id, "all");
    return;
  }

  double top_z = -std::numeric_limits<double>::infinity();
  for (std::uint32_t i : mesh.indices) top_z = std::max(top_z, mesh.positions_m[i].z());
  const double eaves_z = top_z - std::max(0.0, volume.shape.roof_height_m) - kEavesToleranceM;
  std::vector<std::uint32_t> walls;
  std::vector<std::uint32_t> roof;
  for (std::uint32_t t : all) {
    const Eigen::Vector3d& a = mesh.positions_m[mesh.indices[std::size_t{t} * 3]];
    const Eigen::Vector3d& b = mesh.positions_m[mesh.indices[std::size_t{t} * 3 + 1]];
    const Eigen::Vector3d& c = mesh.positions_m[mesh.indices[std::size_t{t} * 3 + 2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    const bool up = len > 0.0 && n.z() / len > kRoofMinNormalUp;
    const bool high = std::min({a.z(), b.z(), c.z()}) >= eaves_z;
    (up && high ? roof : walls).push_back(t);
  }
  if (!walls.empty()) {
    out.primitives.push_back(builder.add_primitive(mesh, vertices, walls, wall_material));
    out.primitives.back().extras = primitive_extras(volume.id, "walls");
  }
  if (!roof.empty()) {
    out.primitives.push_back(builder.add_primitive(mesh, vertices, roof, roof_material));
    out.primitives.back().extras = primitive_extras(volume.id, "roof");
  }
}

tg::Value building_extras(const BuiltBuilding& b) {
  tg::Value::Object tags;
  for (const auto& [k, v] : b.tags) tags.emplace(k, string_value(v));
  tg::Value::Array parts;
  for (const BuiltVolume& v : b.volumes)
    parts.emplace_back(tg::Value::Object{{"osm_id", string_value(v.id.to_string())},
                                         {"min_height_m", tg::Value(v.shape.min_height_m)},
                                         {"height_m", tg::Value(v.shape.height_m)},
                                         {"roof_height_m", tg::Value(v.shape.roof_height_m)},
                                         {"roof_shape", string_value(std::string(to_string(v.shape.roof_shape)))}});
  return tg::Value(tg::Value::Object{{"osm_id", string_value(b.id.to_string())},
                                     {"tags", tg::Value(std::move(tags))},
                                     {"base_z_m", tg::Value(b.base_z_m)},
                                     {"parts", tg::Value(std::move(parts))}});
}

tg::Value world_extras(const WorldModel& world) {
  const WorldAnchor& a = world.anchor;
  return tg::Value(tg::Value::Object{
      {"anchor", tg::Value(tg::Value::Object{{"lat_deg", tg::Value(a.lat_deg)},
                                             {"lon_deg", tg::Value(a.lon_deg)},
                                             {"utm_zone", tg::Value(a.utm_zone)},
                                             {"northern", tg::Value(a.northern_hemisphere)},
                                             {"easting_m", tg::Value(a.easting_m)},
                                             {"northing_m", tg::Value(a.northing_m)}})},
      {"frame", string_value("ENU on UTM grid, metres, z = orthometric height")},
      {"gltf_axes", string_value("x = east, y = up, z = south: glTF (x, y, z) = W (x, z, -y)")},
      {"attribution", string_value(world.attribution)}});
}

} // namespace

GlbWriteStats write_glb(const WorldModel& world, const std::filesystem::path& out, const GlbWriteOptions& options) {
  // Check everything before touching the filesystem: a malformed model leaves no file behind.
  for (const BuiltBuilding& b : world.buildings)
    for (const BuiltVolume& v : b.volumes)
      check_mesh(v.mesh, fmt::format("building {} volume {}", b.id.to_string(), v.id.to_string()));
  const bool with_terrain = options.include_terrain && world.terrain.has_value();
  if (with_terrain) check_mesh(*world.terrain, "terrain");

  GlbBuilder builder;
  tg::Node root;
  root.name = "world";
  root.extras = world_extras(world);
  const int root_index = builder.add_node(std::move(root));

  tg::Node buildings;
  buildings.name = "buildings";
  const int buildings_index = builder.add_node(std::move(buildings));
  builder.node(root_index).children.push_back(buildings_index);

  for (const BuiltBuilding& b : world.buildings) {
    tg::Node node;
    node.name = b.id.to_string();
    node.extras = building_extras(b);
    std::vector<const Mesh*> meshes;
    for (const BuiltVolume& v : b.volumes) meshes.push_back(&v.mesh);
    const Eigen::Vector3d origin_W = rounded_centre(meshes).value_or(Eigen::Vector3d::Zero());
    set_translation(node, origin_W);
    tg::Mesh mesh;
    mesh.name = node.name;
    for (const BuiltVolume& v : b.volumes) add_volume_primitives(builder, v, origin_W, mesh);
    // glTF requires at least one primitive per mesh; a building without triangles keeps its node
    // (and its tags) but has no mesh.
    if (!mesh.primitives.empty()) node.mesh = builder.add_mesh(std::move(mesh));
    const int index = builder.add_node(std::move(node));
    builder.node(buildings_index).children.push_back(index);
  }

  if (with_terrain && world.terrain->triangle_count() > 0) {
    const Mesh& terrain = *world.terrain;
    tg::Node node;
    node.name = "terrain";
    const Eigen::Vector3d origin_W =
        rounded_centre(std::array<const Mesh*, 1>{&terrain}).value_or(Eigen::Vector3d::Zero());
    set_translation(node, origin_W);
    std::vector<std::uint32_t> all(terrain.triangle_count());
    for (std::size_t t = 0; t < all.size(); ++t) all[t] = static_cast<std::uint32_t>(t);
    tg::Mesh mesh;
    mesh.name = "terrain";
    const VertexSet vertices = builder.add_vertices(terrain, origin_W);
    mesh.primitives.push_back(builder.add_primitive(terrain, vertices, all, builder.terrain_material()));
    node.mesh = builder.add_mesh(std::move(mesh));
    const int index = builder.add_node(std::move(node));
    builder.node(root_index).children.push_back(index);
  }

  // GLB stores its total length as uint32; refuse before spending time on a file that cannot be.
  constexpr std::uint64_t kGlbMaxBytes = std::numeric_limits<std::uint32_t>::max();
  if (builder.geometry_bytes() > kGlbMaxBytes)
    throw OutputError(out.string(), fmt::format("{} bytes of geometry exceed the GLB limit of 4 GiB",
                                                builder.geometry_bytes()));
  builder.finish();
  tg::Model& model = builder.model();
  if (!world.attribution.empty()) model.asset.copyright = world.attribution;
  tg::Scene scene;
  scene.name = "world";
  scene.nodes.push_back(root_index);
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;

  detail::AtomicFile file(out);
  {
    detail::AtomicFileStreamBuf buf(file);
    std::ostream stream(&buf);
    tg::TinyGLTF writer;
    const bool ok = writer.WriteGltfSceneToStream(&model, stream, /*prettyPrint=*/false, /*writeBinary=*/true);
    buf.finish();
    if (!ok) throw OutputError(out.string(), "tinygltf could not serialise the model");
  }
  if (file.bytes_written() > kGlbMaxBytes)
    throw OutputError(out.string(), fmt::format("{} bytes exceed the GLB limit of 4 GiB", file.bytes_written()));
  file.commit();

  GlbWriteStats stats;
  stats.nodes = model.nodes.size();
  stats.meshes = model.meshes.size();
  stats.triangles = builder.triangles();
  stats.bytes = static_cast<std::size_t>(file.bytes_written());
  return stats;
}

} // namespace ave::world
