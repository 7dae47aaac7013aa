#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

TEST(InputError, NamesTheInput) {
  const ave::base::core::InputError e("roads.osm.pbf", "truncated block");
  EXPECT_EQ(e.input(), "roads.osm.pbf");
  EXPECT_STREQ(e.what(), "roads.osm.pbf: truncated block");
}

TEST(OutputError, NamesTheOutput) {
  const ave::base::core::OutputError e("world.glb", "No space left on device");
  EXPECT_EQ(e.output(), "world.glb");
  EXPECT_STREQ(e.what(), "world.glb: No space left on device");
}

#include "ave/base/core/json_text.hpp"

TEST(JsonText, InvalidUtf8BecomesReplacementCharacterNotAnError) {
  // A camera's Make in Latin-1, as the fuzzer found: nlohmann::json::dump() would throw.
  const nlohmann::json j = {{"make", std::string("Appl\xe9\xff")}};
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);
  EXPECT_EQ(ave::base::core::json_text(j), "{\"make\":\"Appl\xef\xbf\xbd\xef\xbf\xbd\"}");
}
