// libFuzzer target: arbitrary bytes as a HID report descriptor, then as input and feature
// reports of what it declares. Input layout: the first byte N (0..255) splits the data: bytes
// 1..N are report bytes, the rest the descriptor (so seeds are a 1-byte prefix plus a real
// descriptor). The only acceptable outcomes are results or ave::base::core::InputError /
// std::invalid_argument (a property the descriptor does not have); anything else (crash,
// sanitizer report, hang, other exception) is a bug.
#include "ave/base/core/error.hpp"
#include "devices/hid/hid_sensors.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

using namespace ave::devices::hid;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::span<const std::uint8_t> all(data, size);
  const std::size_t n = std::min<std::size_t>(all[0], size - 1);
  const auto report_bytes = all.subspan(1, n);
  const auto descriptor = all.subspan(1 + n);
  try {
    const SensorHub hub = SensorHub::from_descriptor(descriptor, "fuzz-descriptor");
    // The given report bytes, then a report of every declared input ID filled from them.
    try {
      (void)hub.decode(report_bytes, 1);
    } catch (const ave::base::core::InputError&) {
    }
    for (const auto& r : hub.descriptor().reports) {
      std::vector<std::uint8_t> buf(hub.descriptor().wire_bytes(r), 0);
      for (std::size_t i = 0; i < buf.size() && !report_bytes.empty(); ++i) buf[i] = report_bytes[i % report_bytes.size()];
      if (hub.descriptor().uses_report_ids && !buf.empty()) buf[0] = r.id;
      try {
        if (r.type == ReportType::input) (void)hub.decode(buf, 2);
      } catch (const ave::base::core::InputError&) {
      }
      for (const auto& f : r.fields) {
        for (std::uint32_t e = 0; e < std::min<std::uint32_t>(f.count, 8); ++e) {
          (void)read_field(f, std::span<const std::uint8_t>(buf).subspan(hub.descriptor().uses_report_ids ? 1 : 0), e);
        }
      }
    }
    for (const auto& p : hub.properties()) {
      for (const std::uint8_t id : hub.property_report_ids(p)) {
        const Report* r = hub.descriptor().find(ReportType::feature, id);
        if (!r) continue;
        std::vector<std::uint8_t> buf(hub.descriptor().wire_bytes(*r), 0);
        for (std::size_t i = 0; i < buf.size() && !report_bytes.empty(); ++i) buf[i] = report_bytes[i % report_bytes.size()];
        if (hub.descriptor().uses_report_ids) buf[0] = id;
        try {
          const auto got = hub.read_properties(p, buf);
          PropertySettings want;
          want.report_interval_ms = 10;
          want.reporting_state = reporting_state::all_events;
          want.power_state = power_state::d0_full_power;
          (void)got;
          (void)hub.write_properties(p, buf, want);
        } catch (const ave::base::core::InputError&) {
        } catch (const std::invalid_argument&) {
        }
      }
    }
  } catch (const ave::base::core::InputError&) {
  }
  return 0;
}
