// libFuzzer target: arbitrary bytes as a subscriber or daemon would send them on the publish
// socket (docs/PUBLISH.md): split into messages by MessageReader at points the input chooses,
// each decoded. Only ProtocolError may come out; a message that decodes and encodes again
// decodes to the same type.
#include "ingest/publish/protocol.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace pub = ave::ingest::publish;
  if (size < 1) return 0;
  // The first byte picks the read size, so a message arrives split in any way.
  const std::size_t step = 1 + data[0] % 64;
  const char* bytes = reinterpret_cast<const char*>(data + 1);
  const std::size_t n = size - 1;
  pub::MessageReader reader(1 << 20);
  try {
    for (std::size_t at = 0; at < n; at += step) {
      reader.feed(bytes + at, std::min(step, n - at));
      while (auto payload = reader.next()) {
        try {
          const pub::Message m = pub::decode_message(*payload);
          std::string again;
          try {
            again = pub::encode(m);
          } catch (const pub::ProtocolError&) {
            continue;  // decodable but not sendable (an over-long string of an unknown member...)
          }
          const pub::Message back = pub::decode_message(std::string_view(again).substr(4));
          if (back.index() != m.index()) std::abort();
        } catch (const pub::ProtocolError&) {
        }
      }
    }
  } catch (const pub::ProtocolError&) {  // a length the reader refuses ends the stream
  }
  return 0;
}
