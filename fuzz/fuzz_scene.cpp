// libFuzzer target "scene": scene files (render/scene_file.h readScene, Scene::validate). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("scene");
  harness.feed(data, size);
  return 0;
}
