#pragma once
// A content digest of a store's tables, for the replay goldens: two stores whose rows are equal
// (every column, in id order) have equal digests, so "a replay gives bit-identical store rows" is
// one string comparison, and a change in behaviour shows as a changed digest.
#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/store/sha256.hpp"

#include <filesystem>
#include <map>
#include <string>

namespace ave::ingest::pipeline {

struct StoreDigest {
  std::map<std::string, std::string> tables;  // table -> SHA-256 hex of its canonical rows
  std::map<std::string, long long> rows;      // table -> row count
};

// Canonical rows: every column in table order, integers in decimal, reals as the 17 significant
// digits that round-trip, text and blobs hex-escaped, NULL as "null". Opens the database read-only.
// Throws ave::base::core::InputError naming the database when it cannot be read.
StoreDigest digest_store(const std::filesystem::path& database);

// The digest of what was published: every posed frame's ids, clocks, image hash, intrinsics,
// pose and covariance (not the image's path, which names the store's directory), in order.
class PublishedDigest final : public PosedFrameSubscriber {
public:
  void on_posed_frame(const PosedFrameEvent& frame) override;
  std::string hex();  // once
  std::uint64_t frames() const { return frames_; }

private:
  ingest::store::Sha256 hash_;
  std::uint64_t frames_ = 0;
};

} // namespace ave::ingest::pipeline
