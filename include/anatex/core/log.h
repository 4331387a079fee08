#pragma once
// The library's warnings: one line each, on stderr, through spdlog (the logger "anatex",
// pattern "anatex: warning: LINE"). A warning is for a problem the call works around and
// goes on (e.g. an illegal m-rep converted anyway, coords/model_coordinates.h); errors are
// thrown (core/error.h), never logged. Warnings are printed even under the CLI's --quiet.
// Thread-safe. spdlog is confined to src/core/log.cpp.
#include <cstddef>
#include <string>

namespace anatex {

// Logs `line` (no trailing newline) as a warning.
void logWarning(const std::string& line);

// How many warnings were logged so far in this process (for tests).
std::size_t warningCount();

}  // namespace anatex
