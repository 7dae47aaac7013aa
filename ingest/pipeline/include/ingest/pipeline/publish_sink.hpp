#pragma once
// Posed frames from the pipeline to the published stream (ave/publish, docs/PUBLISH.md).
// Publisher::publish never blocks: a slow subscriber loses its oldest queued frames, counted.
#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/publish/publisher.hpp"

namespace ave::ingest::pipeline {

ingest::publish::PublishedFrame to_published(const PosedFrameEvent& frame);

class PublisherSink final : public PosedFrameSubscriber {
public:
  explicit PublisherSink(ingest::publish::Publisher& publisher) : publisher_(publisher) {}
  void on_posed_frame(const PosedFrameEvent& frame) override { publisher_.publish(to_published(frame)); }
  // Per-device counters of the pipeline as stats messages.
  void publish_stats(const PipelineCounters& counters);

private:
  ingest::publish::Publisher& publisher_;
};

} // namespace ave::ingest::pipeline
