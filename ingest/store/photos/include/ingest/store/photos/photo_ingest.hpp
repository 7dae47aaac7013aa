#pragma once
// Photos into the AVE store: each file's EXIF/XMP (ave_photo) becomes a frame row with its
// intrinsics and capture time, its bytes a content-addressed image, and its GPS position (when
// present) a geo_poses row with source 'exif'. One transaction per photo; a photo already in the
// store (same SHA-256) is reported "already present" and not duplicated.
#include "ingest/store/store.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::store::photos {

// True for the extensions a directory walk picks up: jpg, jpeg, heic, heif, png, tif, tiff
// (any letter case).
bool is_photo_extension(const std::filesystem::path& file);

struct PhotoListing {
  std::vector<std::filesystem::path> files;  // deterministic: sorted by path (byte order), unique
  std::vector<std::pair<std::string, std::string>> errors;  // (input, why) for inputs that cannot be listed
};

// Expands inputs: a directory is walked recursively (following no symlinked directories) for
// photo extensions; a file given by name is taken whatever its extension. Missing or unreadable
// inputs are reported in `errors`, not thrown.
PhotoListing list_photo_files(const std::vector<std::filesystem::path>& inputs);

enum class PhotoOutcome { stored, already_present, failed };
const char* to_string(PhotoOutcome outcome);

struct PhotoItemResult {
  std::filesystem::path file;
  PhotoOutcome outcome = PhotoOutcome::failed;
  std::string sha256;          // empty when the file could not be read
  std::int64_t frame_id = 0;   // the frame holding this photo (new or existing); 0 when failed
  bool has_gps = false;        // a geo pose was stored with it
  std::vector<std::string> warnings;  // metadata fields that were present but unsound
  std::string error;           // why it failed
};

struct PhotoIngestOptions {
  std::string session_label;
};

struct PhotoIngestSummary {
  std::int64_t session_id = 0;
  std::size_t files = 0, stored = 0, already_present = 0, failed = 0, with_gps = 0, warnings = 0;
  std::vector<std::pair<std::string, std::string>> errors;  // (file, why), in ingest order
  // Set when the run stopped early because the store could not be written (disk full, I/O): the
  // message names the output. Everything reported before it is stored whole.
  std::optional<std::string> fatal_error;
  nlohmann::json to_json() const;
};

// Called after each photo, once its transaction has committed (or it failed), with its 0-based
// index in `files`. May throw to stop the run; the exception propagates.
using PhotoCallback = std::function<void(const PhotoItemResult&, std::size_t index, std::size_t total)>;

// Ingests `files` in order into a new photo_ingest session. Per-file problems (unreadable, not an
// image) are counted and the rest continue; a failure to write the store ends the run with
// `fatal_error` set. Throws only what `on_item` throws, or ave::base::core::OutputError when even the session
// cannot be created.
PhotoIngestSummary ingest_photos(ingest::store::Store& store, const std::vector<std::filesystem::path>& files,
                                 const PhotoIngestOptions& options = {}, const PhotoCallback& on_item = {});

} // namespace ave::ingest::store::photos
