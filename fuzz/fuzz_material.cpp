// libFuzzer target "material": material files (synth/material.h loadMaterial). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("material");
  harness.feed(data, size);
  return 0;
}
