// libFuzzer target: arbitrary bytes through the framed-protocol StreamDecoder, split into
// pushes at points the input chooses. Nothing may crash, throw, hang or leak; the buffer stays
// within its bound; every packet decoded re-encodes (the decoder only accepts what the encoder
// can write) and decodes back to itself.
#include "devices/framing/framing_decoder.hpp"
#include "devices/framing/framing_protocol.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

namespace {

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

// The input as packets with valid framing (PROTOCOL.md §2: magic, version, type, flags, sequence,
// length, header CRC, payload, CRC): each record of the input is [type][flags lo][flags hi]
// [length lo][length hi] then that many payload bytes. Mutations then reach the payload parsers
// instead of dying at the CRC checks.
std::vector<std::uint8_t> framed(std::span<const std::uint8_t> in) {
  using ave::devices::framing::crc32c;
  std::vector<std::uint8_t> out;
  std::uint32_t seq = 0;
  std::size_t at = 0;
  while (at + 5 <= in.size()) {
    const std::uint8_t type = in[at];
    const std::uint16_t flags = static_cast<std::uint16_t>(in[at + 1] | (in[at + 2] << 8));
    const std::size_t len = std::min<std::size_t>(static_cast<std::size_t>(in[at + 3] | (in[at + 4] << 8)), in.size() - at - 5);
    std::vector<std::uint8_t> p(20, 0);
    p[0] = 'A';
    p[1] = 'V';
    p[2] = 'E';
    p[3] = 'P';
    p[4] = 1;
    p[5] = type;
    p[6] = static_cast<std::uint8_t>(flags);
    p[7] = static_cast<std::uint8_t>(flags >> 8);
    put_u32(p, 8, seq++);
    put_u32(p, 12, static_cast<std::uint32_t>(len));
    put_u32(p, 16, crc32c(std::span<const std::uint8_t>(p.data(), 16)));
    p.insert(p.end(), in.begin() + static_cast<std::ptrdiff_t>(at + 5), in.begin() + static_cast<std::ptrdiff_t>(at + 5 + len));
    const std::uint32_t crc = crc32c(p);
    p.resize(p.size() + 4);
    put_u32(p, p.size() - 4, crc);
    out.insert(out.end(), p.begin(), p.end());
    at += 5 + len;
  }
  return out;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ave::devices::framing;
  if (size == 0) return 0;
  // The first byte picks the push size (so packets straddle pushes in every way) and, with its
  // top bit, whether the rest is a raw byte stream or packet records to be framed validly.
  const std::size_t step = 1 + data[0] % 64;
  const std::span<const std::uint8_t> raw(data + 1, size - 1);
  const std::vector<std::uint8_t> framed_input = (data[0] & 0x80) ? framed(raw) : std::vector<std::uint8_t>();
  const std::span<const std::uint8_t> in = (data[0] & 0x80) ? std::span<const std::uint8_t>(framed_input) : raw;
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
      std::vector<ave::base::core::DeviceMessage> out;
      append_device_messages(std::move(p->packet), p->device, p->host_ns, out);
    }
  }
  return 0;
}
