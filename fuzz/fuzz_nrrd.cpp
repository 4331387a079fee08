// libFuzzer target "nrrd": NRRD volumes (io/image_io.h readImageInfo, readImage). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("nrrd");
  harness.feed(data, size);
  return 0;
}
