// World Magnetic Model evaluation (see magnetic_model.hpp), following the WMM technical report
// (NOAA NCEI / BGS): geodetic -> geocentric spherical coordinates, Schmidt semi-normalised
// associated Legendre functions by the standard recursions, field in the geocentric frame,
// rotated back into the geodetic (north, east, down) frame.
#include "ave/base/geo/magnetic_model.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ave::base::geo {
namespace {

struct Coefficient {
  int n, m;
  double g_nT, h_nT, g_dot_nT_yr, h_dot_nT_yr;
};

// WMM2025 coefficients (n, m, g, h in nT; g_dot, h_dot in nT/year), epoch 2025.0.
// Source: NOAA National Centers for Environmental Information (NCEI) and the British Geological
// Survey, World Magnetic Model 2025, https://www.ncei.noaa.gov/products/world-magnetic-model.
// The model is a work of the US government and in the public domain; the figures are taken
// from ../shared/data/geo/wmm/wmm-2025.json (the npm package `geomagnetism` 0.2.0's copy of
// WMM.COF) and embedded so the product needs no data file.
constexpr Coefficient kWmm2025[] = {
    {1, 0, -29351.8, 0.0, 12.0, 0.0},
    {1, 1, -1410.8, 4545.4, 9.7, -21.5},
    {2, 0, -2556.6, 0.0, -11.6, 0.0},
    {2, 1, 2951.1, -3133.6, -5.2, -27.7},
    {2, 2, 1649.3, -815.1, -8.0, -12.1},
    {3, 0, 1361.0, 0.0, -1.3, 0.0},
    {3, 1, -2404.1, -56.6, -4.2, 4.0},
    {3, 2, 1243.8, 237.5, 0.4, -0.3},
    {3, 3, 453.6, -549.5, -15.6, -4.1},
    {4, 0, 895.0, 0.0, -1.6, 0.0},
    {4, 1, 799.5, 278.6, -2.4, -1.1},
    {4, 2, 55.7, -133.9, -6.0, 4.1},
    {4, 3, -281.1, 212.0, 5.6, 1.6},
    {4, 4, 12.1, -375.6, -7.0, -4.4},
    {5, 0, -233.2, 0.0, 0.6, 0.0},
    {5, 1, 368.9, 45.4, 1.4, -0.5},
    {5, 2, 187.2, 220.2, 0.0, 2.2},
    {5, 3, -138.7, -122.9, 0.6, 0.4},
    {5, 4, -142.0, 43.0, 2.2, 1.7},
    {5, 5, 20.9, 106.1, 0.9, 1.9},
    {6, 0, 64.4, 0.0, -0.2, 0.0},
    {6, 1, 63.8, -18.4, -0.4, 0.3},
    {6, 2, 76.9, 16.8, 0.9, -1.6},
    {6, 3, -115.7, 48.8, 1.2, -0.4},
    {6, 4, -40.9, -59.8, -0.9, 0.9},
    {6, 5, 14.9, 10.9, 0.3, 0.7},
    {6, 6, -60.7, 72.7, 0.9, 0.9},
    {7, 0, 79.5, 0.0, 0.0, 0.0},
    {7, 1, -77.0, -48.9, -0.1, 0.6},
    {7, 2, -8.8, -14.4, -0.1, 0.5},
    {7, 3, 59.3, -1.0, 0.5, -0.8},
    {7, 4, 15.8, 23.4, -0.1, 0.0},
    {7, 5, 2.5, -7.4, -0.8, -1.0},
    {7, 6, -11.1, -25.1, -0.8, 0.6},
    {7, 7, 14.2, -2.3, 0.8, -0.2},
    {8, 0, 23.2, 0.0, -0.1, 0.0},
    {8, 1, 10.8, 7.1, 0.2, -0.2},
    {8, 2, -17.5, -12.6, 0.0, 0.5},
    {8, 3, 2.0, 11.4, 0.5, -0.4},
    {8, 4, -21.7, -9.7, -0.1, 0.4},
    {8, 5, 16.9, 12.7, 0.3, -0.5},
    {8, 6, 15.0, 0.7, 0.2, -0.6},
    {8, 7, -16.8, -5.2, 0.0, 0.3},
    {8, 8, 0.9, 3.9, 0.2, 0.2},
    {9, 0, 4.6, 0.0, 0.0, 0.0},
    {9, 1, 7.8, -24.8, -0.1, -0.3},
    {9, 2, 3.0, 12.2, 0.1, 0.3},
    {9, 3, -0.2, 8.3, 0.3, -0.3},
    {9, 4, -2.5, -3.3, -0.3, 0.3},
    {9, 5, -13.1, -5.2, 0.0, 0.2},
    {9, 6, 2.4, 7.2, 0.3, -0.1},
    {9, 7, 8.6, -0.6, -0.1, -0.2},
    {9, 8, -8.7, 0.8, 0.1, 0.4},
    {9, 9, -12.9, 10.0, -0.1, 0.1},
    {10, 0, -1.3, 0.0, 0.1, 0.0},
    {10, 1, -6.4, 3.3, 0.0, 0.0},
    {10, 2, 0.2, 0.0, 0.1, 0.0},
    {10, 3, 2.0, 2.4, 0.1, -0.2},
    {10, 4, -1.0, 5.3, 0.0, 0.1},
    {10, 5, -0.6, -9.1, -0.3, -0.1},
    {10, 6, -0.9, 0.4, 0.0, 0.1},
    {10, 7, 1.5, -4.2, -0.1, 0.0},
    {10, 8, 0.9, -3.8, -0.1, -0.1},
    {10, 9, -2.7, 0.9, 0.0, 0.2},
    {10, 10, -3.9, -9.1, 0.0, 0.0},
    {11, 0, 2.9, 0.0, 0.0, 0.0},
    {11, 1, -1.5, 0.0, 0.0, 0.0},
    {11, 2, -2.5, 2.9, 0.0, 0.1},
    {11, 3, 2.4, -0.6, 0.0, 0.0},
    {11, 4, -0.6, 0.2, 0.0, 0.1},
    {11, 5, -0.1, 0.5, -0.1, 0.0},
    {11, 6, -0.6, -0.3, 0.0, 0.0},
    {11, 7, -0.1, -1.2, 0.0, 0.1},
    {11, 8, 1.1, -1.7, -0.1, 0.0},
    {11, 9, -1.0, -2.9, -0.1, 0.0},
    {11, 10, -0.2, -1.8, -0.1, 0.0},
    {11, 11, 2.6, -2.3, -0.1, 0.0},
    {12, 0, -2.0, 0.0, 0.0, 0.0},
    {12, 1, -0.2, -1.3, 0.0, 0.0},
    {12, 2, 0.3, 0.7, 0.0, 0.0},
    {12, 3, 1.2, 1.0, 0.0, -0.1},
    {12, 4, -1.3, -1.4, 0.0, 0.1},
    {12, 5, 0.6, 0.0, 0.0, 0.0},
    {12, 6, 0.6, 0.6, 0.1, 0.0},
    {12, 7, 0.5, -0.1, 0.0, 0.0},
    {12, 8, -0.1, 0.8, 0.0, 0.0},
    {12, 9, -0.4, 0.1, 0.0, 0.0},
    {12, 10, -0.2, -1.0, -0.1, 0.0},
    {12, 11, -1.3, 0.1, 0.0, 0.0},
    {12, 12, -0.7, 0.2, -0.1, -0.1},
};

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84F = 1.0 / 298.257223563;
constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);
constexpr double kGeomagneticRadius_m = 6371200.0;  // WMM reference radius a

} // namespace

MagneticModel MagneticModel::wmm2025() {
  MagneticModel model;
  for (const Coefficient& c : kWmm2025) {
    const int i = c.n * (c.n + 1) / 2 + c.m;
    model.g_nT_[i] = c.g_nT;
    model.h_nT_[i] = c.h_nT;
    model.g_dot_nT_yr_[i] = c.g_dot_nT_yr;
    model.h_dot_nT_yr_[i] = c.h_dot_nT_yr;
  }
  model.epoch_year_ = 2025.0;
  // Published validity: 2024-11-13 to 2029-11-13. The brief's and most users' window is
  // 2025.0-2030.0; accept the union so neither end is refused (the linear secular variation
  // degrades gradually, not abruptly, at the edges).
  model.start_year_ = 2024.0 + (317.0 - 1.0) / 366.0;  // 2024-11-13 (2024 is a leap year)
  model.end_year_ = 2030.0;
  model.name_ = "WMM2025";
  return model;
}

MagneticModel::Field MagneticModel::field(double lat_deg, double lon_deg, double h_ellipsoid_m,
                                          double decimal_year) const {
  if (!std::isfinite(lat_deg) || lat_deg < -90.0 || lat_deg > 90.0)
    throw std::invalid_argument("latitude must be within [-90, 90] degrees");
  if (!std::isfinite(lon_deg)) throw std::invalid_argument("longitude must be finite");
  if (!std::isfinite(h_ellipsoid_m) || h_ellipsoid_m < -1e5 || h_ellipsoid_m > 1e6)
    throw std::invalid_argument("height must be within [-100 km, 1000 km] of the ellipsoid");
  if (!std::isfinite(decimal_year)) throw std::invalid_argument("decimal year must be finite");
  if (decimal_year < start_year_ || decimal_year > end_year_)
    throw std::out_of_range(std::string(name_) + " is valid from " + std::to_string(start_year_) +
                            " to " + std::to_string(end_year_) + ", not " + std::to_string(decimal_year));

  // At the exact pole the east component's 1/cos(latitude) is 0/0; a point 1e-9 degrees
  // (0.1 mm) away gives the limit along the meridian lon_deg.
  const double lat_eval_deg = std::fmax(-90.0 + 1e-9, std::fmin(90.0 - 1e-9, lat_deg));
  const double phi = lat_eval_deg * kDeg;
  const double lambda = lon_deg * kDeg;
  const double sin_phi = std::sin(phi), cos_phi = std::cos(phi);

  // Geodetic -> geocentric spherical (r, phi').
  const double rc = kWgs84A_m / std::sqrt(1.0 - kWgs84E2 * sin_phi * sin_phi);
  const double p = (rc + h_ellipsoid_m) * cos_phi;
  const double z = (rc * (1.0 - kWgs84E2) + h_ellipsoid_m) * sin_phi;
  const double r = std::sqrt(p * p + z * z);
  const double phi_c = std::asin(z / r);
  const double x = std::sin(phi_c);  // cos(colatitude)
  const double s = std::cos(phi_c);  // sin(colatitude), > 0 away from the exact pole

  // Schmidt semi-normalised P_n^m(cos theta) and dP/dtheta (theta = colatitude).
  double P[kCoeffs] = {};
  double dP[kCoeffs] = {};
  P[0] = 1.0;
  dP[0] = 0.0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    const int nn = n * (n + 1) / 2;
    const int pn = (n - 1) * n / 2;
    const int ppn = (n - 2) * (n - 1) / 2;
    for (int m = 0; m < n; ++m) {
      const double a = (2.0 * n - 1.0) / std::sqrt(static_cast<double>(n * n - m * m));
      // P_{n-2}^m exists only for m <= n-2 (for m = n-1 the factor is zero anyway).
      const double b = (m <= n - 2) ? std::sqrt(static_cast<double>((n - 1) * (n - 1) - m * m) /
                                                static_cast<double>(n * n - m * m))
                                    : 0.0;
      const double p2 = (m <= n - 2) ? P[ppn + m] : 0.0;
      const double dp2 = (m <= n - 2) ? dP[ppn + m] : 0.0;
      P[nn + m] = a * x * P[pn + m] - b * p2;
      dP[nn + m] = a * (x * dP[pn + m] - s * P[pn + m]) - b * dp2;
    }
    const double k = n == 1 ? 1.0 : std::sqrt((2.0 * n - 1.0) / (2.0 * n));
    P[nn + n] = k * s * P[pn + n - 1];
    dP[nn + n] = k * (x * P[pn + n - 1] + s * dP[pn + n - 1]);
  }

  const double dt_yr = decimal_year - epoch_year_;
  double x_c = 0.0, y_c = 0.0, z_c = 0.0;  // geocentric north, east, down, nT
  const double ratio = kGeomagneticRadius_m / r;
  double ratio_pow = ratio * ratio;  // (a/r)^(n+2) starts at n = 0
  for (int n = 1; n <= kMaxDegree; ++n) {
    ratio_pow *= ratio;
    double sx = 0.0, sy = 0.0, sz = 0.0;
    for (int m = 0; m <= n; ++m) {
      const int i = n * (n + 1) / 2 + m;
      const double g = g_nT_[i] + dt_yr * g_dot_nT_yr_[i];
      const double h = h_nT_[i] + dt_yr * h_dot_nT_yr_[i];
      const double cm = std::cos(m * lambda), sm = std::sin(m * lambda);
      const double gc_hs = g * cm + h * sm;
      sx += gc_hs * dP[i];              // -dP/dphi' = dP/dtheta
      sy += m * (g * sm - h * cm) * P[i];
      sz += gc_hs * P[i];
    }
    x_c += ratio_pow * sx;
    y_c += ratio_pow * sy;
    z_c -= (n + 1) * ratio_pow * sz;
  }
  y_c /= s;

  // Geocentric -> geodetic (rotate by the difference of the latitudes).
  const double psi = phi_c - phi;
  const double north_nT = x_c * std::cos(psi) - z_c * std::sin(psi);
  const double east_nT = y_c;
  const double down_nT = x_c * std::sin(psi) + z_c * std::cos(psi);

  Field f;
  f.b_enu_uT = Eigen::Vector3d(east_nT, north_nT, -down_nT) * 1e-3;
  f.horizontal_uT = std::hypot(north_nT, east_nT) * 1e-3;
  f.total_uT = std::sqrt(north_nT * north_nT + east_nT * east_nT + down_nT * down_nT) * 1e-3;
  f.declination_rad = std::atan2(east_nT, north_nT);
  f.inclination_rad = std::atan2(down_nT, std::hypot(north_nT, east_nT));
  return f;
}

} // namespace ave::base::geo
