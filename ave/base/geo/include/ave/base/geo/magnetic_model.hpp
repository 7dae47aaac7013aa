#pragma once
// The World Magnetic Model (WMM2025): the main geomagnetic field at a point and date, for
// heading references (declination: true north vs magnetic north) and for the magnetometer's
// disturbance test (expected strength and dip). The coefficients are embedded, so this works
// without ../shared.
#include <Eigen/Core>

namespace ave::base::geo {

class MagneticModel {
public:
  // The embedded WMM2025 (epoch 2025.0, degree and order 12).
  static MagneticModel wmm2025();

  struct Field {
    Eigen::Vector3d b_enu_uT = Eigen::Vector3d::Zero();  // east, north, up components, µT
    double declination_rad = 0.0;  // D: magnetic north east of true north (positive east)
    double inclination_rad = 0.0;  // I: dip, positive when the field points below the horizon
    double total_uT = 0.0;         // F
    double horizontal_uT = 0.0;    // H
  };

  // The field at a WGS84 point: lat_deg [-90, 90], lon_deg any finite value, h_ellipsoid_m
  // height above the WGS84 ellipsoid in [-1e5, 1e6] m (the model is defined from about 1 km
  // below the surface to 850 km above it; the range allows for that with margin),
  // decimal_year (e.g. 2026.5) within [start_year(), end_year()].
  // Throws std::invalid_argument for non-finite or out-of-range arguments and std::out_of_range
  // for a date outside the model's validity (the secular variation is linear only for five years).
  // At the poles (|lat| within 1e-9 deg of 90) declination is with respect to the meridian lon_deg.
  Field field(double lat_deg, double lon_deg, double h_ellipsoid_m, double decimal_year) const;

  double epoch_year() const { return epoch_year_; }
  double start_year() const { return start_year_; }
  double end_year() const { return end_year_; }
  const char* name() const { return name_; }

private:
  MagneticModel() = default;
  static constexpr int kMaxDegree = 12;
  static constexpr int kCoeffs = (kMaxDegree + 1) * (kMaxDegree + 2) / 2;  // index n*(n+1)/2 + m
  double g_nT_[kCoeffs] = {};
  double h_nT_[kCoeffs] = {};
  double g_dot_nT_yr_[kCoeffs] = {};
  double h_dot_nT_yr_[kCoeffs] = {};
  double epoch_year_ = 0.0;
  double start_year_ = 0.0;
  double end_year_ = 0.0;
  const char* name_ = "";
};

} // namespace ave::base::geo
