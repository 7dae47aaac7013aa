#include "ave/world/files/gltf_export.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "json_writer.hpp"
#include "ave/base/core/error.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>


#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <string_view>
#include <stdexcept>
#include <string>
#include <vector>

namespace ave::world::files {
namespace {

using detail::JsonWriter;

// sRGB colours for what OSM leaves untagged: light walls, darker roofs, a neutral ground.
constexpr model::Rgb8 kDefaultWallColour{200, 200, 200};
constexpr model::Rgb8 kDefaultRoofColour{140, 140, 140};
constexpr model::Rgb8 kTerrainColour{160, 160, 150};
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

std::string hex(model::Rgb8 c) { return fmt::format("#{:02x}{:02x}{:02x}", c.r, c.g, c.b); }

bool finite(const Eigen::Vector3d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

// Rejects what would make an invalid glTF rather than writing it; `what` names the mesh.
void check_mesh(const model::Mesh& mesh, const std::string& what) {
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

constexpr int kFloat = 5126;          // GL_FLOAT
constexpr int kUnsignedShort = 5123;  // GL_UNSIGNED_SHORT
constexpr int kUnsignedInt = 5125;    // GL_UNSIGNED_INT
constexpr int kTriangles = 4;         // GL_TRIANGLES

// The accessors of one mesh's vertices, shared by all primitives drawn from that mesh (a
// volume's walls and roof use the same vertices with different index lists).
struct VertexSet {
  int position = -1;
  int normal = -1;
  int uv = -1;
  std::size_t count = 0;
};

std::size_t vertex_stride(const model::Mesh& mesh) {
  return sizeof(float) * (3 + (mesh.normals.empty() ? 0 : 3) + (mesh.uvs_m.empty() ? 0 : 2));
}

// uint16 halves the index data of the many small buildings; 65535 itself is excluded because
// it is the primitive-restart value, which glTF forbids as an index.
bool small_indices(std::size_t vertex_count) { return vertex_count < 0xFFFF; }

// Collects geometry into a few pools, one per vertex layout and one per index type, each of
// which becomes a single bufferView of the single buffer. One view per accessor would be simpler
// but costs ~100 bytes of JSON per accessor, which for a city is tens of megabytes.
//
// The JSON is written as text while the geometry is collected (no document tree: a city has
// hundreds of thousands of accessors, and a tree costs allocations per value and most of the
// export time). For that every accessor must know its bufferView when it is written, so the
// pools are planned first: plan() every mesh that will be written, then start(), then add.
// Planning also sizes the pools, so that none grows by reallocation.
class GlbBuilder {
public:
  GlbBuilder() {
    accessors_.begin_array();
    materials_.begin_array();
  }

  std::size_t triangles() const { return triangles_; }
  std::size_t accessor_count() const { return accessor_count_; }
  std::size_t material_count() const { return material_count_; }

  // Announces a mesh that add_vertices() and add_primitive() will be called for (at most two
  // primitives); meshes without triangles are not written and need no plan.
  void plan(const model::Mesh& mesh) {
    const std::size_t tris = mesh.triangle_count();
    if (tris == 0) return;
    const std::size_t stride = vertex_stride(mesh);
    planned_vertex_bytes_[stride] += mesh.positions_m.size() * stride;
    // Two primitives at most, each padded by at most 2 bytes.
    if (small_indices(mesh.positions_m.size())) planned_index16_bytes_ += tris * 3 * sizeof(std::uint16_t) + 4;
    else planned_index32_bytes_ += tris * 3 * sizeof(std::uint32_t);
  }

  // Creates the pools in bufferView order (vertex pools by stride, then uint16, then uint32
  // indices) and reserves their planned size.
  void start() {
    for (const auto& [stride, bytes] : planned_vertex_bytes_) {
      vertex_pool_of_stride_[stride] = pools_.size();
      pools_.push_back(Pool{{}, stride, kArrayBuffer});
      pools_.back().bytes.reserve(bytes);
    }
    if (planned_index16_bytes_ > 0) {
      index16_pool_ = pools_.size();
      pools_.push_back(Pool{{}, 0, kElementArrayBuffer});
      pools_.back().bytes.reserve(planned_index16_bytes_);
    }
    if (planned_index32_bytes_ > 0) {
      index32_pool_ = pools_.size();
      pools_.push_back(Pool{{}, 0, kElementArrayBuffer});
      pools_.back().bytes.reserve(planned_index32_bytes_);
    }
  }

  // An upper bound of the geometry bytes, known after planning.
  std::size_t planned_geometry_bytes() const {
    std::size_t n = planned_index16_bytes_ + planned_index32_bytes_;
    for (const auto& [stride, bytes] : planned_vertex_bytes_) n += bytes;
    return n;
  }

  int colour_material(model::Rgb8 colour) {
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

  // Writes all vertices of a checked, planned mesh, relative to `origin_W`, interleaved as
  // POSITION [NORMAL] [TEXCOORD_0].
  VertexSet add_vertices(const model::Mesh& mesh, const Eigen::Vector3d& origin_W) {
    const bool has_normals = !mesh.normals.empty();
    const bool has_uvs = !mesh.uvs_m.empty();
    const std::size_t stride = vertex_stride(mesh);
    const std::size_t n = mesh.positions_m.size();
    std::vector<float>& interleaved = float_scratch_;
    interleaved.clear();
    interleaved.reserve(n * stride / sizeof(float));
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

    const std::size_t pool = vertex_pool_of_stride_.at(stride);
    std::size_t offset = append(pool, interleaved.data(), interleaved.size() * sizeof(float));
    VertexSet set;
    set.count = n;
    auto attribute = [&](const char* type, std::size_t floats, const std::array<double, 3>* lo,
                         const std::array<double, 3>* hi) {
      const int index = add_accessor(pool, offset, kFloat, n, type, lo, hi);
      offset += floats * sizeof(float);
      return index;
    };
    set.position = attribute("VEC3", 3, &min_pos, &max_pos);
    if (has_normals) set.normal = attribute("VEC3", 3, nullptr, nullptr);
    if (has_uvs) set.uv = attribute("VEC2", 2, nullptr, nullptr);
    return set;
  }

  // Appends to `out` (an array of primitives) a primitive drawing the triangles `triangles`
  // (indices into mesh.indices / 3) of `mesh`, whose vertices `vertices` holds; with extras
  // {osm_id, surface} unless `surface` is null.
  void add_primitive(JsonWriter& out, const model::Mesh& mesh, const VertexSet& vertices,
                     const std::vector<std::uint32_t>& triangles, int material, const std::string& osm_id,
                     const char* surface) {
    const std::size_t count = triangles.size() * 3;
    int indices = -1;
    if (small_indices(vertices.count)) {
      std::vector<std::uint16_t>& idx = index16_scratch_;
      idx.clear();
      idx.reserve(count);
      for (std::uint32_t t : triangles)
        for (std::size_t k = 0; k < 3; ++k) idx.push_back(static_cast<std::uint16_t>(mesh.indices[std::size_t{t} * 3 + k]));
      const std::size_t offset = append(index16_pool_, idx.data(), idx.size() * sizeof(std::uint16_t));
      indices = add_accessor(index16_pool_, offset, kUnsignedShort, count, "SCALAR", nullptr, nullptr);
    } else {
      std::vector<std::uint32_t>& idx = index32_scratch_;
      idx.clear();
      idx.reserve(count);
      for (std::uint32_t t : triangles)
        for (std::size_t k = 0; k < 3; ++k) idx.push_back(mesh.indices[std::size_t{t} * 3 + k]);
      const std::size_t offset = append(index32_pool_, idx.data(), idx.size() * sizeof(std::uint32_t));
      indices = add_accessor(index32_pool_, offset, kUnsignedInt, count, "SCALAR", nullptr, nullptr);
    }
    triangles_ += triangles.size();

    out.begin_object().key("attributes").begin_object();
    if (vertices.normal >= 0) out.member("NORMAL", vertices.normal);
    out.member("POSITION", vertices.position);
    if (vertices.uv >= 0) out.member("TEXCOORD_0", vertices.uv);
    out.end_object();
    if (surface != nullptr)
      out.key("extras").begin_object().member("osm_id", osm_id).member("surface", surface).end_object();
    out.member("indices", indices).member("material", material).member("mode", kTriangles).end_object();
  }

  // The bytes of the pools, laid out in order in the one buffer (each is a multiple of 4 long).
  std::size_t geometry_bytes() const {
    std::size_t n = 0;
    for (const Pool& p : pools_) n += p.bytes.size();
    return n;
  }

  // The "accessors" and "materials" arrays (closed by the first call; call once).
  const std::string& accessors_json() {
    accessors_.end_array();
    return accessors_text_;
  }
  const std::string& materials_json() {
    materials_.end_array();
    return materials_text_;
  }

  // The "bufferViews" array, one view per non-empty pool, in pool order.
  std::string buffer_views_json() const {
    std::string text;
    JsonWriter j(text);
    j.begin_array();
    std::size_t offset = 0;
    for (const Pool& p : pools_) {
      j.begin_object().member("buffer", 0).member("byteLength", p.bytes.size()).member("byteOffset", offset);
      if (p.stride > 0) j.member("byteStride", p.stride);
      j.member("target", p.target).end_object();
      offset += p.bytes.size();
    }
    j.end_array();
    return text;
  }

  // Writes the pools, which make up the BIN chunk's data, to `file`.
  void write_geometry(base::core::AtomicFile& file) const {
    for (const Pool& p : pools_)
      if (!p.bytes.empty()) file.write(p.bytes.data(), p.bytes.size());
  }

private:
  struct Pool {
    std::vector<unsigned char> bytes;
    std::size_t stride = 0;  // bytes, 0 for index data
    int target = 0;
  };

  int add_material(const std::string& name, model::Rgb8 colour) {
    JsonWriter& j = materials_;
    j.begin_object();
    j.key("extras").begin_object().member("srgb", hex(colour)).end_object();
    j.member("name", name);
    j.key("pbrMetallicRoughness").begin_object();
    j.key("baseColorFactor")
        .begin_array()
        .value(srgb_to_linear(colour.r))
        .value(srgb_to_linear(colour.g))
        .value(srgb_to_linear(colour.b))
        .value(1.0)
        .end_array();
    j.member("metallicFactor", 0.0).member("roughnessFactor", kRoughness).end_object();
    j.end_object();
    return static_cast<int>(material_count_++);
  }

  // Appends at a 4-byte boundary, which every component type needs (float32, uint32) and glTF
  // requires of vertex attributes; uint16 index runs are padded up to it. The pools were
  // reserved by start(), so this never reallocates.
  std::size_t append(std::size_t pool_index, const void* data, std::size_t size) {
    std::vector<unsigned char>& bytes = pools_[pool_index].bytes;
    const std::size_t offset = bytes.size();
    const auto* p = static_cast<const unsigned char*>(data);
    bytes.insert(bytes.end(), p, p + size);
    bytes.resize((bytes.size() + 3) & ~std::size_t{3}, 0);
    return offset;
  }

  int add_accessor(std::size_t pool, std::size_t byte_offset, int component_type, std::size_t count, const char* type,
                   const std::array<double, 3>* lo, const std::array<double, 3>* hi) {
    JsonWriter& j = accessors_;
    j.begin_object()
        .member("bufferView", static_cast<int>(pool))
        .member("byteOffset", byte_offset)
        .member("componentType", component_type)
        .member("count", count);
    if (hi != nullptr) j.key("max").begin_array().value((*hi)[0]).value((*hi)[1]).value((*hi)[2]).end_array();
    if (lo != nullptr) j.key("min").begin_array().value((*lo)[0]).value((*lo)[1]).value((*lo)[2]).end_array();
    j.member("type", type).end_object();
    return static_cast<int>(accessor_count_++);
  }

  std::size_t triangles_ = 0;
  std::map<model::Rgb8, int> colour_materials_;
  int terrain_material_ = -1;

  std::map<std::size_t, std::size_t> planned_vertex_bytes_;  // by byte stride
  std::size_t planned_index16_bytes_ = 0;
  std::size_t planned_index32_bytes_ = 0;
  std::vector<Pool> pools_;  // in bufferView order: a pool's index is its view's
  std::map<std::size_t, std::size_t> vertex_pool_of_stride_;
  std::size_t index16_pool_ = 0;
  std::size_t index32_pool_ = 0;

  std::string accessors_text_;
  JsonWriter accessors_{accessors_text_};
  std::size_t accessor_count_ = 0;
  std::string materials_text_;
  JsonWriter materials_{materials_text_};
  std::size_t material_count_ = 0;

  std::vector<float> float_scratch_;
  std::vector<std::uint16_t> index16_scratch_;
  std::vector<std::uint32_t> index32_scratch_;
};

// The centre of the bounding box of the given meshes, rounded to whole metres (exact in JSON and
// easy to read); nullopt when they hold no vertices.
template <typename Meshes>
std::optional<Eigen::Vector3d> rounded_centre(const Meshes& meshes) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  bool any = false;
  for (const model::Mesh* m : meshes)
    for (const Eigen::Vector3d& p : m->positions_m) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      any = true;
    }
  if (!any) return std::nullopt;
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  return Eigen::Vector3d(std::round(c.x()), std::round(c.y()), std::round(c.z()));
}

void write_translation(JsonWriter& node, const Eigen::Vector3d& origin_W) {
  const std::array<double, 3> t = to_gltf(origin_W);
  if (t[0] != 0.0 || t[1] != 0.0 || t[2] != 0.0)
    node.key("translation").begin_array().value(t[0]).value(t[1]).value(t[2]).end_array();
}

void add_volume_primitives(GlbBuilder& builder, const model::BuiltVolume& volume, const Eigen::Vector3d& origin_W,
                           JsonWriter& out, std::size_t& primitives) {
  const model::Mesh& mesh = volume.mesh;
  const std::size_t triangle_count = mesh.triangle_count();
  if (triangle_count == 0) return;
  const int wall_material = builder.colour_material(volume.shape.building_colour.value_or(kDefaultWallColour));
  const int roof_material = builder.colour_material(volume.shape.roof_colour.value_or(kDefaultRoofColour));
  const std::string osm_id = volume.id.to_string();

  const VertexSet vertices = builder.add_vertices(mesh, origin_W);
  std::vector<std::uint32_t> all(triangle_count);
  for (std::size_t t = 0; t < triangle_count; ++t) all[t] = static_cast<std::uint32_t>(t);
  if (wall_material == roof_material) {
    builder.add_primitive(out, mesh, vertices, all, wall_material, osm_id, "all");
    ++primitives;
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
    builder.add_primitive(out, mesh, vertices, walls, wall_material, osm_id, "walls");
    ++primitives;
  }
  if (!roof.empty()) {
    builder.add_primitive(out, mesh, vertices, roof, roof_material, osm_id, "roof");
    ++primitives;
  }
}

// Keys in sorted order, as a JSON library over std::map would write them.
void write_building_extras(JsonWriter& j, const model::BuiltBuilding& b, const std::string& osm_id) {
  j.begin_object();
  j.member("base_z_m", b.base_z_m);
  j.member("osm_id", osm_id);
  j.key("parts").begin_array();
  for (const model::BuiltVolume& v : b.volumes)
    j.begin_object()
        .member("height_m", v.shape.height_m)
        .member("min_height_m", v.shape.min_height_m)
        .member("osm_id", v.id.to_string())
        .member("roof_height_m", v.shape.roof_height_m)
        .member("roof_shape", to_string(v.shape.roof_shape))
        .end_object();
  j.end_array();
  j.key("tags").begin_object();
  for (const auto& [k, v] : b.tags) j.member(k, v);  // a std::map: sorted and unique
  j.end_object();
  j.end_object();
}

void write_world_extras(JsonWriter& j, const model::WorldModel& world) {
  const model::WorldAnchor& a = world.anchor;
  j.begin_object();
  j.key("anchor")
      .begin_object()
      .member("easting_m", a.easting_m)
      .member("lat_deg", a.lat_deg)
      .member("lon_deg", a.lon_deg)
      .member("northern", a.northern_hemisphere)
      .member("northing_m", a.northing_m)
      .member("utm_zone", a.utm_zone)
      .end_object();
  j.member("attribution", world.attribution);
  j.member("frame", "ENU on UTM grid, metres, z = orthometric height");
  j.member("gltf_axes", "x = east, y = up, z = south: glTF (x, y, z) = W (x, z, -y)");
  j.end_object();
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFFu);
}

} // namespace

GlbWriteStats write_glb(const model::WorldModel& world, const std::filesystem::path& out, const GlbWriteOptions& options) {
  // Check everything before touching the filesystem: a malformed model leaves no file behind.
  for (const model::BuiltBuilding& b : world.buildings)
    for (const model::BuiltVolume& v : b.volumes)
      check_mesh(v.mesh, fmt::format("building {} volume {}", b.id.to_string(), v.id.to_string()));
  const bool with_terrain = options.include_terrain && world.terrain.has_value();
  if (with_terrain) check_mesh(*world.terrain, "terrain");
  const bool terrain_node = with_terrain && world.terrain->triangle_count() > 0;

  GlbBuilder builder;
  for (const model::BuiltBuilding& b : world.buildings)
    for (const model::BuiltVolume& v : b.volumes) builder.plan(v.mesh);
  if (terrain_node) builder.plan(*world.terrain);
  // GLB stores its total length as uint32; refuse before spending time on a file that cannot be.
  constexpr std::uint64_t kGlbMaxBytes = std::numeric_limits<std::uint32_t>::max();
  if (builder.planned_geometry_bytes() > kGlbMaxBytes)
    throw base::core::OutputError(out.string(), fmt::format("{} bytes of geometry exceed the GLB limit of 4 GiB",
                                                builder.planned_geometry_bytes()));
  builder.start();

  // Node indices are known up front: 0 "world", 1 "buildings", then one per building, then
  // "terrain"; so the nodes are written in order as they are made.
  const std::size_t first_building_node = 2;
  const std::size_t terrain_node_index = first_building_node + world.buildings.size();
  std::string nodes_text;
  std::string meshes_text;
  JsonWriter nodes(nodes_text);
  JsonWriter meshes(meshes_text);
  nodes.begin_array();
  meshes.begin_array();
  std::size_t mesh_count = 0;

  nodes.begin_object().key("children").begin_array().value(std::size_t{1});
  if (terrain_node) nodes.value(terrain_node_index);
  nodes.end_array();
  nodes.key("extras");
  write_world_extras(nodes, world);
  nodes.member("name", "world").end_object();

  nodes.begin_object();
  if (!world.buildings.empty()) {
    nodes.key("children").begin_array();
    for (std::size_t i = 0; i < world.buildings.size(); ++i) nodes.value(first_building_node + i);
    nodes.end_array();
  }
  nodes.member("name", "buildings").end_object();

  std::vector<const model::Mesh*> volume_meshes;
  std::string primitives_text;
  for (const model::BuiltBuilding& b : world.buildings) {
    const std::string name = b.id.to_string();
    volume_meshes.clear();
    for (const model::BuiltVolume& v : b.volumes) volume_meshes.push_back(&v.mesh);
    const Eigen::Vector3d origin_W = rounded_centre(volume_meshes).value_or(Eigen::Vector3d::Zero());
    primitives_text.clear();
    std::size_t primitives = 0;
    {
      JsonWriter prims(primitives_text);
      prims.begin_array();
      for (const model::BuiltVolume& v : b.volumes) add_volume_primitives(builder, v, origin_W, prims, primitives);
      prims.end_array();
    }
    nodes.begin_object();
    nodes.key("extras");
    write_building_extras(nodes, b, name);
    // glTF requires at least one primitive per mesh; a building without triangles keeps its node
    // (and its tags) but has no mesh.
    if (primitives > 0) {
      meshes.begin_object().member("name", name).key("primitives").raw_value(primitives_text).end_object();
      nodes.member("mesh", mesh_count++);
    }
    nodes.member("name", name);
    write_translation(nodes, origin_W);
    nodes.end_object();
  }

  if (terrain_node) {
    const model::Mesh& terrain = *world.terrain;
    const Eigen::Vector3d origin_W =
        rounded_centre(std::array<const model::Mesh*, 1>{&terrain}).value_or(Eigen::Vector3d::Zero());
    std::vector<std::uint32_t> all(terrain.triangle_count());
    for (std::size_t t = 0; t < all.size(); ++t) all[t] = static_cast<std::uint32_t>(t);
    const int material = builder.terrain_material();
    const VertexSet vertices = builder.add_vertices(terrain, origin_W);
    primitives_text.clear();
    {
      JsonWriter prims(primitives_text);
      prims.begin_array();
      builder.add_primitive(prims, terrain, vertices, all, material, std::string(), nullptr);
      prims.end_array();
    }
    meshes.begin_object().member("name", "terrain").key("primitives").raw_value(primitives_text).end_object();
    nodes.begin_object().member("mesh", mesh_count++).member("name", "terrain");
    write_translation(nodes, origin_W);
    nodes.end_object();
  }
  nodes.end_array();
  meshes.end_array();

  // --- the JSON chunk, in pieces (the big arrays are not copied again) ----------------------
  const std::size_t bin_bytes = builder.geometry_bytes();
  std::string head;
  {
    JsonWriter j(head);
    j.begin_object().key("asset").begin_object();
    if (!world.attribution.empty()) j.member("copyright", world.attribution);
    j.member("generator", "AVE world export").member("version", "2.0").end_object();
    j.member("scene", 0);
    j.key("scenes").begin_array().begin_object().member("name", "world");
    j.key("nodes").begin_array().value(0).end_array().end_object().end_array();
    head += ",\"nodes\":";
  }
  std::string tail;
  if (builder.accessor_count() > 0) {
    tail += ",\"bufferViews\":";
    tail += builder.buffer_views_json();
    // An empty buffer is invalid glTF (byteLength >= 1); a world of empty meshes has no buffer.
    tail += fmt::format(",\"buffers\":[{{\"byteLength\":{}}}]", bin_bytes);
  }
  tail += '}';
  const std::string meshes_key = ",\"meshes\":";
  const std::string materials_key = ",\"materials\":";
  const std::string accessors_key = ",\"accessors\":";
  std::vector<std::string_view> json{head, nodes_text};
  if (mesh_count > 0) json.insert(json.end(), {meshes_key, meshes_text});
  const std::string& materials_text = builder.materials_json();
  if (builder.material_count() > 0) json.insert(json.end(), {materials_key, materials_text});
  const std::string& accessors_text = builder.accessors_json();
  if (builder.accessor_count() > 0) json.insert(json.end(), {accessors_key, accessors_text});
  json.push_back(tail);
  std::size_t json_bytes = 0;
  for (std::string_view piece : json) json_bytes += piece.size();
  const std::size_t json_padding = (4 - json_bytes % 4) % 4;  // spaces, as GLB requires
  const std::size_t json_chunk = json_bytes + json_padding;

  // --- the GLB container: header, JSON chunk, BIN chunk (the pools, written as they are) -----
  const bool with_bin = bin_bytes > 0;
  const std::uint64_t total = 12 + 8 + std::uint64_t{json_chunk} + (with_bin ? 8 + std::uint64_t{bin_bytes} : 0);
  if (total > kGlbMaxBytes)
    throw base::core::OutputError(out.string(), fmt::format("{} bytes exceed the GLB limit of 4 GiB", total));
  std::string header;
  header += "glTF";
  put_u32(header, 2);
  put_u32(header, static_cast<std::uint32_t>(total));
  put_u32(header, static_cast<std::uint32_t>(json_chunk));
  header += "JSON";

  base::core::AtomicFile file(out);
  file.write(header.data(), header.size());
  for (std::string_view piece : json) file.write(piece.data(), piece.size());
  file.write("   ", json_padding);
  if (with_bin) {
    std::string bin_header;
    put_u32(bin_header, static_cast<std::uint32_t>(bin_bytes));  // a multiple of 4: no padding
    bin_header.append("BIN\0", 4);
    file.write(bin_header.data(), bin_header.size());
    builder.write_geometry(file);
  }
  if (file.bytes_written() != total)
    throw base::core::OutputError(out.string(), fmt::format("wrote {} bytes, expected {}", file.bytes_written(), total));
  file.commit();

  GlbWriteStats stats;
  stats.nodes = terrain_node_index + (terrain_node ? 1 : 0);
  stats.meshes = mesh_count;
  stats.triangles = builder.triangles();
  stats.bytes = static_cast<std::size_t>(file.bytes_written());
  return stats;
}

} // namespace ave::world::files
