// The HID report-descriptor parser against the four real descriptors of
// ../shared/data/devices/hid-sensor-descriptors/ (their README lists what a parser must get),
// against descriptors built here, and against malformed input.
#include "ave/base/core/error.hpp"
#include "devices/hid/hid_descriptor.hpp"
#include "hid_test_util.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace ave::devices::hid;
using ave::test::hid::DescriptorBuilder;

ReportDescriptor parse_shared(const std::filesystem::path& p) {
  const auto bytes = ave::test::hid::read_bytes(p);
  return parse_report_descriptor(bytes, p.filename().string());
}

const Field* field_with_usage(const Report& r, std::uint32_t usage) {
  for (const auto& f : r.fields) {
    for (std::uint32_t e = 0; e < f.count; ++e) {
      if (f.is_variable() && f.usage_of_element(e) == usage) return &f;
    }
  }
  return nullptr;
}

TEST(HidDescriptor, ParsesAllFourRealDescriptors) {
  for (const char* name : {ave::test::hid::surface_pro_2, ave::test::hid::surface_3,
                           ave::test::hid::surface_laptop_studio, ave::test::hid::chromebook}) {
    const auto p = ave::test::hid::shared_descriptor(name);
    if (!p) GTEST_SKIP() << "../shared/" << ave::test::hid::descriptor_dir << name << " is absent";
    const auto d = parse_shared(*p);
    EXPECT_TRUE(d.uses_report_ids) << name;
    EXPECT_GT(d.reports.size(), 3u) << name;
    EXPECT_FALSE(d.collections.empty()) << name;
  }
}

TEST(HidDescriptor, InputReportIdsMatchTheReadme) {
  const std::vector<std::pair<const char*, std::vector<int>>> expected = {
      {ave::test::hid::surface_pro_2, {1, 2, 3, 4, 5, 6, 7, 13, 14}},
      {ave::test::hid::surface_3, {1, 2, 3, 4, 16, 17, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41}},
      {ave::test::hid::surface_laptop_studio, {137, 161, 165, 166, 177, 178, 179, 180}},
      {ave::test::hid::chromebook, {1, 8, 9, 14}},
  };
  for (const auto& [name, ids] : expected) {
    const auto p = ave::test::hid::shared_descriptor(name);
    if (!p) GTEST_SKIP() << name << " is absent";
    const auto d = parse_shared(*p);
    std::vector<int> got;
    for (const auto& r : d.reports) {
      if (r.type == ReportType::input) got.push_back(r.id);
    }
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, ids) << name;
  }
}

// README: report 1 (accelerometer 3D; 15 bytes with the ID): sensor state u8 (selectors
// 0x0800-0x0806), sensor event u16 (0x0810-0x0815), custom u32 (0x0541), X/Y/Z s16 +-32767
// exponent -3, motion state u8 (0x0451).
TEST(HidDescriptor, SurfacePro2AccelReportLayout) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto d = parse_shared(path);
  const Report* r = d.find(ReportType::input, 1);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(d.wire_bytes(*r), 15u);
  ASSERT_EQ(r->fields.size(), 7u);
  const auto& state = r->fields[0];
  EXPECT_EQ(state.bit_offset, 0u);
  EXPECT_EQ(state.bit_size, 8u);
  EXPECT_FALSE(state.is_variable());
  EXPECT_EQ(state.usage_of_array_value(0), 0x200800u);
  EXPECT_EQ(state.usage_of_array_value(6), 0x200806u);
  EXPECT_EQ(state.usage_of_array_value(7), std::nullopt);
  EXPECT_EQ(state.innermost_collection_usage(), 0x200201u);
  const auto& event = r->fields[1];
  EXPECT_EQ(event.bit_offset, 8u);
  EXPECT_EQ(event.bit_size, 16u);
  EXPECT_EQ(event.usage_of_array_value(5), 0x200815u);
  const Field* custom = field_with_usage(*r, 0x200541);
  ASSERT_NE(custom, nullptr);
  EXPECT_EQ(custom->bit_offset, 24u);
  EXPECT_EQ(custom->bit_size, 32u);
  const std::uint32_t offsets[3] = {56, 72, 88};
  for (std::uint32_t axis = 0; axis < 3; ++axis) {
    const Field* f = field_with_usage(*r, 0x200453 + axis);
    ASSERT_NE(f, nullptr) << axis;
    EXPECT_EQ(f->bit_offset, offsets[axis]);
    EXPECT_EQ(f->bit_size, 16u);
    EXPECT_TRUE(f->is_signed);
    EXPECT_EQ(f->logical_min, -32767);
    EXPECT_EQ(f->logical_max, 32767);
    EXPECT_EQ(f->unit_exponent, -3);
    EXPECT_EQ(f->unit, 0u);
    // Path: Sensor application collection (0x200001), then the accelerometer (0x200073).
    ASSERT_GE(f->collection_path.size(), 2u);
    EXPECT_EQ(f->collection_path[0].usage, 0x200001u);
    EXPECT_EQ(f->collection_path[0].type, collection_type::application);
    EXPECT_EQ(f->collection_path[1].usage, 0x200073u);
    EXPECT_EQ(f->collection_path[1].type, collection_type::physical);
  }
  const Field* motion = field_with_usage(*r, 0x200451);
  ASSERT_NE(motion, nullptr);
  EXPECT_EQ(motion->bit_offset, 104u);
  EXPECT_EQ(motion->bit_size, 8u);
}

TEST(HidDescriptor, SurfacePro2GyroIsS16ExponentMinus1) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto d = parse_shared(path);
  const Report* r = d.find(ReportType::input, 2);
  ASSERT_NE(r, nullptr);
  for (std::uint32_t axis = 0; axis < 3; ++axis) {
    const Field* f = field_with_usage(*r, 0x200457 + axis);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->bit_size, 16u);
    EXPECT_TRUE(f->is_signed);
    EXPECT_EQ(f->unit_exponent, -1);
  }
}

TEST(HidDescriptor, LaptopStudioGyroIsS32ExponentMinus6) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_laptop_studio);
  const auto d = parse_shared(path);
  const Report* r = d.find(ReportType::input, 180);
  ASSERT_NE(r, nullptr);
  for (std::uint32_t axis = 0; axis < 3; ++axis) {
    const Field* f = field_with_usage(*r, 0x200457 + axis);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->bit_size, 32u);
    EXPECT_TRUE(f->is_signed);
    EXPECT_EQ(f->unit_exponent, -6);
    EXPECT_EQ(f->innermost_collection_usage() & 0xFFFFu, 0x76u);
  }
}

TEST(HidDescriptor, ChromebookPenReportCarriesSensorFieldsOutsideSensorCollections) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::chromebook);
  const auto d = parse_shared(path);
  const Report* r = d.find(ReportType::input, 8);
  ASSERT_NE(r, nullptr);
  for (std::uint32_t u : {0x200453u, 0x200454u, 0x200455u, 0x200457u, 0x200458u, 0x200459u, 0x200472u, 0x200473u, 0x200474u}) {
    const Field* f = field_with_usage(*r, u);
    ASSERT_NE(f, nullptr) << std::hex << u;
    EXPECT_EQ(f->bit_size, 16u);
    EXPECT_TRUE(f->is_signed);
    EXPECT_EQ(f->logical_min, -2047);
    EXPECT_EQ(f->logical_max, 2047);
    EXPECT_EQ(f->unit, 0u);  // "Unit," with no data clears the inherited Degrees
    for (const auto& level : f->collection_path) {
      EXPECT_NE(usage_page_of(level.usage), 0x20) << std::hex << u;
    }
  }
  // Push/Pop around X/Y: the Inch unit (0x13) does not leak past Pop into the tip pressure
  // field, which gets the Centimeter (0x11) in effect before the Push back.
  const Field* x = field_with_usage(*r, 0x010030);
  const Field* pressure = field_with_usage(*r, 0x0D0030);
  ASSERT_NE(x, nullptr);
  ASSERT_NE(pressure, nullptr);
  EXPECT_EQ(x->unit, 0x13u);
  EXPECT_EQ(pressure->unit, 0x11u);
}

TEST(HidDescriptor, UnitExponentIsASignedNibble) {
  for (int nibble = 0; nibble < 16; ++nibble) {
    DescriptorBuilder b;
    b.usage_page(0xFF00).usage(1).collection(1);
    b.var_input(2, 8, 0, 255, 0, static_cast<std::uint8_t>(nibble));
    b.end_collection();
    const auto d = parse_report_descriptor(b.bytes(), "built");
    EXPECT_EQ(d.reports.at(0).fields.at(0).unit_exponent, nibble < 8 ? nibble : nibble - 16);
  }
  // A full signed byte (0xFD) is read as -3 too, as the kernel does.
  DescriptorBuilder b;
  b.usage(1).logical_min(0).logical_max(1).report_size(8).report_count(1).raw({0x55, 0xFD}).input(2);
  EXPECT_EQ(parse_report_descriptor(b.bytes(), "built").reports.at(0).fields.at(0).unit_exponent, -3);
}

TEST(HidDescriptor, OffsetsSignednessAndUnsignedLogicalMax) {
  DescriptorBuilder b;
  b.usage_page(0xFF00).usage(1).collection(1).report_id(3);
  b.var_input(0x10, 3, -4, 3);                    // bits 0..2 signed
  b.var_input(0x11, 5, 0, 31);                    // bits 3..7
  b.usage(0x12).logical_min(0).raw({0x27, 0xFF, 0xFF, 0xFF, 0xFF}).report_size(32).report_count(1).input(2);
  b.var_input(0x13, 12, -2048, 2047, 0, 0, 2);    // two 12-bit elements at 40, 52
  b.end_collection();
  const auto d = parse_report_descriptor(b.bytes(), "built");
  ASSERT_EQ(d.reports.size(), 1u);
  const auto& r = d.reports[0];
  EXPECT_EQ(r.id, 3);
  EXPECT_EQ(r.bit_length, 64u);
  EXPECT_TRUE(r.fields[0].is_signed);
  EXPECT_FALSE(r.fields[1].is_signed);
  EXPECT_EQ(r.fields[2].logical_max, 0xFFFFFFFFll);  // 4-byte Logical Maximum (-1) with minimum 0
  EXPECT_FALSE(r.fields[2].is_signed);
  EXPECT_EQ(r.fields[3].element_bit_offset(1), 52u);
  EXPECT_EQ(r.fields[3].usage_of_element(1), 0xFF000013u);  // the last usage repeats

  std::vector<std::uint8_t> payload(8, 0);
  ASSERT_TRUE(write_field(r.fields[0], payload, -3));
  ASSERT_TRUE(write_field(r.fields[1], payload, 21));
  ASSERT_TRUE(write_field(r.fields[2], payload, 0xDEADBEEF));
  ASSERT_TRUE(write_field(r.fields[3], payload, -1000, 0));
  ASSERT_TRUE(write_field(r.fields[3], payload, 2047, 1));
  EXPECT_EQ(read_field(r.fields[0], payload), -3);
  EXPECT_EQ(read_field(r.fields[1], payload), 21);
  EXPECT_EQ(read_field(r.fields[2], payload), 0xDEADBEEFll);
  EXPECT_EQ(read_field(r.fields[3], payload, 0), -1000);
  EXPECT_EQ(read_field(r.fields[3], payload, 1), 2047);
  EXPECT_EQ(payload[0], static_cast<std::uint8_t>((21 << 3) | 0x5));  // -3 = 0b101 in 3 bits
  // Bounds: a short payload, a missing element.
  EXPECT_EQ(read_field(r.fields[3], std::span(payload).first(7), 1), std::nullopt);
  EXPECT_EQ(read_field(r.fields[3], payload, 2), std::nullopt);
  EXPECT_FALSE(write_field(r.fields[3], std::span(payload).first(6), 1, 1));
}

TEST(HidDescriptor, BitExtractionAtAnyOffset) {
  const std::vector<std::uint8_t> data = {0xEF, 0xCD, 0xAB, 0x89, 0x67, 0x45, 0x23, 0x01, 0xFF};
  EXPECT_EQ(extract_bits(data, 0, 64), 0x0123456789ABCDEFull);
  EXPECT_EQ(extract_bits(data, 4, 8), 0xDEu);
  EXPECT_EQ(extract_bits(data, 1, 3), 0x7u);
  EXPECT_EQ(extract_bits(data, 68, 4), 0xFu);
  EXPECT_EQ(extract_bits(data, 69, 4), std::nullopt);
  EXPECT_EQ(extract_bits(data, 0, 0), std::nullopt);
  EXPECT_EQ(extract_bits(data, 0, 65), std::nullopt);
  EXPECT_EQ(extract_bits(data, 0xFFFFFFF0u, 32), std::nullopt);
  EXPECT_EQ(sign_extend(0x8000, 16), -32768);
  EXPECT_EQ(sign_extend(0x7FFF, 16), 32767);
  EXPECT_EQ(sign_extend(0xFFFFFFFF, 32), -1);
  EXPECT_EQ(sign_extend(0x1, 1), -1);
  // Insert then extract at every offset and size up to 32.
  std::mt19937 rng(7);
  for (std::uint32_t size = 1; size <= 32; ++size) {
    for (std::uint32_t off = 0; off < 40; ++off) {
      std::vector<std::uint8_t> buf(10);
      for (auto& x : buf) x = static_cast<std::uint8_t>(rng());
      const auto before = buf;
      const std::uint64_t v = rng() & ((std::uint64_t{1} << size) - 1);
      ASSERT_TRUE(insert_bits(buf, off, size, v));
      ASSERT_EQ(extract_bits(buf, off, size), v);
      // Bits outside the field are untouched.
      for (std::uint32_t bit = 0; bit < 80; ++bit) {
        if (bit >= off && bit < off + size) continue;
        ASSERT_EQ((buf[bit / 8] >> (bit % 8)) & 1, (before[bit / 8] >> (bit % 8)) & 1);
      }
    }
  }
}

TEST(HidDescriptor, PushPopRestoresGlobals) {
  DescriptorBuilder b;
  b.usage_page(0x01).usage(0x02).collection(1).report_size(8).report_count(1).logical_min(0).logical_max(100);
  b.push().usage_page(0x20).unit(0xE011).unit_exponent_nibble(0xE).report_size(16).usage(0x453).input(2).pop();
  b.usage(0x30).input(2).end_collection();
  const auto d = parse_report_descriptor(b.bytes(), "built");
  const auto& f = d.reports.at(0).fields;
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].usage_of_element(0), 0x200453u);
  EXPECT_EQ(f[0].unit, 0xE011u);
  EXPECT_EQ(f[0].bit_size, 16u);
  EXPECT_EQ(f[1].usage_of_element(0), 0x010030u);
  EXPECT_EQ(f[1].unit, 0u);
  EXPECT_EQ(f[1].unit_exponent, 0);
  EXPECT_EQ(f[1].bit_size, 8u);
  EXPECT_EQ(f[1].bit_offset, 16u);
}

TEST(HidDescriptor, LocalItemsRangesExtendedUsagesDelimitersAndLongItems) {
  DescriptorBuilder b;
  b.usage_page(0x07).usage(0x06).collection(1);
  b.raw({0xFE, 0x03, 0x42, 1, 2, 3});  // long item: skipped
  b.usage_min(0xE0).usage_max(0xE7).logical_min(0).logical_max(1).report_size(1).report_count(8).input(2);
  b.usage32(0x000C00E9).report_count(1).report_size(8).input(2);  // extended usage: its own page
  b.delimiter(true).usage(0x10).usage(0x11).delimiter(false).input(2);  // first alternative kept
  b.end_collection();
  const auto d = parse_report_descriptor(b.bytes(), "built");
  const auto& f = d.reports.at(0).fields;
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].usage_of_element(0), 0x0700E0u);
  EXPECT_EQ(f[0].usage_of_element(7), 0x0700E7u);
  EXPECT_EQ(f[0].element_of_usage(0x0700E3u), 3u);
  EXPECT_EQ(f[1].usage_of_element(0), 0x0C00E9u);
  ASSERT_EQ(f[2].usages.size(), 1u);
  EXPECT_EQ(f[2].usage_of_element(0), 0x070010u);
  EXPECT_EQ(d.collections.at(0).usage, 0x070006u);
}

TEST(HidDescriptor, UsagePageDeclaredAfterTheUsagesApplies) {
  DescriptorBuilder b;
  b.usage(0x453).usage_page(0x20).logical_min(0).logical_max(1).report_size(8).report_count(1).input(2);
  const auto d = parse_report_descriptor(b.bytes(), "built");
  EXPECT_EQ(d.reports.at(0).fields.at(0).usage_of_element(0), 0x200453u);
  EXPECT_FALSE(d.uses_report_ids);
}

TEST(HidDescriptor, FeatureAndOutputReportsAreSeparate) {
  DescriptorBuilder b;
  b.usage_page(0x20).usage(0x73).collection(0).report_id(9);
  b.usage(0x30E).logical_min(0).logical_max(-1).report_size(32).report_count(1).feature(2);
  b.usage(0x453).logical_min(-128).logical_max(127).report_size(8).input(2).output(2);
  b.end_collection();
  const auto d = parse_report_descriptor(b.bytes(), "built");
  ASSERT_NE(d.find(ReportType::feature, 9), nullptr);
  ASSERT_NE(d.find(ReportType::input, 9), nullptr);
  ASSERT_NE(d.find(ReportType::output, 9), nullptr);
  EXPECT_EQ(d.find(ReportType::feature, 9)->bit_length, 32u);
  EXPECT_EQ(d.find(ReportType::input, 9)->bit_length, 8u);
  EXPECT_EQ(d.find(ReportType::input, 9)->fields[0].bit_offset, 0u);
  EXPECT_EQ(d.wire_bytes(*d.find(ReportType::feature, 9)), 5u);
}

// --- malformed input: InputError naming the source, never a crash ---

void expect_input_error(const std::vector<std::uint8_t>& bytes, const std::string& fragment) {
  try {
    parse_report_descriptor(bytes, "evil.bin");
    ADD_FAILURE() << "no error; expected one containing '" << fragment << "'";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), "evil.bin");
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(HidDescriptorMalformed, SpecificDefectsAreNamed) {
  expect_input_error({}, "empty");
  expect_input_error({0x05}, "needs 1 data bytes");
  expect_input_error({0x27, 0x01, 0x02}, "needs 4 data bytes");
  expect_input_error({0xFE, 0x10, 0x00, 0x01}, "long item data");
  expect_input_error({0xFE}, "long item header");
  expect_input_error({0xB4}, "Pop without Push");
  expect_input_error({0xC0}, "End Collection without Collection");
  expect_input_error({0xA1, 0x01}, "not closed");
  expect_input_error({0x85, 0x00}, "Report ID 0");
  expect_input_error({0x96, 0xFF, 0xFF}, "Report Count 65535");
  expect_input_error({0x76, 0xFF, 0x01}, "Report Size 511");
  expect_input_error({0x81, 0x02}, "without a Report Size");
  expect_input_error({0x75, 0x08, 0x81, 0x02}, "without a Report Count");
  expect_input_error({0x29, 0x05}, "Usage Maximum without Usage Minimum");
  expect_input_error({0x19, 0x05, 0x29, 0x01}, "below Usage Minimum");
  expect_input_error({0x0C}, "reserved item type");  // type 3
  expect_input_error({0xF4}, "reserved global item tag");
  expect_input_error({0xA9, 0x01, 0xA9, 0x01}, "nested Delimiter");
  // Deep nesting.
  std::vector<std::uint8_t> deep;
  for (int i = 0; i < 40; ++i) deep.insert(deep.end(), {0xA1, 0x00});
  expect_input_error(deep, "nested deeper than 32");
  // Push past the limit.
  expect_input_error(std::vector<std::uint8_t>(17, 0xA4), "Push nested deeper");
  // A report past 64 Kibit: 256-bit fields, 8192 of them is 2 Mibit.
  expect_input_error({0x75, 0xFF, 0x96, 0x00, 0x20, 0x81, 0x02}, "grows past");
  // Absurd descriptor length (checked before parsing anything).
  expect_input_error(std::vector<std::uint8_t>(20000, 0x00), "more than the");
  // Fields before the first Report ID in a descriptor that uses IDs.
  expect_input_error({0x75, 0x08, 0x95, 0x01, 0x81, 0x02, 0x85, 0x01, 0x81, 0x02}, "before the first Report ID");
}

TEST(HidDescriptorMalformed, EveryTruncationOfTheRealDescriptorsIsHandled) {
  for (const char* name : {ave::test::hid::surface_pro_2, ave::test::hid::surface_3,
                           ave::test::hid::surface_laptop_studio, ave::test::hid::chromebook}) {
    const auto p = ave::test::hid::shared_descriptor(name);
    if (!p) GTEST_SKIP() << name << " is absent";
    const auto bytes = ave::test::hid::read_bytes(*p);
    std::size_t errors = 0;
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      try {
        parse_report_descriptor(std::span(bytes).first(n), name);
      } catch (const ave::base::core::InputError&) {
        ++errors;
      }
    }
    // Almost every proper prefix leaves a collection open or cuts an item; the few that end
    // right after a top-level End Collection are whole descriptors.
    EXPECT_GT(errors, bytes.size() * 9 / 10) << name;
  }
}

TEST(HidDescriptorMalformed, RandomBytesAndMutationsNeverCrash) {
  std::mt19937 rng(12345);
  std::vector<std::vector<std::uint8_t>> seeds;
  for (const char* name : {ave::test::hid::surface_pro_2, ave::test::hid::chromebook}) {
    if (const auto p = ave::test::hid::shared_descriptor(name)) seeds.push_back(ave::test::hid::read_bytes(*p));
  }
  std::size_t parsed = 0, rejected = 0;
  for (int i = 0; i < 3000; ++i) {
    std::vector<std::uint8_t> bytes;
    if (!seeds.empty() && i % 2 == 0) {
      bytes = seeds[static_cast<std::size_t>(i / 2) % seeds.size()];
      for (int m = 0; m < 4; ++m) bytes[rng() % bytes.size()] = static_cast<std::uint8_t>(rng());
    } else {
      bytes.resize(1 + rng() % 300);
      for (auto& x : bytes) x = static_cast<std::uint8_t>(rng());
    }
    try {
      const auto d = parse_report_descriptor(bytes, "random");
      ++parsed;
      // Reading every field of a zero-filled report of the declared size stays in bounds.
      for (const auto& r : d.reports) {
        std::vector<std::uint8_t> payload(r.payload_bytes());
        for (const auto& f : r.fields) {
          if (f.bit_size <= 64) {
            for (std::uint32_t e = 0; e < std::min<std::uint32_t>(f.count, 4); ++e) EXPECT_TRUE(read_field(f, payload, e));
          }
        }
      }
    } catch (const ave::base::core::InputError& e) {
      EXPECT_EQ(e.input(), "random");
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 0u);
  EXPECT_EQ(parsed + rejected, 3000u);
}

} // namespace
