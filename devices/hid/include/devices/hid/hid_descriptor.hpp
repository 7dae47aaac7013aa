#pragma once
// A general HID report-descriptor parser (HID 1.11, section 6.2.2) and bit-exact access to the
// fields of a report. A descriptor comes from a device, so it is untrusted input: every count is
// checked against DescriptorLimits before anything is allocated, and malformed input throws
// ave::base::core::InputError naming the source.
//
// Usages are 32-bit: (usage page << 16) | usage id. Bit offsets are counted from the start of
// the report's payload, i.e. AFTER the one-byte report ID when the descriptor uses report IDs
// (split_report() separates the two).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::devices::hid {

enum class ReportType : std::uint8_t { input = 0, output = 1, feature = 2 };
const char* to_string(ReportType type);

// Bits of the data of an Input/Output/Feature main item (HID 1.11, 6.2.2.5).
namespace main_flag {
inline constexpr std::uint32_t constant = 1u << 0;       // else data
inline constexpr std::uint32_t variable = 1u << 1;       // else array
inline constexpr std::uint32_t relative = 1u << 2;       // else absolute
inline constexpr std::uint32_t wrap = 1u << 3;
inline constexpr std::uint32_t nonlinear = 1u << 4;
inline constexpr std::uint32_t no_preferred = 1u << 5;
inline constexpr std::uint32_t null_state = 1u << 6;
inline constexpr std::uint32_t volatile_ = 1u << 7;      // Output/Feature only
inline constexpr std::uint32_t buffered_bytes = 1u << 8;
} // namespace main_flag

// Collection types (HID 1.11, 6.2.2.6).
namespace collection_type {
inline constexpr std::uint8_t physical = 0x00;
inline constexpr std::uint8_t application = 0x01;
inline constexpr std::uint8_t logical = 0x02;
inline constexpr std::uint8_t report = 0x03;
inline constexpr std::uint8_t named_array = 0x04;
inline constexpr std::uint8_t usage_switch = 0x05;
inline constexpr std::uint8_t usage_modifier = 0x06;
} // namespace collection_type

inline constexpr std::uint32_t make_usage(std::uint16_t page, std::uint16_t id) {
  return (static_cast<std::uint32_t>(page) << 16) | id;
}
inline constexpr std::uint16_t usage_page_of(std::uint32_t usage) { return static_cast<std::uint16_t>(usage >> 16); }
inline constexpr std::uint16_t usage_id_of(std::uint32_t usage) { return static_cast<std::uint16_t>(usage & 0xFFFFu); }

// One open collection on the way from the descriptor's top level to a field.
struct CollectionLevel {
  std::size_t index = 0;   // into ReportDescriptor::collections (descriptor order)
  std::uint8_t type = 0;   // collection_type
  std::uint32_t usage = 0; // the collection's usage; 0 when none was declared
};

struct Collection {
  std::uint8_t type = 0;
  std::uint32_t usage = 0;
  std::optional<std::size_t> parent;  // index into ReportDescriptor::collections
  std::size_t depth = 0;              // 1 = top level
};

// A contiguous run of usages, from a single Usage (first == last) or Usage Minimum/Maximum.
struct UsageRange {
  std::uint32_t first = 0;
  std::uint32_t last = 0;
  std::uint64_t size() const { return static_cast<std::uint64_t>(last) - first + 1; }
};

// One Input/Output/Feature main item: `count` elements of `bit_size` bits each.
struct Field {
  ReportType type = ReportType::input;
  std::uint8_t report_id = 0;     // 0 when the descriptor uses no report IDs
  std::uint32_t bit_offset = 0;   // of element 0, from the start of the payload
  std::uint32_t bit_size = 0;     // Report Size, 1..max_report_size_bits
  std::uint32_t count = 0;        // Report Count, >= 1
  std::uint32_t flags = 0;        // main_flag bits
  bool is_signed = false;         // logical minimum < 0 (HID has no other signedness marker)
  std::int64_t logical_min = 0, logical_max = 0;
  std::int64_t physical_min = 0, physical_max = 0;  // as declared (0/0 = same as logical)
  std::uint32_t unit = 0;         // HID unit code (system nibble + dimension exponents)
  int unit_exponent = 0;          // power of ten: value = raw * 10^unit_exponent (in `unit`)
  std::vector<UsageRange> usages; // declared local usages, in order
  std::vector<CollectionLevel> collection_path;  // outermost first; empty outside collections

  bool is_constant() const { return (flags & main_flag::constant) != 0; }
  bool is_variable() const { return (flags & main_flag::variable) != 0; }
  std::uint64_t declared_usage_count() const;
  // The usage of element `element` of a variable field: the element-th declared usage, the last
  // one repeating when fewer usages than elements were declared; 0 when none were declared.
  std::uint32_t usage_of_element(std::uint32_t element) const;
  // For an array field: the usage a raw element value selects (value - logical_min indexes the
  // declared usages), nullopt for out-of-range (e.g. "no key") values.
  std::optional<std::uint32_t> usage_of_array_value(std::int64_t value) const;
  // Index of the first element whose usage is `usage`, for variable fields.
  std::optional<std::uint32_t> element_of_usage(std::uint32_t usage) const;
  std::uint32_t element_bit_offset(std::uint32_t element) const { return bit_offset + element * bit_size; }
  // The usage of the innermost collection, 0 when outside any collection.
  std::uint32_t innermost_collection_usage() const;
};

struct Report {
  ReportType type = ReportType::input;
  std::uint8_t id = 0;
  std::uint32_t bit_length = 0;   // payload bits, excluding the report ID byte
  std::vector<Field> fields;
  std::size_t payload_bytes() const { return (bit_length + 7) / 8; }
};

struct ReportDescriptor {
  std::string source;             // what the descriptor was read from (for messages)
  bool uses_report_ids = false;
  std::vector<Report> reports;    // one per (type, id), in order of first appearance
  std::vector<Collection> collections;

  const Report* find(ReportType type, std::uint8_t id) const;
  // Report bytes as exchanged with the device: payload plus the ID byte when IDs are used.
  std::size_t wire_bytes(const Report& report) const { return report.payload_bytes() + (uses_report_ids ? 1 : 0); }
};

// Checked BEFORE allocating. Defaults accommodate every real descriptor seen (the Linux kernel
// itself caps descriptors at 4 KiB via HID_MAX_DESCRIPTOR_SIZE and reports at 16 KiB).
struct DescriptorLimits {
  std::size_t max_descriptor_bytes = 16 * 1024;
  std::size_t max_items = 8192;
  std::size_t max_collection_depth = 32;
  std::size_t max_collections = 1024;
  std::size_t max_push_depth = 16;
  std::size_t max_local_usages = 1024;     // usages + usage ranges declared before one main item
  std::uint32_t max_report_size_bits = 256;
  std::uint32_t max_report_count = 8192;
  std::uint32_t max_report_bits = 64 * 1024;  // one report's payload, bits (8 KiB)
  std::size_t max_fields = 8192;
};

// Parses a report descriptor. `source` names it in errors (a sysfs path, a file name).
// Throws ave::base::core::InputError on: an item running past the end, unknown or reserved items used in a
// way that has no meaning, Report ID 0, Report Size/Count outside the limits, a main item with
// no Report Size/Count, unbalanced collections, Pop without Push, nesting past the limits, a
// report longer than max_report_bits, or a descriptor/item count past the limits.
// Long items (0xFE) are skipped; Delimiter sets are accepted and their first usage is kept.
ReportDescriptor parse_report_descriptor(std::span<const std::uint8_t> bytes, const std::string& source,
                                         const DescriptorLimits& limits = {});

// Reads `bit_size` (1..64) bits at `bit_offset` of `payload` (little-endian bit order, as HID
// packs fields). nullopt when the bits do not lie wholly inside `payload` or bit_size is invalid.
std::optional<std::uint64_t> extract_bits(std::span<const std::uint8_t> payload, std::uint32_t bit_offset,
                                          std::uint32_t bit_size);
// Writes the low `bit_size` bits of `value` at `bit_offset`, leaving other bits untouched.
// Returns false (and writes nothing) when out of bounds.
bool insert_bits(std::span<std::uint8_t> payload, std::uint32_t bit_offset, std::uint32_t bit_size, std::uint64_t value);
// Two's-complement sign extension of a `bit_size`-bit value (1..64).
std::int64_t sign_extend(std::uint64_t raw, std::uint32_t bit_size);

// The raw value of one element of `field` from the payload of its report: sign-extended when
// the field is signed, zero-extended otherwise. nullopt when the payload is too short or
// `element` >= field.count, or the field is wider than 64 bits.
std::optional<std::int64_t> read_field(const Field& field, std::span<const std::uint8_t> payload,
                                       std::uint32_t element = 0);
// Writes one element (value truncated to the field's bits). False when out of bounds.
bool write_field(const Field& field, std::span<std::uint8_t> payload, std::int64_t value, std::uint32_t element = 0);

// Splits a report as read from the device into its ID and payload (the ID is 0 and the payload
// the whole buffer when the descriptor uses no IDs). nullopt for an empty buffer.
struct SplitReport {
  std::uint8_t id = 0;
  std::span<const std::uint8_t> payload;
};
std::optional<SplitReport> split_report(const ReportDescriptor& descriptor, std::span<const std::uint8_t> data);

} // namespace ave::devices::hid
