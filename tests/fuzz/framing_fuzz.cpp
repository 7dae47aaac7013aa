// libFuzzer target: arbitrary bytes through the framed-protocol StreamDecoder, split into
// pushes at points the input chooses. Nothing may crash, throw, hang or leak; the buffer stays
// within its bound; every packet decoded re-encodes (the decoder only accepts what the encoder
// can write) and decodes back to itself.
#include "ave/devices/framing_decoder.hpp"
#include "ave/devices/framing_protocol.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ave::devices::framing;
  if (size == 0) return 0;
  // The first byte picks the push size, so packets straddle pushes in every way.
  const std::size_t step = 1 + data[0] % 64;
  const std::span<const std::uint8_t> in(data + 1, size - 1);
  StreamDecoder d("fuzz:input", 4096);
  for (std::size_t off = 0; off < in.size(); off += step) {
    d.push(in.subspan(off, std::min(step, in.size() - off)), static_cast<std::int64_t>(off));
    if (d.buffer_capacity() > d.max_buffer_bytes()) std::abort();
    while (auto p = d.pop_packet()) {
      if (packet_problem(p->packet)) std::abort();  // accepted yet breaking a rule
      const auto again = encode_packet(p->packet, p->sequence);
      StreamDecoder check("fuzz:check");
      check.push(again, 0);
      const auto back = check.pop_packet();
      if (!back || !(back->packet == p->packet) || check.counters().rejected_packets() != 0) std::abort();
      std::vector<ave::DeviceMessage> out;
      append_device_messages(std::move(p->packet), p->device, p->host_ns, out);
    }
  }
  return 0;
}
