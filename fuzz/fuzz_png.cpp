// libFuzzer target "png": PNG exemplars (io/png_io.h readImage2D). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("png");
  harness.feed(data, size);
  return 0;
}
