#pragma once
// The daemon's processing, one message at a time, on one thread: what a live run and a replay
// both execute, so that a replay does what the live run did (CONVENTIONS.md: replay runs on a
// simulated host clock taken from the log).
//
// For every message, in the order given:
//   1. it is handed to the recorder (every raw sample and frame, valid or not, is recorded);
//   2. a device seen for the first time is registered in the store (devices table);
//   3. samples feed the pose estimator of the device's fusion group (one PoseEstimator per
//      group: a phone is a group of one; a rig's camera, IMU and GNSS receiver form one);
//   4. a camera frame is validated (encoding, size, dimensions), its image stored
//      (content-addressed) and a `frames` row written; it is queued in its group's estimator;
//   5. poses that became ready are written as `poses` rows (source ekf), and published once the
//      transaction that holds them has committed.
// Writes are grouped: process_batch() is one transaction, so a batch is stored whole or not at all.
// A message the store refuses (a constraint, a value it cannot hold) or that fails otherwise is
// rejected alone, counted for its device, and the batch goes on: no device's message can stop
// the pipeline.
//
// Determinism: nothing here reads a clock. Store rows' creation times are derived from the
// session's clock anchor (UTC at a host time) and the message's host time, so two runs over the
// same messages write identical rows. Thread safety: none inside; one thread calls it.
#include "ave/base/core/device_messages.hpp"
#include "fusion/clock/clock_model.hpp"
#include "fusion/navigation/frame_pose.hpp"
#include "fusion/navigation/pose_estimator.hpp"
#include "ingest/store/store.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::base::geo {
class Egm96Geoid;
}

namespace ave::ingest::pipeline {

// What the configuration says about one device (docs/CONFIG.md); devices without an entry get
// the defaults: their own fusion group, the phone's back camera in its natural orientation.
struct DeviceSettings {
  std::string fusion_group;  // empty: the device's own id
  bool drives_imu = true;    // its gyro/accel/mag drive the group's estimator
  ingest::store::DeviceKind kind = ingest::store::DeviceKind::phone;
  std::optional<fusion::navigation::CameraExtrinsics> extrinsics;  // nullopt: from the HELLO platform, back camera
  // Pinhole intrinsics of the images as sent, pixels; used when a frame carries none.
  std::optional<std::array<double, 4>> intrinsics_fx_fy_cx_cy_px;
  fusion::clock::ClockModelOptions clock;
};

// UTC at one host monotonic time: how host times become UTC in this session (live: read once at
// start; replay: taken from the log).
struct ClockAnchor {
  std::int64_t utc_ns = 0;
  std::int64_t host_ns = 0;
  std::int64_t utc_of(std::int64_t host_ns_value) const { return utc_ns + (host_ns_value - host_ns); }
};

struct PipelineOptions {
  ingest::store::WorldRecord world;  // must exist in the store (id set)
  std::string session_label = "aved";
  ingest::store::SessionKind session_kind = ingest::store::SessionKind::live;
  ClockAnchor clock_anchor;
  std::map<std::string, DeviceSettings, std::less<>> devices;
  fusion::navigation::PoseEstimatorOptions estimator;  // imu_device and extrinsics are set per group
  std::string recording_path;              // recorded in the session's meta, for people
  // Pose estimators kept at once (about 1 MiB each). A group gets one with its first sample or
  // stored frame (a HELLO alone, or rejected data, costs none); beyond this many, the group whose
  // last message is oldest is finished (its poses written) and forgotten: devices that come and go
  // under new ids cannot grow memory without bound.
  std::size_t max_groups = 128;
};

// A frame whose pose was stored: what subscribers get (the image is in the store).
struct PosedFrameEvent {
  std::int64_t frame_id = 0;  // store ids
  std::int64_t pose_id = 0;
  std::int64_t session_id = 0;
  std::int64_t world_id = 0;
  std::string device;
  std::int64_t host_ns = 0;     // exposure start, host clock
  std::int64_t device_ns = 0;   // mid-exposure, device clock
  std::int64_t utc_ns = 0;      // mid-exposure, UTC
  std::filesystem::path image_path;
  std::string image_sha256;
  std::string encoding;
  int width_px = 0, height_px = 0;
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  std::array<double, 3> p_W_m{};
  std::array<double, 4> q_W_C{1, 0, 0, 0};  // w, x, y, z
  std::array<double, 36> covariance{};      // [δθ_C rad, δp_W m], row-major
  std::string pose_source = "ekf";
};

struct DeviceCounters {
  std::uint64_t messages = 0;
  std::uint64_t hellos = 0, gyro = 0, accel = 0, mag = 0, gnss = 0, frames = 0;
  std::uint64_t frames_stored = 0;
  std::uint64_t frames_rejected = 0;  // bad encoding, size or dimensions: recorded, not stored
  std::uint64_t samples_rejected = 0; // non-finite values
  std::uint64_t messages_rejected = 0; // messages that failed as a whole (the store refused a row)
  std::uint64_t poses = 0;
};

struct PipelineCounters {
  std::uint64_t messages = 0;
  std::uint64_t batches = 0;
  std::uint64_t frames_stored = 0;
  std::uint64_t poses_stored = 0;
  std::uint64_t recorder_errors = 0;
  std::uint64_t messages_rejected = 0;  // over all devices (DeviceCounters::messages_rejected)
  std::map<std::string, DeviceCounters, std::less<>> devices;
};

// Sinks, called on the pipeline thread. The recorder sees every message before it is processed;
// it must not throw for a message it cannot record (count it instead): the live run goes on.
class MessageRecorder {
public:
  virtual ~MessageRecorder() = default;
  virtual void record(const base::core::DeviceMessage& message) = 0;
  virtual void flush() {}
};

class PosedFrameSubscriber {
public:
  virtual ~PosedFrameSubscriber() = default;
  virtual void on_posed_frame(const PosedFrameEvent& frame) = 0;
};

class PipelineCore {
public:
  // Opens a session in `store` (kind and label from options). Throws std::invalid_argument when
  // options.world has no id, ave::base::core::OutputError when the store cannot be written.
  PipelineCore(PipelineOptions options, ingest::store::Store& store, std::shared_ptr<const base::geo::Egm96Geoid> geoid);
  ~PipelineCore();
  PipelineCore(const PipelineCore&) = delete;
  PipelineCore& operator=(const PipelineCore&) = delete;

  void set_recorder(MessageRecorder* recorder) { recorder_ = recorder; }  // not owned; may be null
  void add_subscriber(PosedFrameSubscriber* subscriber);                   // not owned

  // One transaction for the batch. Throws ave::base::core::OutputError when the store cannot be written
  // (the batch's rows are rolled back, and so are the counters: they say what the store holds; the
  // store keeps everything committed before).
  void process_batch(std::span<const base::core::DeviceMessage> batch);
  void process(const base::core::DeviceMessage& message) { process_batch(std::span<const base::core::DeviceMessage>(&message, 1)); }

  // Flushes every estimator (offline: RTS-smoothed poses are NOT rewritten; the stored poses are
  // the causal ones a live run publishes), ends the session at the last host time seen.
  void finish();

  std::int64_t session_id() const { return session_id_; }
  const PipelineCounters& counters() const { return counters_; }
  // The estimator of a fusion group, null when none has been created.
  const fusion::navigation::PoseEstimator* estimator(std::string_view group) const;
  std::optional<std::int64_t> last_host_ns() const { return last_host_ns_; }

private:
  struct Group;
  struct Device;
  struct PendingFrame;

  Device& device_for(const base::core::DeviceMessage& message);
  Group& group_for(Device& device);
  // Finishes and forgets the group whose last message is oldest (not `keep`).
  void evict_idlest_group(const std::string& keep);
  void handle(const base::core::DeviceMessage& message, std::vector<PosedFrameEvent>& published);
  // handle() that rejects and counts a failing message instead of failing the batch.
  void handle_or_reject(const base::core::DeviceMessage& message, std::vector<PosedFrameEvent>& published);
  void store_frame(Device& device, const base::core::CameraFrame& frame);
  void collect_poses(const std::vector<fusion::navigation::FramePose>& poses, std::vector<PosedFrameEvent>& published);

  PipelineOptions options_;
  ingest::store::Store& store_;
  std::shared_ptr<const base::geo::Egm96Geoid> geoid_;
  std::int64_t session_id_ = 0;
  MessageRecorder* recorder_ = nullptr;
  std::vector<PosedFrameSubscriber*> subscribers_;
  std::map<std::string, std::unique_ptr<Device>, std::less<>> devices_;
  std::map<std::string, std::unique_ptr<Group>, std::less<>> groups_;
  std::vector<PosedFrameEvent>* published_ = nullptr;  // the batch in progress's, for evicted groups' poses
  std::map<std::int64_t, PendingFrame> pending_frames_;  // store frame id -> what the pose row needs
  std::vector<std::int64_t> batch_frames_;  // frames stored by the batch in progress
  PipelineCounters counters_;
  std::optional<std::int64_t> last_host_ns_;
  bool finished_ = false;
};

} // namespace ave::ingest::pipeline
