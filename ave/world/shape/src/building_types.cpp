// Default storeys per building type, for the ~70% of Monaco's buildings (and most of OSM) that
// carry neither height nor building:levels. The numbers are typical storey counts of the type in
// a European town, so that a street of untagged buildings has a plausible skyline; a type that is
// one tall hall (church, hangar, stadium) gets the storey count of its height at ~3 m per storey.
//   1 storey   sheds, garages, huts, kiosks, toilets, greenhouses, kindergartens: one-floor types
//   2 storeys  houses (detached, semi-detached, terrace, farm), retail and supermarkets (one tall
//              sales floor), chapels, fire stations, barns (a tall single storey)
//   3 storeys  generic urban types: residential, commercial, industrial and warehouse halls
//              (~9 m), civic/public/school, and "yes", which is also the row for unknown types:
//              in OSM "yes" is mostly unclassified town buildings
//   4-5        apartments (4: the median of Monaco's 372 apartments with building:levels, and
//              a typical European block), hotels, offices, hospitals, churches (nave ~12-15 m),
//              hangars, stadiums
//   8          cathedrals and towers (~24 m)
// roof_only: building=roof and carport are roofs on posts: one storey high, and the volume is
// the roof slab alone (see ShapeDefaults::roof_structure_thickness_m).
#include "ave/world/shape/s3db_tags.hpp"

#include <algorithm>
#include <array>

namespace ave::world::shape {
namespace {

constexpr std::array kTypes{
    BuildingTypeDefaults{"apartments", 4.0, false},
    BuildingTypeDefaults{"barn", 2.0, false},
    BuildingTypeDefaults{"bungalow", 1.0, false},
    BuildingTypeDefaults{"bunker", 1.0, false},
    BuildingTypeDefaults{"cabin", 1.0, false},
    BuildingTypeDefaults{"carport", 1.0, true},
    BuildingTypeDefaults{"castle", 4.0, false},
    BuildingTypeDefaults{"cathedral", 8.0, false},
    BuildingTypeDefaults{"chapel", 2.0, false},
    BuildingTypeDefaults{"church", 5.0, false},
    BuildingTypeDefaults{"civic", 3.0, false},
    BuildingTypeDefaults{"college", 4.0, false},
    BuildingTypeDefaults{"commercial", 3.0, false},
    BuildingTypeDefaults{"construction", 3.0, false},
    BuildingTypeDefaults{"container", 1.0, false},
    BuildingTypeDefaults{"detached", 2.0, false},
    BuildingTypeDefaults{"dormitory", 4.0, false},
    BuildingTypeDefaults{"farm", 2.0, false},
    BuildingTypeDefaults{"farm_auxiliary", 1.0, false},
    BuildingTypeDefaults{"fire_station", 2.0, false},
    BuildingTypeDefaults{"garage", 1.0, false},
    BuildingTypeDefaults{"garages", 1.0, false},
    BuildingTypeDefaults{"government", 4.0, false},
    BuildingTypeDefaults{"grandstand", 2.0, false},
    BuildingTypeDefaults{"greenhouse", 1.0, false},
    BuildingTypeDefaults{"hangar", 4.0, false},
    BuildingTypeDefaults{"hospital", 5.0, false},
    BuildingTypeDefaults{"hotel", 5.0, false},
    BuildingTypeDefaults{"house", 2.0, false},
    BuildingTypeDefaults{"houseboat", 1.0, false},
    BuildingTypeDefaults{"hut", 1.0, false},
    BuildingTypeDefaults{"industrial", 3.0, false},
    BuildingTypeDefaults{"kindergarten", 1.0, false},
    BuildingTypeDefaults{"kiosk", 1.0, false},
    BuildingTypeDefaults{"manufacture", 3.0, false},
    BuildingTypeDefaults{"mosque", 4.0, false},
    BuildingTypeDefaults{"office", 5.0, false},
    BuildingTypeDefaults{"parking", 3.0, false},
    BuildingTypeDefaults{"pavilion", 1.0, false},
    BuildingTypeDefaults{"police", 3.0, false},
    BuildingTypeDefaults{"public", 3.0, false},
    BuildingTypeDefaults{"religious", 3.0, false},
    BuildingTypeDefaults{"residential", 3.0, false},
    BuildingTypeDefaults{"retail", 2.0, false},
    BuildingTypeDefaults{"roof", 1.0, true},
    BuildingTypeDefaults{"ruins", 1.0, false},
    BuildingTypeDefaults{"school", 3.0, false},
    BuildingTypeDefaults{"semidetached_house", 2.0, false},
    BuildingTypeDefaults{"service", 1.0, false},
    BuildingTypeDefaults{"shed", 1.0, false},
    BuildingTypeDefaults{"sports_hall", 3.0, false},
    BuildingTypeDefaults{"stable", 1.0, false},
    BuildingTypeDefaults{"stadium", 5.0, false},
    BuildingTypeDefaults{"static_caravan", 1.0, false},
    BuildingTypeDefaults{"supermarket", 2.0, false},
    BuildingTypeDefaults{"synagogue", 4.0, false},
    BuildingTypeDefaults{"temple", 3.0, false},
    BuildingTypeDefaults{"tent", 1.0, false},
    BuildingTypeDefaults{"terrace", 2.0, false},
    BuildingTypeDefaults{"toilets", 1.0, false},
    BuildingTypeDefaults{"tower", 8.0, false},
    BuildingTypeDefaults{"train_station", 3.0, false},
    BuildingTypeDefaults{"transportation", 2.0, false},
    BuildingTypeDefaults{"university", 4.0, false},
    BuildingTypeDefaults{"warehouse", 3.0, false},
    BuildingTypeDefaults{"yes", 3.0, false},
};

constexpr bool types_sorted_unique() {
  for (std::size_t i = 1; i < kTypes.size(); ++i)
    if (!(kTypes[i - 1].type < kTypes[i].type)) return false;
  return true;
}
static_assert(types_sorted_unique(), "kTypes must be sorted by type for binary search");

constexpr const BuildingTypeDefaults* find_type(std::string_view type) {
  const auto* it = std::lower_bound(kTypes.begin(), kTypes.end(), type,
                                    [](const BuildingTypeDefaults& row, std::string_view t) { return row.type < t; });
  return (it != kTypes.end() && it->type == type) ? it : nullptr;
}
static_assert(find_type("yes") != nullptr, "unknown types fall back to the row of \"yes\"");

} // namespace

std::span<const BuildingTypeDefaults> building_type_defaults() { return kTypes; }

const BuildingTypeDefaults& building_type_defaults_for(std::string_view type) {
  if (const auto* row = find_type(type)) return *row;
  return *find_type("yes");
}

} // namespace ave::world::shape
