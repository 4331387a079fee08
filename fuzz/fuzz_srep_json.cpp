// libFuzzer target "srep_json": SlicerSALT s-reps, *.srep.json (medial/mrep_io.h readMRep). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("srep_json");
  harness.feed(data, size);
  return 0;
}
