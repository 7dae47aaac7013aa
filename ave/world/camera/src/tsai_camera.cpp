#include "ave/world/camera/tsai_camera.hpp"

#include "ave/base/core/error.hpp"

#include <expat.h>

#include <cctype>
#include <charconv>
#include <initializer_list>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string_view>

namespace ave::world::camera {
namespace {

constexpr double kMmPerM = 1000.0;

// The attributes of every element by element name (the calibration has one of each).
struct XmlElements {
  std::map<std::string, std::map<std::string, std::string>> attributes;
  std::string root;
};

void XMLCALL on_start(void* user, const XML_Char* name, const XML_Char** atts) {
  auto* doc = static_cast<XmlElements*>(user);
  if (doc->root.empty()) doc->root = name;
  auto& map = doc->attributes[name];
  for (std::size_t i = 0; atts[i] != nullptr && atts[i + 1] != nullptr; i += 2) map[atts[i]] = atts[i + 1];
}

XmlElements parse_xml(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw base::core::InputError(path.string(), "cannot open the Tsai calibration file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (text.size() > (1U << 20)) throw base::core::InputError(path.string(), "Tsai calibration file is larger than 1 MiB");

  XmlElements doc;
  const std::unique_ptr<XML_ParserStruct, decltype(&XML_ParserFree)> parser(XML_ParserCreate(nullptr), &XML_ParserFree);
  if (!parser) throw std::bad_alloc();
  XML_SetUserData(parser.get(), &doc);
  XML_SetStartElementHandler(parser.get(), on_start);
  if (XML_Parse(parser.get(), text.data(), static_cast<int>(text.size()), XML_TRUE) == XML_STATUS_ERROR) {
    throw base::core::InputError(path.string(), "malformed XML at line " + std::to_string(XML_GetCurrentLineNumber(parser.get())) +
                                        ": " + XML_ErrorString(XML_GetErrorCode(parser.get())));
  }
  return doc;
}

double attribute(const XmlElements& doc, const std::filesystem::path& path, const std::string& element,
                 const std::string& name) {
  const auto e = doc.attributes.find(element);
  if (e == doc.attributes.end()) throw base::core::InputError(path.string(), "no <" + element + "> element");
  const auto a = e->second.find(name);
  if (a == e->second.end()) throw base::core::InputError(path.string(), "<" + element + "> has no attribute '" + name + "'");
  std::string_view s = a->second;
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  double v = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v))
    throw base::core::InputError(path.string(), "<" + element + "> attribute " + name + "=\"" + a->second + "\" is not a finite number");
  return v;
}

std::optional<double> optional_attribute(const XmlElements& doc, const std::filesystem::path& path,
                                         const std::string& element, const std::string& name) {
  const auto e = doc.attributes.find(element);
  if (e == doc.attributes.end() || e->second.find(name) == e->second.end()) return std::nullopt;
  return attribute(doc, path, element, name);
}

int size_attribute(const XmlElements& doc, const std::filesystem::path& path, const std::string& name) {
  const double v = attribute(doc, path, "Geometry", name);
  if (!(v >= 1.0 && v <= 1e6) || v != std::floor(v))
    throw base::core::InputError(path.string(), "<Geometry> " + name + " must be a positive whole number of pixels");
  return static_cast<int>(v);
}

bool positive_finite(double v) { return std::isfinite(v) && v > 0.0; }

// The smallest non-negative root r_d of κ1·r_d³ + r_d − r_u = 0, or nullopt when there is none
// (κ1 < 0 and r_u beyond the maximum 2/3·r_max that the distortion reaches at r_max = 1/√(−3κ1)).
std::optional<double> distorted_radius(double kappa1, double ru) {
  if (ru == 0.0 || kappa1 == 0.0) return ru;
  double lo = 0.0, hi = 0.0;
  if (kappa1 > 0.0) {
    hi = ru;  // g(r) = r + κ1 r³ ≥ r: the root is at most r_u, and g is monotonic
  } else {
    const double r_max = 1.0 / std::sqrt(-3.0 * kappa1);
    if (ru > r_max * (2.0 / 3.0)) return std::nullopt;
    lo = ru;  // g(r) ≤ r: the root is at least r_u, and below r_max where g stops rising
    hi = r_max;
  }
  // Newton, kept inside the bracket (bisection when a step would leave it).
  double r = kappa1 > 0.0 ? hi : lo;
  for (int i = 0; i < 100; ++i) {
    const double g = kappa1 * r * r * r + r - ru;
    if (g == 0.0) break;
    if (g > 0.0) hi = r; else lo = r;
    const double dg = 3.0 * kappa1 * r * r + 1.0;
    double next = dg > 0.0 ? r - g / dg : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - r) <= 1e-16 * std::max(1.0, r)) {
      r = next;
      break;
    }
    r = next;
  }
  return r;
}

} // namespace

TsaiCamera::TsaiCamera(const TsaiParameters& p) : p_(p) {
  if (p_.width_px <= 0 || p_.height_px <= 0) throw std::invalid_argument("Tsai camera: image size must be positive");
  if (!positive_finite(p_.focal_mm) || !positive_finite(p_.dpx_mm) || !positive_finite(p_.dpy_mm) ||
      !positive_finite(p_.sx))
    throw std::invalid_argument("Tsai camera: focal, dpx, dpy and sx must be positive");
  for (const double v : {p_.kappa1_per_mm2, p_.cx_px, p_.cy_px, p_.tx_mm, p_.ty_mm, p_.tz_mm, p_.rx_rad, p_.ry_rad, p_.rz_rad})
    if (!std::isfinite(v)) throw std::invalid_argument("Tsai camera: parameters must be finite");
  const double sa = std::sin(p_.rx_rad), ca = std::cos(p_.rx_rad);
  const double sb = std::sin(p_.ry_rad), cb = std::cos(p_.ry_rad);
  const double sg = std::sin(p_.rz_rad), cg = std::cos(p_.rz_rad);
  R_C_W_ << cb * cg, cg * sa * sb - ca * sg, sa * sg + ca * cg * sb,  //
      cb * sg, sa * sb * sg + ca * cg, ca * sb * sg - cg * sa,        //
      -sb, cb * sa, ca * cb;
  t_C_m_ = Eigen::Vector3d(p_.tx_mm, p_.ty_mm, p_.tz_mm) / kMmPerM;
  centre_W_m_ = -R_C_W_.transpose() * t_C_m_;
}

TsaiCamera TsaiCamera::from_xml_file(const std::filesystem::path& path) {
  const XmlElements doc = parse_xml(path);
  if (doc.root != "Camera") throw base::core::InputError(path.string(), "root element is <" + doc.root + ">, not <Camera>");
  TsaiParameters p;
  p.width_px = size_attribute(doc, path, "width");
  p.height_px = size_attribute(doc, path, "height");
  p.ncx = attribute(doc, path, "Geometry", "ncx");
  p.nfx = attribute(doc, path, "Geometry", "nfx");
  p.dx_mm = attribute(doc, path, "Geometry", "dx");
  p.dy_mm = attribute(doc, path, "Geometry", "dy");
  p.focal_mm = attribute(doc, path, "Intrinsic", "focal");
  p.kappa1_per_mm2 = attribute(doc, path, "Intrinsic", "kappa1");
  p.cx_px = attribute(doc, path, "Intrinsic", "cx");
  p.cy_px = attribute(doc, path, "Intrinsic", "cy");
  p.sx = attribute(doc, path, "Intrinsic", "sx");
  p.tx_mm = attribute(doc, path, "Extrinsic", "tx");
  p.ty_mm = attribute(doc, path, "Extrinsic", "ty");
  p.tz_mm = attribute(doc, path, "Extrinsic", "tz");
  p.rx_rad = attribute(doc, path, "Extrinsic", "rx");
  p.ry_rad = attribute(doc, path, "Extrinsic", "ry");
  p.rz_rad = attribute(doc, path, "Extrinsic", "rz");
  const std::initializer_list<std::pair<const char*, double>> positive = {
      {"ncx", p.ncx}, {"nfx", p.nfx}, {"dx", p.dx_mm}, {"dy", p.dy_mm}, {"focal", p.focal_mm}, {"sx", p.sx}};
  for (const auto& [name, v] : positive)
    if (!(v > 0.0)) throw base::core::InputError(path.string(), std::string(name) + " must be positive");
  p.dpx_mm = p.dx_mm * p.ncx / p.nfx;
  p.dpy_mm = p.dy_mm;
  // A file whose stored dpx/dpy disagree with its own sensor geometry is not one model.
  const auto check = [&](const char* name, double derived) {
    if (const auto stored = optional_attribute(doc, path, "Geometry", name);
        stored && std::abs(*stored - derived) > 1e-6 * derived)
      throw base::core::InputError(path.string(), std::string("<Geometry> ") + name + "=" + std::to_string(*stored) +
                                          " disagrees with the sensor geometry (" + std::to_string(derived) + ")");
  };
  check("dpx", p.dpx_mm);
  check("dpy", p.dpy_mm);
  TsaiCamera camera(p);
  if (const auto e = doc.attributes.find("Camera"); e != doc.attributes.end())
    if (const auto n = e->second.find("name"); n != e->second.end()) camera.name_ = n->second;
  return camera;
}

std::optional<Eigen::Vector2d> TsaiCamera::project_C(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() > 0.0)) return std::nullopt;
  const double xu = p_.focal_mm * p_C.x() / p_C.z();
  const double yu = p_.focal_mm * p_C.y() / p_C.z();
  const double ru = std::hypot(xu, yu);
  const std::optional<double> rd = distorted_radius(p_.kappa1_per_mm2, ru);
  if (!rd) return std::nullopt;
  const double scale = ru > 0.0 ? *rd / ru : 1.0;
  const double xd = xu * scale, yd = yu * scale;
  return Eigen::Vector2d(xd * p_.sx / p_.dpx_mm + p_.cx_px, yd / p_.dpy_mm + p_.cy_px);
}

std::optional<Eigen::Vector2d> TsaiCamera::project(const Eigen::Vector3d& p_W_m) const {
  return project_C(R_C_W_ * p_W_m + t_C_m_);
}

Eigen::Vector3d TsaiCamera::ray_direction_C(const Eigen::Vector2d& pixel) const {
  const double xd = (pixel.x() - p_.cx_px) * p_.dpx_mm / p_.sx;
  const double yd = (pixel.y() - p_.cy_px) * p_.dpy_mm;
  const double factor = 1.0 + p_.kappa1_per_mm2 * (xd * xd + yd * yd);
  return Eigen::Vector3d(xd * factor, yd * factor, p_.focal_mm).normalized();
}

Eigen::Vector3d TsaiCamera::ray_direction_W(const Eigen::Vector2d& pixel) const {
  return R_C_W_.transpose() * ray_direction_C(pixel);
}

bool TsaiCamera::pixel_in_valid_region(const Eigen::Vector2d& pixel) const {
  if (!std::isfinite(pixel.x()) || !std::isfinite(pixel.y())) return false;
  if (p_.kappa1_per_mm2 >= 0.0) return true;
  const double xd = (pixel.x() - p_.cx_px) * p_.dpx_mm / p_.sx;
  const double yd = (pixel.y() - p_.cy_px) * p_.dpy_mm;
  return (xd * xd + yd * yd) * (-3.0 * p_.kappa1_per_mm2) < 1.0;
}

CameraPose TsaiCamera::pose_W_C() const {
  CameraPose pose;
  pose.q_W_C = Eigen::Quaterniond(R_C_W_.transpose()).normalized();
  pose.p_W_m = centre_W_m_;
  return pose;
}

} // namespace ave::world::camera
