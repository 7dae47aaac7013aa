#include "ingest/store/photos/photo_ingest.hpp"

#include "ave/base/core/error.hpp"
#include "ave/perception/photo/photo_metadata.hpp"
#include "ingest/store/sha256.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>

namespace ave::ingest::store::photos {
namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; });
  return s;
}

// The extension the stored copy gets: one spelling per format, so the same bytes named .JPG or
// .jpeg map to one file.
std::string store_extension(const fs::path& file) {
  std::string ext = lower(file.extension().string());
  if (!ext.empty()) ext.erase(0, 1);
  if (ext == "jpeg" || ext == "jpe") return "jpg";
  if (ext == "tiff") return "tif";
  const bool ok = !ext.empty() && ext.size() <= 8 &&
                  std::all_of(ext.begin(), ext.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'); });
  return ok ? ext : "bin";
}

std::vector<std::uint8_t> read_bytes(const fs::path& file) {
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec) throw base::core::InputError(file.string(), std::string("cannot read: ") + ec.message());
  if (size > perception::photo::max_photo_file_bytes)
    throw base::core::InputError(file.string(), fmt::format("{} bytes is larger than the {} bytes a photo may have", size, perception::photo::max_photo_file_bytes));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw base::core::InputError(file.string(), std::string("cannot open: ") + std::strerror(errno));
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (in.gcount() != static_cast<std::streamsize>(bytes.size()))
    throw base::core::InputError(file.string(), "short read (the file changed while it was read?)");
  return bytes;
}

ingest::store::FrameRecord frame_from(const perception::photo::PhotoMetadata& meta, std::int64_t session_id, const ingest::store::StoredImage& image,
                              const fs::path& file) {
  ingest::store::FrameRecord f;
  f.session_id = session_id;
  f.source = ingest::store::FrameSource::photo;
  if (meta.capture_time) {
    f.local_ns = meta.capture_time->local_ns;
    f.utc_offset_min = meta.capture_time->utc_offset_min;
    f.utc_ns = meta.capture_time->utc_ns();
  }
  f.image_sha256 = image.sha256;
  f.image_ext = image.ext;
  f.image_bytes = image.bytes;
  std::error_code ec;
  const fs::path abs = fs::absolute(file, ec);
  f.source_path = (ec ? file : abs).lexically_normal().string();
  if (meta.intrinsics) {
    f.width_px = meta.intrinsics->width_px;
    f.height_px = meta.intrinsics->height_px;
    f.intrinsics = ingest::store::FrameIntrinsics{meta.intrinsics->fx_px, meta.intrinsics->fy_px, meta.intrinsics->cx_px,
                                          meta.intrinsics->cy_px, perception::photo::to_string(meta.intrinsics->source)};
  } else if (meta.image_width_px && meta.image_height_px && *meta.image_width_px > 0 && *meta.image_height_px > 0) {
    // Orientations 5..8 transpose the image (CONVENTIONS.md: sizes are after orientation).
    const bool swap = meta.orientation >= 5 && meta.orientation <= 8;
    f.width_px = swap ? *meta.image_height_px : *meta.image_width_px;
    f.height_px = swap ? *meta.image_width_px : *meta.image_height_px;
  }
  f.meta = perception::photo::to_exif_json(meta);
  return f;
}

bool in_range(const std::optional<double>& v, double lo, double hi) { return v && *v >= lo && *v <= hi; }

ingest::store::GeoPoseRecord geo_pose_from(const perception::photo::GpsInfo& gps, const std::optional<perception::photo::CameraPoseHint>& hint,
                                   std::int64_t frame_id) {
  ingest::store::GeoPoseRecord g;
  g.frame_id = frame_id;
  g.source = ingest::store::GeoPoseSource::exif;
  g.lat_deg = gps.lat_deg;
  g.lon_deg = gps.lon_deg;
  // EXIF GPSAltitude is above mean sea level (photo_metadata.hpp); never store it as ellipsoidal.
  g.h_msl_m = gps.alt_m;
  g.fix_utc_ns = gps.gps_time_utc_ns;
  g.horizontal_error_m = gps.hpos_error_m;
  g.meta = {{"gps_tags", gps.source}};
  if (gps.dop) g.meta["dop"] = *gps.dop;
  if (gps.img_direction_deg && *gps.img_direction_deg >= 0.0 && *gps.img_direction_deg < 360.0) {
    if (gps.img_direction_ref) {
      g.heading_deg = gps.img_direction_deg;
      g.heading_true_north = *gps.img_direction_ref == perception::photo::DirectionRef::true_north;
    } else {
      // Without GPSImgDirectionRef nobody knows which north it is; keep it for people, not as a heading.
      g.meta["img_direction_deg_unknown_ref"] = *gps.img_direction_deg;
    }
  }
  if (gps.dest_bearing_deg) g.meta["dest_bearing_deg"] = *gps.dest_bearing_deg;
  if (hint) {
    if (in_range(hint->pitch_deg, -90.0, 90.0)) g.pitch_deg = hint->pitch_deg;
    if (in_range(hint->roll_deg, -180.0, 180.0)) g.roll_deg = hint->roll_deg;
    if (hint->yaw_deg) g.meta["pose_hint_yaw_deg"] = *hint->yaw_deg;
    g.meta["pose_hint_source"] = hint->source;
  }
  return g;
}

bool sound_position(const perception::photo::GpsInfo& gps) {
  return std::isfinite(gps.lat_deg) && std::isfinite(gps.lon_deg) && gps.lat_deg >= -90.0 && gps.lat_deg <= 90.0 &&
         gps.lon_deg >= -180.0 && gps.lon_deg <= 180.0;
}

} // namespace

bool is_photo_extension(const fs::path& file) {
  static const std::set<std::string> exts{".jpg", ".jpeg", ".heic", ".heif", ".png", ".tif", ".tiff"};
  return exts.contains(lower(file.extension().string()));
}

const char* to_string(PhotoOutcome outcome) {
  switch (outcome) {
    case PhotoOutcome::stored: return "stored";
    case PhotoOutcome::already_present: return "already present";
    case PhotoOutcome::failed: return "failed";
  }
  return "failed";
}

PhotoListing list_photo_files(const std::vector<fs::path>& inputs) {
  PhotoListing out;
  std::set<fs::path> found;
  for (const fs::path& input : inputs) {
    std::error_code ec;
    const auto st = fs::status(input, ec);
    if (ec || !fs::exists(st)) {
      out.errors.emplace_back(input.string(), "no such file or directory");
      continue;
    }
    if (fs::is_regular_file(st)) {
      found.insert(input.lexically_normal());
      continue;
    }
    if (!fs::is_directory(st)) {
      out.errors.emplace_back(input.string(), "neither a file nor a directory");
      continue;
    }
    fs::recursive_directory_iterator it(input, fs::directory_options::skip_permission_denied, ec);
    for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      std::error_code fe;
      if (it->is_regular_file(fe) && is_photo_extension(it->path())) found.insert(it->path().lexically_normal());
    }
    if (ec) out.errors.emplace_back(input.string(), std::string("cannot list: ") + ec.message());
  }
  out.files.assign(found.begin(), found.end());  // std::set orders paths deterministically
  return out;
}

nlohmann::json PhotoIngestSummary::to_json() const {
  nlohmann::json errs = nlohmann::json::array();
  for (const auto& [file, why] : errors) errs.push_back({{"file", file}, {"error", why}});
  return {{"session_id", session_id}, {"files", files}, {"stored", stored}, {"already_present", already_present},
          {"failed", failed}, {"with_gps", with_gps}, {"warnings", warnings}, {"errors", errs},
          {"fatal_error", fatal_error ? nlohmann::json(*fatal_error) : nlohmann::json(nullptr)}};
}

PhotoIngestSummary ingest_photos(ingest::store::Store& store, const std::vector<fs::path>& files, const PhotoIngestOptions& options,
                                 const PhotoCallback& on_item) {
  PhotoIngestSummary summary;
  summary.files = files.size();
  {
    ingest::store::Transaction tx(store);
    ingest::store::SessionRecord s;
    s.kind = ingest::store::SessionKind::photo_ingest;
    s.label = options.session_label;
    s.started_utc_ns = ingest::store::utc_now_ns();
    s.meta = {{"files", files.size()}};
    summary.session_id = store.add_session(s);
    tx.commit();
  }

  for (std::size_t i = 0; i < files.size(); ++i) {
    const fs::path& file = files[i];
    PhotoItemResult item;
    item.file = file;
    try {
      const std::vector<std::uint8_t> bytes = read_bytes(file);
      item.sha256 = ingest::store::sha256_hex(bytes);
      if (const auto existing = store.frame_by_image(item.sha256)) {
        item.outcome = PhotoOutcome::already_present;
        item.frame_id = existing->id;
      } else {
        const perception::photo::PhotoMetadata meta = perception::photo::read_photo_metadata(bytes, file.string());
        item.warnings = meta.warnings;
        // The image first, durable, then the rows: a crash in between leaves an orphan file only.
        const ingest::store::StoredImage image = store.put_image(bytes, store_extension(file));
        ingest::store::Transaction tx(store);
        std::optional<std::int64_t> device_id;
        if (!meta.make.empty() || !meta.model.empty()) {
          ingest::store::DeviceRecord d;
          d.kind = ingest::store::DeviceKind::camera;
          d.make = meta.make;
          d.model = meta.model;
          device_id = store.upsert_device(d);
        }
        ingest::store::FrameRecord frame = frame_from(meta, summary.session_id, image, file);
        frame.device_id = device_id;
        const ingest::store::FrameInsert ins = store.add_frame(frame);
        item.frame_id = ins.frame_id;
        item.outcome = ins.inserted ? PhotoOutcome::stored : PhotoOutcome::already_present;
        if (ins.inserted && meta.gps && sound_position(*meta.gps)) {
          store.add_geo_pose(geo_pose_from(*meta.gps, meta.pose_hint, ins.frame_id));
          item.has_gps = true;
        }
        tx.commit();
      }
    } catch (const base::core::OutputError& e) {
      // The store cannot take more; stop rather than fail every remaining file the same way.
      item.outcome = PhotoOutcome::failed;
      item.error = e.what();
      summary.fatal_error = e.what();
    } catch (const base::core::InputError& e) {
      item.outcome = PhotoOutcome::failed;
      item.error = e.what();
    }
    switch (item.outcome) {
      case PhotoOutcome::stored: ++summary.stored; break;
      case PhotoOutcome::already_present: ++summary.already_present; break;
      case PhotoOutcome::failed:
        ++summary.failed;
        summary.errors.emplace_back(file.string(), item.error);
        break;
    }
    if (item.has_gps) ++summary.with_gps;
    summary.warnings += item.warnings.size();
    if (on_item) on_item(item, i, files.size());
    if (summary.fatal_error) return summary;
  }

  try {
    ingest::store::Transaction tx(store);
    store.end_session(summary.session_id, ingest::store::utc_now_ns());
    tx.commit();
  } catch (const base::core::OutputError& e) {
    summary.fatal_error = e.what();
  }
  return summary;
}

} // namespace ave::ingest::store::photos
