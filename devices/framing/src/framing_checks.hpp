#pragma once
// The value rules of PROTOCOL.md, shared by the decoder (which counts a violation) and by
// packet_problem() (which names it). Structure (lengths, counts) is the codec's business.
#include "devices/framing/framing_protocol.hpp"

#include <cstdint>
#include <string>

namespace ave::devices::framing::detail {

enum class Problem : std::uint8_t {
  none,
  non_finite,
  out_of_range,
  bad_text,
  bad_dimensions,
  bad_image,
};

struct Finding {
  Problem problem = Problem::none;
  std::string what;  // names the field
  explicit operator bool() const { return problem != Problem::none; }
};

Finding check_imu_sample(const ImuSampleRecord& s);
// Whole-packet rules; for an ImuBatch only the batch-level ones (count), not each sample.
Finding check_packet(const Packet& packet);

} // namespace ave::devices::framing::detail
