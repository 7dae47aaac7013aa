#include "ave/core/error.hpp"

#include <gtest/gtest.h>

TEST(InputError, NamesTheInput) {
  const ave::InputError e("roads.osm.pbf", "truncated block");
  EXPECT_EQ(e.input(), "roads.osm.pbf");
  EXPECT_STREQ(e.what(), "roads.osm.pbf: truncated block");
}

TEST(OutputError, NamesTheOutput) {
  const ave::OutputError e("world.glb", "No space left on device");
  EXPECT_EQ(e.output(), "world.glb");
  EXPECT_STREQ(e.what(), "world.glb: No space left on device");
}
