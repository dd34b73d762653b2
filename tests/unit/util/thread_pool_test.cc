#include "core/util/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace handkin {
namespace {

TEST(ThreadPool, RunsEveryIndexExactlyOnce) {
  ThreadPool pool(4);
  EXPECT_EQ(pool.concurrency(), 4);
  std::vector<std::atomic<int>> hits(10000);
  pool.Run(10000, [&](int64_t i) { hits[static_cast<size_t>(i)]++; });
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
}

TEST(ThreadPool, NestedRunsComplete) {
  ThreadPool pool(2);
  std::atomic<int64_t> sum{0};
  pool.Run(8, [&](int64_t i) { pool.Run(100, [&](int64_t j) { sum += i * 100 + j; }); });
  EXPECT_EQ(sum.load(), 800 * 799 / 2);
}

TEST(ThreadPool, RethrowsTheFirstExceptionAfterAllCallsReturn) {
  ThreadPool pool(3);
  std::atomic<int> ran{0};
  EXPECT_THROW(pool.Run(50,
                        [&](int64_t i) {
                          ran++;
                          if (i == 7) throw std::runtime_error("boom");
                        }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 50);
  // The pool still works afterwards.
  std::atomic<int> again{0};
  pool.Run(10, [&](int64_t) { again++; });
  EXPECT_EQ(again.load(), 10);
}

}  // namespace
}  // namespace handkin
