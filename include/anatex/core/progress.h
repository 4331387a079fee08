#pragma once
// One progress-and-cancel callback for every long call (openvdb's interrupter).
//
// A long library call takes `const Progress& progress = {}` and calls
// progress.update(stage, fraction) now and then, fraction in [0, 1]. The callback
// returns false to cancel; update() then throws anatex::Cancelled. An empty Progress
// does nothing. Only the CLI draws a bar.
//
// Process-wide cancellation: after requestCancel() (the CLI's SIGINT/SIGTERM handler,
// apps/anatex/signals.cpp), every update(), of an empty Progress too, throws Cancelled.
// update() is never called inside a parallelFor body (core/parallel.h), so the throw
// unwinds the calling thread only.
#include <atomic>
#include <functional>
#include <string_view>

#include "anatex/core/error.h"

namespace anatex {

namespace detail {
inline std::atomic<bool> cancelFlag{false};
}
// Asks every running long call to stop at its next progress update. Async-signal-safe
// (a lock-free atomic store).
inline void requestCancel() noexcept { detail::cancelFlag.store(true, std::memory_order_relaxed); }
inline bool cancelRequested() noexcept { return detail::cancelFlag.load(std::memory_order_relaxed); }

class Progress {
 public:
  using Callback = std::function<bool(std::string_view stage, double fraction)>;
  Progress() = default;
  Progress(Callback cb) : cb_(std::move(cb)) {}  // NOLINT: implicit by design
  void update(std::string_view stage, double fraction) const {
    if (cancelRequested() || (cb_ && !cb_(stage, fraction))) throw Cancelled();
  }
  explicit operator bool() const { return static_cast<bool>(cb_); }

 private:
  Callback cb_;
};

}  // namespace anatex
