#include "ingest/recording/device_log.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <stdexcept>

namespace ave::ingest::recording {

namespace {
constexpr const char* meta_device = "ave.device";
constexpr const char* meta_stream = "ave.stream";
constexpr const char* meta_format = "ave.format";
} // namespace

void DeviceLogWriter::open(const std::filesystem::path& path, DeviceLogOptions options) {
  if (is_open()) close();
  options_ = std::move(options);
  schema_ids_.clear();
  channel_ids_.clear();
  writer_.reset();
  writer_.emplace(path, options_.mcap);
}

void DeviceLogWriter::write(const base::core::DeviceMessage& message) {
  if (!is_open()) throw std::logic_error("DeviceLogWriter::write on a log that is not open");
  if (message.device.empty() || message.device.size() > base::core::max_device_id_bytes)
    throw std::invalid_argument(fmt::format("device id of {} bytes (1..{} allowed)", message.device.size(),
                                            base::core::max_device_id_bytes));
  const DeviceStream stream = stream_of(message.payload);
  auto key = std::make_pair(message.device, stream);
  auto it = channel_ids_.find(key);
  if (it == channel_ids_.end()) {
    auto sit = schema_ids_.find(stream);
    if (sit == schema_ids_.end())
      sit = schema_ids_
                .emplace(stream, writer_->add_schema(std::string(schema_name(stream)), "jsonschema", schema_json(stream)))
                .first;
    const std::uint16_t id =
        writer_->add_channel(sit->second, device_topic(message.device, stream), "json",
                             {{meta_device, message.device}, {meta_stream, std::string(stream_name(stream))},
                              {meta_format, "1"}});
    it = channel_ids_.emplace(std::move(key), id).first;
  }
  const std::int64_t host = base::core::host_time_ns(message.payload);
  const std::uint64_t log_time = host > 0 ? static_cast<std::uint64_t>(host) : 0;
  std::uint64_t publish_time = log_time;
  if (options_.device_to_host) {
    const std::int64_t device_ns = std::visit(
        [](const auto& p) -> std::int64_t {
          using T = std::decay_t<decltype(p)>;
          if constexpr (std::is_same_v<T, base::core::CameraFrame>) return p.timing.exposure_start.device_ns;
          else return p.t.device_ns;
        },
        message.payload);
    const auto mapped = options_.device_to_host(message.device, device_ns);
    if (mapped && *mapped >= 0) publish_time = static_cast<std::uint64_t>(*mapped);
  }
  const std::string text = encode_payload_json(message);
  writer_->write(it->second, log_time, publish_time,
                 std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

void DeviceLogWriter::add_metadata(const std::string& name, const std::map<std::string, std::string>& values) {
  if (!is_open()) throw std::logic_error("DeviceLogWriter::add_metadata on a log that is not open");
  writer_->add_metadata(Metadata{name, values});
}

void DeviceLogWriter::flush() {
  if (is_open()) writer_->flush_chunk();
}

void DeviceLogWriter::close() {
  if (writer_) writer_->close();
}

WriterProgress DeviceLogWriter::progress() const { return writer_ ? writer_->progress() : WriterProgress{}; }

const std::filesystem::path& DeviceLogWriter::path() const {
  static const std::filesystem::path none;
  return writer_ ? writer_->path() : none;
}

void DeviceLogReader::open(const std::filesystem::path& path, McapReaderOptions options) {
  kinds_.clear();
  skipped_ = 0;
  reader_.reset();
  reader_.emplace(path, options);
}

std::optional<DeviceLogEntry> DeviceLogReader::next() {
  if (!reader_) throw std::logic_error("DeviceLogReader::next on a log that is not open");
  while (auto m = reader_->next()) {
    auto it = kinds_.find(m->channel_id);
    if (it == kinds_.end()) {
      ChannelKind k;
      const Channel* ch = reader_->channel(m->channel_id);
      if (ch != nullptr && ch->message_encoding == "json") {
        const auto d = ch->metadata.find(meta_device);
        const auto s = ch->metadata.find(meta_stream);
        if (d != ch->metadata.end() && s != ch->metadata.end() && !d->second.empty() &&
            d->second.size() <= base::core::max_device_id_bytes) {
          if (const auto stream = parse_stream(s->second)) {
            k.ours = true;
            k.device = d->second;
            k.stream = *stream;
          }
        }
      }
      if (!k.ours)
        spdlog::warn("{}: skipping channel {} ({}): not an AVE device channel", reader_->path().string(), m->channel_id,
                     ch ? ch->topic : std::string("?"));
      it = kinds_.emplace(m->channel_id, std::move(k)).first;
    }
    if (!it->second.ours) {
      ++skipped_;
      continue;
    }
    const Channel* ch = reader_->channel(m->channel_id);
    DeviceLogEntry e;
    e.message.device = it->second.device;
    const std::string input = fmt::format("{} (topic {}, sequence {})", reader_->path().string(), ch->topic, m->sequence);
    e.message.payload = decode_payload_json(
        it->second.stream, std::string_view(reinterpret_cast<const char*>(m->data.data()), m->data.size()), input);
    e.log_time_ns = m->log_time;
    e.publish_time_ns = m->publish_time;
    e.channel_id = m->channel_id;
    e.sequence = m->sequence;
    e.topic = ch->topic;
    return e;
  }
  return std::nullopt;
}

const McapSummary& DeviceLogReader::summary() const {
  if (!reader_) throw std::logic_error("DeviceLogReader::summary on a log that is not open");
  return reader_->summary();
}

const std::optional<Truncation>& DeviceLogReader::truncation() const {
  static const std::optional<Truncation> none;
  return reader_ ? reader_->truncation() : none;
}

} // namespace ave::ingest::recording
