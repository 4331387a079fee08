// libFuzzer target "m3d": Pablo m-reps, *.m3d (medial/mrep_io.h readMRep). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("m3d");
  harness.feed(data, size);
  return 0;
}
