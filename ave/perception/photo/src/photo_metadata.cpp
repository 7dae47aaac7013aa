// Reading EXIF and XMP with Exiv2 0.27 into PhotoMetadata.
//
// Exiv2 0.27 has process-wide state: the XMP toolkit must be initialised once (and given a lock
// to be thread-safe), and it logs warnings to stderr through a global handler. Both are set up
// exactly once by init_exiv2() (std::call_once). The handler does not print: it appends the
// message to the warnings of the file being read on the calling thread (a thread_local pointer
// set by LogCapture for the duration of one read), so `ave exif --json` keeps stdout and stderr
// clean and each file's defects are reported with that file.
#include "ave/perception/photo/photo_metadata.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"
#include "exif_time.hpp"
#include "photo_reader_detail.hpp"

#include <fmt/format.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Woverloaded-virtual"
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"
#include <exiv2/exiv2.hpp>
#pragma GCC diagnostic pop

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <string_view>
#include <utility>

namespace ave::perception::photo {
namespace {

using Warnings = std::vector<std::string>;

// ---------------------------------------------------------------------------------------------
// Exiv2 process state.

// Bounds what one hostile file can add to its warning list through Exiv2's logger.
constexpr std::size_t max_exiv2_messages = 32;
thread_local Warnings* t_exiv2_messages = nullptr;

void exiv2_log_handler(int level, const char* msg) {
  if (!t_exiv2_messages || level < Exiv2::LogMsg::warn) return;
  if (t_exiv2_messages->size() >= max_exiv2_messages) return;
  std::string text = msg ? msg : "";
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  t_exiv2_messages->push_back("exiv2: " + text);
}

struct LogCapture {
  explicit LogCapture(Warnings& w) : previous(t_exiv2_messages) { t_exiv2_messages = &w; }
  ~LogCapture() { t_exiv2_messages = previous; }
  LogCapture(const LogCapture&) = delete;
  LogCapture& operator=(const LogCapture&) = delete;
  Warnings* previous;
};

// The XMP toolkit is not re-entrant; Exiv2 calls this around every use of it.
std::mutex& xmp_mutex() {
  static std::mutex m;
  return m;
}
void xmp_lock(void* data, bool lock) {
  auto* m = static_cast<std::mutex*>(data);
  if (lock)
    m->lock();
  else
    m->unlock();
}

void init_exiv2() {
  static std::once_flag once;
  std::call_once(once, [] {
    Exiv2::XmpParser::initialize(&xmp_lock, &xmp_mutex());
    Exiv2::LogMsg::setLevel(Exiv2::LogMsg::warn);
    Exiv2::LogMsg::setHandler(&exiv2_log_handler);
#ifdef EXV_ENABLE_BMFF
    // Debian's 0.27.6 is built with BMFF (HEIF/AVIF/CR3) support, but it is off until enabled.
    Exiv2::enableBMFF(true);
#endif
  });
}

std::unique_ptr<Exiv2::Image> open_image(std::span<const std::uint8_t> bytes) {
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
  // Exiv2 0.27 returns std::auto_ptr; ownership moves straight into a unique_ptr. MemIo does not
  // copy, so `bytes` must outlive the image (it does: both live in read_photo_metadata).
  Exiv2::Image::AutoPtr p = Exiv2::ImageFactory::open(reinterpret_cast<const Exiv2::byte*>(bytes.data()),
                                                      static_cast<long>(bytes.size()));
  return std::unique_ptr<Exiv2::Image>(p.release());
#pragma GCC diagnostic pop
}

std::unique_ptr<Exiv2::Image> open_image_file(const std::string& path) {
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
  Exiv2::Image::AutoPtr p = Exiv2::ImageFactory::open(path, false);  // false: never fetch URLs
  return std::unique_ptr<Exiv2::Image>(p.release());
#pragma GCC diagnostic pop
}

// ---------------------------------------------------------------------------------------------
// Typed access to EXIF entries, warning on wrong types instead of guessing.

class ExifView {
public:
  explicit ExifView(const Exiv2::ExifData& ed) {
    // One pass: first occurrence per (group, tag) wins, as in exiftool without -a.
    for (const auto& d : ed) {
      const std::string g = d.groupName();
      if (g != "Image" && g != "Photo" && g != "GPSInfo") continue;
      const Key k{g, d.tag()};
      if (std::none_of(entries_.begin(), entries_.end(), [&](const auto& e) { return e.first == k; }))
        entries_.emplace_back(k, &d);
    }
  }
  const Exiv2::Exifdatum* find(const char* group, std::uint16_t tag) const {
    for (const auto& e : entries_)
      if (e.first.tag == tag && e.first.group == group) return e.second;
    return nullptr;
  }
  bool has_group(const char* group) const {
    return std::any_of(entries_.begin(), entries_.end(), [&](const auto& e) { return e.first.group == group; });
  }

private:
  struct Key {
    std::string group;
    std::uint16_t tag;
    bool operator==(const Key&) const = default;
  };
  std::vector<std::pair<Key, const Exiv2::Exifdatum*>> entries_;
};

std::string tag_name(const Exiv2::Exifdatum& d) {
  try {
    return d.tagName();
  } catch (const std::exception&) {
    return fmt::format("0x{:04x}", d.tag());
  }
}

std::optional<std::string> exif_text(const Exiv2::Exifdatum* d, Warnings& w) {
  if (!d) return std::nullopt;
  if (d->typeId() != Exiv2::asciiString) {
    w.push_back(fmt::format("{} has type {} instead of ASCII; ignored", tag_name(*d),
                            Exiv2::TypeInfo::typeName(d->typeId()) ? Exiv2::TypeInfo::typeName(d->typeId()) : "?"));
    return std::nullopt;
  }
  std::string s(base::core::trim(d->toString(), detail::kExifBlanks));
  if (s.empty()) return std::nullopt;
  return s;
}

// Element i of a numeric entry as a double; rationals kept exact (Exiv2's toFloat is single
// precision, too coarse for GPS seconds).
std::optional<double> exif_number(const Exiv2::Exifdatum* d, long i, Warnings& w) {
  if (!d) return std::nullopt;
  if (i >= d->count()) {
    w.push_back(fmt::format("{} has {} value(s), expected at least {}; ignored", tag_name(*d), d->count(), i + 1));
    return std::nullopt;
  }
  const Exiv2::Value& v = d->value();
  auto from_ratio = [&](double n, double den) -> std::optional<double> {
    if (den == 0.0) {
      w.push_back(fmt::format("{} has a zero denominator; ignored", tag_name(*d)));
      return std::nullopt;
    }
    return n / den;
  };
  switch (d->typeId()) {
    case Exiv2::unsignedRational: {
      const auto* r = dynamic_cast<const Exiv2::URationalValue*>(&v);
      if (!r) break;
      const auto& p = r->value_.at(static_cast<std::size_t>(i));
      return from_ratio(p.first, p.second);
    }
    case Exiv2::signedRational: {
      const auto* r = dynamic_cast<const Exiv2::RationalValue*>(&v);
      if (!r) break;
      const auto& p = r->value_.at(static_cast<std::size_t>(i));
      return from_ratio(p.first, p.second);
    }
    case Exiv2::unsignedByte:
    case Exiv2::unsignedShort:
    case Exiv2::unsignedLong:
    case Exiv2::signedByte:
    case Exiv2::signedShort:
    case Exiv2::signedLong:
      return static_cast<double>(d->toLong(i));
    case Exiv2::tiffFloat:
    case Exiv2::tiffDouble: {
      const double x = static_cast<double>(d->toFloat(i));
      if (std::isfinite(x)) return x;
      w.push_back(fmt::format("{} is not a finite number; ignored", tag_name(*d)));
      return std::nullopt;
    }
    default:
      break;
  }
  const char* tn = Exiv2::TypeInfo::typeName(d->typeId());
  w.push_back(fmt::format("{} has non-numeric type {}; ignored", tag_name(*d), tn ? tn : "?"));
  return std::nullopt;
}

std::optional<int> exif_int(const Exiv2::Exifdatum* d, Warnings& w) {
  const auto x = exif_number(d, 0, w);
  if (!x) return std::nullopt;
  if (*x < std::numeric_limits<int>::min() || *x > std::numeric_limits<int>::max() || *x != std::floor(*x)) {
    w.push_back(fmt::format("{} = {} is not an integer; ignored", tag_name(*d), *x));
    return std::nullopt;
  }
  return static_cast<int>(*x);
}

// ---------------------------------------------------------------------------------------------
// XMP.

// XMP property by prefix and name ("exif", "GPSLatitude"); the prefix is the one Exiv2 knows or
// the one the packet declared for a namespace Exiv2 did not know (drone-dji, GPano).
const Exiv2::Xmpdatum* xmp_find(const Exiv2::XmpData& xd, std::string_view prefix, std::string_view name) {
  for (const auto& d : xd) {
    if (d.groupName() == prefix && d.tagName() == name) return &d;
  }
  return nullptr;
}

std::optional<std::string> xmp_text(const Exiv2::XmpData& xd, std::string_view prefix, std::string_view name) {
  const auto* d = xmp_find(xd, prefix, name);
  if (!d) return std::nullopt;
  std::string s(base::core::trim(d->toString(), detail::kExifBlanks));
  // Language alternatives print as lang="x-default" text.
  if (s.rfind("lang=", 0) == 0) {
    const auto sp = s.find(' ');
    s = sp == std::string::npos ? std::string()
                                : std::string(base::core::trim(std::string_view(s).substr(sp + 1), detail::kExifBlanks));
  }
  if (s.empty()) return std::nullopt;
  return s;
}

std::optional<double> parse_double(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(x)) return std::nullopt;
  return x;
}

// XMP rationals are written "n/d"; plain decimals also occur.
std::optional<double> parse_xmp_number(std::string_view s) {
  const auto slash = s.find('/');
  if (slash == std::string_view::npos) return parse_double(s);
  const auto n = parse_double(s.substr(0, slash));
  const auto d = parse_double(s.substr(slash + 1));
  if (!n || !d || *d == 0.0) return std::nullopt;
  return *n / *d;
}

std::optional<double> xmp_number(const Exiv2::XmpData& xd, std::string_view prefix, std::string_view name,
                                 Warnings& w) {
  const auto t = xmp_text(xd, prefix, name);
  if (!t) return std::nullopt;
  const auto x = parse_xmp_number(*t);
  if (!x) w.push_back(fmt::format("XMP {}:{} = \"{}\" is not a number; ignored", prefix, name, *t));
  return x;
}

// XMP GPS coordinate (XMP Specification Part 2, "GPSCoordinate"): "DDD,MM,SSk" or "DDD,MM.mmk",
// k = N/S/E/W.
std::optional<double> parse_xmp_coordinate(std::string s, char pos_ref, char neg_ref) {
  s = std::string(base::core::trim(s, detail::kExifBlanks));
  if (s.size() < 2) return std::nullopt;
  const char ref = static_cast<char>(std::toupper(static_cast<unsigned char>(s.back())));
  if (ref != pos_ref && ref != neg_ref) return std::nullopt;
  s.pop_back();
  std::vector<double> parts;
  std::size_t start = 0;
  while (start <= s.size()) {
    const auto comma = s.find(',', start);
    const auto part = parse_double(std::string_view(s).substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (!part || *part < 0) return std::nullopt;
    parts.push_back(*part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.empty() || parts.size() > 3) return std::nullopt;
  double deg = parts[0] + (parts.size() > 1 ? parts[1] / 60.0 : 0.0) + (parts.size() > 2 ? parts[2] / 3600.0 : 0.0);
  return ref == neg_ref ? -deg : deg;
}

std::optional<DirectionRef> parse_direction_ref(const std::string& s) {
  if (s == "T") return DirectionRef::true_north;
  if (s == "M") return DirectionRef::magnetic_north;
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Field groups.

void read_camera(const ExifView& ex, const Exiv2::XmpData& xd, PhotoMetadata& m) {
  Warnings& w = m.warnings;
  m.make = exif_text(ex.find("Image", 0x010f), w).value_or(xmp_text(xd, "tiff", "Make").value_or(""));
  m.model = exif_text(ex.find("Image", 0x0110), w).value_or(xmp_text(xd, "tiff", "Model").value_or(""));
  m.lens_make = exif_text(ex.find("Photo", 0xa433), w).value_or(xmp_text(xd, "exifEX", "LensMake").value_or(""));
  m.lens = exif_text(ex.find("Photo", 0xa434), w)
               .value_or(xmp_text(xd, "exifEX", "LensModel").value_or(xmp_text(xd, "aux", "Lens").value_or("")));

  auto positive = [&](std::optional<double> v, const char* what) -> std::optional<double> {
    if (v && !(*v > 0.0)) {
      // FocalLengthIn35mmFilm = 0 means "unknown" by definition (Exif 2.3); other zeros are writer bugs.
      if (std::strcmp(what, "FocalLengthIn35mmFilm") != 0)
        w.push_back(fmt::format("{} = {} is not positive; ignored", what, *v));
      return std::nullopt;
    }
    return v;
  };
  m.focal_length_mm = positive(exif_number(ex.find("Photo", 0x920a), 0, w), "FocalLength");
  if (!m.focal_length_mm) m.focal_length_mm = positive(xmp_number(xd, "exif", "FocalLength", w), "FocalLength");
  m.focal_length_35mm_mm = positive(exif_number(ex.find("Photo", 0xa405), 0, w), "FocalLengthIn35mmFilm");
  if (!m.focal_length_35mm_mm)
    m.focal_length_35mm_mm = positive(xmp_number(xd, "exif", "FocalLengthIn35mmFilm", w), "FocalLengthIn35mmFilm");
  m.focal_plane_x_resolution = positive(exif_number(ex.find("Photo", 0xa20e), 0, w), "FocalPlaneXResolution");
  m.focal_plane_y_resolution = positive(exif_number(ex.find("Photo", 0xa20f), 0, w), "FocalPlaneYResolution");
  m.focal_plane_resolution_unit = exif_int(ex.find("Photo", 0xa210), w);
  if (m.focal_plane_x_resolution && !m.focal_plane_resolution_unit) m.focal_plane_resolution_unit = 2;  // EXIF default: inch

  auto dimension = [&](const Exiv2::Exifdatum* d) -> std::optional<int> {
    const auto v = exif_int(d, w);
    if (v && (*v <= 0 || *v > 1'000'000)) {
      w.push_back(fmt::format("{} = {} is not a plausible pixel count; ignored", tag_name(*d), *v));
      return std::nullopt;
    }
    return v;
  };
  m.image_width_px = dimension(ex.find("Photo", 0xa002));
  m.image_height_px = dimension(ex.find("Photo", 0xa003));
  if (!m.image_width_px || !m.image_height_px) {
    // TIFF-based files keep the size in IFD0.
    m.image_width_px = dimension(ex.find("Image", 0x0100));
    m.image_height_px = dimension(ex.find("Image", 0x0101));
  }
  if (!m.image_width_px || !m.image_height_px) {
    m.image_width_px = m.stored_width_px;
    m.image_height_px = m.stored_height_px;
  }

  std::optional<int> orientation = exif_int(ex.find("Image", 0x0112), w);
  if (!orientation) {
    if (const auto t = xmp_text(xd, "tiff", "Orientation")) {
      const auto x = parse_double(*t);
      if (x && *x == std::floor(*x)) orientation = static_cast<int>(*x);
    }
  }
  if (orientation && (*orientation < 1 || *orientation > 8)) {
    w.push_back(fmt::format("Orientation = {} is outside 1..8; treated as 1", *orientation));
    orientation.reset();
  }
  m.orientation = orientation.value_or(1);
}

void read_time(const ExifView& ex, const Exiv2::XmpData& xd, PhotoMetadata& m) {
  Warnings& w = m.warnings;
  const auto dto = exif_text(ex.find("Photo", 0x9003), w);
  std::optional<detail::ParsedDateTime> parsed;
  if (dto) {
    parsed = detail::parse_date_time(*dto);
    if (!parsed) w.push_back(fmt::format("DateTimeOriginal \"{}\" is not a valid date and time; ignored", *dto));
  }
  const auto xmp_dto = xmp_text(xd, "exif", "DateTimeOriginal");
  const auto xmp_parsed = xmp_dto ? detail::parse_date_time(*xmp_dto) : std::nullopt;
  if (parsed) {
    if (const auto sub = exif_text(ex.find("Photo", 0x9291), w)) {
      const auto ns = detail::parse_subsec_ns(*sub);
      if (ns)
        parsed->local_ns += *ns;
      else
        w.push_back(fmt::format("SubSecTimeOriginal \"{}\" is not decimal digits; ignored", *sub));
    }
    if (const auto off = exif_text(ex.find("Photo", 0x9011), w)) {
      parsed->utc_offset_min = detail::parse_utc_offset_min(*off);
      if (!parsed->utc_offset_min)
        w.push_back(fmt::format("OffsetTimeOriginal \"{}\" is not +HH:MM; local time zone unknown", *off));
    }
    // The XMP copy of the same wall time often carries the zone the EXIF one lacks (Lightroom
    // writes it); take the zone only when the wall time is the same second.
    if (!parsed->utc_offset_min && xmp_parsed && xmp_parsed->utc_offset_min &&
        xmp_parsed->local_ns / 1'000'000'000 == parsed->local_ns / 1'000'000'000)
      parsed->utc_offset_min = xmp_parsed->utc_offset_min;
  } else if (xmp_parsed) {
    parsed = xmp_parsed;
  } else if (xmp_dto) {
    w.push_back(fmt::format("XMP exif:DateTimeOriginal \"{}\" is not a valid date and time; ignored", *xmp_dto));
  }
  if (!parsed) return;
  CaptureTime t;
  t.local_ns = parsed->local_ns;
  t.utc_offset_min = parsed->utc_offset_min;
  t.state = t.utc_offset_min ? TimeZoneState::utc_known : TimeZoneState::local_zone_unknown;
  m.capture_time = t;
}

bool valid_deg(double x, double limit) { return std::isfinite(x) && std::abs(x) <= limit; }

std::optional<double> exif_dms(const Exiv2::Exifdatum* d, Warnings& w) {
  if (!d) return std::nullopt;
  if (d->count() == 0) return std::nullopt;
  double deg = 0;
  // Degrees, minutes, seconds; some writers give only degrees (decimal) or degrees and minutes.
  static constexpr double scale[] = {1.0, 60.0, 3600.0};
  for (long i = 0; i < std::min<long>(3, d->count()); ++i) {
    const auto x = exif_number(d, i, w);
    if (!x || *x < 0) return std::nullopt;
    deg += *x / scale[i];
  }
  return deg;
}

std::optional<std::int64_t> exif_gps_time(const ExifView& ex, Warnings& w) {
  const auto date = exif_text(ex.find("GPSInfo", 0x001d), w);
  const auto* ts = ex.find("GPSInfo", 0x0007);
  if (!date || !ts) return std::nullopt;
  const auto days = detail::parse_date_days(*date);
  const auto h = exif_number(ts, 0, w), mi = exif_number(ts, 1, w), s = exif_number(ts, 2, w);
  if (!days || !h || !mi || !s || *h < 0 || *h >= 24 || *mi < 0 || *mi >= 60 || *s < 0 || *s >= 61) {
    w.push_back(fmt::format("GPSDateStamp/GPSTimeStamp \"{}\" / \"{}\" is not a valid UTC time; ignored", *date,
                            ts->toString()));
    return std::nullopt;
  }
  const double sod = *h * 3600.0 + *mi * 60.0 + *s;
  return *days * 86'400'000'000'000LL + std::llround(sod * 1e9);
}

void read_gps(const ExifView& ex, const Exiv2::XmpData& xd, PhotoMetadata& m) {
  Warnings& w = m.warnings;
  GpsInfo g;
  bool have = false;
  const auto lat = exif_dms(ex.find("GPSInfo", 0x0002), w);
  const auto lon = exif_dms(ex.find("GPSInfo", 0x0004), w);
  const auto lat_ref = exif_text(ex.find("GPSInfo", 0x0001), w);
  const auto lon_ref = exif_text(ex.find("GPSInfo", 0x0003), w);
  if (lat && lon) {
    const bool refs_ok = lat_ref && lon_ref && (*lat_ref == "N" || *lat_ref == "S") && (*lon_ref == "E" || *lon_ref == "W");
    if (!refs_ok) {
      // Without its hemisphere a position is wrong by up to the whole globe; like exiftool's
      // Composite:GPSLatitude, do not guess.
      w.push_back(fmt::format("GPSLatitudeRef/GPSLongitudeRef \"{}\"/\"{}\" missing or invalid; GPS position ignored",
                              lat_ref.value_or(""), lon_ref.value_or("")));
    } else {
      g.lat_deg = *lat_ref == "S" ? -*lat : *lat;
      g.lon_deg = *lon_ref == "W" ? -*lon : *lon;
      if (!valid_deg(g.lat_deg, 90.0) || !valid_deg(g.lon_deg, 180.0))
        w.push_back(fmt::format("GPS position {}, {} is out of range; ignored", g.lat_deg, g.lon_deg));
      else
        have = true;
    }
  } else if (ex.has_group("GPSInfo") && (ex.find("GPSInfo", 0x0002) || ex.find("GPSInfo", 0x0004))) {
    w.push_back("GPS IFD has GPSLatitude/GPSLongitude but no usable position");
  }

  if (have) {
    g.source = "exif";
    if (const auto* ar = ex.find("GPSInfo", 0x0005)) {
      const auto v = exif_number(ar, 0, w);
      if (v && (*v == 0 || *v == 1)) {
        if (ar->typeId() != Exiv2::unsignedByte)
          w.push_back(fmt::format("GPSAltitudeRef has type {} instead of BYTE; value {} used",
                                  Exiv2::TypeInfo::typeName(ar->typeId()) ? Exiv2::TypeInfo::typeName(ar->typeId()) : "?", *v));
        g.alt_ref = *v == 1 ? AltitudeRef::below_sea_level : AltitudeRef::above_sea_level;
      } else if (v) {
        w.push_back(fmt::format("GPSAltitudeRef = {} is not 0 or 1; altitude ignored", *v));
      }
    }
    if (const auto alt = exif_number(ex.find("GPSInfo", 0x0006), 0, w)) {
      if (!std::isfinite(*alt) || std::abs(*alt) > 100'000.0)
        w.push_back(fmt::format("GPSAltitude = {} m is not plausible; ignored", *alt));
      else if (ex.find("GPSInfo", 0x0005) && !g.alt_ref)
        ;  // the ref was present but unusable: already warned, do not guess the sign
      else
        g.alt_m = g.alt_ref == AltitudeRef::below_sea_level ? -*alt : *alt;
    }
    g.gps_time_utc_ns = exif_gps_time(ex, w);
    g.dop = exif_number(ex.find("GPSInfo", 0x000b), 0, w);
    g.hpos_error_m = exif_number(ex.find("GPSInfo", 0x001f), 0, w);
    auto direction = [&](std::uint16_t ref_tag, std::uint16_t tag, std::optional<double>& deg,
                         std::optional<DirectionRef>& ref) {
      deg = exif_number(ex.find("GPSInfo", tag), 0, w);
      if (deg && !(*deg >= 0.0 && *deg <= 360.0)) {
        w.push_back(fmt::format("{} = {} is outside 0..360 degrees; ignored", tag_name(*ex.find("GPSInfo", tag)), *deg));
        deg.reset();
      }
      if (const auto r = exif_text(ex.find("GPSInfo", ref_tag), w)) {
        ref = parse_direction_ref(*r);
        if (!ref) w.push_back(fmt::format("{} \"{}\" is not T or M", tag_name(*ex.find("GPSInfo", ref_tag)), *r));
      }
    };
    direction(0x0010, 0x0011, g.img_direction_deg, g.img_direction_ref);
    direction(0x0017, 0x0018, g.dest_bearing_deg, g.dest_bearing_ref);
  } else if (const auto xlat = xmp_text(xd, "exif", "GPSLatitude")) {
    // XMP fallback (some editors and Samsung's 360 camera write GPS only there).
    const auto xlon = xmp_text(xd, "exif", "GPSLongitude");
    const auto plat = parse_xmp_coordinate(*xlat, 'N', 'S');
    const auto plon = xlon ? parse_xmp_coordinate(*xlon, 'E', 'W') : std::nullopt;
    if (!plat || !plon || !valid_deg(*plat, 90.0) || !valid_deg(*plon, 180.0)) {
      w.push_back(fmt::format("XMP exif:GPSLatitude/GPSLongitude \"{}\"/\"{}\" is not a valid position; ignored", *xlat,
                              xlon.value_or("")));
    } else {
      g.source = "xmp";
      g.lat_deg = *plat;
      g.lon_deg = *plon;
      have = true;
      const auto ref = xmp_number(xd, "exif", "GPSAltitudeRef", w);
      if (ref && (*ref == 0 || *ref == 1)) g.alt_ref = *ref == 1 ? AltitudeRef::below_sea_level : AltitudeRef::above_sea_level;
      if (const auto alt = xmp_number(xd, "exif", "GPSAltitude", w))
        g.alt_m = g.alt_ref == AltitudeRef::below_sea_level ? -*alt : *alt;
      g.dop = xmp_number(xd, "exif", "GPSDOP", w);
      g.hpos_error_m = xmp_number(xd, "exifEX", "GPSHPositioningError", w);
      g.img_direction_deg = xmp_number(xd, "exif", "GPSImgDirection", w);
      if (const auto r = xmp_text(xd, "exif", "GPSImgDirectionRef")) g.img_direction_ref = parse_direction_ref(*r);
      g.dest_bearing_deg = xmp_number(xd, "exif", "GPSDestBearing", w);
      if (const auto r = xmp_text(xd, "exif", "GPSDestBearingRef")) g.dest_bearing_ref = parse_direction_ref(*r);
    }
  }
  if (!have) return;
  if (!g.gps_time_utc_ns) {
    // XMP exif:GPSTimeStamp is a full ISO 8601 date-time (exiftool: XMP-exif:GPSDateTime).
    if (const auto t = xmp_text(xd, "exif", "GPSTimeStamp")) {
      const auto p = detail::parse_date_time(*t);
      if (p) g.gps_time_utc_ns = p->local_ns - std::int64_t{p->utc_offset_min.value_or(0)} * 60'000'000'000LL;
    }
  }
  m.gps = g;
}

void read_pose_and_calibration(const Exiv2::XmpData& xd, PhotoMetadata& m) {
  Warnings& w = m.warnings;
  struct Candidate {
    const char* prefix;
    const char* yaw;
    const char* pitch;
    const char* roll;
    const char* source;
  };
  // The gimbal is the camera; GPano's pose is the camera's; the flight attitude is the airframe's
  // and only a fallback.
  static constexpr Candidate candidates[] = {
      {"drone-dji", "GimbalYawDegree", "GimbalPitchDegree", "GimbalRollDegree", "xmp:drone-dji:Gimbal"},
      {"GPano", "PoseHeadingDegrees", "PosePitchDegrees", "PoseRollDegrees", "xmp:GPano:Pose"},
      {"drone-dji", "FlightYawDegree", "FlightPitchDegree", "FlightRollDegree", "xmp:drone-dji:Flight"},
  };
  for (const auto& c : candidates) {
    CameraPoseHint p;
    p.yaw_deg = xmp_number(xd, c.prefix, c.yaw, w);
    p.pitch_deg = xmp_number(xd, c.prefix, c.pitch, w);
    p.roll_deg = xmp_number(xd, c.prefix, c.roll, w);
    auto in_range = [&](std::optional<double>& v, double lo, double hi, const char* name) {
      if (v && !(*v >= lo && *v <= hi)) {
        w.push_back(fmt::format("XMP {}:{} = {} is outside [{}, {}]; ignored", c.prefix, name, *v, lo, hi));
        v.reset();
      }
    };
    in_range(p.yaw_deg, -360.0, 360.0, c.yaw);
    in_range(p.pitch_deg, -180.0, 180.0, c.pitch);
    in_range(p.roll_deg, -180.0, 180.0, c.roll);
    if (p.yaw_deg || p.pitch_deg || p.roll_deg) {
      p.source = c.source;
      m.pose_hint = p;
      break;
    }
  }
}

// DJI enterprise cameras write a factory calibration (pixels of the full-resolution image).
std::optional<Intrinsics> xmp_calibration(const Exiv2::XmpData& xd, const PhotoMetadata& m) {
  Warnings scratch;
  const auto f = xmp_number(xd, "drone-dji", "CalibratedFocalLength", scratch);
  if (!f || !(*f > 0) || !m.image_width_px || !m.image_height_px) return std::nullopt;
  const auto cx = xmp_number(xd, "drone-dji", "CalibratedOpticalCenterX", scratch);
  const auto cy = xmp_number(xd, "drone-dji", "CalibratedOpticalCenterY", scratch);
  const double ref_w = *m.image_width_px, ref_h = *m.image_height_px;
  const double sw = m.stored_width_px.value_or(*m.image_width_px), sh = m.stored_height_px.value_or(*m.image_height_px);
  if (std::abs((sw / sh) / (ref_w / ref_h) - 1.0) > 0.01 + 2.0 / std::min(sw, sh)) return std::nullopt;
  Intrinsics k;
  k.source = IntrinsicsSource::xmp_calibration;
  k.fx_px = *f * sw / ref_w;
  k.fy_px = *f * sh / ref_h;
  k.cx_px = (cx ? *cx : ref_w / 2.0) * sw / ref_w;
  k.cy_px = (cy ? *cy : ref_h / 2.0) * sh / ref_h;
  k.width_px = static_cast<int>(sw);
  k.height_px = static_cast<int>(sh);
  if (m.orientation != 1) return std::nullopt;  // drones write 1; anything else we do not trust here
  return k;
}

const char* format_name(int type) {
  switch (type) {
    case Exiv2::ImageType::jpeg: return "jpeg";
    case Exiv2::ImageType::tiff: return "tiff";
    case Exiv2::ImageType::png: return "png";
#ifdef EXV_ENABLE_BMFF
    case Exiv2::ImageType::bmff: return "heif";
#endif
    default: return "other";
  }
}

void fill_from(const Exiv2::ExifData& ed, const Exiv2::XmpData& xd, PhotoMetadata& m) {
  const ExifView ex(ed);
  read_camera(ex, xd, m);
  read_time(ex, xd, m);
  read_gps(ex, xd, m);
  read_pose_and_calibration(xd, m);
  m.intrinsics = xmp_calibration(xd, m);
  if (!m.intrinsics) m.intrinsics = detail::derive_intrinsics(m, &m.warnings);
}

// HEIF through libheif, for when Exiv2 cannot read the file's metadata.
bool read_heif_with_libheif(std::span<const std::uint8_t> bytes, PhotoMetadata& m) {
  if (!detail::have_libheif()) return false;
  int w = 0, h = 0;
  auto block = detail::heif_exif_block(bytes, w, h);
  m.format = "heif";
  if (w > 0 && h > 0) {
    m.stored_width_px = w;
    m.stored_height_px = h;
  }
  Exiv2::ExifData ed;
  if (block && !block->empty()) {
    Exiv2::ExifParser::decode(ed, reinterpret_cast<const Exiv2::byte*>(block->data()), static_cast<std::uint32_t>(block->size()));
  } else {
    m.warnings.push_back("HEIF file has no Exif item");
  }
  fill_from(ed, Exiv2::XmpData{}, m);
  return true;
}

// Everything after Exiv2 recognised the file; `bytes` is only needed for the libheif fallback.
PhotoMetadata read_opened(std::unique_ptr<Exiv2::Image> image, PhotoMetadata m, bool bmff,
                          std::span<const std::uint8_t> bytes) {
  const std::string name = m.file;
  const LogCapture capture(m.warnings);
  if (!image) throw base::core::InputError(name, "not an image Exiv2 can read");
  m.format = format_name(image->imageType());
  std::string read_error;
  try {
    image->readMetadata();
  } catch (const std::exception& e) {
    read_error = e.what();
  }
  if (image->pixelWidth() > 0 && image->pixelHeight() > 0) {
    m.stored_width_px = image->pixelWidth();
    m.stored_height_px = image->pixelHeight();
  }
  if (!read_error.empty()) {
    if (image->exifData().empty() && image->xmpData().empty() && !m.stored_width_px) {
      if (bmff) {
        try {
          if (read_heif_with_libheif(bytes, m)) return m;
        } catch (const std::exception&) {
          // fall through to Exiv2's own error, which names the first defect
        }
      }
      throw base::core::InputError(name, fmt::format("unreadable image: {}", read_error));
    }
    m.warnings.push_back(fmt::format("metadata only partly readable: {}", read_error));
  }
  if (bmff && image->exifData().empty() && detail::have_libheif()) {
    PhotoMetadata via_heif;
    via_heif.file = name;
    try {
      if (read_heif_with_libheif(bytes, via_heif) && (via_heif.make.size() || via_heif.gps || via_heif.capture_time)) {
        via_heif.warnings.insert(via_heif.warnings.begin(), m.warnings.begin(), m.warnings.end());
        return via_heif;
      }
    } catch (const std::exception& e) {
      m.warnings.push_back(fmt::format("libheif: {}", e.what()));
    }
  }
  try {
    fill_from(image->exifData(), image->xmpData(), m);
  } catch (const std::exception& e) {
    // A value Exiv2 decoded but cannot convert: keep what was read before it.
    m.warnings.push_back(fmt::format("metadata only partly readable: {}", e.what()));
  }
  return m;
}

}  // namespace

std::optional<std::int64_t> CaptureTime::utc_ns() const {
  if (!utc_offset_min) return std::nullopt;
  return local_ns - std::int64_t{*utc_offset_min} * 60'000'000'000LL;
}

PhotoMetadata read_photo_metadata(std::span<const std::uint8_t> bytes, std::string name) {
  init_exiv2();
  if (bytes.empty()) throw base::core::InputError(name, "empty file");
  if (bytes.size() > max_photo_file_bytes)
    throw base::core::InputError(name, fmt::format("{} bytes is larger than the {} byte limit for a photo", bytes.size(),
                                       max_photo_file_bytes));
  PhotoMetadata m;
  m.file = name;
  const LogCapture capture(m.warnings);
  const bool bmff = detail::looks_like_bmff(bytes);
  std::unique_ptr<Exiv2::Image> image;
  try {
    image = open_image(bytes);
  } catch (const std::exception& e) {
    if (bmff) {
      try {
        if (read_heif_with_libheif(bytes, m)) return m;
      } catch (const std::exception& he) {
        throw base::core::InputError(name, fmt::format("unreadable HEIF file: {}", he.what()));
      }
    }
    throw base::core::InputError(name, fmt::format("not an image Exiv2 can read: {}", e.what()));
  }
  return read_opened(std::move(image), std::move(m), bmff, bytes);
}

PhotoMetadata read_photo_metadata(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code ec;
  const auto status = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(status)) throw base::core::InputError(name, "no such file");
  if (!std::filesystem::is_regular_file(status)) throw base::core::InputError(name, "not a regular file");
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) throw base::core::InputError(name, fmt::format("cannot read the file size: {}", ec.message()));
  if (size > max_photo_file_bytes)
    throw base::core::InputError(name, fmt::format("{} bytes is larger than the {} byte limit for a photo", size, max_photo_file_bytes));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw base::core::InputError(name, "cannot open the file");
  // Not HEIF: let Exiv2 read the file itself. It reads only the metadata segments (for JPEG it
  // stops at the start of the scan), which is most of the speed against exiftool on large photos.
  std::array<std::uint8_t, 12> head{};
  in.read(reinterpret_cast<char*>(head.data()), head.size());
  if (!detail::looks_like_bmff(std::span<const std::uint8_t>(head.data(), static_cast<std::size_t>(in.gcount())))) {
    init_exiv2();
    if (size == 0) throw base::core::InputError(name, "empty file");
    PhotoMetadata m;
    m.file = name;
    std::unique_ptr<Exiv2::Image> image;
    {
      const LogCapture capture(m.warnings);
      try {
        image = open_image_file(name);
      } catch (const std::exception& e) {
        throw base::core::InputError(name, fmt::format("not an image Exiv2 can read: {}", e.what()));
      }
    }
    if (!image) throw base::core::InputError(name, "not an image Exiv2 can read");
    return read_opened(std::move(image), std::move(m), false, {});
  }
  in.seekg(0);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (in.gcount() != static_cast<std::streamsize>(bytes.size())) throw base::core::InputError(name, "read error (file changed while reading?)");
  return read_photo_metadata(std::span<const std::uint8_t>(bytes), name);
}

}  // namespace ave::perception::photo
