// libFuzzer target "http": the viewer's HTTP requests (io/http_server.h answerRequest). See harness.h.
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static anatex::fuzz::Harness harness("http");
  harness.feed(data, size);
  return 0;
}
