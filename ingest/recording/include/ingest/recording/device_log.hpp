#pragma once
// AVE's replay log: every DeviceMessage the daemon accepts, in an MCAP file Foxglove can open.
//
// Channels: one per (device, stream), topic "/<device>/<stream>" with stream one of hello, gyro,
// accel, mag, gnss, camera (bytes of the device id outside [A-Za-z0-9_.:-] are written %XX, so
// distinct devices get distinct topics). Channel metadata: "ave.device" (the id exactly),
// "ave.stream", "ave.format" ("1"). Message encoding "json", schema encoding "jsonschema":
//   hello   ave.DeviceHello        gyro  ave.GyroSample    accel  ave.AccelSample
//   mag     ave.MagSample          gnss  foxglove.LocationFix (+ AVE's fields)
//   camera  foxglove.CompressedImage (timestamp{sec,nsec} = host arrival, frame_id = device id,
//           data = base64 bytes, format = encoding "jpeg"/"png"; + AVE's fields)
// Every message carries both clocks (device_ns, host_ns) and SI values (rad/s, m/s², µT, m, m/s,
// pixels). Doubles are JSON numbers written so they parse back bit-exactly; non-finite values
// are the strings "NaN", "Infinity", "-Infinity" (a NaN's payload bits are not kept).
//
// Times: log_time = host arrival ns (CLOCK_MONOTONIC; negative clamps to 0); publish_time = the
// device time mapped to the host clock by DeviceLogOptions::device_to_host when given, else
// log_time (the spec's rule when no publish time is known).
//
// Replay order: DeviceLogReader returns messages in file order, which is the order the daemon
// accepted them; messages with equal timestamps keep that order.
#include "ave/base/core/device_messages.hpp"
#include "ingest/recording/mcap_reader.hpp"
#include "ingest/recording/mcap_writer.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace ave::ingest::recording {

enum class DeviceStream { hello, gyro, accel, mag, gnss, camera };
inline constexpr int device_stream_count = 6;

std::string_view stream_name(DeviceStream stream);  // "hello", "gyro", ...
std::optional<DeviceStream> parse_stream(std::string_view name);
DeviceStream stream_of(const base::core::DevicePayload& payload);
// "/<escaped device>/<stream>".
std::string device_topic(const std::string& device, DeviceStream stream);

// The JSON Schema name and text of a stream's messages.
std::string_view schema_name(DeviceStream stream);
const std::string& schema_json(DeviceStream stream);

// A payload as the JSON text of its channel, and back. decode throws InputError(input, ...) for
// text that is not a valid message of that stream (limits of device_messages.hpp enforced).
std::string encode_payload_json(const base::core::DeviceMessage& message);
base::core::DevicePayload decode_payload_json(DeviceStream stream, std::string_view json, const std::string& input);

struct DeviceLogOptions {
  McapWriterOptions mcap;
  // Maps a device's clock to the host clock for publish_time; nullopt or absent: log_time.
  std::function<std::optional<std::int64_t>(const std::string& device, std::int64_t device_ns)> device_to_host;
};

class DeviceLogWriter {
public:
  DeviceLogWriter() = default;
  // Creates the log (truncating an existing file). Throws OutputError.
  void open(const std::filesystem::path& path, DeviceLogOptions options = {});
  // Appends one message. Throws std::invalid_argument for a device id that is empty or longer
  // than max_device_id_bytes, OutputError when the file cannot be written, std::logic_error
  // when not open.
  void write(const base::core::DeviceMessage& message);
  // A Metadata record (session description, configuration) after the chunks written so far.
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& values);
  void flush();  // writes the open chunk
  void close();  // summary and footer; idempotent
  bool is_open() const { return writer_.has_value() && writer_->is_open(); }
  WriterProgress progress() const;
  const std::filesystem::path& path() const;

private:
  std::optional<McapWriter> writer_;
  DeviceLogOptions options_;
  std::map<DeviceStream, std::uint16_t> schema_ids_;
  std::map<std::pair<std::string, DeviceStream>, std::uint16_t> channel_ids_;
};

struct DeviceLogEntry {
  base::core::DeviceMessage message;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::string topic;
};

class DeviceLogReader {
public:
  DeviceLogReader() = default;
  // Throws InputError (see McapReader).
  void open(const std::filesystem::path& path, McapReaderOptions options = {});
  // The next message in file order (or log_time order if the options asked), nullopt at the end.
  // Messages on channels that are not AVE device channels are skipped and counted. Throws
  // InputError for corrupt data or a message that does not decode.
  std::optional<DeviceLogEntry> next();
  const McapSummary& summary() const;
  std::uint64_t skipped_messages() const { return skipped_; }
  const std::optional<Truncation>& truncation() const;

private:
  struct ChannelKind {
    bool ours = false;
    std::string device;
    DeviceStream stream = DeviceStream::hello;
  };
  std::optional<McapReader> reader_;
  std::map<std::uint16_t, ChannelKind> kinds_;
  std::uint64_t skipped_ = 0;
};

} // namespace ave::ingest::recording
