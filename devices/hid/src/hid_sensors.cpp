#include "devices/hid/hid_sensors.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>
#include <tuple>
#include <utility>

namespace ave::devices::hid {

const char* to_string(SensorKind kind) {
  switch (kind) {
    case SensorKind::accelerometer_3d: return "accelerometer 3D";
    case SensorKind::gyrometer_3d: return "gyrometer 3D";
    case SensorKind::compass_3d: return "compass 3D";
    case SensorKind::inclinometer_3d: return "inclinometer 3D";
    case SensorKind::device_orientation: return "device orientation";
    case SensorKind::location: return "location";
  }
  return "?";
}

namespace {

namespace su = sensor_usage;

// HID unit codes as the HID Sensors usage tables write them (the byte pairs after Unit(0x66)
// read little-endian), plus the deprecated one-byte sensor unit codes that do not collide with
// them.
constexpr std::uint32_t unit_none = 0;
constexpr std::uint32_t unit_m_s2 = 0xE011;
constexpr std::uint32_t unit_deg = 0x14;
constexpr std::uint32_t unit_rad = 0x12;
constexpr std::uint32_t unit_deg_s = 0xF014;
constexpr std::uint32_t unit_rad_s = 0xF012;
constexpr std::uint32_t unit_gauss = 0x00F0E101;
constexpr std::uint32_t unit_cm = 0x11;
constexpr std::uint32_t unit_second = 0x1001;
constexpr std::uint32_t deprecated_meter = 0x08;
constexpr std::uint32_t deprecated_m_s2 = 0x09;
constexpr std::uint32_t deprecated_deg_s = 0x15;
constexpr std::uint32_t deprecated_ms = 0x19;
constexpr std::uint32_t deprecated_g = 0x1A;
constexpr std::uint32_t deprecated_mgauss = 0x1C;

constexpr double standard_gravity = 9.80665;
constexpr double deg_to_rad = std::numbers::pi / 180.0;

enum class Quantity { acceleration, angular_velocity, magnetic_flux, angle_rad, angle_deg, distance, unitless, time_ns, interval_ms };

const char* quantity_name(Quantity q) {
  switch (q) {
    case Quantity::acceleration: return "an acceleration";
    case Quantity::angular_velocity: return "an angular velocity";
    case Quantity::magnetic_flux: return "a magnetic flux density";
    case Quantity::angle_rad: case Quantity::angle_deg: return "an angle";
    case Quantity::distance: return "a distance";
    case Quantity::unitless: return "unitless";
    case Quantity::time_ns: case Quantity::interval_ms: return "a time";
  }
  return "?";
}

// The factor from one unit of `unit` to AVE's unit for `q`; nullopt when `unit` is not a unit of q.
std::optional<double> unit_factor(Quantity q, std::uint32_t unit) {
  switch (q) {
    case Quantity::acceleration:  // to m/s²; default g
      if (unit == unit_none || unit == deprecated_g) return standard_gravity;
      if (unit == unit_m_s2 || unit == deprecated_m_s2) return 1.0;
      return std::nullopt;
    case Quantity::angular_velocity:  // to rad/s; default deg/s
      if (unit == unit_none || unit == unit_deg_s || unit == deprecated_deg_s) return deg_to_rad;
      if (unit == unit_rad_s) return 1.0;
      return std::nullopt;
    case Quantity::magnetic_flux:  // to µT; default milligauss
      if (unit == unit_none || unit == deprecated_mgauss) return 0.1;
      if (unit == unit_gauss) return 100.0;
      return std::nullopt;
    case Quantity::angle_rad:  // to rad; default degrees
      if (unit == unit_none || unit == unit_deg) return deg_to_rad;
      if (unit == unit_rad) return 1.0;
      return std::nullopt;
    case Quantity::angle_deg:  // to degrees (latitude/longitude); default degrees
      if (unit == unit_none || unit == unit_deg) return 1.0;
      if (unit == unit_rad) return 180.0 / std::numbers::pi;
      return std::nullopt;
    case Quantity::distance:  // to m; default m
      if (unit == unit_none || unit == deprecated_meter) return 1.0;
      if (unit == unit_cm) return 0.01;
      return std::nullopt;
    case Quantity::unitless:
      if (unit == unit_none) return 1.0;
      return std::nullopt;
    case Quantity::time_ns:  // to ns; default seconds (as the kernel's hid-sensor-attributes reads it)
      if (unit == unit_none || unit == unit_second) return 1e9;
      if (unit == deprecated_ms) return 1e6;
      return std::nullopt;
    case Quantity::interval_ms:  // to ms; default ms
      if (unit == unit_none || unit == deprecated_ms) return 1.0;
      if (unit == unit_second) return 1000.0;
      return std::nullopt;
  }
  return std::nullopt;
}

std::optional<SensorKind> kind_of_collection(std::uint32_t usage) {
  switch (usage) {
    case su::accelerometer_3d: return SensorKind::accelerometer_3d;
    case su::gyrometer_3d: return SensorKind::gyrometer_3d;
    case su::compass_3d: return SensorKind::compass_3d;
    case su::inclinometer_3d: return SensorKind::inclinometer_3d;
    case su::device_orientation: return SensorKind::device_orientation;
    default: break;
  }
  if (usage >= 0x200051 && usage <= 0x200057) return SensorKind::location;  // broadcast .. triangulation
  return std::nullopt;
}

bool is_sensor_type_usage(std::uint32_t usage) {
  return usage_page_of(usage) == su::page && usage_id_of(usage) >= 0x10 && usage_id_of(usage) <= 0xFF;
}

// The innermost sensor-type collection a field lies in.
std::optional<CollectionLevel> sensor_collection_of(const Field& f) {
  for (auto it = f.collection_path.rbegin(); it != f.collection_path.rend(); ++it) {
    if (is_sensor_type_usage(it->usage)) return *it;
  }
  return std::nullopt;
}

enum class Role { axis0, axis1, axis2, quat, latitude, longitude, alt_ellipsoid, alt_msl, geoid_sep, error_radius, alt_error, timestamp };

struct RoleInfo {
  SensorKind kind;
  Role role;
  Quantity quantity;
};

// The data field a usage names, with the sensor kind it implies. Modifier usages never match.
std::optional<RoleInfo> role_of(std::uint32_t usage) {
  if (usage_page_of(usage) != su::page || sensor_usage_modifier(usage) != 0) return std::nullopt;
  auto axis = [](std::uint32_t u, std::uint32_t x, SensorKind k, Quantity q) -> std::optional<RoleInfo> {
    if (u >= x && u <= x + 2) return RoleInfo{k, static_cast<Role>(u - x), q};
    return std::nullopt;
  };
  if (auto r = axis(usage, su::acceleration_x, SensorKind::accelerometer_3d, Quantity::acceleration)) return r;
  if (auto r = axis(usage, su::angular_velocity_x, SensorKind::gyrometer_3d, Quantity::angular_velocity)) return r;
  if (auto r = axis(usage, su::magnetic_flux_x, SensorKind::compass_3d, Quantity::magnetic_flux)) return r;
  if (auto r = axis(usage, su::tilt_x, SensorKind::inclinometer_3d, Quantity::angle_rad)) return r;
  switch (usage) {
    case su::quaternion: return RoleInfo{SensorKind::device_orientation, Role::quat, Quantity::unitless};
    case su::location_latitude: return RoleInfo{SensorKind::location, Role::latitude, Quantity::angle_deg};
    case su::location_longitude: return RoleInfo{SensorKind::location, Role::longitude, Quantity::angle_deg};
    case su::location_altitude_ellipsoid: return RoleInfo{SensorKind::location, Role::alt_ellipsoid, Quantity::distance};
    case su::location_altitude_sea_level: return RoleInfo{SensorKind::location, Role::alt_msl, Quantity::distance};
    case su::location_geoidal_separation: return RoleInfo{SensorKind::location, Role::geoid_sep, Quantity::distance};
    case su::location_error_radius: return RoleInfo{SensorKind::location, Role::error_radius, Quantity::distance};
    case su::location_altitude_ellipsoid_error: return RoleInfo{SensorKind::location, Role::alt_error, Quantity::distance};
    default: return std::nullopt;
  }
}

double pow10(int e) { return std::pow(10.0, static_cast<double>(e)); }

ScaledField scaled(const Field& f, std::uint32_t element, std::uint32_t usage, double factor) {
  ScaledField s;
  s.usage = usage;
  s.bit_offset = f.element_bit_offset(element);
  s.bit_size = f.bit_size;
  s.is_signed = f.is_signed;
  s.logical_min = f.logical_min;
  s.logical_max = f.logical_max;
  s.scale = factor * pow10(f.unit_exponent);
  return s;
}

struct Group {
  SensorInput input;
  std::vector<std::string> problems;
  bool quat_overflow = false;
  std::size_t quat_count = 0;
};

std::optional<std::int64_t> read_scaled_raw(const ScaledField& s, std::span<const std::uint8_t> payload) {
  auto raw = extract_bits(payload, s.bit_offset, s.bit_size);
  if (!raw) return std::nullopt;
  return s.is_signed ? sign_extend(*raw, s.bit_size) : static_cast<std::int64_t>(*raw);
}

bool in_logical_range(const ScaledField& s, std::int64_t raw) {
  // HID logical limits are 32-bit data: they cannot bound a wider field (64-bit timestamps).
  if (s.bit_size > 32) return true;
  if (s.logical_min >= s.logical_max) return true;  // no usable range declared
  return raw >= s.logical_min && raw <= s.logical_max;
}

std::string describe(const SensorInput& in) {
  return fmt::format("{} in input report {}{}", to_string(in.kind), in.report_id,
                     in.collection ? "" : " (outside any sensor collection)");
}

} // namespace

SensorHub SensorHub::from_descriptor(std::span<const std::uint8_t> bytes, const std::string& source) {
  return SensorHub(parse_report_descriptor(bytes, source));
}

SensorHub::SensorHub(ReportDescriptor descriptor) : descriptor_(std::move(descriptor)) {
  // --- inputs: group data fields by (report, sensor collection or kind when outside one) ---
  using Key = std::tuple<std::uint8_t, SensorKind, std::size_t>;  // collection index, or SIZE_MAX
  constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  std::map<Key, Group> groups;
  std::vector<Key> order;
  // Timestamps per (report, collection index or none).
  std::map<std::pair<std::uint8_t, std::size_t>, ScaledField> timestamps;
  std::vector<std::string> timestamp_problems;

  for (const auto& report : descriptor_.reports) {
    if (report.type != ReportType::input) continue;
    for (const auto& f : report.fields) {
      if (f.is_constant() || !f.is_variable() || f.usages.empty()) continue;
      const auto sc = sensor_collection_of(f);
      const std::optional<SensorKind> coll_kind = sc ? kind_of_collection(sc->usage) : std::nullopt;
      for (std::uint32_t e = 0; e < f.count; ++e) {
        const std::uint32_t usage = f.usage_of_element(e);
        if (usage == su::timestamp) {
          const auto factor = unit_factor(Quantity::time_ns, f.unit);
          if (!factor || f.bit_size > 64) {
            timestamp_problems.push_back(fmt::format("timestamp in input report {} has unit 0x{:X} / {} bits; ignored", f.report_id, f.unit, f.bit_size));
            continue;
          }
          timestamps.emplace(std::pair{f.report_id, sc ? sc->index : none}, scaled(f, e, usage, *factor));
          continue;
        }
        const auto role = role_of(usage);
        if (!role) continue;
        if (sc) {
          // Inside a sensor collection only the collection's own data fields count.
          if (!coll_kind || *coll_kind != role->kind) continue;
        }
        const Key key{f.report_id, role->kind, sc ? sc->index : none};
        auto [it, inserted] = groups.try_emplace(key);
        Group& g = it->second;
        if (inserted) {
          order.push_back(key);
          g.input.kind = role->kind;
          g.input.report_id = f.report_id;
          if (sc) g.input.collection = sc->index;
        }
        const auto factor = unit_factor(role->quantity, f.unit);
        if (!factor) {
          g.problems.push_back(fmt::format("usage 0x{:06X} has unit 0x{:X}, which is not {}", usage, f.unit, quantity_name(role->quantity)));
          continue;
        }
        if (f.bit_size > 64) {
          g.problems.push_back(fmt::format("usage 0x{:06X} is {} bits wide (at most 64 are decoded)", usage, f.bit_size));
          continue;
        }
        const ScaledField s = scaled(f, e, usage, *factor);
        auto& in = g.input;
        switch (role->role) {
          case Role::axis0: case Role::axis1: case Role::axis2:
            in.axis[static_cast<std::size_t>(role->role)] = s;
            break;
          case Role::quat:
            if (g.quat_count < 4) {
              in.quaternion_xyzw[g.quat_count] = s;
            } else {
              g.quat_overflow = true;
            }
            ++g.quat_count;
            break;
          case Role::latitude: in.latitude_deg = s; break;
          case Role::longitude: in.longitude_deg = s; break;
          case Role::alt_ellipsoid: in.altitude_ellipsoid_m = s; break;
          case Role::alt_msl: in.altitude_sea_level_m = s; break;
          case Role::geoid_sep: in.geoidal_separation_m = s; break;
          case Role::error_radius: in.error_radius_m = s; break;
          case Role::alt_error: in.altitude_ellipsoid_error_m = s; break;
          case Role::timestamp: break;
        }
      }
    }
  }
  for (auto& p : timestamp_problems) warnings_.push_back(descriptor_.source + ": " + p);

  for (const auto& key : order) {
    Group& g = groups.at(key);
    auto& in = g.input;
    // Missing fields are only worth saying when no field was refused outright.
    if (g.problems.empty()) switch (in.kind) {
      case SensorKind::accelerometer_3d: case SensorKind::gyrometer_3d: case SensorKind::compass_3d:
      case SensorKind::inclinometer_3d:
        if (!in.axis[0] || !in.axis[1] || !in.axis[2]) g.problems.push_back("does not declare all of x, y and z");
        break;
      case SensorKind::device_orientation:
        if (g.quat_count != 4) g.problems.push_back(fmt::format("quaternion has {} elements, not 4", g.quat_count));
        break;
      case SensorKind::location:
        if (!in.latitude_deg || !in.longitude_deg) g.problems.push_back("does not declare both latitude and longitude");
        break;
    }
    if (!g.problems.empty()) {
      std::string why;
      for (const auto& p : g.problems) why += (why.empty() ? "" : "; ") + p;
      warnings_.push_back(fmt::format("{}: {}: {}; not decoded", descriptor_.source, describe(in), why));
      continue;
    }
    auto ts = timestamps.find({in.report_id, in.collection ? *in.collection : none});
    if (ts != timestamps.end()) in.timestamp_ns = ts->second;
    inputs_.push_back(std::move(in));
  }

  // --- properties: feature fields of each sensor collection ---
  std::map<std::size_t, std::size_t> prop_index;  // collection -> properties_ index
  auto props_for = [&](const CollectionLevel& c) -> SensorProperties& {
    auto it = prop_index.find(c.index);
    if (it == prop_index.end()) {
      SensorProperties p;
      p.sensor_usage = c.usage;
      p.collection = c.index;
      properties_.push_back(p);
      it = prop_index.emplace(c.index, properties_.size() - 1).first;
    }
    return properties_[it->second];
  };
  constexpr std::uint64_t max_selectors = 64;
  auto standard_selectors = [](std::uint32_t property) {
    const std::uint32_t first = property == su::reporting_state ? reporting_state::no_events : power_state::undefined;
    std::vector<std::uint32_t> s;
    for (std::uint32_t i = 0; i < 6; ++i) s.push_back(first + i);
    return s;
  };
  for (const auto& report : descriptor_.reports) {
    if (report.type != ReportType::feature) continue;
    for (const auto& f : report.fields) {
      if (f.is_constant() || f.bit_size > 64) continue;
      const auto sc = sensor_collection_of(f);
      if (!sc) continue;
      if (f.is_variable()) {
        for (std::uint32_t e = 0; e < f.count; ++e) {
          const std::uint32_t usage = f.usage_of_element(e);
          if (usage == su::report_interval) {
            const auto factor = unit_factor(Quantity::interval_ms, f.unit);
            if (!factor) {
              warnings_.push_back(fmt::format("{}: report interval in feature report {} has unit 0x{:X}; ignored", descriptor_.source, f.report_id, f.unit));
              continue;
            }
            props_for(*sc).report_interval = PropertyField{f.report_id, scaled(f, e, usage, *factor), {}};
          } else if (usage == su::reporting_state || usage == su::power_state) {
            // Declared as a plain value: the selectors are the standard ones, in standard order.
            PropertyField p{f.report_id, scaled(f, e, usage, 1.0), standard_selectors(usage)};
            (usage == su::reporting_state ? props_for(*sc).reporting_state : props_for(*sc).power_state) = std::move(p);
          }
        }
      } else {
        const std::uint32_t property = f.innermost_collection_usage();
        if (property != su::reporting_state && property != su::power_state) continue;
        PropertyField p{f.report_id, scaled(f, 0, property, 1.0), {}};
        if (f.declared_usage_count() > max_selectors) {
          warnings_.push_back(fmt::format("{}: property 0x{:06X} lists {} selectors; ignored", descriptor_.source, property, f.declared_usage_count()));
          continue;
        }
        for (const auto& r : f.usages) {
          for (std::uint64_t u = r.first; u <= r.last; ++u) p.selectors.push_back(static_cast<std::uint32_t>(u));
        }
        (property == su::reporting_state ? props_for(*sc).reporting_state : props_for(*sc).power_state) = std::move(p);
      }
    }
  }
  // Collections with no property we handle are of no use to a caller.
  std::erase_if(properties_, [](const SensorProperties& p) { return !p.report_interval && !p.reporting_state && !p.power_state; });
}

std::vector<SensorReading> SensorHub::decode(std::span<const std::uint8_t> report, std::int64_t host_ns) const {
  std::vector<SensorReading> out;
  const auto split = split_report(descriptor_, report);
  if (!split) throw base::core::InputError(descriptor_.source, "empty input report");
  auto need = [&](const ScaledField& s) -> std::int64_t {
    auto raw = read_scaled_raw(s, split->payload);
    if (!raw) {
      throw base::core::InputError(descriptor_.source,
                       fmt::format("input report {} is {} bytes, too short for usage 0x{:06X} at bits {}..{}", split->id,
                                   report.size(), s.usage, s.bit_offset, s.bit_offset + s.bit_size - 1));
    }
    return *raw;
  };
  auto value = [&](const ScaledField& s, bool& valid) {
    const std::int64_t raw = need(s);
    if (!in_logical_range(s, raw)) valid = false;
    return static_cast<double>(raw) * s.scale;
  };
  for (const auto& in : inputs_) {
    if (in.report_id != split->id) continue;
    base::core::SampleTime t;
    t.host_ns = host_ns;
    bool valid = true;
    if (in.timestamp_ns) {
      bool ts_valid = true;
      const double ns = value(*in.timestamp_ns, ts_valid);
      if (ts_valid && std::isfinite(ns) && std::abs(ns) < 9.2e18) t.device_ns = std::llround(ns);
    }
    switch (in.kind) {
      case SensorKind::accelerometer_3d: case SensorKind::gyrometer_3d: case SensorKind::compass_3d:
      case SensorKind::inclinometer_3d: {
        const Eigen::Vector3d v(value(*in.axis[0], valid), value(*in.axis[1], valid), value(*in.axis[2], valid));
        if (!valid) break;
        if (in.kind == SensorKind::accelerometer_3d) out.emplace_back(base::core::AccelSample{t, v});
        if (in.kind == SensorKind::gyrometer_3d) out.emplace_back(base::core::GyroSample{t, v});
        if (in.kind == SensorKind::compass_3d) out.emplace_back(base::core::MagSample{t, v});
        if (in.kind == SensorKind::inclinometer_3d) out.emplace_back(InclinationSample{t, v});
        break;
      }
      case SensorKind::device_orientation: {
        const double x = value(*in.quaternion_xyzw[0], valid), y = value(*in.quaternion_xyzw[1], valid);
        const double z = value(*in.quaternion_xyzw[2], valid), w = value(*in.quaternion_xyzw[3], valid);
        if (!valid) break;
        OrientationSample o{t, w, x, y, z};
        const double n = std::sqrt(w * w + x * x + y * y + z * z);
        if (n <= 0) break;  // a zero quaternion carries no orientation
        o.w /= n; o.x /= n; o.y /= n; o.z /= n;
        out.emplace_back(o);
        break;
      }
      case SensorKind::location: {
        base::core::GnssFix fix;
        fix.t = t;
        fix.lat_deg = value(*in.latitude_deg, valid);
        fix.lon_deg = value(*in.longitude_deg, valid);
        if (!valid || std::abs(fix.lat_deg) > 90 || std::abs(fix.lon_deg) > 180) break;
        constexpr double unknown = std::numeric_limits<double>::quiet_NaN();
        auto optional_value = [&](const std::optional<ScaledField>& s) {
          if (!s) return unknown;
          bool ok = true;
          const double v = value(*s, ok);
          return ok ? v : unknown;
        };
        fix.h_ellipsoid_m = optional_value(in.altitude_ellipsoid_m);
        if (std::isnan(fix.h_ellipsoid_m)) {
          // h = H + N when the receiver gives the geoid separation with its sea-level altitude.
          fix.h_ellipsoid_m = optional_value(in.altitude_sea_level_m) + optional_value(in.geoidal_separation_m);
        }
        fix.horizontal_accuracy_m = optional_value(in.error_radius_m);
        fix.vertical_accuracy_m = optional_value(in.altitude_ellipsoid_error_m);
        out.emplace_back(fix);
        break;
      }
    }
  }
  return out;
}

namespace {

std::int64_t read_property_raw(const ReportDescriptor& d, const PropertyField& p, std::span<const std::uint8_t> payload) {
  auto raw = read_scaled_raw(p.value, payload);
  if (!raw) {
    throw base::core::InputError(d.source, fmt::format("feature report {} is too short for property 0x{:06X} at bits {}..{}", p.report_id,
                                           p.value.usage, p.value.bit_offset, p.value.bit_offset + p.value.bit_size - 1));
  }
  return *raw;
}

std::optional<std::uint32_t> selector_of(const PropertyField& p, std::int64_t raw) {
  const std::int64_t index = raw - p.value.logical_min;
  if (index < 0 || index >= static_cast<std::int64_t>(p.selectors.size())) return std::nullopt;
  return p.selectors[static_cast<std::size_t>(index)];
}

} // namespace

std::vector<std::uint8_t> SensorHub::property_report_ids(const SensorProperties& sensor) const {
  std::vector<std::uint8_t> ids;
  for (const auto* p : {&sensor.report_interval, &sensor.reporting_state, &sensor.power_state}) {
    if (*p && std::find(ids.begin(), ids.end(), (*p)->report_id) == ids.end()) ids.push_back((*p)->report_id);
  }
  return ids;
}

PropertySettings SensorHub::read_properties(const SensorProperties& sensor, std::span<const std::uint8_t> feature_report) const {
  PropertySettings out;
  const auto split = split_report(descriptor_, feature_report);
  if (!split) throw base::core::InputError(descriptor_.source, "empty feature report");
  if (sensor.report_interval && sensor.report_interval->report_id == split->id) {
    out.report_interval_ms = static_cast<double>(read_property_raw(descriptor_, *sensor.report_interval, split->payload)) *
                             sensor.report_interval->value.scale;
  }
  if (sensor.reporting_state && sensor.reporting_state->report_id == split->id) {
    out.reporting_state = selector_of(*sensor.reporting_state, read_property_raw(descriptor_, *sensor.reporting_state, split->payload));
  }
  if (sensor.power_state && sensor.power_state->report_id == split->id) {
    out.power_state = selector_of(*sensor.power_state, read_property_raw(descriptor_, *sensor.power_state, split->payload));
  }
  return out;
}

std::vector<std::uint8_t> SensorHub::write_properties(const SensorProperties& sensor, std::span<const std::uint8_t> current,
                                                      const PropertySettings& wanted) const {
  const auto split = split_report(descriptor_, current);
  if (!split) throw base::core::InputError(descriptor_.source, "empty feature report");
  const std::uint8_t id = split->id;
  const Report* report = descriptor_.find(ReportType::feature, id);
  if (!report) throw base::core::InputError(descriptor_.source, fmt::format("feature report {} is not in the descriptor", id));
  if (split->payload.size() < report->payload_bytes()) {
    throw base::core::InputError(descriptor_.source, fmt::format("feature report {} is {} bytes, the descriptor says {}", id,
                                                     current.size(), descriptor_.wire_bytes(*report)));
  }
  std::vector<std::uint8_t> out(current.begin(), current.end());
  std::span<std::uint8_t> payload(out);
  if (descriptor_.uses_report_ids) payload = payload.subspan(1);
  auto place = [&](const std::optional<PropertyField>& p, const char* what, std::int64_t raw) {
    if (!p || p->report_id != id) throw std::invalid_argument(fmt::format("{}: this sensor has no {} in feature report {}", descriptor_.source, what, id));
    const auto& v = p->value;
    const bool fits = v.logical_min < v.logical_max ? (raw >= v.logical_min && raw <= v.logical_max) : true;
    const bool fits_bits = v.bit_size >= 64 ||
                           (v.is_signed ? (raw >= -(std::int64_t{1} << (v.bit_size - 1)) && raw < (std::int64_t{1} << (v.bit_size - 1)))
                                        : (raw >= 0 && raw < (std::int64_t{1} << v.bit_size)));
    if (!fits || !fits_bits) throw std::invalid_argument(fmt::format("{}: {} value {} does not fit its field", descriptor_.source, what, raw));
    insert_bits(payload, v.bit_offset, v.bit_size, static_cast<std::uint64_t>(raw));
  };
  auto selector_raw = [&](const std::optional<PropertyField>& p, const char* what, std::uint32_t selector) -> std::int64_t {
    if (!p) throw std::invalid_argument(fmt::format("{}: this sensor has no {}", descriptor_.source, what));
    const auto it = std::find(p->selectors.begin(), p->selectors.end(), selector);
    if (it == p->selectors.end()) {
      throw std::invalid_argument(fmt::format("{}: {} selector 0x{:06X} is not one the descriptor lists", descriptor_.source, what, selector));
    }
    return p->value.logical_min + (it - p->selectors.begin());
  };
  if (wanted.report_interval_ms) {
    const double ms = *wanted.report_interval_ms;
    if (!sensor.report_interval) throw std::invalid_argument(descriptor_.source + ": this sensor has no report interval");
    if (!(ms >= 0) || !std::isfinite(ms)) throw std::invalid_argument(fmt::format("{}: report interval {} ms is not >= 0", descriptor_.source, ms));
    const double raw = std::round(ms / sensor.report_interval->value.scale);
    if (raw > 9.2e18) throw std::invalid_argument(fmt::format("{}: report interval {} ms does not fit its field", descriptor_.source, ms));
    place(sensor.report_interval, "report interval", static_cast<std::int64_t>(raw));
  }
  if (wanted.reporting_state) {
    place(sensor.reporting_state, "reporting state", selector_raw(sensor.reporting_state, "reporting state", *wanted.reporting_state));
  }
  if (wanted.power_state) {
    place(sensor.power_state, "power state", selector_raw(sensor.power_state, "power state", *wanted.power_state));
  }
  return out;
}

} // namespace ave::devices::hid
