#include "ave/app/scene/surface_textures.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/store.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>

namespace ave::app::scene {
namespace {

std::vector<std::uint8_t> encode_png(const cv::Mat& m, const std::string& what) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", m, bytes)) throw std::runtime_error("cannot encode " + what + " as PNG");
  return bytes;
}

void check(const SurfaceTexture& t) {
  const auto texels = static_cast<std::size_t>(t.width_px) * static_cast<std::size_t>(t.height_px);
  if (t.width_px <= 0 || t.height_px <= 0 || t.width_px > 16384 || t.height_px > 16384)
    throw std::invalid_argument(fmt::format("surface {}: size {}x{} is outside 1..16384", t.surface, t.width_px, t.height_px));
  if (t.rgba.size() != texels * 4 || t.source_index.size() != texels)
    throw std::invalid_argument(fmt::format("surface {}: pixel arrays do not match {}x{}", t.surface, t.width_px, t.height_px));
  if (t.sources.size() > 65535) throw std::invalid_argument(fmt::format("surface {}: more than 65535 source frames", t.surface));
  for (const auto i : t.source_index)
    if (i < -1 || i >= static_cast<std::int64_t>(t.sources.size()))
      throw std::invalid_argument(fmt::format("surface {}: source index {} out of range", t.surface, i));
}

std::vector<std::uint8_t> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw base::core::InputError(p.string(), "baked texture file is missing");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

} // namespace

void save_surface_textures(ingest::store::Store& store, std::int64_t world_id, const std::vector<SurfaceTexture>& textures) {
  std::vector<ingest::store::SurfaceTextureRecord> rows;
  for (const auto& t : textures) {
    check(t);
    // RGBA → BGRA for OpenCV; the alpha channel keeps "painted or not" visible in any PNG viewer.
    cv::Mat rgba(t.height_px, t.width_px, CV_8UC4, const_cast<std::uint8_t*>(t.rgba.data()));
    cv::Mat bgra;
    cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
    // Source map: index + 1 in 16 bits, 0 where no frame painted the texel; lossless PNG.
    cv::Mat map(t.height_px, t.width_px, CV_16UC1);
    for (int y = 0; y < t.height_px; ++y)
      for (int x = 0; x < t.width_px; ++x)
        map.at<std::uint16_t>(y, x) =
            static_cast<std::uint16_t>(t.source_index[static_cast<std::size_t>(y) * t.width_px + x] + 1);
    const auto colour = store.put_image(encode_png(bgra, "surface " + t.surface), "png");
    const auto sources = store.put_image(encode_png(map, "source map of " + t.surface), "png");
    ingest::store::SurfaceTextureRecord row;
    row.world_id = world_id;
    row.surface = t.surface;
    row.width_px = t.width_px;
    row.height_px = t.height_px;
    row.colour_sha256 = colour.sha256;
    row.colour_ext = colour.ext;
    row.sources_sha256 = sources.sha256;
    row.sources_ext = sources.ext;
    row.sources = nlohmann::json::array();
    for (const auto& s : t.sources) row.sources.push_back({s.frame_id, s.time_ns});
    rows.push_back(std::move(row));
  }
  ingest::store::Transaction tx(store);
  for (const auto& row : rows) store.upsert_surface_texture(row);
  tx.commit();
}

std::vector<SurfaceTexture> load_surface_textures(const ingest::store::Store& store, std::int64_t world_id) {
  std::vector<SurfaceTexture> out;
  for (const auto& row : store.surface_textures(world_id)) {
    SurfaceTexture t;
    t.surface = row.surface;
    t.width_px = row.width_px;
    t.height_px = row.height_px;
    const auto colour_path = store.image_path(row.colour_sha256, row.colour_ext);
    const auto map_path = store.image_path(row.sources_sha256, row.sources_ext);
    const auto colour_bytes = read_file(colour_path);
    const auto map_bytes = read_file(map_path);
    const cv::Mat bgra = cv::imdecode(colour_bytes, cv::IMREAD_UNCHANGED);
    if (bgra.empty() || bgra.type() != CV_8UC4 || bgra.cols != row.width_px || bgra.rows != row.height_px)
      throw base::core::InputError(colour_path.string(), fmt::format("is not a {}x{} RGBA PNG", row.width_px, row.height_px));
    const cv::Mat map = cv::imdecode(map_bytes, cv::IMREAD_UNCHANGED);
    if (map.empty() || map.type() != CV_16UC1 || map.cols != row.width_px || map.rows != row.height_px)
      throw base::core::InputError(map_path.string(), fmt::format("is not a {}x{} 16-bit source map", row.width_px, row.height_px));
    if (!row.sources.is_array()) throw base::core::InputError(store.database_path().string(), "surface_textures.sources_json is not a list");
    for (const auto& s : row.sources) {
      if (!s.is_array() || s.size() != 2 || !s[0].is_number_integer() || !s[1].is_number_integer())
        throw base::core::InputError(store.database_path().string(),
                         fmt::format("surface {}: a source is not [frame_id, time_ns]", row.surface));
      t.sources.push_back({s[0].get<std::int64_t>(), s[1].get<std::int64_t>()});
    }
    cv::Mat rgba;
    cv::cvtColor(bgra, rgba, cv::COLOR_BGRA2RGBA);
    t.rgba.assign(rgba.datastart, rgba.dataend);
    t.source_index.resize(static_cast<std::size_t>(row.width_px) * row.height_px);
    for (int y = 0; y < row.height_px; ++y)
      for (int x = 0; x < row.width_px; ++x) {
        const int v = map.at<std::uint16_t>(y, x);
        if (v > static_cast<int>(t.sources.size()))
          throw base::core::InputError(map_path.string(), fmt::format("texel ({}, {}) names source {} of {}", x, y, v - 1, t.sources.size()));
        t.source_index[static_cast<std::size_t>(y) * row.width_px + x] = v - 1;
      }
    out.push_back(std::move(t));
  }
  return out;
}

} // namespace ave::app::scene
