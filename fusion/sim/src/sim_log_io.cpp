#include "fusion/sim/sim_log_io.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <charconv>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string_view>
#include <system_error>

// JSON for Eigen's fixed-size vectors and matrices: arrays (a matrix row by row).
namespace nlohmann {
template <>
struct adl_serializer<Eigen::Vector3d> {
  static void to_json(json& j, const Eigen::Vector3d& v) { j = json::array({v.x(), v.y(), v.z()}); }
  static void from_json(const json& j, Eigen::Vector3d& v) {
    if (!j.is_array() || j.size() != 3) throw std::invalid_argument("expected an array of 3 numbers");
    for (int i = 0; i < 3; ++i) v[i] = j.at(static_cast<std::size_t>(i)).get<double>();
  }
};
template <>
struct adl_serializer<Eigen::Matrix3d> {
  static void to_json(json& j, const Eigen::Matrix3d& m) {
    j = json::array();
    for (int r = 0; r < 3; ++r) j.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  }
  static void from_json(const json& j, Eigen::Matrix3d& m) {
    if (!j.is_array() || j.size() != 3) throw std::invalid_argument("expected a 3x3 array");
    for (int r = 0; r < 3; ++r) {
      const json& row = j.at(static_cast<std::size_t>(r));
      if (!row.is_array() || row.size() != 3) throw std::invalid_argument("expected a 3x3 array");
      for (int c = 0; c < 3; ++c) m(r, c) = row.at(static_cast<std::size_t>(c)).get<double>();
    }
  }
};
} // namespace nlohmann

namespace ave::fusion::sim {

using nlohmann::json;

NLOHMANN_JSON_SERIALIZE_ENUM(Scenario, {{Scenario::stationary, "stationary"},
                                        {Scenario::walk, "walk"},
                                        {Scenario::pan, "pan"},
                                        {Scenario::vehicle, "vehicle"}})
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(TimeWindow, start_s, duration_s)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(GyroOptions, rate_hz, noise_density_rad_s_sqrt_hz, bias_random_walk_rad_s2_sqrt_hz,
                                   bias_instability_rad_s, bias_correlation_time_s, turn_on_bias_sigma_rad_s,
                                   scale_factor_sigma, misalignment_sigma_rad, quantization_rad_s, saturation_rad_s)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(AccelOptions, rate_hz, noise_density_m_s2_sqrt_hz, bias_random_walk_m_s3_sqrt_hz,
                                   bias_instability_m_s2, bias_correlation_time_s, turn_on_bias_sigma_m_s2,
                                   scale_factor_sigma, misalignment_sigma_rad, quantization_m_s2, saturation_m_s2)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(InertialErrors, turn_on_bias, transform)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(MagDisturbance, start_s, duration_s, ramp_s, field_W_uT)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(MagOptions, rate_hz, noise_sigma_uT, hard_iron_sigma_uT, soft_iron_diagonal_sigma,
                                   soft_iron_off_diagonal_sigma, quantization_uT, saturation_uT, random_disturbances,
                                   disturbances)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(MagErrors, hard_iron_uT, soft_iron)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(GnssOptions, rate_hz, horizontal_white_sigma_m, vertical_white_sigma_m,
                                   horizontal_correlated_sigma_m, vertical_correlated_sigma_m, correlation_time_s,
                                   velocity_sigma_m_s, report_velocity, reported_accuracy_scale, outages)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(CameraOptions, fps, exposure_s, start_jitter_sigma_s, timestamp_noise_sigma_s,
                                   first_frame_s)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ClockOptions, host_epoch_ns, device_epoch_ns, drift_ppm_sigma)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(DeliveryOptions, latency_s, jitter_mean_s, burst_rate_hz, burst_mean_duration_s)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SimTruthParameters, gravity_m_s2, grid_convergence_rad, geoid_undulation_m,
                                   earth_field_enu_uT, earth_field_W_uT, earth_rate_W_rad_s, gyro, accel, mag, mag_disturbances,
                                   clock_drift_ppm, device_epoch_ns, host_epoch_ns)

namespace {

constexpr int kFormatVersion = 1;

json options_to_json(const SimOptions& o) {
  return json{{"scenario", o.scenario},
              {"duration_s", o.duration_s},
              {"seed", o.seed},
              {"anchor", {{"lat_deg", o.anchor.lat_deg}, {"lon_deg", o.anchor.lon_deg}}},
              {"start_W_m", o.start_W_m},
              {"earth_field_from_wmm", o.earth_field_from_wmm},
              {"decimal_year", o.decimal_year},
              {"earth_field_enu_uT", o.earth_field_enu_uT},
              {"earth_rotation", o.earth_rotation},
              {"geoid_grid", o.geoid_grid.string()},
              {"gyro", o.gyro},
              {"accel", o.accel},
              {"mag", o.mag},
              {"gnss", o.gnss},
              {"camera", o.camera},
              {"clock", o.clock},
              {"imu_delivery", o.imu_delivery},
              {"mag_delivery", o.mag_delivery},
              {"gnss_delivery", o.gnss_delivery},
              {"camera_delivery", o.camera_delivery}};
}

SimOptions options_from_json(const json& j) {
  SimOptions o;
  j.at("scenario").get_to(o.scenario);
  j.at("duration_s").get_to(o.duration_s);
  j.at("seed").get_to(o.seed);
  j.at("anchor").at("lat_deg").get_to(o.anchor.lat_deg);
  j.at("anchor").at("lon_deg").get_to(o.anchor.lon_deg);
  j.at("start_W_m").get_to(o.start_W_m);
  j.at("earth_field_from_wmm").get_to(o.earth_field_from_wmm);
  j.at("decimal_year").get_to(o.decimal_year);
  j.at("earth_field_enu_uT").get_to(o.earth_field_enu_uT);
  j.at("earth_rotation").get_to(o.earth_rotation);
  o.geoid_grid = j.at("geoid_grid").get<std::string>();
  j.at("gyro").get_to(o.gyro);
  j.at("accel").get_to(o.accel);
  j.at("mag").get_to(o.mag);
  j.at("gnss").get_to(o.gnss);
  j.at("camera").get_to(o.camera);
  j.at("clock").get_to(o.clock);
  j.at("imu_delivery").get_to(o.imu_delivery);
  j.at("mag_delivery").get_to(o.mag_delivery);
  j.at("gnss_delivery").get_to(o.gnss_delivery);
  j.at("camera_delivery").get_to(o.camera_delivery);
  return o;
}

// ---- CSV layout: one header per file, shared by the writer and the reader -------------------

constexpr std::string_view kGyroHeader = "device_ns,host_ns,wx_rad_s,wy_rad_s,wz_rad_s";
constexpr std::string_view kAccelHeader = "device_ns,host_ns,fx_m_s2,fy_m_s2,fz_m_s2";
constexpr std::string_view kMagHeader = "device_ns,host_ns,mx_uT,my_uT,mz_uT";
constexpr std::string_view kGnssHeader =
    "device_ns,host_ns,lat_deg,lon_deg,h_ellipsoid_m,horizontal_accuracy_m,vertical_accuracy_m,"
    "ve_m_s,vn_m_s,vu_m_s,speed_accuracy_m_s";
constexpr std::string_view kFramesHeader =
    "frame_id,exposure_start_device_ns,exposure_start_host_ns,exposure_ns,true_mid_exposure_ns";
constexpr std::string_view kTruthHeader =
    "true_ns,device_ns,px_m,py_m,pz_m,vx_m_s,vy_m_s,vz_m_s,ax_m_s2,ay_m_s2,az_m_s2,qw,qx,qy,qz,"
    "wx_rad_s,wy_rad_s,wz_rad_s,bgx_rad_s,bgy_rad_s,bgz_rad_s,bax_m_s2,bay_m_s2,baz_m_s2";

using Buffer = fmt::memory_buffer;

void put_vec(Buffer& b, const Eigen::Vector3d& v) { fmt::format_to(std::back_inserter(b), ",{},{},{}", v.x(), v.y(), v.z()); }

// Splits one file into lines and fields, and reports errors by file and line.
class CsvFile {
public:
  CsvFile(std::filesystem::path path, std::string_view header, std::size_t columns)
      : path_(std::move(path)), columns_(columns) {
    std::ifstream in(path_, std::ios::binary);
    if (!in) throw base::core::InputError(path_.string(), "cannot open");
    std::ostringstream ss;
    ss << in.rdbuf();
    text_ = ss.str();
    if (text_.empty()) throw base::core::InputError(path_.string(), "empty file (no header)");
    if (text_.back() != '\n') throw base::core::InputError(path_.string(), "truncated: the last line has no newline");
    std::string_view first;
    if (!next_line(first)) throw base::core::InputError(path_.string(), "no header");
    if (first != header) throw base::core::InputError(path_.string(), "line 1: expected the header '" + std::string(header) + "'");
  }

  // Advances to the next data row; false at the end of the file.
  bool next_row() {
    std::string_view line;
    if (!next_line(line)) return false;
    fields_.clear();
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = line.find(',', start);
      fields_.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (fields_.size() != columns_)
      fail(fmt::format("expected {} columns, found {}", columns_, fields_.size()));
    ++rows_;
    return true;
  }

  std::int64_t i64(std::size_t col) const { return parse<std::int64_t>(col); }
  std::uint64_t u64(std::size_t col) const { return parse<std::uint64_t>(col); }
  double f64(std::size_t col) const { return parse<double>(col); }
  bool empty(std::size_t col) const { return fields_[col].empty(); }
  Eigen::Vector3d vec(std::size_t col) const { return {f64(col), f64(col + 1), f64(col + 2)}; }
  std::size_t rows() const { return rows_; }
  const std::filesystem::path& path() const { return path_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw base::core::InputError(path_.string(), fmt::format("line {}: {}", line_no_, what));
  }

private:
  bool next_line(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t nl = text_.find('\n', pos_);
    line = std::string_view(text_).substr(pos_, nl - pos_);
    pos_ = nl + 1;
    ++line_no_;
    return true;
  }

  template <typename T>
  T parse(std::size_t col) const {
    const std::string_view f = fields_[col];
    T value{};
    const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
    if (ec != std::errc() || ptr != f.data() + f.size() || f.empty())
      fail(fmt::format("column {}: '{}' is not a valid number", col + 1, f));
    return value;
  }

  std::filesystem::path path_;
  std::size_t columns_;
  std::string text_;
  std::size_t pos_ = 0;
  std::size_t line_no_ = 0;
  std::size_t rows_ = 0;
  std::vector<std::string_view> fields_;
};

std::size_t count_columns(std::string_view header) {
  return static_cast<std::size_t>(std::count(header.begin(), header.end(), ',')) + 1;
}

void check_count(const CsvFile& f, const json& counts, const char* key) {
  const auto expected = counts.at(key).get<std::size_t>();
  if (f.rows() != expected)
    throw base::core::InputError(f.path().string(), fmt::format("{} rows, but meta.json announces {} (truncated?)", f.rows(), expected));
}

// gyro, accel and mag share one layout: device_ns, host_ns, then one body-frame vector.
template <class Sample>
void read_vector_stream(const std::filesystem::path& path, std::string_view header, const json& counts, const char* key,
                        Eigen::Vector3d Sample::*vector, std::vector<Sample>& out) {
  CsvFile f(path, header, count_columns(header));
  while (f.next_row()) {
    Sample s;
    s.t = {f.i64(0), f.i64(1)};
    s.*vector = f.vec(2);
    out.push_back(s);
  }
  check_count(f, counts, key);
}

} // namespace

std::string sim_meta_json(const SimLog& log) {
  const json meta{
      {"format", "ave-sim-log"},
      {"format_version", kFormatVersion},
      {"scenario", log.options.scenario},
      {"seed", log.options.seed},
      {"duration_s", log.options.duration_s},
      {"anchor", {{"lat_deg", log.options.anchor.lat_deg}, {"lon_deg", log.options.anchor.lon_deg}}},
      {"clocks",
       {{"truth_index", "true_ns: ns since the start of the run; host_ns = host_epoch_ns + true_ns + delivery delay"},
        {"device", "device_ns = device_epoch_ns + true_ns + round(true_ns * clock_drift_ppm * 1e-6)"}}},
      {"counts",
       {{"gyro", log.gyro.size()},
        {"accel", log.accel.size()},
        {"mag", log.mag.size()},
        {"gnss", log.gnss.size()},
        {"frames", log.frames.size()},
        {"truth", log.truth.size()}}},
      {"options", options_to_json(log.options)},
      {"truth_parameters", log.params}};
  return meta.dump(2) + "\n";
}

void write_sim_log(const SimLog& log, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw base::core::OutputError(dir.string(), "cannot create the directory: " + ec.message());
  auto out = [](Buffer& b) { return std::back_inserter(b); };
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kGyroHeader);
    for (const auto& s : log.gyro) {
      fmt::format_to(out(b), "{},{}", s.t.device_ns, s.t.host_ns);
      put_vec(b, s.omega_B_rad_s);
      b.push_back('\n');
    }
    base::core::write_file_atomically(dir / "gyro.csv", std::string_view(b.data(), b.size()));
  }
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kAccelHeader);
    for (const auto& s : log.accel) {
      fmt::format_to(out(b), "{},{}", s.t.device_ns, s.t.host_ns);
      put_vec(b, s.f_B_m_s2);
      b.push_back('\n');
    }
    base::core::write_file_atomically(dir / "accel.csv", std::string_view(b.data(), b.size()));
  }
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kMagHeader);
    for (const auto& s : log.mag) {
      fmt::format_to(out(b), "{},{}", s.t.device_ns, s.t.host_ns);
      put_vec(b, s.m_B_uT);
      b.push_back('\n');
    }
    base::core::write_file_atomically(dir / "mag.csv", std::string_view(b.data(), b.size()));
  }
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kGnssHeader);
    for (const auto& s : log.gnss) {
      fmt::format_to(out(b), "{},{},{},{},{},{},{}", s.t.device_ns, s.t.host_ns, s.lat_deg, s.lon_deg, s.h_ellipsoid_m,
                     s.horizontal_accuracy_m, s.vertical_accuracy_m);
      if (s.velocity_enu_m_s) {
        put_vec(b, *s.velocity_enu_m_s);
        fmt::format_to(out(b), ",{}\n", s.speed_accuracy_m_s);
      } else {
        fmt::format_to(out(b), ",,,,\n");
      }
    }
    base::core::write_file_atomically(dir / "gnss.csv", std::string_view(b.data(), b.size()));
  }
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kFramesHeader);
    for (std::size_t i = 0; i < log.frames.size(); ++i) {
      const auto& f = log.frames[i];
      const std::int64_t mid = i < log.frame_true_mid_ns.size() ? log.frame_true_mid_ns[i] : 0;
      fmt::format_to(out(b), "{},{},{},{},{}\n", f.frame_id, f.exposure_start.device_ns, f.exposure_start.host_ns,
                     f.exposure_ns, mid);
    }
    base::core::write_file_atomically(dir / "frames.csv", std::string_view(b.data(), b.size()));
  }
  {
    Buffer b;
    fmt::format_to(out(b), "{}\n", kTruthHeader);
    for (const auto& r : log.truth) {
      fmt::format_to(out(b), "{},{}", r.true_ns, r.device_ns);
      put_vec(b, r.p_W_m);
      put_vec(b, r.v_W_m_s);
      put_vec(b, r.a_W_m_s2);
      fmt::format_to(out(b), ",{},{},{},{}", r.q_W_B.w(), r.q_W_B.x(), r.q_W_B.y(), r.q_W_B.z());
      put_vec(b, r.omega_B_rad_s);
      put_vec(b, r.gyro_bias_rad_s);
      put_vec(b, r.accel_bias_m_s2);
      b.push_back('\n');
    }
    base::core::write_file_atomically(dir / "truth.csv", std::string_view(b.data(), b.size()));
  }
  base::core::write_file_atomically(dir / "meta.json", sim_meta_json(log));
}

SimLog read_sim_log(const std::filesystem::path& dir) {
  SimLog log;
  const std::filesystem::path meta_path = dir / "meta.json";
  json counts;
  {
    std::ifstream in(meta_path, std::ios::binary);
    if (!in) throw base::core::InputError(meta_path.string(), "cannot open (not a sim log directory?)");
    try {
      const json meta = json::parse(in);
      if (meta.at("format").get<std::string>() != "ave-sim-log")
        throw base::core::InputError(meta_path.string(), "not an ave-sim-log");
      const int version = meta.at("format_version").get<int>();
      if (version != kFormatVersion)
        throw base::core::InputError(meta_path.string(), fmt::format("format_version {} is not supported (expected {})", version, kFormatVersion));
      log.options = options_from_json(meta.at("options"));
      meta.at("truth_parameters").get_to(log.params);
      counts = meta.at("counts");
      for (const char* key : {"gyro", "accel", "mag", "gnss", "frames", "truth"}) (void)counts.at(key).get<std::size_t>();
    } catch (const json::exception& e) {
      throw base::core::InputError(meta_path.string(), e.what());
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError(meta_path.string(), e.what());
    }
  }
  read_vector_stream(dir / "gyro.csv", kGyroHeader, counts, "gyro", &base::core::GyroSample::omega_B_rad_s, log.gyro);
  read_vector_stream(dir / "accel.csv", kAccelHeader, counts, "accel", &base::core::AccelSample::f_B_m_s2, log.accel);
  read_vector_stream(dir / "mag.csv", kMagHeader, counts, "mag", &base::core::MagSample::m_B_uT, log.mag);
  {
    CsvFile f(dir / "gnss.csv", kGnssHeader, count_columns(kGnssHeader));
    while (f.next_row()) {
      base::core::GnssFix s;
      s.t = {f.i64(0), f.i64(1)};
      s.lat_deg = f.f64(2);
      s.lon_deg = f.f64(3);
      s.h_ellipsoid_m = f.f64(4);
      s.horizontal_accuracy_m = f.f64(5);
      s.vertical_accuracy_m = f.f64(6);
      const bool none = f.empty(7) && f.empty(8) && f.empty(9) && f.empty(10);
      if (!none) {
        s.velocity_enu_m_s = f.vec(7);
        s.speed_accuracy_m_s = f.f64(10);
      }
      log.gnss.push_back(s);
    }
    check_count(f, counts, "gnss");
  }
  {
    CsvFile f(dir / "frames.csv", kFramesHeader, count_columns(kFramesHeader));
    while (f.next_row()) {
      base::core::FrameTiming t;
      t.frame_id = f.u64(0);
      t.exposure_start = {f.i64(1), f.i64(2)};
      t.exposure_ns = f.i64(3);
      log.frames.push_back(t);
      log.frame_true_mid_ns.push_back(f.i64(4));
    }
    check_count(f, counts, "frames");
  }
  {
    CsvFile f(dir / "truth.csv", kTruthHeader, count_columns(kTruthHeader));
    while (f.next_row()) {
      TruthSample r;
      r.true_ns = f.i64(0);
      r.device_ns = f.i64(1);
      r.p_W_m = f.vec(2);
      r.v_W_m_s = f.vec(5);
      r.a_W_m_s2 = f.vec(8);
      r.q_W_B = Eigen::Quaterniond(f.f64(11), f.f64(12), f.f64(13), f.f64(14));
      r.omega_B_rad_s = f.vec(15);
      r.gyro_bias_rad_s = f.vec(18);
      r.accel_bias_m_s2 = f.vec(21);
      if (!log.truth.empty() && r.true_ns <= log.truth.back().true_ns) f.fail("true_ns is not increasing");
      log.truth.push_back(r);
    }
    check_count(f, counts, "truth");
  }
  return log;
}

} // namespace ave::fusion::sim
