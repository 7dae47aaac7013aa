// MOTChallenge text I/O: tolerant reading, errors that name file and line, fixed-format writing.
#include "fusion/mot/mot_file.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace {

using ave::fusion::mot::format_mot_text;
using ave::fusion::mot::MotRow;
using ave::fusion::mot::parse_mot_text;
using ave::fusion::mot::read_mot_file;
using ave::fusion::mot::write_mot_file;

TEST(MotFile, ParsesCommasSpacesAndShortRows) {
  const std::string text =
      "1,9,499,158,31.03,75.17,1,-4.1554,-7.3591,0\n"
      "\n"
      "# a comment\n"
      "2 15  258 219\t32.913 88.702\r\n"
      "3, 4, 1.5, 2.5, 10, 20, 0.75\n"
      "4,5,0,0,1,1,-1,-1,-1,-1\n"
      "5,6,0,0,1,1,1,2.5,-3,\n"
      "6.0,7,0,0,1,1,1,-1,-1\n";
  const auto seq = parse_mot_text(text, "mem.txt");
  EXPECT_EQ(seq.source, "mem.txt");
  ASSERT_EQ(seq.rows.size(), 6u);
  const MotRow& a = seq.rows[0];
  EXPECT_EQ(a.frame, 1);
  EXPECT_EQ(a.id, 9);
  EXPECT_DOUBLE_EQ(a.left_px, 499.0);
  EXPECT_DOUBLE_EQ(a.height_px, 75.17);
  EXPECT_DOUBLE_EQ(a.conf, 1.0);
  EXPECT_TRUE(a.has_world);
  EXPECT_DOUBLE_EQ(a.x_m, -4.1554);
  EXPECT_DOUBLE_EQ(a.y_m, -7.3591);
  EXPECT_EQ(a.line, 1);
  const MotRow& b = seq.rows[1];
  EXPECT_EQ(b.frame, 2);
  EXPECT_EQ(b.id, 15);
  EXPECT_DOUBLE_EQ(b.width_px, 32.913);
  EXPECT_DOUBLE_EQ(b.conf, -1.0);  // absent conf: not a flag-0 row
  EXPECT_FALSE(b.has_world);
  EXPECT_EQ(b.line, 4);
  EXPECT_DOUBLE_EQ(seq.rows[2].conf, 0.75);
  EXPECT_FALSE(seq.rows[3].has_world);  // -1,-1,-1 is "no world position"
  EXPECT_TRUE(seq.rows[4].has_world);   // 9 fields (trailing comma): z taken as 0
  EXPECT_DOUBLE_EQ(seq.rows[4].x_m, 2.5);
  EXPECT_DOUBLE_EQ(seq.rows[4].z_m, 0.0);
  EXPECT_EQ(seq.rows[5].frame, 6);      // 6.0 is a whole number
  EXPECT_FALSE(seq.rows[5].has_world);
}

void expect_error(const std::string& text, const std::string& needle) {
  try {
    (void)parse_mot_text(text, "res.txt");
    ADD_FAILURE() << "no error for: " << text;
  } catch (const ave::base::core::InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.input(), "res.txt");
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(MotFile, BadLinesNameFileAndLine) {
  expect_error("1,2,3,4,5,6\n1,2,3,4,5\n", "line 2: 5 fields");
  expect_error("1,2,3,4,5,6,7,8,9,10,11\n", "line 1: 11 fields");
  expect_error("\n\n1,2,x,4,5,6\n", "line 3: field 3");
  expect_error("1,2,3,,5,6\n", "line 1: empty or malformed field");
  expect_error("1.5,2,3,4,5,6\n", "line 1: frame 1.5");
  expect_error("1,2.25,3,4,5,6\n", "id 2.25");
  expect_error("0,2,3,4,5,6\n", "frame 0 is before frame 1");
  expect_error("1,2,3,4,-5,6\n", "negative box");
  expect_error("1,2,3,4,nan,6\n", "not a finite number");
  expect_error("1,2,3 4,5,6,7\n", "line 1: empty or malformed field");
}

TEST(MotFile, WriteReadRoundTrip) {
  ave::test::ScratchDir dir;
  std::vector<MotRow> rows(2);
  rows[0] = {3, 12, 10.004, 20.5, 30.0, 40.126, 1.0, -4.15549, 7.0, 0.0, true, 0};
  rows[1] = {4, 13, 1.0, 2.0, 3.0, 4.0, 0.875, -1.0, -1.0, -1.0, false, 0};
  const std::string text = format_mot_text(rows);
  EXPECT_EQ(text, "3,12,10.00,20.50,30.00,40.13,1,-4.155,7.000,0.000\n4,13,1.00,2.00,3.00,4.00,0.875,-1,-1,-1\n");
  write_mot_file(dir / "out.txt", rows);
  const auto back = read_mot_file(dir / "out.txt");
  ASSERT_EQ(back.rows.size(), 2u);
  EXPECT_EQ(back.rows[0].frame, 3);
  EXPECT_EQ(back.rows[0].id, 12);
  EXPECT_DOUBLE_EQ(back.rows[0].height_px, 40.13);
  EXPECT_DOUBLE_EQ(back.rows[0].x_m, -4.155);
  EXPECT_TRUE(back.rows[0].has_world);
  EXPECT_FALSE(back.rows[1].has_world);
  EXPECT_DOUBLE_EQ(back.rows[1].conf, 0.875);
  EXPECT_THROW(read_mot_file(dir / "missing.txt"), ave::base::core::InputError);
  EXPECT_THROW(write_mot_file(dir / "no_such_dir" / "x.txt", rows), ave::base::core::OutputError);
}

TEST(MotFile, ReadsThePetsGroundTruth) {
  AVE_REQUIRE_SHARED_FILE(gt_path, "data/tracking/pets09-s2l1/gt/gt.txt");
  const auto gt = read_mot_file(gt_path);
  // README: 4,650 rows, 174 of them flag 0, all with world positions.
  EXPECT_EQ(gt.rows.size(), 4650u);
  int flag0 = 0, world = 0;
  for (const auto& r : gt.rows) {
    flag0 += r.conf == 0.0;
    world += r.has_world;
  }
  EXPECT_EQ(flag0, 174);
  EXPECT_EQ(world, 4650);
}

} // namespace
