#include "devices/hid/hid_descriptor.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <map>
#include <utility>

namespace ave::devices::hid {

const char* to_string(ReportType type) {
  switch (type) {
    case ReportType::input: return "input";
    case ReportType::output: return "output";
    case ReportType::feature: return "feature";
  }
  return "?";
}

std::uint64_t Field::declared_usage_count() const {
  std::uint64_t n = 0;
  for (const auto& r : usages) n += r.size();
  return n;
}

namespace {
// The index-th usage over the ranges, or nullopt past the end.
std::optional<std::uint32_t> nth_usage(const std::vector<UsageRange>& ranges, std::uint64_t index) {
  for (const auto& r : ranges) {
    if (index < r.size()) return static_cast<std::uint32_t>(r.first + index);
    index -= r.size();
  }
  return std::nullopt;
}
} // namespace

std::uint32_t Field::usage_of_element(std::uint32_t element) const {
  if (usages.empty()) return 0;
  if (auto u = nth_usage(usages, element)) return *u;
  return usages.back().last;
}

std::optional<std::uint32_t> Field::usage_of_array_value(std::int64_t value) const {
  if (value < logical_min || value > logical_max) return std::nullopt;
  return nth_usage(usages, static_cast<std::uint64_t>(value - logical_min));
}

std::optional<std::uint32_t> Field::element_of_usage(std::uint32_t usage) const {
  std::uint64_t index = 0;
  for (const auto& r : usages) {
    if (usage >= r.first && usage <= r.last) {
      const std::uint64_t e = index + (usage - r.first);
      if (e < count) return static_cast<std::uint32_t>(e);
      // A trailing usage repeats over the remaining elements; its first element is count-1 at most.
      return std::nullopt;
    }
    index += r.size();
  }
  return std::nullopt;
}

std::uint32_t Field::innermost_collection_usage() const {
  return collection_path.empty() ? 0 : collection_path.back().usage;
}

const Report* ReportDescriptor::find(ReportType type, std::uint8_t id) const {
  for (const auto& r : reports) {
    if (r.type == type && r.id == id) return &r;
  }
  return nullptr;
}

namespace {

struct GlobalState {
  std::uint16_t usage_page = 0;
  std::int64_t logical_min = 0, logical_max = 0;
  std::uint32_t logical_max_raw = 0;  // unsigned reading of the Logical Maximum data
  std::int64_t physical_min = 0, physical_max = 0;
  std::uint32_t physical_max_raw = 0;
  int unit_exponent = 0;
  std::uint32_t unit = 0;
  std::optional<std::uint32_t> report_size;
  std::optional<std::uint32_t> report_count;
  std::uint8_t report_id = 0;
};

struct LocalUsage {
  UsageRange range;
  bool extended = false;  // declared with 4 bytes: the page is part of the data
};

struct LocalState {
  std::vector<LocalUsage> usages;
  std::optional<std::uint32_t> usage_min;  // pending Usage Minimum (combined)
  bool usage_min_extended = false;
  int delimiter_depth = 0;
  bool delimiter_first_taken = false;  // inside a delimiter set, only the first usage counts
  void clear() { *this = LocalState{}; }
};

class Parser {
public:
  Parser(std::span<const std::uint8_t> bytes, const std::string& source, const DescriptorLimits& limits)
      : bytes_(bytes), limits_(limits) {
    out_.source = source;
  }

  ReportDescriptor run() {
    if (bytes_.empty()) fail(0, "empty report descriptor");
    if (bytes_.size() > limits_.max_descriptor_bytes) {
      fail(0, fmt::format("report descriptor is {} bytes, more than the {} allowed", bytes_.size(),
                          limits_.max_descriptor_bytes));
    }
    std::size_t pos = 0;
    std::size_t items = 0;
    while (pos < bytes_.size()) {
      if (++items > limits_.max_items) fail(pos, fmt::format("more than {} items", limits_.max_items));
      const std::uint8_t prefix = bytes_[pos];
      if (prefix == 0xFE) {  // long item: bDataSize, bLongItemTag, data (none are defined; skip)
        if (pos + 3 > bytes_.size()) fail(pos, "long item header runs past the end");
        const std::size_t len = bytes_[pos + 1];
        if (pos + 3 + len > bytes_.size()) fail(pos, "long item data runs past the end");
        pos += 3 + len;
        continue;
      }
      static constexpr std::array<std::size_t, 4> sizes{0, 1, 2, 4};
      const std::size_t size = sizes[prefix & 0x3u];
      if (pos + 1 + size > bytes_.size()) {
        fail(pos, fmt::format("item 0x{:02X} needs {} data bytes, only {} left", prefix, size, bytes_.size() - pos - 1));
      }
      std::uint32_t udata = 0;
      for (std::size_t i = 0; i < size; ++i) udata |= static_cast<std::uint32_t>(bytes_[pos + 1 + i]) << (8 * i);
      std::int64_t sdata = udata;
      if (size > 0 && (udata >> (8 * size - 1)) & 1u) sdata = static_cast<std::int64_t>(udata) - (std::int64_t{1} << (8 * size));
      const unsigned type = (prefix >> 2) & 0x3u;
      const unsigned tag = prefix >> 4;
      item_pos_ = pos;
      switch (type) {
        case 0: main_item(tag, udata); break;
        case 1: global_item(tag, udata, sdata, static_cast<std::uint32_t>(size)); break;
        case 2: local_item(tag, udata, static_cast<std::uint32_t>(size)); break;
        default: fail(pos, fmt::format("reserved item type 3 (prefix 0x{:02X})", prefix));
      }
      pos += 1 + size;
    }
    if (!stack_.empty()) fail(bytes_.size(), fmt::format("{} collection(s) not closed", stack_.size()));
    out_.uses_report_ids = uses_ids_;
    for (const auto& r : out_.reports) {
      if (uses_ids_ && r.id == 0) fail(bytes_.size(), "fields declared before the first Report ID in a descriptor that uses report IDs");
    }
    return std::move(out_);
  }

private:
  [[noreturn]] void fail(std::size_t pos, const std::string& what) const {
    throw base::core::InputError(out_.source, fmt::format("HID report descriptor, byte {}: {}", pos, what));
  }

  void main_item(unsigned tag, std::uint32_t data) {
    switch (tag) {
      case 0x8: add_field(ReportType::input, data); break;
      case 0x9: add_field(ReportType::output, data); break;
      case 0xB: add_field(ReportType::feature, data); break;
      case 0xA: open_collection(data); break;
      case 0xC:
        if (stack_.empty()) fail(item_pos_, "End Collection without Collection");
        stack_.pop_back();
        break;
      default: fail(item_pos_, fmt::format("reserved main item tag 0x{:X}", tag));
    }
    local_.clear();
  }

  void open_collection(std::uint32_t data) {
    if (stack_.size() >= limits_.max_collection_depth) {
      fail(item_pos_, fmt::format("collections nested deeper than {}", limits_.max_collection_depth));
    }
    if (out_.collections.size() >= limits_.max_collections) {
      fail(item_pos_, fmt::format("more than {} collections", limits_.max_collections));
    }
    const auto usages = resolved_usages();
    Collection c;
    c.type = static_cast<std::uint8_t>(data & 0xFFu);
    c.usage = usages.empty() ? 0 : usages.front().first;
    if (!stack_.empty()) c.parent = stack_.back().index;
    c.depth = stack_.size() + 1;
    out_.collections.push_back(c);
    stack_.push_back(CollectionLevel{out_.collections.size() - 1, c.type, c.usage});
  }

  // The local usages combined with their pages, following the kernel's reading of HID 1.11
  // 6.2.2.8: 1-2 byte usages take the page in effect when declared, unless the last declared
  // Usage Page was not used by any of them — then the last page applies to all (descriptors that
  // put Usage Page after the usages).
  std::vector<UsageRange> resolved_usages() const {
    std::vector<UsageRange> out;
    out.reserve(local_.usages.size());
    bool last_page_used = false;
    bool any_short = false;
    for (const auto& u : local_.usages) {
      if (u.extended) continue;
      any_short = true;
      if (usage_page_of(u.range.first) == global_.usage_page) last_page_used = true;
    }
    for (const auto& u : local_.usages) {
      UsageRange r = u.range;
      if (!u.extended && any_short && !last_page_used) {
        r.first = make_usage(global_.usage_page, usage_id_of(r.first));
        r.last = make_usage(global_.usage_page, usage_id_of(r.last));
      }
      out.push_back(r);
    }
    return out;
  }

  void add_field(ReportType type, std::uint32_t flags) {
    if (!global_.report_size) fail(item_pos_, "main item without a Report Size");
    if (!global_.report_count) fail(item_pos_, "main item without a Report Count");
    const std::uint32_t size = *global_.report_size;
    const std::uint32_t count = *global_.report_count;
    if (size == 0 || count == 0) return;  // declares no bits (legal, seen as padding placeholders)
    Report& report = report_for(type, global_.report_id);
    const std::uint64_t bits = static_cast<std::uint64_t>(size) * count;
    if (report.bit_length + bits > limits_.max_report_bits) {
      fail(item_pos_, fmt::format("{} report {} grows past {} bits", to_string(type), global_.report_id,
                                  limits_.max_report_bits));
    }
    if (++field_count_ > limits_.max_fields) fail(item_pos_, fmt::format("more than {} fields", limits_.max_fields));
    Field f;
    f.type = type;
    f.report_id = global_.report_id;
    f.bit_offset = report.bit_length;
    f.bit_size = size;
    f.count = count;
    f.flags = flags & 0x1FFu;
    f.logical_min = global_.logical_min;
    f.logical_max = global_.logical_max;
    // Logical Maximum is signed data; with a non-negative minimum the device meant it unsigned
    // (Logical Maximum (-1) on a 32-bit field is 0xFFFFFFFF), as the kernel reads it.
    if (f.logical_min >= 0 && f.logical_max < f.logical_min) f.logical_max = global_.logical_max_raw;
    f.physical_min = global_.physical_min;
    f.physical_max = global_.physical_max;
    if (f.physical_min >= 0 && f.physical_max < f.physical_min) f.physical_max = global_.physical_max_raw;
    f.is_signed = f.logical_min < 0;
    f.unit = global_.unit;
    f.unit_exponent = global_.unit_exponent;
    f.usages = resolved_usages();
    f.collection_path = stack_;
    report.bit_length += static_cast<std::uint32_t>(bits);
    report.fields.push_back(std::move(f));
  }

  Report& report_for(ReportType type, std::uint8_t id) {
    for (auto& r : out_.reports) {
      if (r.type == type && r.id == id) return r;
    }
    Report r;
    r.type = type;
    r.id = id;
    out_.reports.push_back(std::move(r));
    return out_.reports.back();
  }

  void global_item(unsigned tag, std::uint32_t udata, std::int64_t sdata, std::uint32_t size) {
    switch (tag) {
      case 0x0:
        if (size > 2) fail(item_pos_, "Usage Page with more than 2 data bytes");
        global_.usage_page = static_cast<std::uint16_t>(udata);
        break;
      case 0x1: global_.logical_min = sdata; break;
      case 0x2:
        global_.logical_max = sdata;
        global_.logical_max_raw = udata;
        break;
      case 0x3: global_.physical_min = sdata; break;
      case 0x4:
        global_.physical_max = sdata;
        global_.physical_max_raw = udata;
        break;
      case 0x5:
        // HID 1.11 codes the exponent as a 4-bit two's-complement nibble (0x0D = -3); a few
        // devices write a full signed byte instead. Read it as the kernel does.
        if ((udata & ~0xFu) == 0) {
          global_.unit_exponent = static_cast<int>(udata >= 8 ? static_cast<int>(udata) - 16 : static_cast<int>(udata));
        } else {
          if (sdata < -38 || sdata > 38) fail(item_pos_, fmt::format("Unit Exponent {} out of range", sdata));
          global_.unit_exponent = static_cast<int>(sdata);
        }
        break;
      case 0x6: global_.unit = udata; break;
      case 0x7:
        if (udata > limits_.max_report_size_bits) {
          fail(item_pos_, fmt::format("Report Size {} exceeds {} bits", udata, limits_.max_report_size_bits));
        }
        global_.report_size = udata;
        break;
      case 0x8:
        if (udata == 0 || udata > 0xFF) fail(item_pos_, fmt::format("Report ID {} is not in 1..255", udata));
        global_.report_id = static_cast<std::uint8_t>(udata);
        uses_ids_ = true;
        break;
      case 0x9:
        if (udata > limits_.max_report_count) {
          fail(item_pos_, fmt::format("Report Count {} exceeds {}", udata, limits_.max_report_count));
        }
        global_.report_count = udata;
        break;
      case 0xA:
        if (push_stack_.size() >= limits_.max_push_depth) {
          fail(item_pos_, fmt::format("Push nested deeper than {}", limits_.max_push_depth));
        }
        push_stack_.push_back(global_);
        break;
      case 0xB:
        if (push_stack_.empty()) fail(item_pos_, "Pop without Push");
        global_ = push_stack_.back();
        push_stack_.pop_back();
        break;
      default: fail(item_pos_, fmt::format("reserved global item tag 0x{:X}", tag));
    }
  }

  void add_local_usage(UsageRange r, bool extended) {
    if (local_.delimiter_depth > 0) {
      // Alternative usages of one control: keep the first (the preferred one).
      if (local_.delimiter_first_taken) return;
      local_.delimiter_first_taken = true;
    }
    if (local_.usages.size() >= limits_.max_local_usages) {
      fail(item_pos_, fmt::format("more than {} usages before one main item", limits_.max_local_usages));
    }
    local_.usages.push_back(LocalUsage{r, extended});
  }

  std::uint32_t combine(std::uint32_t udata, std::uint32_t size) const {
    return size == 4 ? udata : make_usage(global_.usage_page, static_cast<std::uint16_t>(udata & 0xFFFFu));
  }

  void local_item(unsigned tag, std::uint32_t udata, std::uint32_t size) {
    switch (tag) {
      case 0x0: {
        const std::uint32_t u = combine(udata, size);
        add_local_usage(UsageRange{u, u}, size == 4);
        break;
      }
      case 0x1:
        local_.usage_min = combine(udata, size);
        local_.usage_min_extended = size == 4;
        break;
      case 0x2: {
        if (!local_.usage_min) fail(item_pos_, "Usage Maximum without Usage Minimum");
        const std::uint32_t first = *local_.usage_min;
        const std::uint32_t last = combine(udata, size);
        if (last < first) fail(item_pos_, fmt::format("Usage Maximum 0x{:X} below Usage Minimum 0x{:X}", last, first));
        if (usage_page_of(first) != usage_page_of(last)) fail(item_pos_, "Usage Minimum and Maximum on different pages");
        add_local_usage(UsageRange{first, last}, local_.usage_min_extended || size == 4);
        local_.usage_min.reset();
        break;
      }
      case 0x3: case 0x4: case 0x5: case 0x7: case 0x8: case 0x9:
        break;  // designators and strings: physical descriptors / string indexes, not needed here
      case 0xA:
        if (udata == 1) {
          if (local_.delimiter_depth > 0) fail(item_pos_, "nested Delimiter");
          local_.delimiter_depth = 1;
          local_.delimiter_first_taken = false;
        } else if (udata == 0) {
          if (local_.delimiter_depth == 0) fail(item_pos_, "Delimiter close without open");
          local_.delimiter_depth = 0;
        } else {
          fail(item_pos_, fmt::format("Delimiter with data {}", udata));
        }
        break;
      default: fail(item_pos_, fmt::format("reserved local item tag 0x{:X}", tag));
    }
  }

  std::span<const std::uint8_t> bytes_;
  const DescriptorLimits& limits_;
  ReportDescriptor out_;
  GlobalState global_;
  LocalState local_;
  std::vector<GlobalState> push_stack_;
  std::vector<CollectionLevel> stack_;
  std::size_t item_pos_ = 0;
  std::size_t field_count_ = 0;
  bool uses_ids_ = false;
};

} // namespace

ReportDescriptor parse_report_descriptor(std::span<const std::uint8_t> bytes, const std::string& source,
                                         const DescriptorLimits& limits) {
  return Parser(bytes, source, limits).run();
}

std::optional<std::uint64_t> extract_bits(std::span<const std::uint8_t> payload, std::uint32_t bit_offset,
                                          std::uint32_t bit_size) {
  if (bit_size == 0 || bit_size > 64) return std::nullopt;
  const std::uint64_t end = static_cast<std::uint64_t>(bit_offset) + bit_size;
  if (end > static_cast<std::uint64_t>(payload.size()) * 8) return std::nullopt;
  std::uint64_t value = 0;
  for (std::uint32_t i = 0; i < bit_size;) {
    const std::uint64_t bit = static_cast<std::uint64_t>(bit_offset) + i;
    const std::size_t byte = static_cast<std::size_t>(bit / 8);
    const unsigned shift = static_cast<unsigned>(bit % 8);
    const unsigned take = std::min<unsigned>(8 - shift, bit_size - i);
    const std::uint64_t chunk = (static_cast<std::uint64_t>(payload[byte]) >> shift) & ((1u << take) - 1u);
    value |= chunk << i;
    i += take;
  }
  return value;
}

bool insert_bits(std::span<std::uint8_t> payload, std::uint32_t bit_offset, std::uint32_t bit_size, std::uint64_t value) {
  if (bit_size == 0 || bit_size > 64) return false;
  const std::uint64_t end = static_cast<std::uint64_t>(bit_offset) + bit_size;
  if (end > static_cast<std::uint64_t>(payload.size()) * 8) return false;
  for (std::uint32_t i = 0; i < bit_size;) {
    const std::uint64_t bit = static_cast<std::uint64_t>(bit_offset) + i;
    const std::size_t byte = static_cast<std::size_t>(bit / 8);
    const unsigned shift = static_cast<unsigned>(bit % 8);
    const unsigned take = std::min<unsigned>(8 - shift, bit_size - i);
    const unsigned mask = ((1u << take) - 1u) << shift;
    const unsigned chunk = static_cast<unsigned>((value >> i) & ((1u << take) - 1u)) << shift;
    payload[byte] = static_cast<std::uint8_t>((payload[byte] & ~mask) | chunk);
    i += take;
  }
  return true;
}

std::int64_t sign_extend(std::uint64_t raw, std::uint32_t bit_size) {
  if (bit_size == 0 || bit_size >= 64) return static_cast<std::int64_t>(raw);
  const std::uint64_t mask = (std::uint64_t{1} << bit_size) - 1;
  raw &= mask;
  if (raw >> (bit_size - 1)) return static_cast<std::int64_t>(raw | ~mask);
  return static_cast<std::int64_t>(raw);
}

std::optional<std::int64_t> read_field(const Field& field, std::span<const std::uint8_t> payload, std::uint32_t element) {
  if (element >= field.count || field.bit_size > 64) return std::nullopt;
  const auto raw = extract_bits(payload, field.element_bit_offset(element), field.bit_size);
  if (!raw) return std::nullopt;
  return field.is_signed ? sign_extend(*raw, field.bit_size) : static_cast<std::int64_t>(*raw);
}

bool write_field(const Field& field, std::span<std::uint8_t> payload, std::int64_t value, std::uint32_t element) {
  if (element >= field.count || field.bit_size > 64) return false;
  return insert_bits(payload, field.element_bit_offset(element), field.bit_size, static_cast<std::uint64_t>(value));
}

std::optional<SplitReport> split_report(const ReportDescriptor& descriptor, std::span<const std::uint8_t> data) {
  if (data.empty()) return std::nullopt;
  if (!descriptor.uses_report_ids) return SplitReport{0, data};
  return SplitReport{data[0], data.subspan(1)};
}

} // namespace ave::devices::hid
