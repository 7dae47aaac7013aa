// `ave exif`: see exif_command.hpp.
#include "ave/base/core/json_text.hpp"
#include "exif_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/terminal_text.hpp"
#include "ave/perception/photo/photo_metadata.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace ave::app::cli {
namespace {

struct ExifArgs {
  std::vector<std::string> files;
  bool json = false;
};

std::string summary(const perception::photo::PhotoMetadata& m) {
  std::string s = fmt::format("{}\n", m.file);
  auto line = [&](const char* k, const std::string& v) { s += fmt::format("  {:<14} {}\n", k, v); };
  if (!m.make.empty() || !m.model.empty()) line("camera", fmt::format("{} {}", m.make, m.model));
  if (!m.lens.empty()) line("lens", m.lens);
  const auto j = perception::photo::to_exif_json(m);
  if (!j["datetime_original"].is_null())
    line("taken", fmt::format("{} (local){}", j["datetime_original"].get<std::string>(),
                              j["datetime_original_utc"].is_null()
                                  ? ", time zone unknown"
                                  : ", " + j["datetime_original_utc"].get<std::string>()));
  if (m.gps) {
    std::string g = fmt::format("{:.7f}, {:.7f}", m.gps->lat_deg, m.gps->lon_deg);
    if (m.gps->alt_m) g += fmt::format(", {:.1f} m above mean sea level", *m.gps->alt_m);
    if (m.gps->img_direction_deg)
      g += fmt::format(", heading {:.1f} deg {}", *m.gps->img_direction_deg,
                       m.gps->img_direction_ref ? perception::photo::to_string(*m.gps->img_direction_ref) : "?");
    if (m.gps->source != "exif") g += " (from " + m.gps->source + ")";
    line("gps", g);
  }
  if (m.focal_length_mm) {
    line("focal length", m.focal_length_35mm_mm ? fmt::format("{} mm ({} mm equivalent on 35 mm film)", *m.focal_length_mm, *m.focal_length_35mm_mm)
                                                : fmt::format("{} mm", *m.focal_length_mm));
  }
  if (m.image_width_px && m.image_height_px)
    line("size", fmt::format("{}x{} px, orientation {}", *m.image_width_px, *m.image_height_px, m.orientation));
  if (m.intrinsics)
    line("intrinsics", fmt::format("fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f} px ({})", m.intrinsics->fx_px,
                                   m.intrinsics->fy_px, m.intrinsics->cx_px, m.intrinsics->cy_px,
                                   perception::photo::to_string(m.intrinsics->source)));
  else
    line("intrinsics", "unknown");
  if (m.pose_hint)
    line("pose hint", fmt::format("yaw {} pitch {} roll {} ({})", j["pose_hint"]["yaw_deg"].dump(),
                                  j["pose_hint"]["pitch_deg"].dump(), j["pose_hint"]["roll_deg"].dump(),
                                  m.pose_hint->source));
  for (const auto& w : m.warnings) line("warning", w);
  return s;
}

void run_exif(const ExifArgs& args) {
  bool any_error = false;
  for (const auto& file : args.files) {
    std::string out;
    try {
      const auto m = perception::photo::read_photo_metadata(std::filesystem::path(file));
      out = args.json ? ave::base::core::json_text(perception::photo::to_exif_json(m)) + "\n" : summary(m);
    } catch (const base::core::InputError& e) {
      any_error = true;
      out = args.json ? ave::base::core::json_text(perception::photo::exif_error_json(file, e.what())) + "\n" : fmt::format("{}\n  error          {}\n", file, e.what());
    }
    if (!args.json) out = base::core::terminal_safe(out);  // Make, Model, lens: the file's own text
    std::fputs(out.c_str(), stdout);
    // Flush per file so a consumer of the JSON Lines sees each file as it is done.
    std::fflush(stdout);
  }
  if (any_error) throw CommandExit{base::core::ExitCode::bad_input};
}

}  // namespace

void register_exif_command(CLI::App& app) {
  auto args = std::make_shared<ExifArgs>();
  CLI::App* cmd = app.add_subcommand("exif", "Print photo metadata (EXIF, XMP) and the camera model derived from it");
  cmd->add_option("files", args->files, "Image files (JPEG, TIFF, PNG, HEIC, ...)")->required();
  cmd->add_flag("--json", args->json, "One JSON object per file per line (JSON Lines)");
  cmd->callback([args] { run_exif(*args); });
}

}  // namespace ave::app::cli
