// Tests of ave_world_terrain: the real SRTM tile and its AAIGrid crop, reprojected copies,
// synthetic GeoTIFFs with known surfaces, errors, voids, footprints and the mesh.
#include "ave/world/terrain/terrain.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace {

using ave::base::core::InputError;
using ave::base::geo::Geodetic;
using ave::base::geo::WorldFrame;
using ave::world::terrain::Box2;
using ave::world::terrain::load_terrain;
using ave::world::terrain::TerrainGrid;
using ave::world::terrain::TerrainOptions;
using ave::world::terrain::TerrainReport;
namespace fs = std::filesystem;

const Geodetic kMonaco{43.7384, 7.4246};
constexpr const char* kHgt = "data/geo/N43E007.hgt";
constexpr const char* kCrop = "data/geo/monaco_srtm3_crop.asc";

Box2 box(double x0, double y0, double x1, double y1) { return Box2{{x0, y0}, {x1, y1}}; }

// The value of one SRTM post (column c from 7 E, row r from 44 N) through GDAL's own tool.
std::optional<double> post_value(const fs::path& hgt, int c, int r) {
  const auto res = ave::test::run_process({"gdallocationinfo", "-valonly", hgt.string(), std::to_string(c),
                                           std::to_string(r)});
  if (res.exit_code != 0 || res.out.empty()) return std::nullopt;
  return std::stod(res.out);
}

// A one-band GeoTIFF written with GDAL's API. `srs_text` empty: no CRS.
void write_geotiff(const fs::path& path, const std::string& srs_text, const std::array<double, 6>& gt, int w, int h,
                   GDALDataType type, const std::function<double(int, int)>& value,
                   std::optional<double> nodata = std::nullopt) {
  GDALAllRegister();
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  ASSERT_NE(drv, nullptr);
  GDALDatasetUniquePtr ds(drv->Create(path.string().c_str(), w, h, 1, type, nullptr));
  ASSERT_TRUE(ds);
  std::array<double, 6> g = gt;
  ASSERT_EQ(ds->SetGeoTransform(g.data()), CE_None);
  if (!srs_text.empty()) {
    OGRSpatialReference srs;
    ASSERT_EQ(srs.SetFromUserInput(srs_text.c_str()), OGRERR_NONE) << srs_text;
    ASSERT_EQ(ds->SetSpatialRef(&srs), CE_None);
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (nodata) {
    ASSERT_EQ(band->SetNoDataValue(*nodata), CE_None);
  }
  std::vector<double> buf(static_cast<std::size_t>(w) * h);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) buf[static_cast<std::size_t>(r) * w + c] = value(c, r);
  ASSERT_EQ(band->RasterIO(GF_Write, 0, 0, w, h, buf.data(), w, h, GDT_Float64, 0, 0, nullptr), CE_None);
}

// A plane in UTM 32N grid coordinates around Monaco, on a 10 m pixel-is-area grid.
struct PlaneDem {
  double e0 = 0, n0 = 0;           // UTM of the raster's north-west corner
  double a = 0.05, b = -0.03, c = 200.0;
  int w = 600, h = 600;
  double px_m = 10.0;
  double z(double e, double n) const { return a * (e - e0) + b * (n - n0) + c; }
  std::array<double, 6> gt() const { return {e0, px_m, 0.0, n0, 0.0, -px_m}; }
  // Post (pixel centre) height.
  double post(int col, int row) const { return z(e0 + (col + 0.5) * px_m, n0 - (row + 0.5) * px_m); }
};

PlaneDem plane_around(const WorldFrame& frame) {
  PlaneDem p;
  // Align the corner to whole metres 3 km west/north of the anchor's UTM position.
  p.e0 = std::floor(frame.origin_easting_m() - 3000.0);
  p.n0 = std::floor(frame.origin_northing_m() + 3000.0);
  return p;
}

double max_abs_error_vs_plane(const TerrainGrid& g, const WorldFrame& frame, const PlaneDem& p, int* checked) {
  const ave::base::geo::UtmProjection utm32({32, true});
  double worst = 0.0;
  *checked = 0;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const auto en = utm32.forward(frame.to_geodetic(g.position_m(i, j)));
      const double want = p.z(en.easting_m, en.northing_m);
      if (std::isnan(g.at(i, j))) return std::numeric_limits<double>::infinity();
      worst = std::max(worst, std::abs(g.at(i, j) - want));
      ++*checked;
    }
  return worst;
}

// --- real SRTM -----------------------------------------------------------------------------

TEST(TerrainSrtm, ReadmeSamplesAndExactPosts) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  if (!ave::test::program_available("gdallocationinfo")) GTEST_SKIP() << "gdallocationinfo not in PATH";
  const WorldFrame frame(kMonaco);
  struct Sample { Geodetic p; double readme_m; };
  for (const Sample& s : {Sample{{43.7314, 7.4197}, 58.0}, Sample{{43.75, 7.43}, 116.0}}) {
    // Post coordinates of the point: posts sit on multiples of 3" from 44 N, 7 E.
    const double cu = (s.p.lon_deg - 7.0) * 1200.0;
    const double rv = (44.0 - s.p.lat_deg) * 1200.0;
    const int c_near = static_cast<int>(std::lround(cu));
    const int r_near = static_cast<int>(std::lround(rv));
    const auto nearest = post_value(hgt, c_near, r_near);
    ASSERT_TRUE(nearest);
    EXPECT_EQ(*nearest, s.readme_m) << "README sample " << s.p.lat_deg << " N " << s.p.lon_deg << " E";

    // Bilinear at the point itself: inside the hull of its 4 posts, within their spread of the nearest.
    const Eigen::Vector2d x = frame.to_local_m(s.p);
    const TerrainGrid g = load_terrain(hgt, frame, box(x.x() - 50, x.y() - 50, x.x() + 50, x.y() + 50));
    const auto h = g.height_at_m(x);
    ASSERT_TRUE(h);
    double lo = 1e9, hi = -1e9;
    const int c0 = static_cast<int>(std::floor(cu)), r0 = static_cast<int>(std::floor(rv));
    for (int dr = 0; dr <= 1; ++dr)
      for (int dc = 0; dc <= 1; ++dc) {
        const auto pv = post_value(hgt, c0 + dc, r0 + dr);
        ASSERT_TRUE(pv);
        lo = std::min(lo, *pv);
        hi = std::max(hi, *pv);
      }
    // height_at_m interpolates the 10 m grid, which interpolates the posts: still within their hull.
    EXPECT_GE(*h, lo - 1e-3);
    EXPECT_LE(*h, hi + 1e-3);
    std::printf("[ figures  ] %.4f N %.4f E: bilinear %.2f m, nearest post %.0f m, posts %.0f..%.0f m\n",
                s.p.lat_deg, s.p.lon_deg, *h, *nearest, lo, hi);

    // Exact: a grid whose first sample lies on the nearest post reproduces the post value.
    const Geodetic post{44.0 - r_near / 1200.0, 7.0 + c_near / 1200.0};
    const Eigen::Vector2d xp = frame.to_local_m(post);
    TerrainReport rep;
    const TerrainGrid gp = load_terrain(hgt, frame, box(xp.x(), xp.y(), xp.x() + 30, xp.y() + 30), {}, &rep);
    EXPECT_NEAR(gp.at(0, 0), *nearest, 1e-3);
    EXPECT_DOUBLE_EQ(gp.vertical_resolution_m, 1.0);
    EXPECT_EQ(rep.source_crs, "WGS 84");
    EXPECT_EQ(rep.dem_width, 1201);
    EXPECT_EQ(rep.dem_height, 1201);
  }
}

TEST(TerrainSrtm, AaigridCropMatchesHgt) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  AVE_REQUIRE_SHARED_FILE(crop, kCrop);
  const WorldFrame frame(kMonaco);
  const Box2 area = box(-2000, -2000, 2000, 2000);
  TerrainReport rh, rc;
  const TerrainGrid a = load_terrain(hgt, frame, area, {}, &rh);
  const TerrainGrid b = load_terrain(crop, frame, area, {}, &rc);
  ASSERT_EQ(a.nx, 401);
  ASSERT_EQ(a.ny, 401);
  ASSERT_EQ(b.nx, a.nx);
  ASSERT_EQ(b.ny, a.ny);
  EXPECT_EQ(rh.nodata_samples, 0u);
  EXPECT_EQ(rc.nodata_samples, 0u);
  EXPECT_DOUBLE_EQ(rh.coverage, 1.0);
  double worst = 0.0;
  for (std::size_t k = 0; k < a.h_msl_m.size(); ++k) worst = std::max(worst, double(std::abs(a.h_msl_m[k] - b.h_msl_m[k])));
  EXPECT_LT(worst, 0.01);
  // Monaco: from the sea to the slopes of Mont Agel's foothills.
  EXPECT_LT(rh.min_h_m, 10.0);
  EXPECT_GT(rh.max_h_m, 300.0);
  std::printf("[ figures  ] 4x4 km at 10 m: %d x %d samples, h %.1f..%.1f m, max |hgt - asc| = %.2g m (%s, %s)\n",
              a.nx, a.ny, rh.min_h_m, rh.max_h_m, worst, rc.source_crs.c_str(), rc.vertical_reference.c_str());
}

// A pixel-is-point GeoTIFF (gdal_translate keeps SRTM's AREA_OR_POINT=Point) gives the tile's heights.
TEST(TerrainSrtm, PixelIsPointGeotiffMatchesHgt) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  if (!ave::test::program_available("gdal_translate")) GTEST_SKIP() << "gdal_translate not in PATH";
  ave::test::ScratchDir dir;
  const fs::path tif = dir / "point.tif";
  const auto res = ave::test::run_process({"gdal_translate", "-q", "-of", "GTiff", "-srcwin", "460", "270", "100",
                                           "90", hgt.string(), tif.string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  const auto info = ave::test::run_process({"gdalinfo", tif.string()});
  EXPECT_NE(info.out.find("AREA_OR_POINT=Point"), std::string::npos) << info.out;
  const WorldFrame frame(kMonaco);
  const Box2 area = box(-1500, -1500, 1500, 1500);
  const TerrainGrid a = load_terrain(hgt, frame, area);
  const TerrainGrid b = load_terrain(tif, frame, area);
  ASSERT_EQ(a.h_msl_m.size(), b.h_msl_m.size());
  double worst = 0.0;
  for (std::size_t k = 0; k < a.h_msl_m.size(); ++k) worst = std::max(worst, double(std::abs(a.h_msl_m[k] - b.h_msl_m[k])));
  EXPECT_LT(worst, 1e-3);
}

// gdalwarp the tile to a projected CRS; heights agree with the geographic source within resampling error.
TEST(TerrainSrtm, ReprojectedCopiesAgree) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  if (!ave::test::program_available("gdalwarp")) GTEST_SKIP() << "gdalwarp not in PATH";
  const WorldFrame frame(kMonaco);
  const Box2 area = box(-2000, -2000, 2000, 2000);
  const TerrainGrid ref = load_terrain(hgt, frame, area);
  ave::test::ScratchDir dir;
  struct Case { std::string srs; std::string res; std::string te; };
  // Output extents in each CRS, a little larger than the area.
  for (const Case& c : {Case{"EPSG:32632", "30", "7.38 43.70 7.47 43.78"}, Case{"EPSG:3857", "40", "7.38 43.70 7.47 43.78"}}) {
    const fs::path out = dir / ("warped_" + c.srs.substr(5) + ".tif");
    std::vector<std::string> argv{"gdalwarp", "-q", "-t_srs", c.srs, "-tr", c.res, c.res, "-r", "bilinear",
                                  "-te_srs", "EPSG:4326", "-te"};
    for (std::size_t p = 0, q; p < c.te.size(); p = q + 1) {
      q = c.te.find(' ', p);
      if (q == std::string::npos) q = c.te.size();
      argv.push_back(c.te.substr(p, q - p));
    }
    argv.push_back(hgt.string());
    argv.push_back(out.string());
    const auto res = ave::test::run_process(argv);
    ASSERT_EQ(res.exit_code, 0) << res.err;
    TerrainReport rep;
    const TerrainGrid g = load_terrain(out, frame, area, {}, &rep);
    EXPECT_EQ(rep.nodata_samples, 0u);
    double sum2 = 0.0, worst = 0.0;
    for (std::size_t k = 0; k < g.h_msl_m.size(); ++k) {
      const double d = g.h_msl_m[k] - ref.h_msl_m[k];
      sum2 += d * d;
      worst = std::max(worst, std::abs(d));
    }
    const double rms = std::sqrt(sum2 / static_cast<double>(g.h_msl_m.size()));
    // Two bilinear resamplings of a 90 m DEM: under a metre RMS here (0.4-0.5 m measured), with
    // about 10 m at single samples on Monaco's cliffs.
    EXPECT_LT(rms, 2.0) << c.srs;
    EXPECT_LT(worst, 30.0) << c.srs;
    std::printf("[ figures  ] %s at %s m (%s): RMS %.2f m, max %.1f m vs the geographic tile\n", c.srs.c_str(),
                c.res.c_str(), rep.source_crs.c_str(), rms, worst);
  }
}

// --- synthetic DEMs with known surfaces ----------------------------------------------------

TEST(TerrainSynthetic, ProjectedPlaneIsReproducedExactly) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const PlaneDem p = plane_around(frame);
  const fs::path tif = dir / "plane32632.tif";
  write_geotiff(tif, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float64, [&](int c, int r) { return p.post(c, r); });
  TerrainReport rep;
  const TerrainGrid g = load_terrain(tif, frame, box(-1500, -1200, 1700, 1400), {.spacing_m = 7.3}, &rep);
  int n = 0;
  const double err = max_abs_error_vs_plane(g, frame, p, &n);
  EXPECT_LT(err, 1e-3);
  EXPECT_GT(n, 100'000);
  EXPECT_EQ(rep.source_crs, "WGS 84 / UTM zone 32N");
  EXPECT_LT(g.vertical_resolution_m, 1e-6);

  // The same DEM in a world frame on UTM 31 (rotated grid, ~2.7 deg convergence): still exact.
  const WorldFrame frame31(kMonaco, ave::base::geo::UtmZone{31, true});
  const Eigen::Vector2d c31 = frame31.to_local_m(kMonaco);
  const TerrainGrid g31 = load_terrain(tif, frame31, box(c31.x() - 1500, c31.y() - 1500, c31.x() + 1500,
                                                         c31.y() + 1500), {.spacing_m = 11.0});
  int n31 = 0;
  const double err31 = max_abs_error_vs_plane(g31, frame31, p, &n31);
  EXPECT_LT(err31, 1e-3);
  std::printf("[ figures  ] plane in EPSG:32632: max error %.2g m over %d samples (W on UTM 32), %.2g m over %d "
              "(W on UTM 31)\n", err, n, err31, n31);
}

TEST(TerrainSynthetic, VerticalCrs) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const PlaneDem p = plane_around(frame);
  const auto val = [&](int c, int r) { return p.post(c, r); };
  const Box2 area = box(-500, -500, 500, 500);
  const fs::path plain = dir / "plain.tif";
  write_geotiff(plain, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float64, val);
  TerrainReport r0;
  const TerrainGrid g0 = load_terrain(plain, frame, area, {}, &r0);
  EXPECT_EQ(r0.vertical_reference, "assumed orthometric (no vertical CRS)");

  const fs::path egm = dir / "egm96.tif";
  write_geotiff(egm, "EPSG:32632+5773", p.gt(), p.w, p.h, GDT_Float64, val);
  TerrainReport r1;
  const TerrainGrid g1 = load_terrain(egm, frame, area, {}, &r1);
  EXPECT_EQ(r1.vertical_reference, "EGM96 height");
  EXPECT_EQ(g1.h_msl_m, g0.h_msl_m);

  // Ellipsoidal heights (a 3D CRS, kept exactly by a VRT): converted by the EGM96 undulation,
  // N = 48.73 m at the anchor (gdaltransform -s_srs EPSG:4979 -t_srs EPSG:4326+5773).
  OGRSpatialReference utm3d;
  ASSERT_EQ(utm3d.SetFromUserInput("EPSG:32632"), OGRERR_NONE);
  ASSERT_EQ(utm3d.PromoteTo3D(nullptr), OGRERR_NONE);
  char* wkt = nullptr;
  const char* const wkt_opts[] = {"FORMAT=WKT2_2019", nullptr};
  ASSERT_EQ(utm3d.exportToWkt(&wkt, wkt_opts), OGRERR_NONE);
  std::string wkt_s(wkt);
  CPLFree(wkt);
  std::string esc;
  for (const char ch : wkt_s) esc += ch == '"' ? std::string("&quot;") : ch == '<' ? std::string("&lt;") : std::string(1, ch);
  const fs::path vrt = dir / "ellipsoidal.vrt";
  {
    std::FILE* f = std::fopen(vrt.string().c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f,
                 "<VRTDataset rasterXSize=\"%d\" rasterYSize=\"%d\">\n <SRS>%s</SRS>\n"
                 " <GeoTransform>%.3f, %.3f, 0, %.3f, 0, %.3f</GeoTransform>\n"
                 " <VRTRasterBand dataType=\"Float64\" band=\"1\"><SimpleSource><SourceFilename relativeToVRT=\"1\">"
                 "plain.tif</SourceFilename><SourceBand>1</SourceBand></SimpleSource></VRTRasterBand>\n</VRTDataset>\n",
                 p.w, p.h, esc.c_str(), p.e0, p.px_m, p.n0, -p.px_m);
    std::fclose(f);
  }
  TerrainReport r2;
  TerrainGrid g2;
  try {
    g2 = load_terrain(vrt, frame, area, {}, &r2);
  } catch (const InputError& e) {
    GTEST_SKIP() << "PROJ cannot apply EGM96 here (grid egm96_15.gtx missing?): " << e.what();
  }
  EXPECT_NE(r2.vertical_reference.find("ellipsoidal"), std::string::npos) << r2.vertical_reference;
  const int ci = g0.nx / 2, cj = g0.ny / 2;  // sample (0, 0) of W = the anchor
  ASSERT_NEAR(g0.position_m(ci, cj).norm(), 0.0, 1e-9);
  const double n_anchor = g0.at(ci, cj) - g2.at(ci, cj);
  EXPECT_NEAR(n_anchor, 48.73, 0.02);
  std::printf("[ figures  ] ellipsoidal DEM: h_ell - h_msl at the anchor = %.3f m (%s)\n", n_anchor,
              r2.vertical_reference.c_str());
}

// --- errors --------------------------------------------------------------------------------

template <typename F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TerrainErrors, AreaNotCovered) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  const WorldFrame frame(kMonaco);
  // 100 km east: about 8.67 E, outside the 7..8 E tile.
  const std::string msg = input_error_of([&] { load_terrain(hgt, frame, box(99'000, -1000, 101'000, 1000)); });
  EXPECT_NE(msg.find("N43E007.hgt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("covers only 0.0%"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not covered"), std::string::npos) << msg;
  // Half outside (straddling 8 E, about 46 km east): also refused, naming the missing part.
  const std::string half = input_error_of([&] { load_terrain(hgt, frame, box(44'000, -1000, 48'000, 1000)); });
  EXPECT_NE(half.find("N43E007.hgt"), std::string::npos) << half;
  EXPECT_NE(half.find("not covered"), std::string::npos) << half;
  EXPECT_EQ(half.find("covers only 0.0%"), std::string::npos) << half;
  // ... but accepted with a low enough min_coverage, leaving the outside as no data.
  TerrainReport rep;
  const TerrainGrid g = load_terrain(hgt, frame, box(44'000, -1000, 48'000, 1000), {.min_coverage = 0.1}, &rep);
  EXPECT_GT(rep.nodata_samples, 0u);
  EXPECT_LT(rep.nodata_samples, g.h_msl_m.size());
  std::printf("[ figures  ] 8 E straddle: coverage %.3f, %zu of %zu samples without data\n%s\n", rep.coverage,
              rep.nodata_samples, g.h_msl_m.size(), half.c_str());
}

TEST(TerrainErrors, BadFilesAndAreas) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const Box2 area = box(-100, -100, 100, 100);

  const fs::path missing = dir / "missing.tif";
  const std::string missing_msg = input_error_of([&] { load_terrain(missing, frame, area); });
  EXPECT_NE(missing_msg.find("missing.tif"), std::string::npos) << missing_msg;
  EXPECT_NE(missing_msg.find("no such file"), std::string::npos) << missing_msg;

  const fs::path junk = dir / "junk.tif";
  {
    std::FILE* f = std::fopen(junk.string().c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("not a raster\n", f);
    std::fclose(f);
  }
  const std::string junk_msg = input_error_of([&] { load_terrain(junk, frame, area); });
  EXPECT_NE(junk_msg.find("junk.tif"), std::string::npos) << junk_msg;
  EXPECT_NE(junk_msg.find("cannot open"), std::string::npos) << junk_msg;

  const PlaneDem p = plane_around(frame);
  const fs::path nocrs = dir / "nocrs.tif";
  write_geotiff(nocrs, "", p.gt(), 50, 50, GDT_Int16, [](int, int) { return 5.0; });
  const std::string crs_msg = input_error_of([&] { load_terrain(nocrs, frame, area); });
  EXPECT_NE(crs_msg.find("nocrs.tif"), std::string::npos) << crs_msg;
  EXPECT_NE(crs_msg.find("no coordinate reference system"), std::string::npos) << crs_msg;

  const fs::path good = dir / "good.tif";
  write_geotiff(good, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float32, [&](int c, int r) { return p.post(c, r); });
  for (const Box2& bad : {box(0, 0, 0, 100), box(0, 0, 100, 0), box(10, 0, 0, 100),
                          box(0, 0, std::numeric_limits<double>::quiet_NaN(), 100)}) {
    const std::string m = input_error_of([&] { load_terrain(good, frame, bad); });
    EXPECT_NE(m.find("good.tif"), std::string::npos) << m;
    EXPECT_NE(m.find("empty or invalid"), std::string::npos) << m;
  }
  EXPECT_NE(input_error_of([&] { load_terrain(good, frame, area, {.spacing_m = 0.0}); }).find("spacing"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] { load_terrain(good, frame, area, {.spacing_m = 0.01}); }).find("limit"),
            std::string::npos);
  EXPECT_NO_THROW(load_terrain(good, frame, area));
}

// --- voids ---------------------------------------------------------------------------------

TEST(TerrainVoids, SmallHolesFilledLargeGapsCounted) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const PlaneDem p = plane_around(frame);
  // Post (col, row) of the anchor in the raster.
  const int ac = static_cast<int>((frame.origin_easting_m() - p.e0) / p.px_m);
  const int ar = static_cast<int>((p.n0 - frame.origin_northing_m()) / p.px_m);
  constexpr double kNoData = -32768.0;
  // A 3x3 void at the anchor and a 20x20 gap (400 posts > 64) 1 km east of it.
  const auto val = [&](int c, int r) {
    if (std::abs(c - ac) <= 1 && std::abs(r - ar) <= 1) return kNoData;
    if (c >= ac + 100 && c < ac + 120 && r >= ar && r < ar + 20) return kNoData;
    return std::round(p.post(c, r));  // integer metres like SRTM
  };
  const fs::path tif = dir / "voids.tif";
  write_geotiff(tif, "EPSG:32632", p.gt(), p.w, p.h, GDT_Int16, val, kNoData);
  TerrainReport rep;
  const TerrainGrid g = load_terrain(tif, frame, box(-500, -500, 1500, 500), {.spacing_m = 5.0}, &rep);
  EXPECT_EQ(rep.void_posts, 9u + 400u);
  EXPECT_EQ(rep.filled_posts, 9u);
  EXPECT_GT(rep.filled_samples, 0u);
  EXPECT_GT(rep.nodata_samples, 0u);
  EXPECT_DOUBLE_EQ(g.vertical_resolution_m, 1.0);
  // The fill at the anchor: inverse-distance from the ring of posts around a plane, within a metre
  // (integer posts, and IDW is not exact on a slope).
  const auto h = g.height_at_m({0.0, 0.0});
  ASSERT_TRUE(h);
  EXPECT_NEAR(*h, p.z(frame.origin_easting_m(), frame.origin_northing_m()), 1.0);
  // The gap stays without data: its centre is ~1.1 km east, 100 m south of the anchor.
  EXPECT_FALSE(g.height_at_m({(ac + 110 + 0.5) * p.px_m + p.e0 - frame.origin_easting_m(),
                              p.n0 - (ar + 10 + 0.5) * p.px_m - frame.origin_northing_m()}));
  // Raising the limit fills it too.
  TerrainReport rep2;
  load_terrain(tif, frame, box(-500, -500, 1500, 500), {.spacing_m = 5.0, .max_void_fill_posts = 400}, &rep2);
  EXPECT_EQ(rep2.filled_posts, 409u);
  EXPECT_EQ(rep2.nodata_samples, 0u);
  std::printf("[ figures  ] voids: %zu void posts, %zu filled, %zu samples filled, %zu samples without data; "
              "fill at anchor %.2f m vs plane %.2f m\n", rep.void_posts, rep.filled_posts, rep.filled_samples,
              rep.nodata_samples, *h, p.z(frame.origin_easting_m(), frame.origin_northing_m()));
}

// Issue 14: a post of 1e9 m (a damaged file) is no data, filled from its neighbours, not a spike
// hundreds of kilometres high.
TEST(TerrainVoids, ImplausiblePostsAreNoData) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const PlaneDem p = plane_around(frame);
  const int ac = static_cast<int>((frame.origin_easting_m() - p.e0) / p.px_m);
  const int ar = static_cast<int>((p.n0 - frame.origin_northing_m()) / p.px_m);
  const auto val = [&](int c, int r) {
    if (c == ac && r == ar) return 1e9;
    if (c == ac + 10 && r == ar) return -1e7;
    return p.post(c, r);
  };
  const fs::path tif = dir / "spike.tif";
  write_geotiff(tif, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float64, val);
  TerrainReport rep;
  const TerrainGrid g = load_terrain(tif, frame, box(-500, -500, 500, 500), {.spacing_m = 5.0}, &rep);
  EXPECT_EQ(rep.implausible_posts, 2u);
  EXPECT_EQ(rep.filled_posts, 2u);
  EXPECT_LT(rep.max_h_m, 9000.0);
  const auto h = g.height_at_m({0.0, 0.0});
  ASSERT_TRUE(h);
  EXPECT_NEAR(*h, p.z(frame.origin_easting_m(), frame.origin_northing_m()), 1.0);
}

// --- footprints ----------------------------------------------------------------------------

TEST(TerrainFootprint, MinimumOverSlopeAndBowl) {
  ave::test::ScratchDir dir;
  const WorldFrame frame(kMonaco);
  const PlaneDem p = plane_around(frame);
  const fs::path tif = dir / "plane.tif";
  write_geotiff(tif, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float64, [&](int c, int r) { return p.post(c, r); });
  const TerrainGrid g = load_terrain(tif, frame, box(-300, -300, 300, 300), {.spacing_m = 10.0});
  // A rotated, concave footprint with a hole; on a plane the minimum is at a vertex of the outer ring.
  ave::world::model::Polygon2 fp;
  fp.outer.points_m = {{-43.3, -17.1}, {12.7, -61.9}, {57.2, 3.3}, {11.1, 8.8}, {21.9, 49.4}, {-38.5, 31.7}};
  fp.holes.push_back({{{0.0, 0.0}, {5.0, 10.0}, {-5.0, 10.0}}});
  const ave::base::geo::UtmProjection utm32({32, true});
  double want = 1e9;
  for (const auto& v : fp.outer.points_m) {
    const auto en = utm32.forward(frame.to_geodetic(v));
    want = std::min(want, p.z(en.easting_m, en.northing_m));
  }
  const auto got = g.min_height_under_m(fp);
  ASSERT_TRUE(got);
  EXPECT_NEAR(*got, want, 1e-3);

  // A bowl z = 100 + k r^2 around (e_c, n_c): the minimum lies inside, away from the boundary.
  const double e_c = frame.origin_easting_m() + 17.0, n_c = frame.origin_northing_m() - 9.0, k = 0.002;
  const fs::path bowl = dir / "bowl.tif";
  write_geotiff(bowl, "EPSG:32632", p.gt(), p.w, p.h, GDT_Float32, [&](int c, int r) {
    const double de = p.e0 + (c + 0.5) * p.px_m - e_c, dn = p.n0 - (r + 0.5) * p.px_m - n_c;
    return 100.0 + k * (de * de + dn * dn);
  });
  const TerrainGrid gb = load_terrain(bowl, frame, box(-300, -300, 300, 300), {.spacing_m = 2.0});
  const auto gotb = gb.min_height_under_m(fp);
  ASSERT_TRUE(gotb);
  // Bilinear over 10 m posts overestimates a parabola by at most k (d/2)^2 per axis = 0.1 m.
  EXPECT_GE(*gotb, 100.0 - 1e-3);
  EXPECT_LE(*gotb, 100.0 + 2 * k * 25.0 + 2 * k + 1e-3);  // + the 2 m grid's own offset
  // A footprint off the data or degenerate: nullopt.
  ave::world::model::Polygon2 off;
  off.outer.points_m = {{1000, 1000}, {1010, 1000}, {1010, 1010}};
  EXPECT_FALSE(g.min_height_under_m(off));
  EXPECT_FALSE(g.min_height_under_m(ave::world::model::Polygon2{}));
  std::printf("[ figures  ] footprint min: plane %.4f m (analytic %.4f), bowl %.4f m (analytic 100)\n", *got, want,
              *gotb);
}

// --- mesh ----------------------------------------------------------------------------------

void expect_mesh_up_and_finite(const ave::world::model::Mesh& m) {
  ASSERT_EQ(m.normals.size(), m.positions_m.size());
  ASSERT_EQ(m.uvs_m.size(), m.positions_m.size());
  for (std::size_t v = 0; v < m.positions_m.size(); ++v) {
    ASSERT_TRUE(m.positions_m[v].allFinite());
    ASSERT_TRUE(m.normals[v].allFinite());
    EXPECT_NEAR(m.normals[v].norm(), 1.0f, 1e-5f);
    EXPECT_GT(m.normals[v].z(), 0.0f);
  }
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    const auto& a = m.positions_m[m.indices[3 * t]];
    const auto& b = m.positions_m[m.indices[3 * t + 1]];
    const auto& c = m.positions_m[m.indices[3 * t + 2]];
    ASSERT_GT((b - a).cross(c - a).z(), 0.0) << "triangle " << t;
  }
}

TEST(TerrainMesh, CountsNormalsAndHoles) {
  TerrainGrid g;
  g.origin_m = {-20.0, 30.0};
  g.spacing_m = 5.0;
  g.nx = 7;
  g.ny = 5;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) g.h_msl_m.push_back(static_cast<float>(10.0 + 3.0 * i - 2.0 * j + 0.5 * i * j));
  const ave::world::model::Mesh full = terrain_mesh(g);
  EXPECT_EQ(full.triangle_count(), 2u * 6u * 4u);
  EXPECT_EQ(full.positions_m.size(), 35u);
  expect_mesh_up_and_finite(full);
  // Interior normal: the central-difference slope of 10 + 3i - 2j + 0.5ij at i=3, j=2 (per 5 m).
  const Eigen::Vector3f n = full.normals[2 * 7 + 3];
  const Eigen::Vector3f want = Eigen::Vector3d(-(3.0 + 0.5 * 2) / 5.0, -(-2.0 + 0.5 * 3) / 5.0, 1.0).normalized().cast<float>();
  EXPECT_LT((n - want).norm(), 1e-6f);
  EXPECT_FLOAT_EQ(full.uvs_m[8].x(), -15.0f);
  EXPECT_FLOAT_EQ(full.uvs_m[8].y(), 35.0f);

  // An interior sample without data removes its 4 cells; a corner one removes 1 cell and itself.
  g.h_msl_m[2 * 7 + 3] = std::numeric_limits<float>::quiet_NaN();
  g.h_msl_m[0] = std::numeric_limits<float>::quiet_NaN();
  const ave::world::model::Mesh holed = terrain_mesh(g);
  EXPECT_EQ(holed.triangle_count(), 48u - 8u - 2u);
  EXPECT_EQ(holed.positions_m.size(), 33u);
  expect_mesh_up_and_finite(holed);
}

TEST(TerrainMesh, MonacoSrtm) {
  AVE_REQUIRE_SHARED_FILE(hgt, kHgt);
  const WorldFrame frame(kMonaco);
  const TerrainGrid g = load_terrain(hgt, frame, box(-1000, -1000, 1000, 1000), {.spacing_m = 20.0});
  const ave::world::model::Mesh m = terrain_mesh(g);
  EXPECT_EQ(m.triangle_count(), 2u * (g.nx - 1) * (g.ny - 1));
  expect_mesh_up_and_finite(m);
  std::printf("[ figures  ] Monaco 2x2 km at 20 m: %zu vertices, %zu triangles\n", m.positions_m.size(),
              m.triangle_count());
}

}  // namespace
