#pragma once
// Test helpers: a small HID report-descriptor builder and access to the real descriptors in
// ../shared/data/devices/hid-sensor-descriptors/.
#include "test_support.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

namespace ave::test::hid {

inline constexpr const char* descriptor_dir = "data/devices/hid-sensor-descriptors/";
inline constexpr const char* surface_pro_2 = "surface-pro-2_0003-045E-07A9.rdesc.bin";
inline constexpr const char* surface_3 = "surface-3_0018-045E-07BD.rdesc.bin";
inline constexpr const char* surface_laptop_studio = "surface-laptop-studio_0019-045E-0922.rdesc.bin";
inline constexpr const char* chromebook = "hp-elite-c1030-chromebook_0018-27C6-0E0D.rdesc.bin";

inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline std::optional<std::filesystem::path> shared_descriptor(const std::string& name) {
  return ave::test::shared_file(std::string(descriptor_dir) + name);
}

// Emits short items with the smallest data size that holds the value (as descriptor authors do).
class DescriptorBuilder {
public:
  DescriptorBuilder& usage_page(std::uint16_t p) { return item(0x04, p); }
  DescriptorBuilder& usage(std::uint16_t u) { return item(0x08, u); }
  DescriptorBuilder& usage32(std::uint32_t u) { return item_n(0x08, u, 4); }
  DescriptorBuilder& usage_min(std::uint16_t u) { return item(0x18, u); }
  DescriptorBuilder& usage_max(std::uint16_t u) { return item(0x28, u); }
  DescriptorBuilder& logical_min(std::int64_t v) { return signed_item(0x14, v); }
  DescriptorBuilder& logical_max(std::int64_t v) { return signed_item(0x24, v); }
  DescriptorBuilder& physical_min(std::int64_t v) { return signed_item(0x34, v); }
  DescriptorBuilder& physical_max(std::int64_t v) { return signed_item(0x44, v); }
  DescriptorBuilder& unit_exponent_nibble(std::uint8_t nibble) { return item_n(0x54, nibble, 1); }
  DescriptorBuilder& unit(std::uint32_t u) { return u == 0 ? item_n(0x64, 0, 0) : item(0x64, u); }
  DescriptorBuilder& report_size(std::uint32_t n) { return item(0x74, n); }
  DescriptorBuilder& report_id(std::uint8_t id) { return item_n(0x84, id, 1); }
  DescriptorBuilder& report_count(std::uint32_t n) { return item(0x94, n); }
  DescriptorBuilder& push() { return item_n(0xA4, 0, 0); }
  DescriptorBuilder& pop() { return item_n(0xB4, 0, 0); }
  DescriptorBuilder& delimiter(bool open) { return item_n(0xA8, open ? 1 : 0, 1); }
  DescriptorBuilder& input(std::uint32_t flags) { return item_n(0x80, flags, 1); }
  DescriptorBuilder& output(std::uint32_t flags) { return item_n(0x90, flags, 1); }
  DescriptorBuilder& feature(std::uint32_t flags) { return item_n(0xB0, flags, 1); }
  DescriptorBuilder& collection(std::uint8_t type) { return item_n(0xA0, type, 1); }
  DescriptorBuilder& end_collection() { return item_n(0xC0, 0, 0); }
  DescriptorBuilder& raw(std::initializer_list<std::uint8_t> b) {
    bytes_.insert(bytes_.end(), b);
    return *this;
  }
  // One variable field: usage, size, count, logical range, unit and exponent nibble.
  DescriptorBuilder& var_input(std::uint16_t usage_id, std::uint32_t size, std::int64_t lmin, std::int64_t lmax,
                               std::uint32_t unit_code = 0, std::uint8_t exp_nibble = 0, std::uint32_t count = 1) {
    usage(usage_id).logical_min(lmin).logical_max(lmax).report_size(size).report_count(count);
    unit(unit_code).unit_exponent_nibble(exp_nibble);
    return input(0x02);
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

private:
  DescriptorBuilder& item(std::uint8_t prefix, std::uint32_t v) {
    const std::size_t n = v <= 0xFF ? 1 : v <= 0xFFFF ? 2 : 4;
    return item_n(prefix, v, n);
  }
  DescriptorBuilder& signed_item(std::uint8_t prefix, std::int64_t v) {
    const std::size_t n = (v >= -128 && v <= 127) ? 1 : (v >= -32768 && v <= 32767) ? 2 : 4;
    return item_n(prefix, static_cast<std::uint32_t>(v), n);
  }
  DescriptorBuilder& item_n(std::uint8_t prefix, std::uint32_t v, std::size_t n) {
    const std::uint8_t code = n == 4 ? 3 : static_cast<std::uint8_t>(n);
    bytes_.push_back(static_cast<std::uint8_t>(prefix | code));
    for (std::size_t i = 0; i < n; ++i) bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    return *this;
  }
  std::vector<std::uint8_t> bytes_;
};

} // namespace ave::test::hid
