#pragma once
// Replays what the fuzzers found (docs/hardening.md): every file under
// tests/<stage>/fuzz-regressions/<target>/ is fed through the fuzz harness (fuzz/harness.h)
// as libFuzzer fed it, and must be accepted or refused with anatex::Error: no other
// exception, and, in the sanitizer build (make test-asan), no sanitizer report.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "harness.h"

namespace testutil {

// The bytes of a regression input, tests/<stage>/fuzz-regressions/<target>/<name>.
inline std::string fuzzRegression(const std::string& stage, const std::string& target, const std::string& name) {
  const std::filesystem::path p =
      std::filesystem::path(ANATEX_SOURCE_DIR) / "tests" / stage / "fuzz-regressions" / target / name;
  std::ifstream f(p, std::ios::binary);
  EXPECT_TRUE(f.good()) << "no regression input " << p;
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Feeds every regression input of the target; returns how many there were.
inline int replayFuzzRegressions(const std::string& stage, const std::string& target) {
  const std::filesystem::path dir = std::filesystem::path(ANATEX_SOURCE_DIR) / "tests" / stage / "fuzz-regressions" / target;
  anatex::fuzz::Harness harness(target);
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    SCOPED_TRACE(e.path().string());
    std::ifstream f(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), {});
    EXPECT_NO_THROW(harness.feed(bytes));
    ++n;
  }
  return n;
}

}  // namespace testutil
