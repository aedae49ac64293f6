// Off-tick searches (daemon.search_beyond_budget): a solve that the tick's
// time budget cut short is run again here, on a thread of its own and
// without a budget, so that the answer the daemon publishes never depends on
// how fast that tick was (issue #22): it is the unbudgeted answer, bit for
// bit, whether the tick finished it or this thread did. One search at a
// time. The tick thread hands a job over and polls for its result through
// one atomic state; it never waits, locks or allocates.
#pragma once

#include <pcc/solver.hpp>

#include <atomic>
#include <cstdint>
#include <thread>

#include <semaphore.h>

namespace pcc {

class BackgroundSearch {
 public:
  /// A solve's inputs, as the tick gave them to its own solve.
  struct Job {
    TargetPose target{};
    Configuration previous{};
    Configuration before_previous{}, before_that{};  // the predictor's history, when used
    bool has_before_previous = false, has_before_that = false;
    std::uint64_t generation = 0;  // the tick's: a result for an older one is dropped
  };

  /// Starts the thread (start-up: allocates, may throw std::system_error).
  /// `solver` is the daemon's solver without a time budget.
  explicit BackgroundSearch(Solver solver);
  ~BackgroundSearch();
  BackgroundSearch(const BackgroundSearch&) = delete;
  BackgroundSearch& operator=(const BackgroundSearch&) = delete;

  /// Tick side: no job in flight and no result unread.
  bool idle() const noexcept { return state_.load(std::memory_order_acquire) == kIdle; }
  /// Tick side: hands `job` over; false (and nothing done) unless idle.
  bool submit(const Job& job) noexcept;
  /// Tick side: the result of the job in flight once it is done, with that
  /// job; then idle again. False while it runs (or with none).
  bool take(SolveResult* result, Job* job) noexcept;
  /// Tick side, while idle: exchanges the solver with `other` (a reload;
  /// Solver's state is one shared pointer: nothing allocates or frees).
  void swap_solver(Solver& other) noexcept;
  /// Searches run so far (for the heartbeat and tests).
  std::int64_t completed() const noexcept { return completed_.load(std::memory_order_relaxed); }

 private:
  enum : int { kIdle = 0, kQueued = 1, kDone = 2 };
  void loop() noexcept;

  Solver solver_;
  Job job_;              // written by the tick while idle, read by the thread while queued
  SolveResult result_;   // written by the thread, read by the tick once done
  std::atomic<int> state_{kIdle};
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> completed_{0};
  sem_t wake_;
  std::thread thread_;
};

}  // namespace pcc
