// Implemented by the geodesy module's author (see tests/geo).
#include "ave/geo/geoid.hpp"
