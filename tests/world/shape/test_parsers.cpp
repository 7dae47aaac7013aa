// The S3DB value parsers: lengths with units, colours, compass directions.
#include "ave/world/shape/s3db_tags.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace ave::world {
namespace {

TEST(ParseLength, AcceptsMetresWithAndWithoutUnits) {
  const std::vector<std::pair<std::string, double>> cases = {
      {"12", 12.0},       {"12.5", 12.5},     {" 12.5 ", 12.5},   {".5", 0.5},          {"12.", 12.0},
      {"0", 0.0},         {"12 m", 12.0},     {"12m", 12.0},      {"12.5m", 12.5},      {"12 M", 12.0},
      {"7 metres", 7.0},  {"7 meters", 7.0},  {"1 metre", 1.0},   {"1 meter", 1.0},     {"3 km", 3000.0},
      {"0.2km", 200.0},   {"120 cm", 1.2},    {"900 mm", 0.9},    {"12\tm", 12.0},
  };
  for (const auto& [text, expected_m] : cases) {
    const auto parsed = shape::parse_length_m(text);
    ASSERT_TRUE(parsed.has_value()) << text;
    EXPECT_NEAR(*parsed, expected_m, 1e-9) << text;
  }
}

TEST(ParseLength, AcceptsFeetAndInches) {
  const std::vector<std::pair<std::string, double>> cases = {
      {"40'", 40 * 0.3048},          {"40 '", 40 * 0.3048},        {"40 ft", 40 * 0.3048},
      {"40ft", 40 * 0.3048},         {"40 FT", 40 * 0.3048},       {"40 feet", 40 * 0.3048},
      {"1 foot", 0.3048},            {"12'6\"", 12 * 0.3048 + 6 * 0.0254},
      {"12' 6\"", 12 * 0.3048 + 6 * 0.0254},                       {"12'6.5\"", 12 * 0.3048 + 6.5 * 0.0254},
      {"6\"", 6 * 0.0254},           {"6 in", 6 * 0.0254},         {"6 inches", 6 * 0.0254},
      {"0'11\"", 11 * 0.0254},
  };
  for (const auto& [text, expected_m] : cases) {
    const auto parsed = shape::parse_length_m(text);
    ASSERT_TRUE(parsed.has_value()) << text;
    EXPECT_NEAR(*parsed, expected_m, 1e-9) << text;
  }
}

TEST(ParseLength, RejectsAmbiguousOrInvalidValues) {
  // Comma decimals are rejected: "1,500" could be 1.5 or 1500, and OSM asks for '.'.
  for (const std::string text :
       {"", " ", "abc", "1,5", "1,5 m", "-5", "-0.5 m", "+5", "nan", "NaN", "inf", "1e3", "12;15", "12 m;15 m",
        "~12", "12 mi", "12 yards", "12 m tall", "1.2.3", ".", "12'6", "12'13\"", "12'x\"", "m", "'", "0x10",
        "12 m 5", "approx 12", "12''"}) {
    EXPECT_FALSE(shape::parse_length_m(text).has_value()) << '"' << text << '"';
  }
}

TEST(ParseLength, RejectsOverflow) {
  const std::string huge = "1" + std::string(400, '0');
  EXPECT_FALSE(shape::parse_length_m(huge).has_value());
}

TEST(ParseColour, KnowsCssNamesCaseInsensitively) {
  EXPECT_EQ(shape::parse_colour("white"), (model::Rgb8{255, 255, 255}));
  EXPECT_EQ(shape::parse_colour("WHITE"), (model::Rgb8{255, 255, 255}));
  EXPECT_EQ(shape::parse_colour("Black"), (model::Rgb8{0, 0, 0}));
  EXPECT_EQ(shape::parse_colour("yellow"), (model::Rgb8{255, 255, 0}));
  EXPECT_EQ(shape::parse_colour("grey"), (model::Rgb8{128, 128, 128}));
  EXPECT_EQ(shape::parse_colour("gray"), shape::parse_colour("grey"));
  EXPECT_EQ(shape::parse_colour("brown"), (model::Rgb8{0xA5, 0x2A, 0x2A}));
  EXPECT_EQ(shape::parse_colour("beige"), (model::Rgb8{0xF5, 0xF5, 0xDC}));
  EXPECT_EQ(shape::parse_colour("aliceblue"), (model::Rgb8{0xF0, 0xF8, 0xFF}));       // first in the list
  EXPECT_EQ(shape::parse_colour("yellowgreen"), (model::Rgb8{0x9A, 0xCD, 0x32}));     // last in the list
  EXPECT_EQ(shape::parse_colour("lightgoldenrodyellow"), (model::Rgb8{0xFA, 0xFA, 0xD2}));
  EXPECT_EQ(shape::parse_colour("rebeccapurple"), std::nullopt);  // CSS4 only, not in CSS3's 147
}

TEST(ParseColour, AcceptsOsmSpellings) {
  EXPECT_EQ(shape::parse_colour("light grey"), (model::Rgb8{0xD3, 0xD3, 0xD3}));
  EXPECT_EQ(shape::parse_colour("light_grey"), shape::parse_colour("lightgrey"));
  EXPECT_EQ(shape::parse_colour("Light-Gray"), shape::parse_colour("lightgray"));
  EXPECT_EQ(shape::parse_colour("dark red"), (model::Rgb8{0x8B, 0, 0}));
  EXPECT_TRUE(shape::parse_colour("cream").has_value());
  EXPECT_TRUE(shape::parse_colour("terracotta").has_value());
  EXPECT_TRUE(shape::parse_colour("light brown").has_value());
  EXPECT_TRUE(shape::parse_colour("dark_brown").has_value());
  EXPECT_TRUE(shape::parse_colour("sand").has_value());
  EXPECT_TRUE(shape::parse_colour("ochre").has_value());
}

TEST(ParseColour, ParsesHex) {
  EXPECT_EQ(shape::parse_colour("#BDB9BA"), (model::Rgb8{0xBD, 0xB9, 0xBA}));  // as tagged in Monaco
  EXPECT_EQ(shape::parse_colour("#bdb9ba"), (model::Rgb8{0xBD, 0xB9, 0xBA}));
  EXPECT_EQ(shape::parse_colour("#fff"), (model::Rgb8{255, 255, 255}));
  EXPECT_EQ(shape::parse_colour("#F80"), (model::Rgb8{0xFF, 0x88, 0x00}));
  EXPECT_EQ(shape::parse_colour("#000000"), (model::Rgb8{0, 0, 0}));
  EXPECT_EQ(shape::parse_colour(" #123456 "), (model::Rgb8{0x12, 0x34, 0x56}));
}

TEST(ParseColour, RejectsInvalid) {
  for (const std::string text : {"", "#", "#12", "#1234", "#12345", "#1234567", "#12345678", "#ggg", "#12345g",
                                 "123456", "bdb9ba", "notacolour", "white;red", "rgb(1,2,3)", "multicolour"}) {
    EXPECT_FALSE(shape::parse_colour(text).has_value()) << '"' << text << '"';
  }
}

TEST(ParseDirection, KnowsAllSixteenCompassPoints) {
  const std::vector<std::string> points = {"N", "NNE", "NE", "ENE", "E", "ESE", "SE", "SSE",
                                           "S", "SSW", "SW", "WSW", "W", "WNW", "NW", "NNW"};
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto rad = shape::parse_direction_rad(points[i]);
    ASSERT_TRUE(rad.has_value()) << points[i];
    EXPECT_NEAR(*rad, static_cast<double>(i) * std::numbers::pi / 8.0, 1e-12) << points[i];
  }
  EXPECT_EQ(shape::parse_direction_rad("sw"), shape::parse_direction_rad("SW"));
  EXPECT_EQ(shape::parse_direction_rad(" Sw "), shape::parse_direction_rad("SW"));
}

TEST(ParseDirection, ParsesAndWrapsDegrees) {
  const std::vector<std::pair<std::string, double>> cases = {
      {"0", 0.0}, {"90", 90.0}, {"225", 225.0}, {"22.5", 22.5}, {"360", 0.0}, {"450", 90.0},
      {"-45", 315.0}, {"-360", 0.0}, {"225\xC2\xB0", 225.0}, {"359.9", 359.9},
  };
  for (const auto& [text, expected_deg] : cases) {
    const auto rad = shape::parse_direction_rad(text);
    ASSERT_TRUE(rad.has_value()) << text;
    EXPECT_NEAR(*rad, expected_deg * std::numbers::pi / 180.0, 1e-12) << text;
    EXPECT_GE(*rad, 0.0);
    EXPECT_LT(*rad, 2.0 * std::numbers::pi);
  }
  // A tiny negative angle wraps to 360 - epsilon, which must not round to exactly 2*pi.
  const auto tiny = shape::parse_direction_rad("-0.00000000000000001");
  ASSERT_TRUE(tiny.has_value());
  EXPECT_LT(*tiny, 2.0 * std::numbers::pi);
}

TEST(ParseDirection, RejectsInvalid) {
  for (const std::string text : {"", "north", "NNNE", "X", "abc", "1,5", "12;15", "--5", "nan", "45 deg", "N 10"}) {
    EXPECT_FALSE(shape::parse_direction_rad(text).has_value()) << '"' << text << '"';
  }
}

} // namespace
} // namespace ave::world
