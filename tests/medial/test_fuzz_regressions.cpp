// Inputs the fuzzers found in the m-rep readers (docs/hardening.md), replayed through the
// fuzz harness: each must be accepted or refused with anatex::Error.
#include <gtest/gtest.h>

#include "fuzz_regressions.h"

TEST(FuzzRegressions, MRepInputsAreRefusedCleanly) {
  anatex::fuzz::Harness harness("srep_json");
  // "2e308": a number beyond a double (io/report.h readJson, tests/io/test_fuzz_regressions.cpp)
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("medial", "srep_json", "number-beyond-double.srep.json")));
  EXPECT_EQ(testutil::replayFuzzRegressions("medial", "srep_json"), 1);
}
