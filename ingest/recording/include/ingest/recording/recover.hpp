#pragma once
// Salvaging an MCAP log that was cut short (kill -9, power loss, full disk): no summary or
// footer, maybe a torn chunk at its end, maybe a damaged chunk inside.
#include "ingest/recording/mcap_writer.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::recording {

struct RecoverOptions {
  // Options of the new file. Its compression is the input's (its first chunk's) unless
  // `compression` is set.
  McapWriterOptions writer;
  std::optional<Compression> compression;
};

struct CutRegion {
  std::uint64_t offset = 0;  // in the input
  std::uint64_t bytes = 0;
  std::string reason;
};

struct RecoveryReport {
  std::uint64_t input_bytes = 0;
  bool input_summary_intact = false;  // the input was already complete (recovery rewrote it anyway)
  std::uint64_t chunks_kept = 0;
  std::uint64_t loose_records_kept = 0;  // Schema/Channel/Message/Metadata records outside chunks
  std::uint64_t messages_kept = 0;
  std::uint64_t bytes_kept = 0;  // input bytes of the records salvaged
  std::uint64_t chunks_cut = 0;
  std::uint64_t bytes_cut = 0;   // input bytes left out (torn or damaged records)
  // Messages known to be lost: complete Message records readable in the cut chunks (a torn
  // chunk's decompressible prefix). A lower bound: a record cut in two is not counted.
  std::uint64_t messages_cut = 0;
  std::vector<CutRegion> cuts;
  std::uint64_t output_bytes = 0;

  nlohmann::json to_json() const;
};

// Writes every complete, CRC-valid chunk and loose record of `input` (in file order, ids,
// sequence numbers and times unchanged) into a new, complete MCAP file `output` with a full
// summary. Throws InputError when `input` is not MCAP (no magic and Header), OutputError when
// `output` cannot be written (or is `input`).
RecoveryReport recover(const std::filesystem::path& input, const std::filesystem::path& output,
                       const RecoverOptions& options = {});

} // namespace ave::ingest::recording
