// DEM (GDAL) -> terrain grid in the world frame W.
#include "ave/world/terrain/terrain.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/regular_file.hpp"

#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <stdexcept>

namespace ave::world::terrain {
namespace {

// Earth's relief, with margin: the Dead Sea shore is at -430 m, Everest at 8849 m.
constexpr double kLowestGround_m = -500.0;
constexpr double kHighestGround_m = 9000.0;

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Routes GDAL's messages away from stderr for the duration of one load, keeping the last one
// for our own error message. CPL's handler stack is per thread, so this touches no shared state.
class GdalErrorScope {
public:
  GdalErrorScope() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~GdalErrorScope() { CPLPopErrorHandler(); }
  GdalErrorScope(const GdalErrorScope&) = delete;
  GdalErrorScope& operator=(const GdalErrorScope&) = delete;
  static std::string last() {
    const char* m = CPLGetLastErrorMsg();
    return (m != nullptr && *m != '\0') ? std::string(m) : std::string("no detail from GDAL");
  }
};

struct CtDeleter {
  void operator()(OGRCoordinateTransformation* ct) const { OGRCoordinateTransformation::DestroyCT(ct); }
};
using CtPtr = std::unique_ptr<OGRCoordinateTransformation, CtDeleter>;

// How the DEM's heights relate to EGM96.
enum class Vertical { assumed_orthometric, egm96, convert };

Vertical classify_vertical(const OGRSpatialReference& srs, std::string& description) {
  if (srs.IsCompound() != 0) {
    const char* vname = srs.GetAttrValue("VERT_CS");
    const std::string name = vname != nullptr ? vname : "unnamed vertical CRS";
    if (name.find("EGM96") != std::string::npos) {
      description = "EGM96 height";
      return Vertical::egm96;
    }
    description = "converted from " + name + " to EGM96";
    return Vertical::convert;
  }
  // A 3D geographic or projected CRS without a vertical part carries ellipsoidal heights.
  if (srs.GetAxesCount() == 3) {
    description = "converted from ellipsoidal (" + std::string(srs.GetName() ? srs.GetName() : "3D CRS") +
                  ") to EGM96";
    return Vertical::convert;
  }
  // SRTM and most DEMs declare only a horizontal CRS and store orthometric heights.
  description = "assumed orthometric (no vertical CRS)";
  return Vertical::assumed_orthometric;
}

// Labels 4-connected no-data components in the window and fills the small ones from the valid
// posts around them by inverse-distance weighting (power 2): SRTM voids are mostly a few posts
// in steep or watery terrain, where any smooth fill beats a hole in the mesh.
void fill_voids(std::vector<float>& h, std::vector<char>& filled, int w, int ht, std::size_t max_posts,
                TerrainReport& rep) {
  std::vector<char> seen(h.size(), 0);
  std::vector<int> comp;
  std::vector<int> border;
  std::deque<int> queue;
  for (int start = 0; start < static_cast<int>(h.size()); ++start) {
    if (!std::isnan(h[start]) || seen[start] != 0) continue;
    comp.clear();
    border.clear();
    queue.assign(1, start);
    seen[start] = 1;
    while (!queue.empty()) {
      const int k = queue.front();
      queue.pop_front();
      comp.push_back(k);
      const int x = k % w;
      const int y = k / w;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx;
          const int yy = y + dy;
          if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= w || yy >= ht) continue;
          const int n = yy * w + xx;
          if (!std::isnan(h[n])) {
            // Only measured posts feed a fill, not those filled for a diagonal neighbour void.
            if (seen[n] == 0 && filled[n] == 0) {
              seen[n] = 2;  // marks a valid post already on this component's border
              border.push_back(n);
            }
          } else if ((dx == 0 || dy == 0) && seen[n] == 0) {
            seen[n] = 1;
            queue.push_back(n);
          }
        }
    }
    for (const int n : border) seen[n] = 0;  // valid posts may border another void too
    rep.void_posts += comp.size();
    if (comp.size() > max_posts || border.empty()) continue;
    for (const int k : comp) {
      const double x = k % w;
      const double y = k / w;
      double sw = 0.0;
      double sh = 0.0;
      for (const int n : border) {
        const double d2 = (n % w - x) * (n % w - x) + (n / w - y) * (n / w - y);
        sw += 1.0 / d2;
        sh += h[n] / d2;
      }
      filled[k] = 1;
      h[k] = static_cast<float>(sh / sw);
    }
    rep.filled_posts += comp.size();
  }
}

std::string lonlat_text(const base::geo::Geodetic& g) { return fmt::format("{:.5f} E, {:.5f} N", g.lon_deg, g.lat_deg); }

}  // namespace

TerrainGrid load_terrain(const fs::path& dem, const base::geo::WorldFrame& frame, const Box2& area,
                         const TerrainOptions& options, TerrainReport* report) {
  const std::string name = dem.string();
  TerrainReport rep;

  // --- the request -------------------------------------------------------------------------
  if (!area.min_m.allFinite() || !area.max_m.allFinite() || !(area.min_m.x() < area.max_m.x()) ||
      !(area.min_m.y() < area.max_m.y()))
    throw base::core::InputError(name, fmt::format("terrain area is empty or invalid: x [{}, {}] m, y [{}, {}] m", area.min_m.x(),
                                       area.max_m.x(), area.min_m.y(), area.max_m.y()));
  if (!(options.spacing_m > 0.0) || !std::isfinite(options.spacing_m))
    throw base::core::InputError(name, fmt::format("terrain spacing must be a positive number of metres, got {}", options.spacing_m));
  if (!(options.min_coverage > 0.0 && options.min_coverage <= 1.0))
    throw base::core::InputError(name, fmt::format("terrain min_coverage must be in (0, 1], got {}", options.min_coverage));
  const double s = options.spacing_m;
  const Eigen::Vector2d extent = area.max_m - area.min_m;
  // Enough samples to reach max_m; the 1e-9 keeps an exact multiple from gaining a column.
  const double nx_d = std::ceil(extent.x() / s - 1e-9) + 1.0;
  const double ny_d = std::ceil(extent.y() / s - 1e-9) + 1.0;
  if (nx_d * ny_d > static_cast<double>(options.max_samples))
    throw base::core::InputError(name, fmt::format("terrain area {:.0f} x {:.0f} m at {} m spacing needs {:.0f} samples, "
                                       "more than the limit of {}", extent.x(), extent.y(), s, nx_d * ny_d,
                                       options.max_samples));
  TerrainGrid grid;
  grid.origin_m = area.min_m;
  grid.spacing_m = s;
  grid.nx = static_cast<int>(nx_d);
  grid.ny = static_cast<int>(ny_d);
  const std::size_t n_samples = static_cast<std::size_t>(grid.nx) * grid.ny;

  // --- the DEM -----------------------------------------------------------------------------
  GDALAllRegister();  // idempotent
  GdalErrorScope gdal_errors;
  // A local path must be a regular file (GDAL would wait forever on a FIFO); virtual paths
  // (/vsizip/, /vsicurl/) are GDAL's to resolve.
  if (name.rfind("/vsi", 0) != 0) base::core::require_regular_file(dem);
  GDALDatasetUniquePtr ds(GDALDataset::Open(name.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) throw base::core::InputError(name, "GDAL cannot open it as a raster: " + GdalErrorScope::last());
  if (ds->GetRasterCount() < 1) throw base::core::InputError(name, "the DEM has no raster band");
  const int dem_w = ds->GetRasterXSize();
  const int dem_h = ds->GetRasterYSize();
  rep.dem_width = dem_w;
  rep.dem_height = dem_h;
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  if (srs == nullptr || srs->IsEmpty() != 0)
    throw base::core::InputError(name, "the DEM has no coordinate reference system (CRS); add one (e.g. a .prj, or "
                           "gdal_edit.py -a_srs) so its posts can be placed");
  std::array<double, 6> gt{};
  if (ds->GetGeoTransform(gt.data()) != CE_None)
    throw base::core::InputError(name, "the DEM has no geotransform, so its posts cannot be placed");
  std::array<double, 6> inv{};
  if (GDALInvGeoTransform(gt.data(), inv.data()) == 0)
    throw base::core::InputError(name, "the DEM's geotransform is degenerate (zero pixel size)");
  rep.source_crs = srs->GetName() != nullptr ? srs->GetName() : "unnamed CRS";
  const Vertical vertical = classify_vertical(*srs, rep.vertical_reference);

  // Lon/lat -> DEM CRS, horizontal only: a vertical part would make PROJ look for a vertical
  // transformation for points that have no height yet.
  OGRSpatialReference wgs84;
  wgs84.importFromEPSG(4326);
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  OGRSpatialReference horizontal(*srs);
  if (horizontal.IsCompound() != 0) horizontal.StripVertical();
  if (horizontal.GetAxesCount() == 3) horizontal.DemoteTo2D(nullptr);
  horizontal.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  CtPtr to_dem(OGRCreateCoordinateTransformation(&wgs84, &horizontal));
  if (!to_dem)
    throw base::core::InputError(name, "no transformation from WGS84 to the DEM's CRS (" + rep.source_crs +
                               "): " + GdalErrorScope::last());

  // --- where each output sample falls in the DEM, in post coordinates ------------------------
  // GDAL's geotransform always maps pixel corners (for pixel-is-point rasters such as SRTM it is
  // shifted by half a pixel already), so post (c, r) sits at pixel coordinates (c + 0.5, r + 0.5).
  std::vector<double> u(n_samples, kNaN);
  std::vector<double> v(n_samples, kNaN);
  {
    std::vector<double> xs(static_cast<std::size_t>(grid.nx));
    std::vector<double> ys(static_cast<std::size_t>(grid.nx));
    std::vector<int> ok(static_cast<std::size_t>(grid.nx));
    for (int j = 0; j < grid.ny; ++j) {
      for (int i = 0; i < grid.nx; ++i) {
        base::geo::Geodetic g;
        try {
          g = frame.to_geodetic(grid.position_m(i, j));
        } catch (const std::invalid_argument& e) {
          throw base::core::InputError(name, fmt::format("terrain area point ({}, {}) m is outside the world frame's "
                                             "projection: {}", grid.position_m(i, j).x(), grid.position_m(i, j).y(),
                                             e.what()));
        }
        xs[i] = g.lon_deg;
        ys[i] = g.lat_deg;
      }
      to_dem->Transform(grid.nx, xs.data(), ys.data(), nullptr, ok.data());
      for (int i = 0; i < grid.nx; ++i) {
        if (ok[i] == 0 || !std::isfinite(xs[i]) || !std::isfinite(ys[i])) continue;
        const std::size_t k = static_cast<std::size_t>(j) * grid.nx + i;
        u[k] = inv[0] + inv[1] * xs[i] + inv[2] * ys[i] - 0.5;
        v[k] = inv[3] + inv[4] * xs[i] + inv[5] * ys[i] - 0.5;
      }
    }
  }

  // --- coverage ----------------------------------------------------------------------------
  constexpr double kEdgeEps = 1e-7;  // posts; absorbs rounding for samples exactly on the DEM's edge
  const auto covered = [&](std::size_t k) {
    return u[k] >= -kEdgeEps && v[k] >= -kEdgeEps && u[k] <= dem_w - 1 + kEdgeEps && v[k] <= dem_h - 1 + kEdgeEps;
  };
  std::size_t n_covered = 0;
  double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
  Eigen::Vector2d miss_lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d miss_hi = -miss_lo;
  for (int j = 0; j < grid.ny; ++j)
    for (int i = 0; i < grid.nx; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * grid.nx + i;
      if (covered(k)) {
        ++n_covered;
        umin = std::min(umin, u[k]);
        umax = std::max(umax, u[k]);
        vmin = std::min(vmin, v[k]);
        vmax = std::max(vmax, v[k]);
      } else {
        miss_lo = miss_lo.cwiseMin(grid.position_m(i, j));
        miss_hi = miss_hi.cwiseMax(grid.position_m(i, j));
      }
    }
  rep.coverage = static_cast<double>(n_covered) / static_cast<double>(n_samples);
  if (rep.coverage < options.min_coverage) {
    // The DEM's own extent, from its corner posts, to say what it does cover.
    const double x0 = gt[0] + 0.5 * gt[1] + 0.5 * gt[2];
    const double y0 = gt[3] + 0.5 * gt[4] + 0.5 * gt[5];
    const double x1 = gt[0] + (dem_w - 0.5) * gt[1] + (dem_h - 0.5) * gt[2];
    const double y1 = gt[3] + (dem_w - 0.5) * gt[4] + (dem_h - 0.5) * gt[5];
    throw base::core::InputError(
        name, fmt::format("the DEM covers only {:.1f}% of the terrain area (at least {:.1f}% needed); not covered: "
                          "x [{:.0f}, {:.0f}] m, y [{:.0f}, {:.0f}] m in the world frame, i.e. {} to {}; "
                          "the DEM's posts span ({:.6f}, {:.6f}) to ({:.6f}, {:.6f}) in {}",
                          100.0 * rep.coverage, 100.0 * options.min_coverage, miss_lo.x(), miss_hi.x(), miss_lo.y(),
                          miss_hi.y(), lonlat_text(frame.to_geodetic(miss_lo)), lonlat_text(frame.to_geodetic(miss_hi)),
                          std::min(x0, x1), std::min(y0, y1), std::max(x0, x1), std::max(y0, y1), rep.source_crs));
  }

  // --- read the window of posts the samples need, with a margin for filling voids -------------
  // The margin is the largest fillable void: a void that reaches the margin's inner edge is then
  // larger than that anyway, so what is filled does not depend on the window.
  const int margin = static_cast<int>(std::min<std::size_t>(options.max_void_fill_posts, 4096)) + 1;
  const int c0 = std::max(0, static_cast<int>(std::floor(umin)) - margin);
  const int r0 = std::max(0, static_cast<int>(std::floor(vmin)) - margin);
  const int c1 = std::min(dem_w - 1, static_cast<int>(std::floor(umax)) + 1 + margin);
  const int r1 = std::min(dem_h - 1, static_cast<int>(std::floor(vmax)) + 1 + margin);
  const int ww = c1 - c0 + 1;
  const int wh = r1 - r0 + 1;
  if (static_cast<double>(ww) * wh > 4.0 * static_cast<double>(options.max_samples))
    throw base::core::InputError(name, fmt::format("the terrain area needs {} x {} DEM posts, more than the limit of {}; "
                                       "use a coarser DEM or a smaller area", ww, wh, 4 * options.max_samples));
  GDALRasterBand* band = ds->GetRasterBand(1);
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  int has_scale = 0;
  int has_offset = 0;
  double scale = band->GetScale(&has_scale);
  double offset = band->GetOffset(&has_offset);
  if (has_scale == 0 || scale == 0.0) scale = 1.0;
  if (has_offset == 0) offset = 0.0;
  std::vector<float> posts(static_cast<std::size_t>(ww) * wh);
  {
    // Rows in blocks through a double buffer, so no integer or float64 value is rounded before
    // the no-data test and the scale.
    constexpr int kBlockRows = 256;
    std::vector<double> buf(static_cast<std::size_t>(ww) * kBlockRows);
    for (int r = 0; r < wh; r += kBlockRows) {
      const int rows = std::min(kBlockRows, wh - r);
      if (band->RasterIO(GF_Read, c0, r0 + r, ww, rows, buf.data(), ww, rows, GDT_Float64, 0, 0, nullptr) != CE_None)
        throw base::core::InputError(name, fmt::format("reading DEM rows {}..{} failed: {}", r0 + r, r0 + r + rows - 1,
                                           GdalErrorScope::last()));
      for (std::size_t k = 0; k < static_cast<std::size_t>(ww) * rows; ++k) {
        const double raw = buf[k];
        const double h = raw * scale + offset;
        bool none = !std::isfinite(raw) || (has_nodata != 0 && raw == nodata);
        // Below the Dead Sea shore by far or above Everest: a damaged post, not a mountain (one 1e9 m
        // post would otherwise raise a spike hundreds of km high over the world).
        if (!none && !(h >= kLowestGround_m && h <= kHighestGround_m)) {
          none = true;
          ++rep.implausible_posts;
        }
        posts[static_cast<std::size_t>(r) * ww + k] = none ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(h);
      }
    }
  }
  std::vector<char> filled(posts.size(), 0);
  fill_voids(posts, filled, ww, wh, options.max_void_fill_posts, rep);

  // --- bilinear resampling -----------------------------------------------------------------
  grid.h_msl_m.assign(n_samples, std::numeric_limits<float>::quiet_NaN());
  std::vector<char> used_fill(n_samples, 0);
  for (std::size_t k = 0; k < n_samples; ++k) {
    if (!covered(k)) continue;
    const double uu = std::clamp(u[k] - c0, 0.0, static_cast<double>(ww - 1));
    const double vv = std::clamp(v[k] - r0, 0.0, static_cast<double>(wh - 1));
    const int i0 = std::min(static_cast<int>(std::floor(uu)), std::max(ww - 2, 0));
    const int j0 = std::min(static_cast<int>(std::floor(vv)), std::max(wh - 2, 0));
    const double fx = std::clamp(uu - i0, 0.0, 1.0);
    const double fy = std::clamp(vv - j0, 0.0, 1.0);
    double sum = 0.0;
    bool valid = true;
    for (int dj = 0; dj <= 1 && valid; ++dj)
      for (int di = 0; di <= 1; ++di) {
        const double wgt = (di != 0 ? fx : 1.0 - fx) * (dj != 0 ? fy : 1.0 - fy);
        // Posts without weight do not matter: a sample on the DEM's last row keeps its height.
        if (wgt == 0.0) continue;
        const std::size_t p = static_cast<std::size_t>(std::min(j0 + dj, wh - 1)) * ww + std::min(i0 + di, ww - 1);
        if (std::isnan(posts[p])) {
          valid = false;
          break;
        }
        sum += wgt * posts[p];
        used_fill[k] = static_cast<char>(used_fill[k] | filled[p]);
      }
    if (valid) grid.h_msl_m[k] = static_cast<float>(sum);
  }

  // --- heights to EGM96 --------------------------------------------------------------------
  if (vertical == Vertical::convert) {
    OGRSpatialReference egm96;
    if (egm96.SetFromUserInput("EPSG:4326+5773") != OGRERR_NONE)
      throw base::core::InputError(name, "cannot build the EGM96 height CRS (EPSG:4326+5773): " + GdalErrorScope::last());
    egm96.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRSpatialReference source(*srs);
    source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRCoordinateTransformationOptions ct_options;
    // A "ballpark" transformation would silently drop the vertical shift when a grid is missing.
    ct_options.SetBallparkAllowed(false);
    CtPtr to_egm96(OGRCreateCoordinateTransformation(&source, &egm96, ct_options));
    if (!to_egm96)
      throw base::core::InputError(name, "cannot convert the DEM's heights (" + rep.source_crs + ") to EGM96: " +
                                 GdalErrorScope::last());
    // The shift depends on position only, so transform height 0 and add the result.
    std::vector<double> xs(static_cast<std::size_t>(grid.nx));
    std::vector<double> ys(xs.size());
    std::vector<double> zs(xs.size());
    std::vector<int> ok(xs.size());
    for (int j = 0; j < grid.ny; ++j) {
      const std::size_t row = static_cast<std::size_t>(j) * grid.nx;
      for (int i = 0; i < grid.nx; ++i) {
        const double px = u[row + i] + 0.5;
        const double py = v[row + i] + 0.5;
        xs[i] = gt[0] + px * gt[1] + py * gt[2];
        ys[i] = gt[3] + px * gt[4] + py * gt[5];
        zs[i] = 0.0;
      }
      to_egm96->Transform(grid.nx, xs.data(), ys.data(), zs.data(), ok.data());
      for (int i = 0; i < grid.nx; ++i) {
        float& h = grid.h_msl_m[row + i];
        if (std::isnan(h)) continue;
        if (ok[i] == 0 || !std::isfinite(zs[i]))
          throw base::core::InputError(name, "PROJ could not convert the DEM's heights to EGM96 (is the geoid grid, e.g. "
                                 "egm96_15.gtx, installed?): " + GdalErrorScope::last());
        h = static_cast<float>(h + zs[i]);
      }
    }
  }

  // --- statistics --------------------------------------------------------------------------
  double hmin = std::numeric_limits<double>::infinity();
  double hmax = -hmin;
  double abs_max = 0.0;
  for (std::size_t k = 0; k < n_samples; ++k) {
    const float h = grid.h_msl_m[k];
    if (std::isnan(h)) {
      ++rep.nodata_samples;
      continue;
    }
    rep.filled_samples += used_fill[k] != 0 ? 1 : 0;
    hmin = std::min(hmin, static_cast<double>(h));
    hmax = std::max(hmax, static_cast<double>(h));
    abs_max = std::max(abs_max, std::abs(static_cast<double>(h)));
  }
  rep.min_h_m = std::isfinite(hmin) ? hmin : kNaN;
  rep.max_h_m = std::isfinite(hmax) ? hmax : kNaN;
  const GDALDataType type = band->GetRasterDataType();
  if (GDALDataTypeIsInteger(type) != 0) {
    grid.vertical_resolution_m = std::abs(scale);
  } else {
    // Continuous values: the rounding step of the band's float type at the largest height.
    const double eps = type == GDT_Float32 ? static_cast<double>(std::numeric_limits<float>::epsilon())
                                           : std::numeric_limits<double>::epsilon();
    grid.vertical_resolution_m = std::max(abs_max, 1.0) * eps * std::abs(scale);
  }
  if (report != nullptr) *report = std::move(rep);
  return grid;
}

}  // namespace ave::world::terrain
