// When is a target too old to act on, and is it a late copy of an older one?
// Judged on the receive side, for every message, in arrival order. Bounded,
// allocation-free, and overflow-safe for any int64 stamp a sender may put in.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

namespace pcc {

/// a - b, saturated to the int64 range: a stamp of INT64_MIN is a very old
/// target, not undefined behaviour.
inline std::int64_t saturating_sub(std::int64_t a, std::int64_t b) noexcept {
  std::int64_t r;
  if (__builtin_sub_overflow(a, b, &r))
    return b < 0 ? std::numeric_limits<std::int64_t>::max() : std::numeric_limits<std::int64_t>::min();
  return r;
}

/// Staleness by the sender's stamp, with the sender's clock offset estimated:
/// offset = min over the last kWindow targets of (receive_utime - utime), the
/// one-way delay of the fastest recent message plus the difference of the two
/// clocks. A target's transit delay is then (receive_utime - utime) - offset,
/// which a constant offset (another machine's clock, a log recorded yesterday
/// and played with lcm-logplayer) does not change, and a message delayed in
/// transit does. Age since arrival (monotonic) is judged separately, by the
/// tick. The first target of a sender has no history: its delay counts as 0,
/// and so does a lone stamp from the future (see on_target).
class SenderClock {
 public:
  static constexpr int kWindow = 128;  // targets: 0.128 s at 1 kHz
  static constexpr int kJumpRun = 3;

  /// jump_guard_us: how far in the future a stamp may be before it is an
  /// outlier or a clock jump (the target timeout).
  explicit SenderClock(std::int64_t jump_guard_us = 250000) : jump_guard_us_(jump_guard_us) {}

  /// Records a target and returns its transit delay beyond the estimated
  /// offset [us], >= 0.
  std::int64_t on_target(std::int64_t sender_utime, std::int64_t receive_utime) noexcept {
    const std::int64_t sample = saturating_sub(receive_utime, sender_utime);
    // A stamp from the future by more than the guard would drag the minimum
    // down and make every later target look delayed: one is an outlier (not
    // recorded, counted on time); kJumpRun in a row are the sender's clock
    // jumping forward, so the history is dropped.
    if (count_ > 0 && sample < saturating_sub(offset_us_, jump_guard_us_)) {
      if (++future_run_ < kJumpRun) return 0;
      reset();
    }
    future_run_ = 0;
    // Later than the guard: delayed in transit, or the sender's clock stepped
    // back. kJumpRun in a row with the same lateness, arriving at the pace
    // they were stamped (a backlog flushed after a stall arrives bunched), are
    // the clock: its history is dropped and this target is on time.
    if (count_ > 0 && sample > saturating_sub(offset_us_, -jump_guard_us_)) {
      const std::int64_t drift = saturating_sub(sample, late_sample_);  // saturated: no abs() of INT64_MIN
      if (late_run_ == 0 || drift > jump_guard_us_ / 4 || drift < -(jump_guard_us_ / 4)) {
        late_run_ = 0;
        late_sample_ = sample, late_receive_ = receive_utime, late_utime_ = sender_utime;
      }
      const bool paced = saturating_sub(receive_utime, late_receive_) >= saturating_sub(sender_utime, late_utime_) / 2;
      if (++late_run_ < kJumpRun || !paced) return saturating_sub(sample, offset_us_);
      reset();
    }
    late_run_ = 0;
    samples_[next_] = sample;
    next_ = (next_ + 1) % kWindow;
    if (count_ < kWindow) ++count_;
    std::int64_t offset = samples_[0];
    for (int i = 1; i < count_; ++i) offset = samples_[i] < offset ? samples_[i] : offset;
    offset_us_ = offset;
    return saturating_sub(sample, offset);
  }
  /// A new sender (or the same one restarted): forget its clock.
  void reset() noexcept { count_ = next_ = future_run_ = late_run_ = 0; }
  std::int64_t offset_us() const noexcept { return offset_us_; }

 private:
  std::array<std::int64_t, kWindow> samples_{};
  std::int64_t jump_guard_us_;
  int count_ = 0, next_ = 0, future_run_ = 0, late_run_ = 0;
  std::int64_t offset_us_ = 0;
  std::int64_t late_sample_ = 0, late_receive_ = 0, late_utime_ = 0;  // the first of a late run
};

/// The order of one sender's targets, by seq: is an older seq a late copy
/// (never acted on) or the first targets of a sender that restarted?
enum class SeqVerdict {
  kAccept,   // newer (or the same) seq
  kRestart,  // a new stream: accept, and forget the old stream's clock
  kLate,     // an older seq: a late or replayed copy, dropped (or the start of a restart not yet confirmed)
};

class StreamOrder {
 public:
  /// Consecutive older-seq targets (seq + 1 each, stamps not going back)
  /// that are a new stream rather than late copies: a restart on a host
  /// whose clock is behind, a log played again from its start.
  static constexpr int kRestartRun = 3;

  /// An older seq with a newer stamp is a restart at once (a late copy
  /// carries its old stamp); an older seq with an older stamp is a late copy
  /// unless kRestartRun of them in a row continue each other.
  SeqVerdict judge(std::int64_t seq, std::int64_t utime) noexcept {
    if (!have_ || seq >= seq_) return take(seq, utime, SeqVerdict::kAccept);
    if (utime > utime_) return take(seq, utime, SeqVerdict::kRestart);
    run_ = (run_ > 0 && seq == run_seq_ + 1 && utime >= run_utime_) ? run_ + 1 : 1;
    run_seq_ = seq;
    run_utime_ = utime;
    if (run_ >= kRestartRun) return take(seq, utime, SeqVerdict::kRestart);
    return SeqVerdict::kLate;
  }

 private:
  SeqVerdict take(std::int64_t seq, std::int64_t utime, SeqVerdict v) noexcept {
    have_ = true;
    seq_ = seq;
    utime_ = utime;
    run_ = 0;  // a late copy between two targets of the stream starts no restart
    return v;
  }
  bool have_ = false;
  std::int64_t seq_ = 0, utime_ = 0;
  int run_ = 0;
  std::int64_t run_seq_ = 0, run_utime_ = 0;
};

}  // namespace pcc
