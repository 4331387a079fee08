#pragma once
// Shared pieces of the anatex CLI: the options every command takes and the progress bar.
// The CLI is a thin layer: each command fills an options struct, calls one library
// function per stage, and writes its outputs through OutputDir and Report.
#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "anatex/core/progress.h"

namespace anatex::cli {

struct CommonOptions {
  std::string out;
  std::uint64_t seed = 1;
  int threads = 0;  // 0: all cores
  bool quiet = false;
};

// Adds --out (required), --seed, --threads and --quiet to a subcommand.
void addCommonOptions(CLI::App* sub, CommonOptions& o);
// Applies --threads.
void applyCommon(const CommonOptions& o);
// A progress callback that draws a bar on stderr when it is a terminal and not --quiet.
Progress makeProgress(const CommonOptions& o);
// Prints an informational line to stderr unless --quiet.
void info(const CommonOptions& o, const std::string& line);

// Command registration, one per cmd_*.cpp file.
void registerPhantom(CLI::App& app);
void registerCoords(CLI::App& app);
void registerSynth(CLI::App&);
void registerMetrics(CLI::App&);
void registerDemo(CLI::App& app);
void registerView(CLI::App&);
void registerRun(CLI::App& app);

}  // namespace anatex::cli
