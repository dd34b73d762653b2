// How long-running core work reports progress and learns that it should stop.
#pragma once

#include <cstdint>
#include <string_view>

namespace handkin {

class Progress {
 public:
  virtual ~Progress() = default;

  // Work done so far out of total, with a short human-readable message ("posture 12/50").
  // May be called from any thread; implementations serialise as they need to.
  virtual void Update(int64_t done, int64_t total, std::string_view message) = 0;

  // Polled between work items; long work stops early (with a kCancelled status) once true.
  virtual bool IsCancelled() const { return false; }
};

// Discards updates and never cancels; for callers that do not watch.
Progress& NoProgress();

}  // namespace handkin
