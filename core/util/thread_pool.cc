#include "core/util/thread_pool.h"

#include <atomic>
#include <exception>

namespace handkin {

struct ThreadPool::Batch {
  int64_t n = 0;
  const std::function<void(int64_t)>* body = nullptr;
  std::atomic<int64_t> next{0};
  std::mutex mu;
  std::condition_variable finished;
  int64_t done = 0;          // guarded by mu
  std::exception_ptr error;  // guarded by mu
};

ThreadPool::ThreadPool(int concurrency) {
  if (concurrency <= 0)
    concurrency = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 1; i < concurrency; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::Work(Batch& batch) {
  int64_t completed = 0;
  std::exception_ptr error;
  for (int64_t i; (i = batch.next.fetch_add(1)) < batch.n;) {
    try {
      (*batch.body)(i);
    } catch (...) {
      if (!error) error = std::current_exception();
    }
    ++completed;
  }
  if (completed == 0) return;
  std::lock_guard lock(batch.mu);
  batch.done += completed;
  if (error && !batch.error) batch.error = error;
  if (batch.done == batch.n) batch.finished.notify_all();
}

void ThreadPool::WorkerLoop() {
  for (;;) {
    std::shared_ptr<Batch> batch;
    {
      std::unique_lock lock(mu_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_ && queue_.empty()) return;
      batch = queue_.front();
      // Once every index is claimed the batch needs no more helpers.
      if (batch->next.load() >= batch->n) {
        queue_.pop_front();
        continue;
      }
    }
    Work(*batch);
  }
}

void ThreadPool::Run(int64_t n, const std::function<void(int64_t)>& body) {
  if (n <= 0) return;
  auto batch = std::make_shared<Batch>();
  batch->n = n;
  batch->body = &body;
  if (!workers_.empty() && n > 1) {
    {
      std::lock_guard lock(mu_);
      queue_.push_back(batch);
    }
    wake_.notify_all();
  }
  Work(*batch);
  std::unique_lock lock(batch->mu);
  batch->finished.wait(lock, [&] { return batch->done == batch->n; });
  if (batch->error) std::rethrow_exception(batch->error);
}

}  // namespace handkin
