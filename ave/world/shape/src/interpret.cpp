// S3DB tags -> BuildingShape. The order of the rules matters because they depend on each other:
// the roof's extent feeds a derived height, the height (with building:levels) gives the storey
// height used for building:min_level, and the height bounds min_height and the roof. Every tag
// is parsed once up front so that each bad value yields exactly one warning.
#include "ave/world/shape/s3db_tags.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"
#include "parse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace ave::world::shape {
namespace {

// The tallest building is 828 m and the most storeys 163: larger values are typos (a height in
// centimetres, a phone number) and would make one building dwarf the whole world.
constexpr double kMaxLength_m = 1000.0;
constexpr double kMaxLevels = 200.0;

struct RoofShapeName {
  std::string_view name;
  model::RoofShape shape;
};

constexpr std::array kRoofShapes{
    RoofShapeName{"flat", model::RoofShape::flat},           RoofShapeName{"skillion", model::RoofShape::skillion},
    RoofShapeName{"gabled", model::RoofShape::gabled},       RoofShapeName{"half-hipped", model::RoofShape::half_hipped},
    RoofShapeName{"half_hipped", model::RoofShape::half_hipped},  // a common misspelling with one meaning
    RoofShapeName{"hipped", model::RoofShape::hipped},       RoofShapeName{"pyramidal", model::RoofShape::pyramidal},
    RoofShapeName{"dome", model::RoofShape::dome},           RoofShapeName{"onion", model::RoofShape::onion},
    RoofShapeName{"round", model::RoofShape::round},         RoofShapeName{"gambrel", model::RoofShape::gambrel},
    RoofShapeName{"mansard", model::RoofShape::mansard},     RoofShapeName{"saltbox", model::RoofShape::saltbox},
    RoofShapeName{"cone", model::RoofShape::cone},
};

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::string format_m(double value_m) {
  // Two decimals are enough to tell the numbers apart in a warning and stay readable.
  std::string text = std::to_string(std::round(value_m * 100.0) / 100.0);
  while (!text.empty() && text.back() == '0') text.pop_back();
  if (!text.empty() && text.back() == '.') text.pop_back();
  return text + " m";
}

// Reads the tags and records warnings in the shape being built.
class TagReader {
public:
  TagReader(const model::Tags& tags, model::BuildingShape& shape) : tags_(tags), shape_(shape) {}

  const std::string* get(const std::string& key) const {
    const auto it = tags_.find(key);
    return it == tags_.end() ? nullptr : &it->second;
  }

  void warn(const std::string& key, std::string_view why) {
    const std::string* value = get(key);
    std::string text = key;
    text += '=';
    if (value) text += *value;
    text += ": ";
    text += why;
    shape_.warnings.push_back(std::move(text));
  }

  // A length tag in metres within [0, kMaxLength_m]; `positive` also rejects 0.
  std::optional<double> length(const std::string& key, bool positive) {
    const std::string* value = get(key);
    if (!value) return std::nullopt;
    const auto parsed = detail::parse_length(*value);
    return checked(key, parsed, positive, kMaxLength_m);
  }

  // A storey count (fractions allowed: roof:levels=0.5 is common) within [0, kMaxLevels].
  std::optional<double> levels(const std::string& key) {
    const std::string* value = get(key);
    if (!value) return std::nullopt;
    const auto parsed = detail::parse_decimal(*value);
    return checked(key, parsed, false, kMaxLevels);
  }

private:
  std::optional<double> checked(const std::string& key, const detail::Parsed<double>& parsed, bool positive,
                                double max) {
    if (!parsed.value) {
      warn(key, parsed.why);
      return std::nullopt;
    }
    if (positive && *parsed.value <= 0.0) {
      warn(key, "must be above 0");
      return std::nullopt;
    }
    if (*parsed.value > max) {
      warn(key, "implausibly large");
      return std::nullopt;
    }
    return parsed.value;
  }

  const model::Tags& tags_;
  model::BuildingShape& shape_;
};

// The type whose defaults apply: building:part=* for a part (S3DB allows building:part=<type>),
// else building=*; "yes" when untagged.
std::string_view building_type(const TagReader& reader, bool is_part) {
  const std::string* building = reader.get("building");
  if (is_part) {
    const std::string* part = reader.get("building:part");
    if (part && *part != "yes") return *part;
  }
  return building ? std::string_view(*building) : std::string_view("yes");
}

void interpret_appearance(TagReader& reader, model::BuildingShape& shape) {
  const auto colour = [&](const std::string& key) -> std::optional<model::Rgb8> {
    const std::string* value = reader.get(key);
    if (!value) return std::nullopt;
    const auto parsed = detail::parse_colour(*value);
    if (!parsed.value) reader.warn(key, parsed.why);
    return parsed.value;
  };
  shape.building_colour = colour("building:colour");
  if (!shape.building_colour) shape.building_colour = colour("colour");  // older, generic key
  shape.roof_colour = colour("roof:colour");
  if (const std::string* v = reader.get("building:material")) shape.building_material = *v;
  if (const std::string* v = reader.get("roof:material")) shape.roof_material = *v;

  if (const std::string* v = reader.get("roof:shape")) {
    const std::string name = lower(base::core::trim(*v));
    const auto* it = std::find_if(kRoofShapes.begin(), kRoofShapes.end(),
                                  [&](const RoofShapeName& row) { return row.name == name; });
    if (it != kRoofShapes.end()) shape.roof_shape = it->shape;
    else reader.warn("roof:shape", "unknown roof shape; using flat");
  }
  if (const std::string* v = reader.get("roof:direction")) {
    const auto parsed = detail::parse_direction(*v);
    if (parsed.value) shape.roof_direction_rad = parsed.value;
    else reader.warn("roof:direction", parsed.why);
  }
  if (const std::string* v = reader.get("roof:orientation")) {
    const std::string name = lower(base::core::trim(*v));
    if (name == "along") shape.roof_orientation = model::RoofOrientation::along;
    else if (name == "across") shape.roof_orientation = model::RoofOrientation::across;
    else reader.warn("roof:orientation", "not along or across; using along");
  }
}

} // namespace

void validate_shape_defaults(const ShapeDefaults& d) {
  // 100 m bounds every storey or roof anyone could mean, and keeps derived heights finite.
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0 && v <= 100.0; };
  if (!positive(d.level_height_m)) throw base::core::InputError("shape defaults", "level_height_m must be in (0, 100]");
  if (!positive(d.roof_level_height_m))
    throw base::core::InputError("shape defaults", "roof_level_height_m must be in (0, 100]");
  if (!positive(d.pitched_roof_height_m))
    throw base::core::InputError("shape defaults", "pitched_roof_height_m must be in (0, 100]");
  if (!positive(d.max_default_roof_fraction) || d.max_default_roof_fraction > 1.0)
    throw base::core::InputError("shape defaults", "max_default_roof_fraction must be in (0, 1]");
  if (!positive(d.roof_structure_thickness_m))
    throw base::core::InputError("shape defaults", "roof_structure_thickness_m must be in (0, 100]");
}

model::BuildingShape interpret_building_tags(const model::Tags& tags, bool is_part, const ShapeDefaults& defaults) {
  validate_shape_defaults(defaults);
  model::BuildingShape shape;
  TagReader reader(tags, shape);
  interpret_appearance(reader, shape);

  const std::string_view type = building_type(reader, is_part);
  const BuildingTypeDefaults& row = building_type_defaults_for(type);

  const auto height_tag = reader.length("height", true);
  const auto min_height_tag = reader.length("min_height", false);
  const auto roof_height_tag = reader.length("roof:height", false);
  const auto levels_tag = reader.levels("building:levels");
  const auto min_level_tag = reader.levels("building:min_level");
  const auto roof_levels_tag = reader.levels("roof:levels");

  // The roof's extent above the eaves. For a flat roof, roof:height/roof:levels still describe
  // storeys on top of building:levels, so they count in a derived height.
  const bool roof_defaulted = !roof_height_tag && !roof_levels_tag;
  double roof_extent_m = 0.0;
  if (roof_height_tag) roof_extent_m = *roof_height_tag;
  else if (roof_levels_tag) roof_extent_m = *roof_levels_tag * defaults.roof_level_height_m;
  else if (shape.roof_shape != model::RoofShape::flat) roof_extent_m = defaults.pitched_roof_height_m;

  // The storey height for building:min_level: with height and building:levels both tagged, the
  // tagged height fixes it, so a part starting at min_level=k sits on top of k real storeys.
  double min_level_height_m = defaults.level_height_m;
  if (height_tag && levels_tag && *levels_tag > 0.0) {
    const double storeys = roof_height_tag ? *levels_tag : *levels_tag + roof_levels_tag.value_or(0.0);
    const double walls_m = *height_tag - (roof_height_tag ? *roof_height_tag : 0.0);
    if (walls_m > 0.0) min_level_height_m = walls_m / storeys;
  }

  std::optional<double> min_tagged_m;
  std::string min_key;
  if (min_height_tag) {
    min_tagged_m = min_height_tag;
    min_key = "min_height";
  } else if (min_level_tag) {
    min_tagged_m = *min_level_tag * min_level_height_m;
    min_key = "building:min_level";
  }

  double height_m = 0.0;
  if (height_tag) {
    height_m = *height_tag;
    shape.height_source = model::HeightSource::tagged_height;
  } else {
    bool from_levels = false;
    if (levels_tag) {
      const double derived_m = *levels_tag * defaults.level_height_m + roof_extent_m;
      if (derived_m > 0.0) {
        height_m = derived_m;
        from_levels = true;
      } else if (!row.roof_only) {
        // building=roof with building:levels=0 is S3DB's "no storeys under the roof": not an error.
        reader.warn("building:levels", "no storeys and no roof; using the default for the building type");
      }
    }
    if (from_levels) {
      shape.height_source = model::HeightSource::levels;
    } else {
      // At least one storey above a tagged bottom, so a part tagged only with min_level works.
      const double walls_m =
          std::max(row.levels * defaults.level_height_m, min_tagged_m.value_or(0.0) + defaults.level_height_m);
      height_m = walls_m + roof_extent_m;
      shape.height_source = model::HeightSource::default_for_type;
    }
  }
  // Only a derived height can get here (tagged lengths are capped); keep the invariant anyway.
  if (!(height_m <= kMaxLength_m)) {
    reader.warn(levels_tag ? std::string("building:levels") : min_key,
                "implausibly large height; using the default for the building type");
    height_m = row.levels * defaults.level_height_m + std::min(roof_extent_m, defaults.pitched_roof_height_m);
    shape.height_source = model::HeightSource::default_for_type;
  }

  double roof_height_m = shape.roof_shape == model::RoofShape::flat ? 0.0 : roof_extent_m;

  if (min_tagged_m) {
    if (*min_tagged_m < height_m) {
      shape.min_height_m = *min_tagged_m;
    } else {
      reader.warn(min_key, "not below the height (" + format_m(height_m) + "); ignored");
      min_tagged_m.reset();
    }
  }
  if (!min_tagged_m && row.roof_only) {
    // A roof on posts: the volume is the roof plus a slab under its eaves.
    const double capped_roof_m = std::min(roof_height_m, defaults.max_default_roof_fraction * height_m);
    shape.min_height_m = std::max(0.0, height_m - capped_roof_m - defaults.roof_structure_thickness_m);
  }

  const double volume_m = height_m - shape.min_height_m;
  if (roof_defaulted) {
    roof_height_m = std::min(roof_height_m, defaults.max_default_roof_fraction * volume_m);
  } else if (roof_height_m > volume_m) {
    reader.warn(roof_height_tag ? "roof:height" : "roof:levels",
                "roof taller than the volume (" + format_m(volume_m) + "); clamped");
    roof_height_m = volume_m;
  }
  shape.height_m = height_m;
  shape.roof_height_m = roof_height_m;
  return shape;
}

} // namespace ave::world::shape
