#pragma once
// The configured device backends (devices/) as pipeline sources.
#include "ingest/config/config.hpp"
#include "ingest/pipeline/live_pipeline.hpp"

#include <memory>
#include <vector>

namespace aved {

// Throws ave::base::core::InputError for a source that cannot be set up as configured (a token file that
// cannot be read, a bind address that is not loopback without a token).
std::vector<std::unique_ptr<ave::ingest::pipeline::DeviceSource>> make_device_sources(const ave::ingest::config::DaemonConfig& config);

} // namespace aved
