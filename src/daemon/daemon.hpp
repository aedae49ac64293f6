// pcc-ikd core: the fixed-rate loop that turns the latest target pose into
// segment parameters. The receive side (an LCM callback on its own thread)
// hands the newest target to the tick side through a wait-free triple buffer;
// the tick side never blocks on it, never allocates, never throws.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <pcc/config.hpp>
#include <pcc/motion.hpp>
#include <pcc/solver.hpp>

#include <pcc/actuator_command_t.hpp>
#include <pcc/actuator_state_t.hpp>
#include <pcc/command_t.hpp>
#include <pcc/configuration_t.hpp>
#include <pcc/configuration_target_t.hpp>
#include <pcc/status_t.hpp>
#include <pcc/target_pose_t.hpp>

#include "background_search.hpp"
#include "instance.hpp"
#include "staleness.hpp"
#include "tick_clock.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace pcc {

/// Monotonic [ns] and wall-clock [us since the epoch] time.
std::int64_t monotonic_ns();
std::int64_t wall_utime();

/// A received target with its arrival times.
struct ReceivedTarget {
  std::int64_t utime = 0;          // sender's stamp [us]
  std::int64_t seq = 0;
  double position[3] = {0, 0, 0};  // [m]
  double orientation[4] = {1, 0, 0, 0};
  std::int64_t receive_utime = 0;  // wall clock at arrival [us]
  std::int64_t receive_mono_ns = 0;
  std::int64_t transit_us = 0;     // delay beyond the sender's estimated clock offset (SenderClock) [us]
};

/// Single-producer single-consumer "latest value" mailbox: wait-free on both
/// sides, the reader always gets the newest complete value.
template <typename T>
class Latest {
 public:
  void write(const T& t) noexcept {
    slots_[back_] = t;
    back_ = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel) & kIndex;
  }
  bool read(T* out) noexcept {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return false;
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
    *out = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kFresh = 4, kIndex = 3;
  T slots_[3];
  std::atomic<std::uint8_t> middle_{1};
  std::uint8_t back_ = 2;   // writer's
  std::uint8_t front_ = 0;  // reader's
};
using LatestTarget = Latest<ReceivedTarget>;

/// A configuration target (configuration_target_t: homing) with its arrival time.
struct ReceivedConfigurationTarget {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  Configuration q{};
  std::int64_t receive_mono_ns = 0;
};

/// A measured actuator state (actuator_state_t) with its arrival time.
struct ReceivedState {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  double length[kMaxActuators] = {};  // [m], the configured count of them
  std::int64_t receive_mono_ns = 0;
};

/// Single-producer single-consumer queue of commands (command_t), in order:
/// unlike targets, no command may be overwritten by the next. Full: the
/// command is dropped (an ESTOP is never lost: it also sets a flag).
struct ReceivedCommand {
  std::int8_t command = 0;
  std::int64_t receive_mono_ns = 0;  // a target that arrived before an ENABLE is not acted on
};
class CommandQueue {
 public:
  static constexpr std::uint32_t kCapacity = 64;
  bool push(const ReceivedCommand& c) noexcept {
    const std::uint32_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= kCapacity) return false;
    items_[head % kCapacity] = c;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  bool pop(ReceivedCommand* c) noexcept {
    const std::uint32_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    *c = items_[tail % kCapacity];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

 private:
  ReceivedCommand items_[kCapacity] = {};
  std::atomic<std::uint32_t> head_{0}, tail_{0};
};

/// The daemon's modes (docs/daemon.md has the diagram). Running is the only
/// one in which targets are acted on.
enum class Mode : std::uint8_t { kRunning, kDisabled, kEstop, kFault, kWaitingForState };
const char* to_string(Mode m);
/// configuration_t's status constant of a mode (OK for running).
std::int8_t mode_status(Mode m);

class Daemon {
 public:
  /// Subscribes and preallocates; throws std::runtime_error on set-up failure.
  Daemon(const Config& config, lcm::LCM& lcm, Instance instance = make_instance());

  /// Receive side: wait up to timeout_ms for one message and dispatch it.
  int receive(int timeout_ms) { return lcm_.handleTimeout(timeout_ms); }

  /// Start-up: listens for `window_ms` on the configuration and status
  /// channels; throws std::runtime_error naming another pcc-ikd that
  /// publishes there (two daemons on one bus answer every target twice).
  void refuse_if_another_instance(int window_ms);

  /// One tick at monotonic time now_ns, lateness_ns after its deadline:
  /// takes the newest target, solves it, publishes configuration_t, and the
  /// heartbeat when due. Real-time safe.
  /// elapsed_s: the time since the last tick's deadline [s]; the motion step
  /// is sized by it, at most one nominal period (0: one nominal period).
  void tick(std::int64_t now_ns, std::int64_t lateness_ns, double elapsed_s = 0.0) noexcept;

  /// daemon.tick_phase: how far to move the following deadlines after the
  /// tick at deadline_ns [ns] (PhaseFollower); 0 in free mode or without a
  /// new target.
  std::int64_t phase_shift_ns(std::int64_t deadline_ns) noexcept;

  /// The fixed-rate loop (absolute deadlines on CLOCK_MONOTONIC) with the
  /// receive thread, until stop becomes true. While reload is set (SIGHUP),
  /// the receive thread clears it and reloads (see request_reload).
  void run(const std::atomic<bool>& stop, std::atomic<bool>* reload = nullptr);

  /// Live reload: `loader` reads and validates the configuration file again
  /// (with the command line's overrides), throwing ConfigError.
  void set_reloader(std::function<Config()> loader) { reloader_ = std::move(loader); }
  /// Receive side (allocates; never the tick): loads the file, refuses what
  /// cannot change while running, builds the new solver and hands it to the
  /// tick, which applies it at a tick boundary unless the configuration it
  /// holds violates the new limits. Logs and counts the outcome.
  void reload() noexcept;
  std::int64_t reloads() const { return reloads_.load(std::memory_order_relaxed); }
  std::int64_t reload_failures() const { return reload_failures_.load(std::memory_order_relaxed); }

  struct Counters {
    std::int64_t ticks = 0;
    std::int64_t missed_ticks = 0;
    std::int64_t targets_rejected = 0;
    std::int64_t targets_unreachable = 0;
    std::int64_t solves_over_budget = 0;
    std::int64_t targets_too_far = 0;
    std::int64_t publish_failures = 0;
  };
  const Counters& counters() const { return counters_; }
  std::int64_t targets_received() const { return targets_received_.load(std::memory_order_relaxed); }
  std::int64_t decode_failures() const { return decode_failures_.load(std::memory_order_relaxed); }
  std::int64_t targets_out_of_order() const { return out_of_order_.load(std::memory_order_relaxed); }
  std::int64_t foreign_messages() const { return foreign_messages_.load(std::memory_order_relaxed); }
  std::int64_t commands_received() const { return commands_received_.load(std::memory_order_relaxed); }
  std::int64_t actuator_states_received() const { return states_received_.load(std::memory_order_relaxed); }
  Mode mode() const { return mode_; }
  std::int64_t mode_transitions() const { return mode_transitions_; }
  /// Receive side: logs the mode transitions the tick recorded (the tick does
  /// not write to stderr itself). Called by the receive thread.
  void log_transitions() noexcept;
  const configuration_t& last_published() const { return out_; }
  /// A solve goes on off the tick (daemon.search_beyond_budget) and its answer is not taken yet.
  bool searching() const noexcept { return searching_; }
  const Instance& instance() const { return instance_; }

 private:
  void on_target(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_own_channel(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_command(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_actuator_state(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_configuration_target(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  /// A configuration target (homing): checked against every limit, then the goal.
  void handle_configuration_target(const ReceivedConfigurationTarget& t) noexcept;
  // The tick's phases: intake (commands and the drivers' state), decide (the
  // mode), the target, motion, publish.
  void apply_commands() noexcept;
  void watch_drivers(std::int64_t now_ns) noexcept;
  void handle_target(std::int64_t now_ns) noexcept;
  /// A finished solve of the current pose target (on this tick, or off it):
  /// the predictor's history, the published fields, accept or refuse.
  /// `from`: the configuration it started from; `predicted`: with history.
  void take_solve(const SolveResult& r, const Configuration& from, bool predicted) noexcept;
  /// daemon.search_beyond_budget: the current target's solve goes on off the
  /// tick (or next, when a search is in flight); the tick holds, SEARCHING.
  void search_off_tick(const BackgroundSearch::Job& job) noexcept;
  /// The off-tick search's answer, when it is done and still wanted.
  bool collect_search() noexcept;  // true when this tick took an off-tick answer
  /// No off-tick answer is wanted any more (a mode change, a configuration target).
  void drop_search() noexcept;
  bool stale(const ReceivedTarget& t, std::int64_t now_ns) const noexcept;
  void publish_tick(std::int64_t now_ns) noexcept;
  /// Starts (or restarts, after RESET) from the measured state; false, with
  /// a FAULT, when it maps to no usable configuration.
  bool start_from_measured() noexcept;
  void enter(Mode m, const char* why) noexcept;
  void apply_pending_reload() noexcept;
  void collect_reload() noexcept;  // receive side: logs and deletes a reload the tick has handled
  void fault(const char* why) noexcept;
  void publish_status(std::int64_t now_ns) noexcept;
  void hold(const TargetPose& target) noexcept;
  /// This tick refuses the pose target: its status, its counter, the reason
  /// in last_error; the held configuration's errors against it. The goal
  /// being moved to (if any) stands.
  void refuse(std::int8_t status, std::int64_t* counter, const char* why) noexcept;
  /// The first actuator limit that q violates, written into text; false if none.
  bool actuator_limit_violated(const Configuration& q, const char* what, char* text, std::size_t size) const noexcept;
  template <typename Message>
  void publish_encoded(const std::string& channel, const Message& m) noexcept;
  void set_error(const char* text) noexcept;

  Config config_;
  lcm::LCM& lcm_;
  Instance instance_;
  Solver solver_;
  // daemon.search_beyond_budget: the off-tick search (null when off), the
  // generation of the job whose answer is wanted, whether one is, and the
  // newest target's job while another search runs (it starts after it).
  std::unique_ptr<BackgroundSearch> search_;
  std::uint64_t search_generation_ = 0;
  bool searching_ = false;
  bool search_queued_ = false;
  BackgroundSearch::Job queued_job_;
  std::int64_t period_ns_;
  std::int64_t status_period_ns_;
  std::int64_t timeout_ns_;

  // receive side (the receive thread only, but for the counters)
  LatestTarget mailbox_;
  std::atomic<std::int64_t> targets_received_{0};
  std::atomic<std::int64_t> decode_failures_{0};
  std::atomic<std::int64_t> out_of_order_{0};
  std::atomic<std::int64_t> foreign_messages_{0};
  std::atomic<std::int64_t> foreign_instance_id_{0};
  target_pose_t decoded_;
  configuration_t peer_configuration_;
  status_t peer_status_;
  std::string foreign_name_;        // a foreign pcc-ikd's instance name, for the start-up refusal
  // What this daemon published on its configuration and status channels, as
  // hashes of the encoded bytes (newest last): a message that comes back on
  // them and is not among these is another publisher's, whatever instance_id
  // it carries, and our own loopback is recognised without decoding it.
  static constexpr std::uint64_t kOwnRing = 4096;
  std::array<std::atomic<std::uint64_t>, kOwnRing> own_hashes_{};
  std::atomic<std::uint64_t> own_written_{0};
  std::atomic<bool> spoofed_id_{false};  // a foreign message carried our own instance_id
  SenderClock sender_clock_;  // guarded by the target timeout (the constructor)
  StreamOrder stream_order_;
  std::int64_t last_foreign_log_ns_ = 0;

  // commands and the drivers' state (receive side)
  CommandQueue commands_;
  std::atomic<bool> estop_pending_{false};
  std::atomic<std::int64_t> commands_received_{0};
  std::atomic<std::int64_t> states_received_{0};
  command_t decoded_command_;
  actuator_state_t decoded_state_;
  Latest<ReceivedState> state_mailbox_;
  Latest<ReceivedConfigurationTarget> home_mailbox_;
  configuration_target_t decoded_home_;
  ActuatorInverseMap inverse_;
  // Transitions for the receive thread to log: (mode, reason) records.
  struct Transition {
    Mode from = Mode::kRunning, to = Mode::kRunning;
    char why[160] = {0};
  };
  static constexpr std::uint32_t kTransitionLog = 32;
  Transition transitions_[kTransitionLog];
  std::atomic<std::uint32_t> transitions_written_{0};
  std::uint32_t transitions_logged_ = 0;

  // Live reload: the receive thread builds a Reload and hands it over in
  // pending_; the tick swaps it in (no allocation, no free) and passes the
  // old state back in retired_, which the receive thread deletes.
  struct Reload {
    Config config;
    Solver solver;
    Solver search_solver;  // without a budget, for the off-tick search
    char verdict[256] = {0};  // written by the tick: "" applied, else why refused
  };
  std::function<Config()> reloader_;
  std::atomic<Reload*> pending_{nullptr};
  std::atomic<Reload*> retired_{nullptr};
  std::atomic<std::int64_t> reloads_{0}, reload_failures_{0};
  Config reload_base_;  // receive side: the configuration in force, for the comparisons and the log
  std::atomic<bool> reload_error_fresh_{false};  // reload_error_text_ is for the heartbeat's last_error
  char reload_error_text_[256] = {0};

  // tick side
  Counters counters_;
  Mode mode_ = Mode::kRunning;
  std::int64_t mode_transitions_ = 0;
  bool have_state_ = false;           // a measured state was taken
  bool commanded_ = true;             // held_ is a command a driver may act on (false until the measured start)
  Configuration published_{};         // the last configuration published (finite)
  ReceivedState state_;               // the newest measured state
  std::int64_t tracking_bad_since_ns_ = -1;  // since when a tracking error has exceeded max_tracking_error
  std::int64_t enabled_at_ns_ = 0;    // when the last ENABLE arrived: older targets are not acted on
  bool have_target_ = false;
  ReceivedTarget current_;
  TargetPose current_pose_;
  Configuration held_;   // the last published configuration (the last finite one)
  Configuration goal_;   // daemon.motion: the exact solution being slewed to
  // The solver's predictor: the configuration the last solve started from,
  // used while held_ is still exactly that solve's answer (no slew in
  // between, or the slew arrived), and the one the solve before started
  // from, when the last solve started from its answer (second order).
  Configuration last_solve_from_{};
  Configuration last_solve_answer_{};
  Configuration second_solve_from_{};
  bool have_last_solve_ = false;
  bool have_second_solve_ = false;
  bool moving_ = false;
  ConfigurationRate rate_ = ConfigurationRate::Zero();  // the published velocity feed-forward (x per s)
  // A stream's goal rate (daemon.motion acceleration caps): from the last
  // accepted pose goal, when it was taken at most kStreamGoalTicks ago.
  static constexpr std::int64_t kStreamGoalTicks = 3;
  ConfigurationRate goal_rate_ = ConfigurationRate::Zero();  // of the last stream goal
  bool accepted_now_ = false;  // this tick accepted a pose goal
  // The status of the newest target when it was refused (kNoRefusal when it
  // was accepted): once the arm arrives at an earlier accepted goal, that
  // refusal stands instead of OK, which would claim the newest was answered.
  static constexpr std::int8_t kNoRefusal = -1;
  std::int8_t newest_refused_ = kNoRefusal;
  bool have_stream_goal_ = false;
  std::int64_t stream_goal_tick_ = 0;
  double stream_goal_time_s_ = 0.0;
  double motion_time_s_ = 0.0;  // the sum of the ticks' (capped) elapsed times, this tick's included [s]
  bool refused_now_ = false;     // this tick refused a target: its status stands, the motion goes on  // the pose stream went stale (said once in last_error)
  configuration_t out_;
  actuator_command_t actuators_out_;  // preallocated to the model's count
  status_t status_;
  std::vector<std::uint8_t> buffer_;  // preallocated encode buffer
  std::int64_t start_ns_ = 0;
  std::int64_t next_status_ns_ = 0;
  std::int64_t window_start_ns_ = 0;
  std::int64_t window_ticks_ = 0;
  std::vector<double> jitter_us_, solve_us_, scratch_;  // preallocated windows
  std::size_t n_jitter_ = 0, n_solve_ = 0;

  // tick phase (follow_targets): the newest target's arrival, for the follower.
  bool new_arrival_ = false;
  std::int64_t arrival_ns_ = 0;
  PhaseFollower phase_;
};

}  // namespace pcc
