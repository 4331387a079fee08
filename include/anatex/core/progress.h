#pragma once
// One progress-and-cancel callback for every long call (openvdb's interrupter).
//
// A long library call takes `const Progress& progress = {}` and calls
// progress.update(stage, fraction) now and then, fraction in [0, 1]. The callback
// returns false to cancel; update() then throws anatex::Cancelled. An empty Progress
// does nothing. Only the CLI draws a bar.
#include <functional>
#include <string_view>

#include "anatex/core/error.h"

namespace anatex {

class Progress {
 public:
  using Callback = std::function<bool(std::string_view stage, double fraction)>;
  Progress() = default;
  Progress(Callback cb) : cb_(std::move(cb)) {}  // NOLINT: implicit by design
  void update(std::string_view stage, double fraction) const {
    if (cb_ && !cb_(stage, fraction)) throw Cancelled();
  }
  explicit operator bool() const { return static_cast<bool>(cb_); }

 private:
  Callback cb_;
};

}  // namespace anatex
