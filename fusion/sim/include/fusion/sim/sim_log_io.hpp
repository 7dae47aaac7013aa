#pragma once
// The simulator's log on disk: a directory of CSV files and meta.json, specified in
// fusion/sim/FORMAT.md (until the daemon's MCAP replay format exists).
#include "fusion/sim/simulator.hpp"

#include <filesystem>
#include <string>

namespace ave::fusion::sim {

// Writes gyro.csv, accel.csv, mag.csv, gnss.csv, frames.csv, truth.csv and meta.json into `dir`
// (created when missing; files already there are replaced). Each file is written to a temporary
// name and renamed, meta.json last, so a directory with meta.json holds a complete log. Doubles
// are written in their shortest round-trip form, so read_sim_log gives back identical values.
// Throws ave::base::core::OutputError naming the file that could not be written.
void write_sim_log(const SimLog& log, const std::filesystem::path& dir);

// Reads a log written by write_sim_log. Throws ave::base::core::InputError naming the file (and the line) that
// is missing, truncated, has the wrong header or column count, or holds a value that does not
// parse; and for a meta.json of another format version.
SimLog read_sim_log(const std::filesystem::path& dir);

// The contents of meta.json (format_version, scenario, seed, options, drawn parameters).
std::string sim_meta_json(const SimLog& log);

} // namespace ave::fusion::sim
