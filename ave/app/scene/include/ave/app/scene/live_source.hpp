#pragma once
// The viewer's live mode: a FrameSource fed by aved's published stream (docs/PUBLISH.md) through
// a publish::Subscriber, and a source that chains several (the store's earlier frames, then live).
#include "ingest/publish/subscriber.hpp"
#include "ave/app/scene/posed_frame.hpp"
#include "ave/app/scene/queue_source.hpp"
#include "ave/world/model/world_model.hpp"

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::app::scene {

// A published frame as the viewer takes it: image_path = the store's image file, intrinsics for
// the image as stored, pose T_W_C, pose_kind from the pose source ("ekf", "manual", "exif",
// "synthetic", "reconstruction"; another source is taken as "ekf"), time_ns = UTC when the frame
// has it, else host ns, label "<device> <image file name>". Throws ave::base::core::InputError naming the
// frame when publish::frame_problem() finds fault with it.
PosedFrame to_posed_frame(const ingest::publish::PublishedFrame& frame);

// Whether a stream's world (its hello) is the viewer's world: same anchor (within 1e-9 deg) and
// UTM zone. Frames of another world would be drawn in the wrong place.
bool same_world(const ingest::publish::WorldInfo& stream, const world::model::WorldAnchor& viewer);

struct LiveSourceOptions {
  std::string endpoint;  // "/run/aved/aved.sock", "unix:PATH", "HOST:PORT", "[::1]:PORT"
  std::string token;     // for a TCP listener with a token
  std::optional<std::vector<std::string>> devices;  // only these devices; absent: all
  std::size_t capacity = 256;  // frames held between polls; beyond, the oldest is dropped (counted)
  // The viewer's world: frames from a stream whose hello names another anchor are dropped
  // (counted, logged once per connection). nullopt: not checked.
  std::optional<world::model::WorldAnchor> world;
};

struct LiveSourceCounters {
  std::uint64_t received = 0;        // posed_frame messages
  std::uint64_t accepted = 0;        // queued for the viewer
  std::uint64_t invalid = 0;         // refused by to_posed_frame
  std::uint64_t other_world = 0;     // dropped: the stream poses in another world
  std::size_t queue_dropped = 0;     // dropped because the viewer polled too rarely
};

class LiveFrameSource final : public FrameSource {
public:
  // Starts the subscriber (which connects, and reconnects, in the background). Throws
  // ave::base::core::InputError naming the endpoint when it does not parse.
  explicit LiveFrameSource(LiveSourceOptions options);
  ~LiveFrameSource() override;
  LiveFrameSource(const LiveFrameSource&) = delete;
  LiveFrameSource& operator=(const LiveFrameSource&) = delete;

  // The frames received since the last poll, in time order (a newer pose of a queued frame
  // replaces it). Never blocks on the network.
  std::vector<PosedFrame> poll() override;
  std::string describe() const override;  // "live <endpoint>"

  LiveSourceCounters counters() const;
  ingest::publish::LinkState state() const;
  ingest::publish::ClientCounters link_counters() const;
  std::optional<ingest::publish::Hello> hello() const;  // the last one received

private:
  struct Shared;
  std::shared_ptr<Shared> shared_;
  std::unique_ptr<ingest::publish::Subscriber> subscriber_;
};

// Polls each source in turn and returns what they all gave, in time order; describe() joins
// theirs with " + ". For `ave view --db D --live S`: the store's frames, then the live ones.
class ChainedFrameSource final : public FrameSource {
public:
  explicit ChainedFrameSource(std::vector<std::unique_ptr<FrameSource>> sources);
  std::vector<PosedFrame> poll() override;
  std::string describe() const override;

private:
  std::vector<std::unique_ptr<FrameSource>> sources_;
};

} // namespace ave::app::scene
