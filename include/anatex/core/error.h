#pragma once
// anatex error conventions (docs/ARCHITECTURE.md, "Errors"):
//  * user and input errors are thrown as anatex::Error; the message is one line that
//    names the file, field or flag and the problem. The CLI prints it and exits 1.
//  * a long call cancelled through its Progress callback throws anatex::Cancelled.
//  * internal invariants are assert()s (debug builds only).
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace anatex {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Cancelled : Error {
  Cancelled() : Error("cancelled") {}
};

// Throws anatex::Error with a fmt-formatted message.
template <class... Args>
[[noreturn]] void fail(fmt::format_string<Args...> f, Args&&... args) {
  throw Error(fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace anatex
