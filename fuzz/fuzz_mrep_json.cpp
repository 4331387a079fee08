// libFuzzer target "mrep_json": anatex m-reps, *.mrep.json (medial/mrep_io.h readMRep). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("mrep_json");
  harness.feed(data, size);
  return 0;
}
