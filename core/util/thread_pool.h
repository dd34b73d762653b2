// A fixed pool of worker threads that implements core's ParallelFor.
//
// The calling thread takes part in its own Run, so a Run issued from inside another Run's
// body (nested parallelism) always makes progress: at worst the caller does all of it.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/util/parallel.h"

namespace handkin {

class ThreadPool final : public ParallelFor {
 public:
  // concurrency: how many calls run at once, counting the caller (concurrency - 1 worker
  // threads are started). 0 means std::thread::hardware_concurrency().
  explicit ThreadPool(int concurrency = 0);
  ~ThreadPool() override;
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Rethrows the first exception a body threw, after every claimed call has returned.
  void Run(int64_t n, const std::function<void(int64_t)>& body) override;
  int concurrency() const override { return static_cast<int>(workers_.size()) + 1; }

 private:
  struct Batch;
  void WorkerLoop();
  static void Work(Batch& batch);

  std::mutex mu_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Batch>> queue_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace handkin
