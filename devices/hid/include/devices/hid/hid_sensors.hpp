#pragma once
// The HID Sensors usage page (0x20; HID Usage Tables, "Sensors Page", from HUTRR39): which
// sensors a report descriptor declares, how their input reports decode to AVE samples in SI
// units, and how their property feature reports are read and written.
//
// Decoding applies each field's own size, sign and Unit Exponent (value = raw * 10^exp, in the
// field's unit; the layouts really differ: Surface Pro 2 accel is s16 with exponent -3, Surface
// Laptop Studio gyro is s32 with exponent -6). When a field declares no unit, the HID Sensors
// default applies: acceleration in g, angular velocity in deg/s, magnetic flux in milligauss,
// angles in degrees, distances in metres, time in seconds, report interval in milliseconds.
// Physical Minimum/Maximum are not used: sensor hubs state scale through Unit Exponent only.
//
// Vectors stay in the device's own axes, signs as the device reports them (the Windows sensor
// convention: x right, y up along the screen, z out of the screen). Whether an accelerometer
// reports +1 g or -1 g along z lying face up is a property of the device's firmware and belongs
// to the device configuration; nothing here flips signs.
#include "ave/base/core/sensor_samples.hpp"
#include "devices/hid/hid_descriptor.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace ave::devices::hid {

namespace sensor_usage {
inline constexpr std::uint16_t page = 0x20;
// Sensor type collections.
inline constexpr std::uint32_t sensor = 0x200001;
inline constexpr std::uint32_t location_gps = 0x200053;
inline constexpr std::uint32_t accelerometer_3d = 0x200073;
inline constexpr std::uint32_t gyrometer_3d = 0x200076;
inline constexpr std::uint32_t compass_3d = 0x200083;
inline constexpr std::uint32_t inclinometer_3d = 0x200086;
inline constexpr std::uint32_t device_orientation = 0x20008A;
// Data fields (input reports).
inline constexpr std::uint32_t location_altitude_ellipsoid_error = 0x200404;
inline constexpr std::uint32_t location_altitude_ellipsoid = 0x200405;
inline constexpr std::uint32_t location_altitude_sea_level = 0x200407;
inline constexpr std::uint32_t location_error_radius = 0x200409;
inline constexpr std::uint32_t location_geoidal_separation = 0x20040C;
inline constexpr std::uint32_t location_latitude = 0x200413;
inline constexpr std::uint32_t location_longitude = 0x200414;
inline constexpr std::uint32_t acceleration_x = 0x200453;  // y, z follow
inline constexpr std::uint32_t angular_velocity_x = 0x200457;
inline constexpr std::uint32_t tilt_x = 0x20047F;
inline constexpr std::uint32_t quaternion = 0x200483;
inline constexpr std::uint32_t magnetic_flux_x = 0x200485;
inline constexpr std::uint32_t timestamp = 0x200529;
// Properties (feature reports).
inline constexpr std::uint32_t report_interval = 0x20030E;
inline constexpr std::uint32_t reporting_state = 0x200316;
inline constexpr std::uint32_t power_state = 0x200319;
} // namespace sensor_usage

// Selector usages of the Reporting State named array (0x0316).
namespace reporting_state {
inline constexpr std::uint32_t no_events = 0x200840;
inline constexpr std::uint32_t all_events = 0x200841;
inline constexpr std::uint32_t threshold_events = 0x200842;
inline constexpr std::uint32_t no_events_wake = 0x200843;
inline constexpr std::uint32_t all_events_wake = 0x200844;
inline constexpr std::uint32_t threshold_events_wake = 0x200845;
} // namespace reporting_state

// Selector usages of the Power State named array (0x0319).
namespace power_state {
inline constexpr std::uint32_t undefined = 0x200850;
inline constexpr std::uint32_t d0_full_power = 0x200851;
inline constexpr std::uint32_t d1_low_power = 0x200852;
inline constexpr std::uint32_t d2_standby_with_wake = 0x200853;
inline constexpr std::uint32_t d3_sleep_with_wake = 0x200854;
inline constexpr std::uint32_t d4_power_off = 0x200855;
} // namespace power_state

// Bits 12-15 of a sensor usage id: a data-field modifier (0x1452 = change sensitivity of
// acceleration 0x0452). A usage with a non-zero modifier is a property, never a data value.
inline constexpr unsigned sensor_usage_modifier(std::uint32_t usage) { return (usage >> 12) & 0xFu; }

enum class SensorKind : std::uint8_t { accelerometer_3d, gyrometer_3d, compass_3d, inclinometer_3d, device_orientation, location };
const char* to_string(SensorKind kind);

// Where one value sits in a report and how its raw integer becomes an SI value.
struct ScaledField {
  std::uint32_t usage = 0;
  std::uint32_t bit_offset = 0;  // in the payload
  std::uint32_t bit_size = 0;    // 1..64
  bool is_signed = false;
  std::int64_t logical_min = 0, logical_max = 0;
  double scale = 1.0;            // SI value = raw * scale (unit conversion * 10^exponent)
};

// One sensor's input data in one input report.
struct SensorInput {
  SensorKind kind = SensorKind::accelerometer_3d;
  std::uint8_t report_id = 0;
  std::optional<std::size_t> collection;  // index into the descriptor's collections; nullopt when
                                          // the fields sit outside any sensor collection
  std::array<std::optional<ScaledField>, 3> axis;  // x, y, z: m/s², rad/s, µT, or rad (tilt)
  // The four elements of the quaternion field in the order HID sends them: x, y, z, w (real part
  // last, as the Windows sensor stack and Linux's hid-sensor-rotation read it). Unitless.
  std::array<std::optional<ScaledField>, 4> quaternion_xyzw;
  std::optional<ScaledField> latitude_deg, longitude_deg;  // scale gives degrees
  std::optional<ScaledField> altitude_ellipsoid_m, altitude_sea_level_m, geoidal_separation_m;
  std::optional<ScaledField> error_radius_m, altitude_ellipsoid_error_m;
  std::optional<ScaledField> timestamp_ns;  // scale gives nanoseconds
};

// A property of a sensor in a feature report.
struct PropertyField {
  std::uint8_t report_id = 0;
  ScaledField value;                  // report interval: scale gives milliseconds
  std::vector<std::uint32_t> selectors;  // named arrays: the selector usages, in declared order
};

struct SensorProperties {
  std::uint32_t sensor_usage = 0;    // the sensor collection's usage (0x200073 ...)
  std::size_t collection = 0;        // index into the descriptor's collections
  std::optional<PropertyField> report_interval, reporting_state, power_state;
};

// A device orientation (fused) sample: Hamilton, scalar first, as HID defines the rotation
// (CONVENTIONS.md: q rotates body coordinates into the sensor's reference frame).
struct OrientationSample {
  base::core::SampleTime t;
  double w = 1, x = 0, y = 0, z = 0;  // normalised when the raw norm is > 0
};

// An inclinometer sample: tilt angles about x, y, z in radians.
struct InclinationSample {
  base::core::SampleTime t;
  Eigen::Vector3d tilt_rad = Eigen::Vector3d::Zero();
};

using SensorReading = std::variant<base::core::AccelSample, base::core::GyroSample, base::core::MagSample, base::core::GnssFix, OrientationSample, InclinationSample>;

// Property values as read back, or as wanted when writing (an empty optional = leave as is).
struct PropertySettings {
  std::optional<double> report_interval_ms;
  std::optional<std::uint32_t> reporting_state;  // a reporting_state:: selector usage
  std::optional<std::uint32_t> power_state;      // a power_state:: selector usage
};

// A parsed descriptor with its HID sensors. Value type; cheap to move.
class SensorHub {
public:
  // Parses and maps. Throws ave::base::core::InputError (naming `source`) for a malformed descriptor.
  static SensorHub from_descriptor(std::span<const std::uint8_t> bytes, const std::string& source);
  explicit SensorHub(ReportDescriptor descriptor);

  const ReportDescriptor& descriptor() const { return descriptor_; }
  const std::vector<SensorInput>& inputs() const { return inputs_; }
  const std::vector<SensorProperties>& properties() const { return properties_; }
  // Sensors whose fields could not be mapped (e.g. a unit that is not the quantity's), one line each.
  const std::vector<std::string>& warnings() const { return warnings_; }
  bool has_sensors() const { return !inputs_.empty() || !properties_.empty(); }

  // Decodes one input report as read from the device (with its ID byte when the descriptor
  // uses IDs) into samples of every sensor in it; `host_ns` stamps every sample. A sample whose
  // values lie outside their logical range (HID's "no data") is left out. device_ns is the
  // sensor timestamp when the report has one, else 0. Reports of IDs with no sensor give {}.
  // Throws ave::base::core::InputError when the report is shorter than the descriptor says.
  std::vector<SensorReading> decode(std::span<const std::uint8_t> report, std::int64_t host_ns) const;

  // The properties of `sensor` found in `feature_report` (as read with hid_get_feature_report,
  // with its ID byte when IDs are used). Selector values outside the declared list read as
  // nullopt. Throws ave::base::core::InputError when the report is too short.
  PropertySettings read_properties(const SensorProperties& sensor, std::span<const std::uint8_t> feature_report) const;

  // Get-modify-set: a copy of `current` (a feature report as read from the device) with the
  // requested properties written and every other bit left as read. Throws ave::base::core::InputError when
  // `current` is too short or is another report, and std::invalid_argument when a requested
  // property is not in this report, a selector is not one the descriptor lists, or the interval
  // is negative or does not fit the field.
  std::vector<std::uint8_t> write_properties(const SensorProperties& sensor, std::span<const std::uint8_t> current,
                                             const PropertySettings& wanted) const;

  // The feature report IDs that hold any of `sensor`'s properties.
  std::vector<std::uint8_t> property_report_ids(const SensorProperties& sensor) const;

private:
  ReportDescriptor descriptor_;
  std::vector<SensorInput> inputs_;
  std::vector<SensorProperties> properties_;
  std::vector<std::string> warnings_;
};

} // namespace ave::devices::hid
