#include "background_search.hpp"

#include <cerrno>
#include <utility>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace pcc {

BackgroundSearch::BackgroundSearch(Solver solver) : solver_(std::move(solver)) {
  sem_init(&wake_, 0, 0);
  thread_ = std::thread([this] { loop(); });
}

BackgroundSearch::~BackgroundSearch() {
  stop_.store(true, std::memory_order_release);
  sem_post(&wake_);
  thread_.join();
  sem_destroy(&wake_);
}

bool BackgroundSearch::submit(const Job& job) noexcept {
  if (!idle()) return false;
  job_ = job;
  state_.store(kQueued, std::memory_order_release);
  sem_post(&wake_);  // a futex wake: no lock, no allocation
  return true;
}

bool BackgroundSearch::take(SolveResult* result, Job* job) noexcept {
  if (state_.load(std::memory_order_acquire) != kDone) return false;
  *result = result_;
  *job = job_;
  state_.store(kIdle, std::memory_order_release);
  return true;
}

void BackgroundSearch::swap_solver(Solver& other) noexcept {
  if (idle()) std::swap(solver_, other);
}

void BackgroundSearch::loop() noexcept {
  // Below the tick, whatever it runs at: an ordinary thread at a low
  // priority (a SCHED_FIFO loop's policy would be inherited otherwise, and a
  // search would compete with the ticks it serves).
  sched_param none{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &none);
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  while (true) {
    while (sem_wait(&wake_) != 0 && errno == EINTR) {
    }
    if (stop_.load(std::memory_order_acquire)) return;
    if (state_.load(std::memory_order_acquire) != kQueued) continue;
    const Job& j = job_;
    result_ = solver_.solve(j.target, j.previous, j.has_before_previous ? &j.before_previous : nullptr,
                            j.has_before_that ? &j.before_that : nullptr);
    completed_.fetch_add(1, std::memory_order_relaxed);
    state_.store(kDone, std::memory_order_release);
  }
}

}  // namespace pcc
