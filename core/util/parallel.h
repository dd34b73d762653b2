// The parallel-for that core/ is handed. core/ never starts threads of its own: whoever calls
// it (the command line, a job executor, a test) decides how much concurrency to give.
#pragma once

#include <cstdint>
#include <functional>

namespace handkin {

class ParallelFor {
 public:
  virtual ~ParallelFor() = default;

  // Calls body(i) once for every i in [0, n) and returns when all calls have returned.
  // Calls may run concurrently and in any order; body must be safe for that. Work items
  // should be coarse (a bone, a posture, a slab of voxels) so scheduling costs nothing.
  virtual void Run(int64_t n, const std::function<void(int64_t)>& body) = 0;

  // How many calls may run at once (1 for the serial implementation).
  virtual int concurrency() const = 0;
};

// Runs everything on the calling thread, in order.
class SerialFor final : public ParallelFor {
 public:
  void Run(int64_t n, const std::function<void(int64_t)>& body) override {
    for (int64_t i = 0; i < n; ++i) body(i);
  }
  int concurrency() const override { return 1; }
};

// Process-wide serial instance, for callers that want no concurrency.
ParallelFor& Serial();

}  // namespace handkin
