// Absolute deadlines on CLOCK_MONOTONIC at a fixed period: the loop of pcc-ikd
// and of pcc-timer-floor (the machine's own timer floor, measured the same way).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <ctime>

#include "staleness.hpp"

namespace pcc {

class TickClock {
 public:
  TickClock(std::int64_t period_ns, std::int64_t first_deadline_ns) : period_ns_(period_ns), next_ns_(first_deadline_ns) {}

  /// Sleeps until the next deadline (TIMER_ABSTIME). Returns false when
  /// interrupted (EINTR: the caller checks its stop flag). On a wake-up more
  /// than a period late, the deadlines missed are counted in *missed and
  /// skipped, not bunched; *late_ns is the lateness against the deadline kept.
  bool wait(std::int64_t now_fn(), std::int64_t* late_ns, std::int64_t* missed) noexcept {
    timespec ts{static_cast<time_t>(next_ns_ / 1000000000LL), static_cast<long>(next_ns_ % 1000000000LL)};
    if (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) return false;
    const std::int64_t now = now_fn();
    std::int64_t late = now - next_ns_;
    *missed = 0;
    if (late >= period_ns_) {
      *missed = late / period_ns_;
      next_ns_ += *missed * period_ns_;
      late -= *missed * period_ns_;
    }
    *late_ns = late;
    deadline_ns_ = next_ns_;
    next_ns_ += period_ns_;
    return true;
  }

  /// Moves the following deadlines by shift_ns (phase alignment); the caller bounds it.
  void shift(std::int64_t shift_ns) noexcept { next_ns_ += shift_ns; }

  std::int64_t deadline_ns() const noexcept { return deadline_ns_; }  // of the tick that wait() returned for
  std::int64_t period_ns() const noexcept { return period_ns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_;
  std::int64_t deadline_ns_ = 0;
};

/// daemon.tick_phase follow_targets: moves the tick grid so that ticks fall
/// `margin_ns` after the targets' arrival, a bounded amount per tick. Pure
/// arithmetic on the tick side: no allocation, no clock of its own.
class PhaseFollower {
 public:
  static constexpr int kWindow = 32;             // arrivals
  static constexpr double kMaxStep = 0.0005;     // of a period, per tick: the tick rate within +-0.05 % of daemon.rate_hz
  static constexpr double kMinRegularity = 0.8;  // mean resultant length of the arrival phases

  PhaseFollower(std::int64_t period_ns, std::int64_t margin_ns) : period_(static_cast<double>(period_ns)), margin_(static_cast<double>(margin_ns)) {}

  /// After the tick at deadline_ns that took a target which arrived at
  /// arrival_ns (both monotonic [ns]): how far to move the following deadlines
  /// [ns], within +-kMaxStep of a period. 0 until kWindow/4 arrivals are seen,
  /// and while their phases are irregular (the grid never moves for an
  /// irregular stream). Not called on a tick without a new target: the phase
  /// holds when the targets stop.
  std::int64_t on_arrival(std::int64_t arrival_ns, std::int64_t deadline_ns) noexcept {
    // Where the tick should have been, as an error against this deadline,
    // wrapped into (-P/2, P/2].
    const double want = static_cast<double>(saturating_sub(arrival_ns, deadline_ns)) + margin_;
    const double err = want - period_ * std::round(want / period_);
    const double angle = 2.0 * M_PI * err / period_;
    c_[next_] = std::cos(angle);
    s_[next_] = std::sin(angle);
    next_ = (next_ + 1) % kWindow;
    if (n_ < kWindow) ++n_;
    double c = 0.0, s = 0.0;
    for (int i = 0; i < n_; ++i) c += c_[i], s += s_[i];
    regularity_ = std::hypot(c, s) / n_;  // 1: every arrival at the same phase
    if (n_ < kWindow / 4 || regularity_ < kMinRegularity) return 0;
    const double max_step = kMaxStep * period_;
    const double step = 0.5 * err;  // half the error: no overshoot from the arrival jitter
    return static_cast<std::int64_t>(step < -max_step ? -max_step : step > max_step ? max_step : step);
  }
  double regularity() const noexcept { return regularity_; }

 private:
  double period_, margin_;
  std::array<double, kWindow> c_{}, s_{};
  int n_ = 0, next_ = 0;
  double regularity_ = 0.0;
};

}  // namespace pcc
