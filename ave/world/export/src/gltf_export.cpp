#include "ave/world/gltf_export.hpp"

#include "atomic_file.hpp"
#include "ave/core/error.hpp"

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

class GlbBuilder {
public:
  GlbBuilder() {
    model_.buffers.emplace_back();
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

  // A primitive made of the triangles `triangles` (indices into mesh.indices / 3) of a checked
  // mesh, with vertices relative to `origin_W`. Only the vertices those triangles use are
  // written, so splitting a volume into walls and roof does not duplicate the other's vertices.
  tg::Primitive add_primitive(const Mesh& mesh, const std::vector<std::uint32_t>& triangles,
                              const Eigen::Vector3d& origin_W, int material) {
    const bool has_normals = !mesh.normals.empty();
    const bool has_uvs = !mesh.uvs_m.empty();
    constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> remap(mesh.positions_m.size(), kUnused);
    std::vector<std::uint32_t> old_of_new;
    std::vector<std::uint32_t> new_indices;
    new_indices.reserve(triangles.size() * 3);
    for (std::uint32_t t : triangles) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t old = mesh.indices[std::size_t{t} * 3 + static_cast<std::size_t>(k)];
        if (remap[old] == kUnused) {
          remap[old] = static_cast<std::uint32_t>(old_of_new.size());
          old_of_new.push_back(old);
        }
        new_indices.push_back(remap[old]);
      }
    }
    const std::size_t vertex_count = old_of_new.size();

    const std::size_t floats_per_vertex = 3 + (has_normals ? 3 : 0) + (has_uvs ? 2 : 0);
    std::vector<float> interleaved;
    interleaved.reserve(vertex_count * floats_per_vertex);
    std::array<double, 3> min_pos{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                                  std::numeric_limits<double>::infinity()};
    std::array<double, 3> max_pos{-min_pos[0], -min_pos[1], -min_pos[2]};
    for (std::uint32_t old : old_of_new) {
      const std::array<double, 3> p = to_gltf(mesh.positions_m[old] - origin_W);
      for (int a = 0; a < 3; ++a) {
        const auto i = static_cast<std::size_t>(a);
        const auto f = static_cast<float>(p[i]);
        interleaved.push_back(f);
        // min/max of the float32 values actually stored: the validator compares exactly.
        min_pos[i] = std::min(min_pos[i], static_cast<double>(f));
        max_pos[i] = std::max(max_pos[i], static_cast<double>(f));
      }
      if (has_normals) {
        const Eigen::Vector3f& n = mesh.normals[old];
        const std::array<double, 3> g{n.x(), n.z(), 0.0 - static_cast<double>(n.y())};
        // Renormalised in double so the float32 result is unit length to within rounding.
        const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        for (double c : g) interleaved.push_back(static_cast<float>(c / len));
      }
      if (has_uvs) {
        interleaved.push_back(mesh.uvs_m[old].x());
        interleaved.push_back(mesh.uvs_m[old].y());
      }
    }

    tg::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = material;

    const std::size_t stride = floats_per_vertex * sizeof(float);
    tg::BufferView vertex_view;
    vertex_view.buffer = 0;
    vertex_view.byteOffset = append(interleaved.data(), interleaved.size() * sizeof(float));
    vertex_view.byteLength = interleaved.size() * sizeof(float);
    vertex_view.byteStride = stride;
    vertex_view.target = kArrayBuffer;
    const int vertex_view_index = add_view(std::move(vertex_view));

    std::size_t offset = 0;
    auto attribute = [&](const char* name, int type, std::size_t floats) {
      tg::Accessor acc;
      acc.bufferView = vertex_view_index;
      acc.byteOffset = offset;
      acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      acc.type = type;
      acc.count = vertex_count;
      offset += floats * sizeof(float);
      const int index = add_accessor(std::move(acc));
      prim.attributes[name] = index;
      return index;
    };
    const int position_accessor = attribute("POSITION", TINYGLTF_TYPE_VEC3, 3);
    model_.accessors[static_cast<std::size_t>(position_accessor)].minValues.assign(min_pos.begin(), min_pos.end());
    model_.accessors[static_cast<std::size_t>(position_accessor)].maxValues.assign(max_pos.begin(), max_pos.end());
    if (has_normals) attribute("NORMAL", TINYGLTF_TYPE_VEC3, 3);
    if (has_uvs) attribute("TEXCOORD_0", TINYGLTF_TYPE_VEC2, 2);

    // uint16 halves the index data for the many small buildings; 65535 itself is excluded because
    // it is the primitive-restart value, which glTF forbids as an index.
    tg::BufferView index_view;
    index_view.buffer = 0;
    index_view.target = kElementArrayBuffer;
    tg::Accessor idx;
    idx.type = TINYGLTF_TYPE_SCALAR;
    idx.count = new_indices.size();
    if (vertex_count < 0xFFFF) {
      std::vector<std::uint16_t> small(new_indices.begin(), new_indices.end());
      index_view.byteOffset = append(small.data(), small.size() * sizeof(std::uint16_t));
      index_view.byteLength = small.size() * sizeof(std::uint16_t);
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    } else {
      index_view.byteOffset = append(new_indices.data(), new_indices.size() * sizeof(std::uint32_t));
      index_view.byteLength = new_indices.size() * sizeof(std::uint32_t);
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    }
    idx.bufferView = add_view(std::move(index_view));
    prim.indices = add_accessor(std::move(idx));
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

  std::size_t buffer_bytes() const { return model_.buffers[0].data.size(); }

private:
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

  // Appends bytes to the single buffer at a 4-byte boundary, which every accessor's component
  // type needs (float32, uint32) and glTF requires of vertex attribute offsets.
  std::size_t append(const void* data, std::size_t size) {
    auto& buf = model_.buffers[0].data;
    const std::size_t offset = buf.size();
    buf.resize(offset + size);
    if (size > 0) std::memcpy(buf.data() + offset, data, size);
    buf.resize((buf.size() + 3) & ~std::size_t{3}, 0);
    return offset;
  }

  int add_view(tg::BufferView view) {
    model_.bufferViews.push_back(std::move(view));
    return static_cast<int>(model_.bufferViews.size() - 1);
  }

  int add_accessor(tg::Accessor acc) {
    model_.accessors.push_back(std::move(acc));
    return static_cast<int>(model_.accessors.size() - 1);
  }

  tg::Model model_;
  std::size_t triangles_ = 0;
  std::map<Rgb8, int> colour_materials_;
  int terrain_material_ = -1;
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

  std::vector<std::uint32_t> all(triangle_count);
  for (std::size_t t = 0; t < triangle_count; ++t) all[t] = static_cast<std::uint32_t>(t);
  if (wall_material == roof_material) {
    out.primitives.push_back(builder.add_primitive(mesh, all, origin_W, wall_material));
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
    out.primitives.push_back(builder.add_primitive(mesh, walls, origin_W, wall_material));
    out.primitives.back().extras = primitive_extras(volume.id, "walls");
  }
  if (!roof.empty()) {
    out.primitives.push_back(builder.add_primitive(mesh, roof, origin_W, roof_material));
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
    mesh.primitives.push_back(builder.add_primitive(terrain, all, origin_W, builder.terrain_material()));
    node.mesh = builder.add_mesh(std::move(mesh));
    const int index = builder.add_node(std::move(node));
    builder.node(root_index).children.push_back(index);
  }

  tg::Model& model = builder.model();
  if (!world.attribution.empty()) model.asset.copyright = world.attribution;
  tg::Scene scene;
  scene.name = "world";
  scene.nodes.push_back(root_index);
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;
  // An empty buffer is invalid glTF (byteLength >= 1); a world of empty meshes has no buffer.
  if (model.buffers[0].data.empty()) model.buffers.clear();

  // GLB stores its total length as uint32; refuse before spending time on a file that cannot be.
  constexpr std::uint64_t kGlbMaxBytes = std::numeric_limits<std::uint32_t>::max();
  if (builder.buffer_bytes() > kGlbMaxBytes)
    throw OutputError(out.string(), fmt::format("{} bytes of geometry exceed the GLB limit of 4 GiB",
                                                builder.buffer_bytes()));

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
