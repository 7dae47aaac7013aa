#pragma once
// Terrain from a DEM: any raster GDAL opens, resampled into the world frame W (CONVENTIONS.md)
// as a regular grid of orthometric (EGM96, above mean sea level) heights, and meshed.
#include "ave/base/geo/world_frame.hpp"
#include "ave/world/model/geometry.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::world::terrain {

// An axis-aligned area in the world frame W, metres. Valid when finite and min_m < max_m on both axes.
struct Box2 {
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
};

// Heights on a regular grid in W. Sample (i, j) lies at origin_m + spacing_m * (i, j).
struct TerrainGrid {
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  // W position of sample (0,0), the south-west one
  double spacing_m = 0.0;                               // sample spacing along x and y, metres, > 0
  int nx = 0;                                           // samples along x (east)
  int ny = 0;                                           // samples along y (grid north)
  std::vector<float> h_msl_m;  // nx*ny orthometric heights, row-major, row 0 = southmost; NaN = no data
  // The height quantum of the source DEM, metres: |scale| for integer bands (1 m for SRTM's
  // integer metres), the float32/float64 rounding step at the data's largest magnitude for float bands.
  double vertical_resolution_m = 1.0;

  // The height stored at sample (i, j); NaN when no data. Requires 0 <= i < nx, 0 <= j < ny.
  float at(int i, int j) const { return h_msl_m[static_cast<std::size_t>(j) * nx + i]; }
  // W position of sample (i, j), metres.
  Eigen::Vector2d position_m(int i, int j) const { return origin_m + spacing_m * Eigen::Vector2d(i, j); }

  // Bilinear height at a W point, metres; nullopt outside the grid or where a sample that carries
  // weight has no data.
  std::optional<double> height_at_m(const Eigen::Vector2d& p_m) const;

  // The lowest terrain under a footprint (outer ring minus holes), metres: the minimum over the grid
  // samples inside it, the bilinear heights at its ring vertices and where its edges cross grid lines.
  // Points without data are ignored; nullopt when none has data (or the footprint is empty).
  std::optional<double> min_height_under_m(const model::Polygon2& footprint) const;
};

struct TerrainOptions {
  double spacing_m = 10.0;                 // output sample spacing, metres, > 0
  std::size_t max_samples = 16'000'000;    // limit on nx*ny (and on DEM posts read: 4x this)
  double min_coverage = 0.99;              // least fraction of the area's samples the DEM must cover, (0, 1]
  std::size_t max_void_fill_posts = 64;    // no-data holes of at most this many DEM posts are filled
};

struct TerrainReport {
  std::string source_crs;           // the DEM's CRS, as a name (e.g. "WGS 84", "WGS 84 / UTM zone 32N")
  std::string vertical_reference;   // how heights were read: "assumed orthometric (no vertical CRS)",
                                    // "EGM96 height", or "converted from <vertical CRS> to EGM96"
  int dem_width = 0, dem_height = 0;  // the DEM raster size, posts
  std::size_t void_posts = 0;         // no-data posts in the part of the DEM that was read
  std::size_t implausible_posts = 0;  // of those, posts whose height lies outside Earth's relief
                                      // ([-500, 9000] m): a damaged file's spike, taken as no data
  std::size_t filled_posts = 0;       // of those, filled by inverse-distance interpolation
  std::size_t filled_samples = 0;     // output samples whose height uses a filled post
  std::size_t nodata_samples = 0;     // output samples left NaN (outside the DEM or in a large gap)
  double coverage = 0.0;              // fraction of output samples inside the DEM's extent
  double min_h_m = 0.0;               // lowest and highest output height (NaN when none has data)
  double max_h_m = 0.0;
};

// Reads a DEM (SRTM .hgt, GeoTIFF, AAIGrid, anything GDAL opens; band 1 with its no-data value,
// scale and offset) and resamples it bilinearly onto a grid in W covering `area` (origin at
// area.min_m; enough samples to reach area.max_m). For each sample: W (x, y) -> WGS84 lon/lat
// (frame) -> DEM CRS (PROJ, via OGRCoordinateTransformation) -> DEM post coordinates -> bilinear
// of the 4 posts around it. Pixel-is-point and pixel-is-area rasters are both handled through the
// geotransform GDAL reports (which always refers to pixel corners); a post is a pixel's centre.
// Heights: a DEM with no vertical CRS (SRTM, most GeoTIFFs) is taken as orthometric; one with a
// vertical CRS other than EGM96, or a 3D CRS (ellipsoidal heights), is converted to EGM96 heights
// by PROJ (needs its grids, e.g. egm96_15.gtx; InputError when the conversion is not available).
// A post outside Earth's relief ([-500, 9000] m after scale and offset) is no data too (counted).
// No-data holes of at most options.max_void_fill_posts posts are filled by inverse-distance
// interpolation from the valid posts around them; larger gaps stay NaN. Both are counted in *report.
// Throws ave::base::core::InputError naming `dem` when: it can't be opened or has no raster band; it has no
// CRS or geotransform; `area` is empty or invalid, or needs more than max_samples samples; or the
// DEM covers less than options.min_coverage of the area (the message names the uncovered extent).
TerrainGrid load_terrain(const std::filesystem::path& dem, const base::geo::WorldFrame& frame, const Box2& area,
                         const TerrainOptions& options = {}, TerrainReport* report = nullptr);

// A regular-grid triangle mesh of the terrain: two triangles per cell whose 4 corners have data,
// counter-clockwise seen from above (normals up), vertices shared between the cells of one sample,
// smooth normals from central differences (one-sided at the edges of the data), uvs = (x, y) in metres.
model::Mesh terrain_mesh(const TerrainGrid& grid);

} // namespace ave::world::terrain
