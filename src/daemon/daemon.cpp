#include "daemon.hpp"

#include <pcc/kinematics.hpp>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <thread>

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>

namespace pcc {

std::int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::int64_t wall_utime() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000LL + ts.tv_nsec / 1000;
}

namespace {

bool same_configuration(const Configuration& a, const Configuration& b) {
  for (int i = 0; i < kNumSegments; ++i)
    if (a[i].theta != b[i].theta || a[i].phi != b[i].phi || a[i].length != b[i].length) return false;
  return true;
}
constexpr std::size_t kMaxErrorLength = 255;
constexpr std::size_t kMaxWindow = 1 << 16;  // statistics samples per status period

// LCM subscribes by regular expression; the names are validated literal
// (A-Z a-z 0-9 _ - . /), and '.' is the one of those that is special.
std::string literal_channel(const std::string& name) {
  std::string re;
  for (char c : name) {
    if (c == '.') re += '\\';
    re += c;
  }
  return re;
}

SolverOptions with_budget(const Config& c) {
  SolverOptions o = c.solver;
  // The tick's share (daemon.solve_budget_fraction), or solver.budget_us when that is tighter.
  const auto tick_share = static_cast<std::int64_t>(c.daemon.solve_budget_fraction * 1e9 / c.daemon.rate_hz);
  o.time_budget_ns = o.time_budget_ns > 0 ? std::min(o.time_budget_ns, tick_share) : tick_share;
  return o;
}

// The off-tick search's solver: the daemon's, without a time budget.
SolverOptions without_budget(const Config& c) {
  SolverOptions o = c.solver;
  o.time_budget_ns = 0;
  return o;
}

bool all_finite(const configuration_t& m) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(m.theta[i]) || !std::isfinite(m.phi[i]) || !std::isfinite(m.length[i]) ||
        !std::isfinite(m.bending_rate_x[i]) || !std::isfinite(m.bending_rate_y[i]) || !std::isfinite(m.length_rate[i]))
      return false;
  return std::isfinite(m.position_error) && std::isfinite(m.orientation_error);
}

void write_configuration(const Configuration& q, const ConfigurationRate& rate, configuration_t* m) {
  for (int i = 0; i < 3; ++i) {
    m->theta[i] = q[i].theta;
    m->phi[i] = q[i].phi;
    m->length[i] = q[i].length;
    m->bending_rate_x[i] = rate(3 * i);
    m->bending_rate_y[i] = rate(3 * i + 1);
    m->length_rate[i] = rate(3 * i + 2);
  }
}

double percentile(std::vector<double>& scratch, const std::vector<double>& data, std::size_t n, double p) {
  if (n == 0) return 0.0;
  std::copy(data.begin(), data.begin() + static_cast<long>(n), scratch.begin());
  const std::size_t k = std::min(n - 1, static_cast<std::size_t>(p * static_cast<double>(n)));
  std::nth_element(scratch.begin(), scratch.begin() + static_cast<long>(k), scratch.begin() + static_cast<long>(n));
  return scratch[k];
}
}  // namespace

const char* to_string(Mode m) {
  switch (m) {
    case Mode::kRunning: return "RUNNING";
    case Mode::kDisabled: return "DISABLED";
    case Mode::kEstop: return "ESTOP";
    case Mode::kFault: return "FAULT";
    case Mode::kWaitingForState: return "WAITING_FOR_STATE";
  }
  return "unknown";
}

std::int8_t mode_status(Mode m) {
  switch (m) {
    case Mode::kRunning: return configuration_t::OK;
    case Mode::kDisabled: return configuration_t::DISABLED;
    case Mode::kEstop: return configuration_t::ESTOP;
    case Mode::kFault: return configuration_t::FAULT;
    case Mode::kWaitingForState: return configuration_t::WAITING_FOR_STATE;
  }
  return configuration_t::FAULT;
}

Daemon::Daemon(const Config& config, lcm::LCM& lcm, Instance instance)
    : config_(config),
      lcm_(lcm),
      instance_(std::move(instance)),
      solver_(config.robot, with_budget(config), config.actuators),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.daemon.rate_hz))),
      status_period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.daemon.status_rate_hz))),
      timeout_ns_(static_cast<std::int64_t>(std::llround(config.daemon.target_timeout_s * 1e9))),
      sender_clock_(timeout_ns_ / 1000),
      reload_base_(config),
      held_(config.robot.initial),
      phase_(period_ns_, static_cast<std::int64_t>(config.daemon.tick_phase_margin_us * 1e3)) {
  if (!lcm_.good()) throw std::runtime_error("LCM is not usable (lcm_url '" + config.daemon.lcm_url + "')");
  if (config_.daemon.search_beyond_budget)
    search_ = std::make_unique<BackgroundSearch>(Solver(config.robot, without_budget(config), config.actuators));
  lcm::Subscription* targets =
      lcm_.subscribe(literal_channel(config_.daemon.channel_target), &Daemon::on_target, this);
  if (!targets) throw std::runtime_error("cannot subscribe to '" + config_.daemon.channel_target + "'");
  // The receive thread drains continuously; the queue only absorbs bursts
  // while it is descheduled. LCM drops the *newest* message when the queue is
  // full, which would leave the loop on an old target until the next one: make
  // it deep enough for a 20 000 /s flood through a 2 s stall.
  targets->setQueueCapacity(50000);
  if (!lcm_.subscribe(literal_channel(config_.daemon.channel_command), &Daemon::on_command, this))
    throw std::runtime_error("cannot subscribe to '" + config_.daemon.channel_command + "'");
  if (!lcm_.subscribe(literal_channel(config_.daemon.channel_configuration_target), &Daemon::on_configuration_target,
                      this))
    throw std::runtime_error("cannot subscribe to '" + config_.daemon.channel_configuration_target + "'");
  if (!lcm_.subscribe(literal_channel(config_.daemon.channel_actuator_state), &Daemon::on_actuator_state, this))
    throw std::runtime_error("cannot subscribe to '" + config_.daemon.channel_actuator_state + "'");
  if (config_.actuators.count > 0) inverse_ = ActuatorInverseMap(config_.actuators);
  decoded_state_.length.reserve(kMaxActuators);  // decode() resizes within it: no allocation
  // Our own channels, to see whoever else publishes on them.
  for (const std::string* ch : {&config_.daemon.channel_configuration, &config_.daemon.channel_status})
    if (!lcm_.subscribe(literal_channel(*ch), &Daemon::on_own_channel, this))
      throw std::runtime_error("cannot subscribe to '" + *ch + "'");

  out_ = configuration_t{};  // the generated structs do not initialise their fields
  status_ = status_t{};
  out_.tick = 0;
  out_.target_seq = out_.target_utime = out_.target_receive_utime = out_.solve_start_utime = -1;
  out_.status = configuration_t::NO_TARGET;
  write_configuration(held_, rate_, &out_);
  out_.position_error = out_.orientation_error = 0.0;
  out_.solve_ns = 0;
  out_.certificate = 0;
  out_.instance_id = instance_.id;
  status_.instance_id = instance_.id;
  status_.instance = instance_.name;
  // Actuators: the command message sized once; the names in the heartbeat.
  actuators_out_.count = config_.actuators.count;
  actuators_out_.length.assign(config_.actuators.count, 0.0);
  actuators_out_.displacement.assign(config_.actuators.count, 0.0);
  actuators_out_.velocity.assign(config_.actuators.count, 0.0);
  actuators_out_.instance_id = instance_.id;
  for (int j = 0; j < config_.actuators.count; ++j)
    status_.actuator_names += std::string(j ? "," : "") + config_.actuators.actuators[j].name.data();
  buffer_.resize(4096 + 16 * static_cast<std::size_t>(config_.actuators.count));
  status_.last_error.reserve(kMaxErrorLength + 1);
  status_.last_error.clear();
  status_.fault.reserve(kMaxErrorLength + 1);
  status_.fault.clear();
  status_.mode_transitions = status_.commands_received = status_.actuator_states_received = 0;
  // The mode at start: waiting for the drivers' state, disabled until ENABLE, or running.
  mode_ = config_.initial_measured ? Mode::kWaitingForState
          : config_.daemon.require_enable ? Mode::kDisabled
                                          : Mode::kRunning;
  commanded_ = !config_.initial_measured;
  if (mode_ != Mode::kRunning) out_.status = mode_status(mode_);
  published_ = held_;
  // Decoding a peer's status assigns its strings: into reserved capacity.
  peer_status_.last_error.reserve(4096);
  peer_status_.instance.reserve(4096);
  foreign_name_.reserve(4096);
  // Statistics windows hold one status period of ticks, bounded (a status
  // period of 10^6 ticks keeps the first kMaxWindow of them).
  const std::size_t window = std::min<std::size_t>(
      static_cast<std::size_t>(std::ceil(config.daemon.rate_hz / config.daemon.status_rate_hz)) + 16, kMaxWindow);
  jitter_us_.assign(window, 0.0);
  solve_us_.assign(window, 0.0);
  scratch_.assign(window, 0.0);
}

void Daemon::on_target(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  ReceivedTarget t;
  t.receive_mono_ns = monotonic_ns();
  t.receive_utime = wall_utime();
  // decode() checks the type fingerprint and that the message fits; a payload
  // with bytes after the message is not a target either.
  if (decoded_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) != static_cast<int>(rbuf->data_size)) {
    decode_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  targets_received_.fetch_add(1, std::memory_order_relaxed);
  switch (stream_order_.judge(decoded_.seq, decoded_.utime)) {
    case SeqVerdict::kLate:  // a late copy: an answer to it would step back in time
      out_of_order_.fetch_add(1, std::memory_order_relaxed);
      return;
    case SeqVerdict::kRestart:
      sender_clock_.reset();
      break;
    case SeqVerdict::kAccept:
      break;
  }
  t.utime = decoded_.utime;
  t.seq = decoded_.seq;
  t.transit_us = sender_clock_.on_target(t.utime, t.receive_utime);
  std::memcpy(t.position, decoded_.position, sizeof t.position);
  std::memcpy(t.orientation, decoded_.orientation, sizeof t.orientation);
  mailbox_.write(t);
}

void Daemon::on_command(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  const int n = static_cast<int>(rbuf->data_size);
  if (decoded_command_.decode(rbuf->data, 0, n) != n) {
    decode_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  commands_received_.fetch_add(1, std::memory_order_relaxed);
  const std::int8_t c = decoded_command_.command;  // an unknown one is refused, with a message, by the tick
  // Full (64 commands between two ticks): dropped, but an ESTOP is never lost.
  if (!commands_.push(ReceivedCommand{c, monotonic_ns()}) && c == command_t::ESTOP)
    estop_pending_.store(true, std::memory_order_release);
}

void Daemon::on_actuator_state(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  const int n = static_cast<int>(rbuf->data_size);
  // The count is checked on the bytes before decode() sizes a vector by it:
  // fingerprint (8), utime (8), seq (8), count (4, big-endian), lengths.
  constexpr int kHeader = 28;
  const auto* b = static_cast<const std::uint8_t*>(rbuf->data);
  const std::int32_t count = n >= kHeader ? static_cast<std::int32_t>((std::uint32_t(b[24]) << 24) | (std::uint32_t(b[25]) << 16) |
                                                                      (std::uint32_t(b[26]) << 8) | std::uint32_t(b[27]))
                                          : -1;
  if (count != config_.actuators.count || n != kHeader + 8 * count || decoded_state_.decode(rbuf->data, 0, n) != n) {
    decode_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ReceivedState st;
  st.receive_mono_ns = monotonic_ns();
  st.utime = decoded_state_.utime;
  st.seq = decoded_state_.seq;
  for (int j = 0; j < count; ++j) {
    if (!std::isfinite(decoded_state_.length[j])) {
      decode_failures_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    st.length[j] = decoded_state_.length[j];
  }
  states_received_.fetch_add(1, std::memory_order_relaxed);
  state_mailbox_.write(st);
}

void Daemon::on_configuration_target(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  const int n = static_cast<int>(rbuf->data_size);
  if (decoded_home_.decode(rbuf->data, 0, n) != n) {
    decode_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  targets_received_.fetch_add(1, std::memory_order_relaxed);
  ReceivedConfigurationTarget t;
  t.receive_mono_ns = monotonic_ns();
  t.utime = decoded_home_.utime;
  t.seq = decoded_home_.seq;
  for (int i = 0; i < kNumSegments; ++i)
    t.q[i] = SegmentParams{decoded_home_.theta[i], decoded_home_.phi[i], decoded_home_.length[i]};
  home_mailbox_.write(t);
}

void Daemon::log_transitions() noexcept {
  const std::uint32_t written = transitions_written_.load(std::memory_order_acquire);
  if (written - transitions_logged_ > kTransitionLog) {
    std::fprintf(stderr, "pcc-ikd: %u mode transitions not logged (too many at once)\n",
                 written - transitions_logged_ - kTransitionLog);
    transitions_logged_ = written - kTransitionLog;
  }
  for (; transitions_logged_ != written; ++transitions_logged_) {
    const Transition& t = transitions_[transitions_logged_ % kTransitionLog];
    std::fprintf(stderr, "pcc-ikd: mode %s -> %s: %s\n", to_string(t.from), to_string(t.to), t.why);
  }
}

namespace {
std::uint64_t fnv1a(const void* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const auto* b = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  return h;
}
}  // namespace

void Daemon::on_own_channel(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  const int n = static_cast<int>(rbuf->data_size);
  // Our own, looped back: among the newest messages we sent (the loopback
  // arrives within milliseconds; the ring covers 4 s at 1 kHz).
  const std::uint64_t h = fnv1a(rbuf->data, rbuf->data_size);
  const std::uint64_t written = own_written_.load(std::memory_order_acquire);
  for (std::uint64_t i = 1; i <= std::min(written, kOwnRing); ++i)
    if (own_hashes_[(written - i) % kOwnRing].load(std::memory_order_relaxed) == h) return;
  std::int64_t id = 0;  // 0: not a pcc-ikd message (wrong type, garbage)
  if (channel == config_.daemon.channel_configuration) {
    if (peer_configuration_.decode(rbuf->data, 0, n) >= 0) id = peer_configuration_.instance_id;
  } else if (peer_status_.decode(rbuf->data, 0, n) >= 0) {
    id = peer_status_.instance_id;
    if (id != instance_.id) foreign_name_.assign(peer_status_.instance, 0, 4000);
  }
  if (id == instance_.id) spoofed_id_.store(true, std::memory_order_relaxed);  // not sent by us, yet our id
  foreign_messages_.fetch_add(1, std::memory_order_relaxed);
  foreign_instance_id_.store(id, std::memory_order_relaxed);
  // Loud, from the receive thread (never the tick), at most once a second.
  const std::int64_t now = monotonic_ns();
  if (now - last_foreign_log_ns_ >= 1000000000LL) {
    last_foreign_log_ns_ = now;
    std::fprintf(stderr, "pcc-ikd: WARNING: another publisher on %s (%s%lld); consumers should pin instance_id %lld\n",
                 channel.c_str(), id ? "pcc-ikd instance_id " : "not a pcc-ikd: instance_id ",
                 static_cast<long long>(id), static_cast<long long>(instance_.id));
  }
}

void Daemon::refuse_if_another_instance(int window_ms) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(window_ms) * 1000000LL;
  for (std::int64_t now = monotonic_ns(); now < end; now = monotonic_ns())
    receive(static_cast<int>(std::max<std::int64_t>(1, (end - now) / 1000000LL)));
  const std::int64_t other = foreign_instance_id_.load();
  if (other != 0)
    throw std::runtime_error("another pcc-ikd publishes on '" + config_.daemon.channel_configuration + "' (instance_id " +
                             std::to_string(other) + (foreign_name_.empty() ? "" : ", " + foreign_name_) +
                             "); two daemons on one bus would answer every target twice: stop it, or give this one "
                             "its own lcm_url or channels");
}

template <typename Message>
void Daemon::publish_encoded(const std::string& channel, const Message& m) noexcept {
  // Into the preallocated buffer, published as bytes: the templated
  // LCM::publish allocates a buffer on every call.
  const int n = m.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
  if (n > 0 && (&channel == &config_.daemon.channel_configuration || &channel == &config_.daemon.channel_status)) {
    const std::uint64_t w = own_written_.load(std::memory_order_relaxed);  // before the publish: its loopback is known
    own_hashes_[w % kOwnRing].store(fnv1a(buffer_.data(), static_cast<std::size_t>(n)), std::memory_order_relaxed);
    own_written_.store(w + 1, std::memory_order_release);
  }
  if (n < 0 || lcm_.publish(channel, buffer_.data(), static_cast<unsigned>(n)) != 0) ++counters_.publish_failures;
}

void Daemon::set_error(const char* text) noexcept {
  const std::size_t n = std::min(std::strlen(text), kMaxErrorLength);
  status_.last_error.assign(text, n);  // within the reserved capacity: no allocation
}

void Daemon::hold(const TargetPose& target) noexcept {
  // A holding answer carries the errors of the held configuration against the
  // target it answers: how far the arm is from what was asked.
  std::array<Frame, kNumSegments + 1> tips;
  forward_kinematics(held_.data(), kNumSegments, tips.data());
  const Mat3 R_goal = target.q_BT.coeffs().allFinite() && target.q_BT.norm() > 0.0
                          ? target.q_BT.normalized().toRotationMatrix()
                          : tips[kNumSegments].R;
  out_.position_error = (tips[kNumSegments].p - target.p_BT).norm();
  out_.orientation_error = orientation_distance(tips[kNumSegments].R, R_goal);
  // A finite target can be so far away that its distance overflows: say "the
  // largest number", never inf (nothing non-finite is published).
  if (!std::isfinite(out_.position_error)) out_.position_error = std::numeric_limits<double>::max();
  if (!std::isfinite(out_.orientation_error)) out_.orientation_error = M_PI;
}

namespace {

std::string num_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// Field by field: a memcmp would also compare the structs' padding bytes.
bool same_actuators(const ActuatorModel& a, const ActuatorModel& b) {
  if (a.count != b.count) return false;
  for (int j = 0; j < a.count; ++j) {
    const Actuator &x = a.actuators[j], &y = b.actuators[j];
    if (x.kind != y.kind || x.first_segment != y.first_segment || x.last_segment != y.last_segment ||
        x.radius != y.radius || x.angle != y.angle || x.displacement_min != y.displacement_min ||
        x.displacement_max != y.displacement_max || std::strcmp(x.name.data(), y.name.data()) != 0)
      return false;
  }
  return true;
}

// What a running daemon cannot change: its bus, channels and rate, its robot's
// geometry, actuators and start, its real-time set-up. "" when none differs.
std::string immutable_difference(const Config& a, const Config& b) {
  const DaemonConfig &x = a.daemon, &y = b.daemon;
  const std::pair<const char*, bool> same[] = {
      {"daemon.lcm_url", x.lcm_url == y.lcm_url},
      {"daemon.channels", x.channel_target == y.channel_target && x.channel_configuration == y.channel_configuration &&
                              x.channel_status == y.channel_status && x.channel_actuators == y.channel_actuators &&
                              x.channel_actuator_state == y.channel_actuator_state &&
                              x.channel_command == y.channel_command &&
                              x.channel_configuration_target == y.channel_configuration_target},
      {"daemon.rate_hz", x.rate_hz == y.rate_hz},
      {"daemon.status_rate_hz", x.status_rate_hz == y.status_rate_hz},
      {"daemon.target_timeout_s", x.target_timeout_s == y.target_timeout_s},
      {"daemon.tick_phase", x.tick_phase == y.tick_phase && x.tick_phase_margin_us == y.tick_phase_margin_us},
      {"daemon.realtime", x.realtime_priority == y.realtime_priority && x.realtime_cpu == y.realtime_cpu &&
                              x.realtime_lock_memory == y.realtime_lock_memory},
      {"daemon.local_only", x.local_only == y.local_only},
      {"daemon.require_enable", x.require_enable == y.require_enable},
      {"daemon.search_beyond_budget", x.search_beyond_budget == y.search_beyond_budget},
      {"robot.initial", a.initial_measured == b.initial_measured &&
                            std::memcmp(&a.robot.initial, &b.robot.initial, sizeof a.robot.initial) == 0},
      {"actuators", same_actuators(a.actuators, b.actuators)},
  };
  for (const auto& [key, equal] : same)
    if (!equal) return key;
  for (int i = 0; i < kNumSegments; ++i)
    if (a.robot.segments[i].length_nominal != b.robot.segments[i].length_nominal)
      return "robot.segments[" + std::to_string(i) + "].length_nominal";
  return "";
}

// The keys whose values a reload changes, for its log line.
std::string changed_keys(const Config& a, const Config& b) {
  std::string out;
  auto note = [&](const std::string& key, double from, double to) {
    if (from != to) out += (out.empty() ? "" : ", ") + key + " " + num_text(from) + " -> " + num_text(to);
  };
  for (int i = 0; i < kNumSegments; ++i) {
    const std::string k = "robot.segments[" + std::to_string(i) + "].";
    note(k + "length_min", a.robot.segments[i].length_min, b.robot.segments[i].length_min);
    note(k + "length_max", a.robot.segments[i].length_max, b.robot.segments[i].length_max);
    note(k + "theta_max", a.robot.segments[i].theta_max, b.robot.segments[i].theta_max);
  }
  note("solver.weights.bending", a.solver.weights.bending, b.solver.weights.bending);
  note("solver.weights.length", a.solver.weights.length, b.solver.weights.length);
  note("solver.max_iterations", a.solver.max_iterations, b.solver.max_iterations);
  note("solver.max_total_iterations", a.solver.max_total_iterations, b.solver.max_total_iterations);
  note("solver.budget_us", double(a.solver.time_budget_ns) * 1e-3, double(b.solver.time_budget_ns) * 1e-3);
  note("daemon.solve_budget_fraction", a.daemon.solve_budget_fraction, b.daemon.solve_budget_fraction);
  note("daemon.motion.max_bending_rate", a.daemon.motion.max_bending_rate, b.daemon.motion.max_bending_rate);
  note("daemon.motion.max_length_rate", a.daemon.motion.max_length_rate, b.daemon.motion.max_length_rate);
  note("daemon.motion.max_actuator_rate", a.daemon.motion.max_actuator_rate, b.daemon.motion.max_actuator_rate);
  note("daemon.motion.max_goal_distance", a.daemon.motion.max_goal_distance, b.daemon.motion.max_goal_distance);
  note("daemon.measured.timeout_s", a.daemon.measured.timeout_s, b.daemon.measured.timeout_s);
  note("daemon.measured.max_residual", a.daemon.measured.max_residual, b.daemon.measured.max_residual);
  note("daemon.measured.max_tracking_error", a.daemon.measured.max_tracking_error,
       b.daemon.measured.max_tracking_error);
  return out.empty() ? "nothing changed" : out;
}

}  // namespace

void Daemon::reload() noexcept {
  collect_reload();  // the last one first, when the tick has handed it back
  auto refuse = [&](const std::string& why) {
    reload_failures_.fetch_add(1, std::memory_order_relaxed);
    std::fprintf(stderr, "pcc-ikd: reload refused, the old configuration stays in force: %s\n", why.c_str());
    if (!reload_error_fresh_.load(std::memory_order_acquire)) {
      std::snprintf(reload_error_text_, sizeof reload_error_text_, "reload refused: %s", why.c_str());
      reload_error_fresh_.store(true, std::memory_order_release);
    }
  };
  if (!reloader_) return refuse("no configuration file to reload");
  if (pending_.load(std::memory_order_acquire)) return refuse("the previous reload is not applied yet");
  try {
    Config next = reloader_();
    const std::string fixed = immutable_difference(reload_base_, next);
    if (!fixed.empty()) return refuse(fixed + " cannot change while running (restart pcc-ikd to change it)");
    std::fprintf(stderr, "pcc-ikd: reload: %s\n", changed_keys(reload_base_, next).c_str());
    Solver solver(next.robot, with_budget(next), next.actuators);
    Solver search_solver(next.robot, without_budget(next), next.actuators);
    pending_.store(new Reload{std::move(next), std::move(solver), std::move(search_solver), {0}},
                   std::memory_order_release);
  } catch (const std::exception& e) {
    refuse(e.what());
  }
}

void Daemon::collect_reload() noexcept {
  if (Reload* done = retired_.exchange(nullptr, std::memory_order_acq_rel)) {
    if (done->verdict[0] == '\0') reload_base_ = done->config;
    std::fprintf(stderr, "pcc-ikd: reload: %s\n", done->verdict[0] ? done->verdict : "applied at a tick boundary");
    delete done;
  }
}

void Daemon::apply_pending_reload() noexcept {
  // Not while an off-tick search runs with the old solver: at the first tick
  // boundary after it (a search takes milliseconds).
  if (search_ && !search_->idle()) return;
  Reload* r = pending_.exchange(nullptr, std::memory_order_acq_rel);
  if (!r) return;
  // The limits must hold where the arm is, and where it is going.
  const Configuration* checks[2] = {&held_, moving_ ? &goal_ : &held_};
  for (const Configuration* q : checks) {
    const int i = first_segment_beyond_limits(r->config.robot, *q);
    if (i < 0 || r->verdict[0]) continue;
    const SegmentLimits& l = r->config.robot.segments[i];
    const SegmentParams& s = (*q)[i];
    std::snprintf(r->verdict, sizeof r->verdict,
                  "refused: the %s configuration violates the new limits of segment %d (theta %.4g rad, theta_max "
                  "%.4g; length %.4g m in [%.4g, %.4g]); the old configuration stays in force",
                  q == &held_ ? "current" : "goal", i + 1, s.theta, l.theta_max, s.length, l.length_min, l.length_max);
  }
  if (r->verdict[0]) {
    reload_failures_.fetch_add(1, std::memory_order_relaxed);
    set_error(r->verdict);
  } else {
    // The mutable parts only (plain values: nothing allocates or frees here);
    // the solver is swapped, and the old one leaves with r.
    config_.robot.segments = r->config.robot.segments;
    config_.solver = r->config.solver;
    config_.daemon.solve_budget_fraction = r->config.daemon.solve_budget_fraction;
    config_.daemon.motion = r->config.daemon.motion;
    config_.daemon.measured = r->config.daemon.measured;
    std::swap(solver_, r->solver);
    if (search_) search_->swap_solver(r->search_solver);  // idle (above)
    drop_search();  // a queued answer would be the old configuration's
    have_last_solve_ = have_second_solve_ = false;  // the predictor's history was another J's
    reloads_.fetch_add(1, std::memory_order_relaxed);
  }
  retired_.store(r, std::memory_order_release);  // the receive thread deletes it
}

void Daemon::enter(Mode m, const char* why) noexcept {
  if (m == mode_) return;
  Transition& t = transitions_[transitions_written_.load(std::memory_order_relaxed) % kTransitionLog];
  t.from = mode_;
  t.to = m;
  std::snprintf(t.why, sizeof t.why, "%s", why);
  transitions_written_.fetch_add(1, std::memory_order_release);  // the receive thread logs it
  ++mode_transitions_;
  mode_ = m;
  if (m != Mode::kRunning) moving_ = false;  // every other mode holds where it is, at once
  if (m == Mode::kRunning && !have_target_) out_.status = configuration_t::NO_TARGET;
}

void Daemon::fault(const char* why) noexcept {
  set_error(why);
  status_.fault.assign(why, std::min(std::strlen(why), kMaxErrorLength));  // within the reserved capacity
  enter(Mode::kFault, why);
}

void Daemon::apply_commands() noexcept {
  ReceivedCommand rc;
  while (commands_.pop(&rc)) {
    const std::int8_t c = rc.command;
    switch (c) {
      case command_t::ESTOP:
        status_.fault.assign("ESTOP received");
        set_error("ESTOP received: holding, latched until RESET");
        enter(Mode::kEstop, "ESTOP received");
        break;
      case command_t::DISABLE:
        if (mode_ == Mode::kRunning) enter(Mode::kDisabled, "DISABLE received");
        break;
      case command_t::ENABLE:
        if (mode_ == Mode::kDisabled) {
          have_target_ = false;  // only targets that arrive after the ENABLE are acted on
          enabled_at_ns_ = rc.receive_mono_ns;
          enter(Mode::kRunning, "ENABLE received");
        } else if (mode_ != Mode::kRunning) {
          char text[kMaxErrorLength + 1];
          std::snprintf(text, sizeof text, "ENABLE ignored in %s%s", to_string(mode_),
                        mode_ == Mode::kEstop   ? ": the ESTOP is latched until RESET"
                        : mode_ == Mode::kFault ? ": RESET first, once the cause is gone"
                                                : ": no measured actuator state yet");
          set_error(text);
        }
        break;
      case command_t::RESET:
        if (mode_ == Mode::kEstop || mode_ == Mode::kFault) {
          if (config_.initial_measured && !have_state_) {
            enter(Mode::kWaitingForState, "RESET received; no measured state yet");
          } else if (config_.initial_measured) {
            // The arm may not be where the last command put it: start again
            // from what the drivers measure (a FAULT again if that is unusable).
            if (start_from_measured()) enter(Mode::kDisabled, "RESET received: restarted from the measured state");
          } else {
            enter(Mode::kDisabled, "RESET received");
          }
        }
        break;
      default: {
        char text[kMaxErrorLength + 1];
        std::snprintf(text, sizeof text, "unknown command %d ignored (ENABLE = 1, DISABLE = 2, ESTOP = 3, RESET = 4)",
                      static_cast<int>(c));
        set_error(text);
      }
    }
  }
  if (estop_pending_.exchange(false, std::memory_order_acq_rel)) {  // an ESTOP the full queue could not take
    status_.fault.assign("ESTOP received");
    enter(Mode::kEstop, "ESTOP received (the command queue was full)");
  }
}

bool Daemon::start_from_measured() noexcept {
  char text[kMaxErrorLength + 1];
  const ActuatorInverse inv = inverse_.apply(state_.length);
  if (inv.status != ActuatorInverseStatus::kOk) {
    fault("the measured actuator lengths determine no configuration (degenerate actuators)");
    return false;
  }
  if (!(inv.residual_m <= config_.daemon.measured.max_residual)) {
    std::snprintf(text, sizeof text,
                  "the measured actuator lengths fit no configuration: RMS residual %.3g m > "
                  "daemon.measured.max_residual = %.3g m (miscalibrated or mis-ordered actuators?)",
                  inv.residual_m, config_.daemon.measured.max_residual);
    fault(text);
    return false;
  }
  const Configuration& q = inv.configuration;
  if (const int i = first_segment_beyond_limits(config_.robot, q); i >= 0) {
    const SegmentLimits& l = config_.robot.segments[i];
    std::snprintf(text, sizeof text,
                  "the measured configuration is outside the limits: segment %d has theta %.4g rad (theta_max "
                  "%.4g), length %.4g m (limits [%.4g, %.4g]); home it by hand, then RESET",
                  i + 1, q[i].theta, l.theta_max, q[i].length, l.length_min, l.length_max);
    fault(text);
    return false;
  }
  if (actuator_limit_violated(q, "the measured configuration", text, sizeof text)) {
    fault(text);
    return false;
  }
  held_ = published_ = q;
  commanded_ = true;
  moving_ = false;
  have_last_solve_ = have_second_solve_ = false;
  tracking_bad_since_ns_ = -1;
  return true;
}

void Daemon::watch_drivers(std::int64_t now_ns) noexcept {
  if (!config_.initial_measured) return;
  if (mode_ == Mode::kWaitingForState) {
    if (have_state_ && start_from_measured())
      enter(config_.daemon.require_enable ? Mode::kDisabled : Mode::kRunning, "started from the measured state");
    return;
  }
  if (mode_ != Mode::kRunning && mode_ != Mode::kDisabled) return;  // latched: RESET decides
  const MeasuredConfig& m = config_.daemon.measured;
  const auto timeout_ns = static_cast<std::int64_t>(m.timeout_s * 1e9);
  char text[kMaxErrorLength + 1];
  const std::int64_t age_ns = saturating_sub(now_ns, state_.receive_mono_ns);
  if (age_ns > timeout_ns) {
    std::snprintf(text, sizeof text,
                  "the actuator state is %.3f s old, beyond daemon.measured.timeout_s = %.3g s: the drivers stopped "
                  "publishing on %s",
                  static_cast<double>(age_ns) * 1e-9, m.timeout_s, config_.daemon.channel_actuator_state.c_str());
    fault(text);
    return;
  }
  // How far each actuator is from the command being held (the drivers follow
  // it with their own lag, hence a window rather than one sample).
  ActuatorValues cmd;
  actuator_forward(config_.actuators, config_.robot, held_, &cmd);
  int worst = 0;
  double worst_error = 0.0;
  for (int j = 0; j < cmd.count; ++j) {
    const double e = std::abs(state_.length[j] - cmd.length[j]);
    if (e > worst_error) worst_error = e, worst = j;
  }
  if (worst_error <= m.max_tracking_error) {
    tracking_bad_since_ns_ = -1;
    return;
  }
  if (tracking_bad_since_ns_ < 0) tracking_bad_since_ns_ = now_ns;
  if (now_ns - tracking_bad_since_ns_ > timeout_ns) {
    std::snprintf(text, sizeof text,
                  "actuator %s is %.2f mm from its command (daemon.measured.max_tracking_error = %.2f mm) for more "
                  "than %.3g s: the driver does not follow",
                  config_.actuators.actuators[worst].name.data(), worst_error * 1e3, m.max_tracking_error * 1e3,
                  m.timeout_s);
    fault(text);
  }
}

void Daemon::tick(std::int64_t now_ns, std::int64_t lateness_ns, double elapsed_s) noexcept {
  // The step is sized by the time that elapsed, at most one period: a
  // shorter period (the phase follower) makes a shorter step; after a missed
  // deadline the arm does not catch up with a larger one (a driver that
  // assumes the nominal period sees no step beyond the caps).
  const double period_s = static_cast<double>(period_ns_) * 1e-9;
  const double dt_s = elapsed_s > 0.0 ? std::min(elapsed_s, period_s) : period_s;
  refused_now_ = accepted_now_ = false;
  motion_time_s_ += dt_s;
  if (counters_.ticks == 0) {
    start_ns_ = window_start_ns_ = now_ns;
    next_status_ns_ = now_ns + status_period_ns_;
  }
  ++counters_.ticks;
  ++window_ticks_;
  if (n_jitter_ < jitter_us_.size()) jitter_us_[n_jitter_++] = std::abs(static_cast<double>(lateness_ns)) * 1e-3;
  // Per tick: a solve's fields say what this tick did, not an older tick.
  out_.solve_ns = 0;
  out_.solve_start_utime = -1;
  out_.certificate = 0;


  // An off-tick answer first, solved under the configuration in force; it is
  // this tick's answer (a pose target that waited for it is read next tick).
  const bool answered_off_tick = collect_search();
  apply_pending_reload();  // at a tick boundary
  // Intake: the newest measured state first, so that a RESET restarts from it.
  if (ReceivedState st; state_mailbox_.read(&st)) {
    state_ = st;
    have_state_ = true;
  }
  apply_commands();  // ENABLE, DISABLE, ESTOP, RESET, in the order they arrived
  watch_drivers(now_ns);   // the measured state: the start, its age, how well the drivers follow
  if (mode_ == Mode::kRunning) {
    // A configuration target (homing) replaces the goal, as a newer pose target would.
    if (ReceivedConfigurationTarget home; home_mailbox_.read(&home) && home.receive_mono_ns >= enabled_at_ns_)
      handle_configuration_target(home);
    else if (!searching_ && !answered_off_tick)
      handle_target(now_ns);
    // else: pose targets that arrive during an off-tick search wait in the
    // mailbox (the newest wins) and are solved from its answer once it is
    // taken. Dropping the search for each newer one would never answer a
    // stream whose every solve outlasts the budget.
    if (refused_now_) newest_refused_ = out_.status;
  } else {
    ReceivedTarget ignored;  // targets are not acted on in this mode, nor later
    while (mailbox_.read(&ignored)) {
    }
    ReceivedConfigurationTarget ignored_home;
    while (home_mailbox_.read(&ignored_home)) {
    }
    have_target_ = false;
    drop_search();
    moving_ = false;  // DISABLE, ESTOP, FAULT: hold at once (the driver's stop, not a motion)
    newest_refused_ = kNoRefusal;
    out_.status = mode_status(mode_);
  }
  const MotionLimits& motion = config_.daemon.motion;
  bool rate_set = false;
  bool at_goal = false;
  const bool stepped = moving_;
  if (moving_ && motion.any_accel_cap()) {
    // Acceleration-limited: from the published configuration and rate.
    // Between two targets of a stream (a tick without a newer one, within
    // kStreamGoalTicks) the goal is extrapolated at the stream's rate, so a
    // late target does not make the arm brake; after that it is at rest.
    const bool coasting = !accepted_now_ && have_stream_goal_ && counters_.ticks - stream_goal_tick_ <= kStreamGoalTicks;
    const MotionStep step =
        motion_step(MotionState{held_, rate_}, goal_, accepted_now_ || coasting ? goal_rate_ : ConfigurationRate::Zero(),
                    coasting ? motion_time_s_ - stream_goal_time_s_ : 0.0, motion, dt_s, config_.robot,
                    &config_.actuators);
    held_ = step.state.q;
    rate_ = step.state.rate;
    rate_set = true;
    moving_ = !step.arrived;
    at_goal = step.at_goal && !coasting;
  } else if (moving_) {  // rate caps only: one capped step along the straight line in (b, L)
    const SlewStep step = slew_step(held_, goal_, motion, dt_s, &config_.actuators);
    held_ = step.q;
    moving_ = !step.arrived;
    at_goal = step.arrived;
  }
  if (mode_ != Mode::kRunning) have_stream_goal_ = false;
  if (mode_ == Mode::kRunning && !refused_now_ && (stepped || out_.status == configuration_t::MOVING)) {
    // OK once the published configuration is the goal (also while moving on
    // with a stream's rate), MOVING on the way; but when the newest target
    // was refused, its refusal stands on arrival (an earlier goal was reached).
    const std::int8_t arrived = newest_refused_ != kNoRefusal ? newest_refused_ : configuration_t::OK;
    out_.status = at_goal || !moving_ ? arrived : configuration_t::MOVING;
    hold(current_pose_);  // the errors of what is published
  }
  // The pose stream stopped: an accepted goal is still completed; then hold,
  // and say so (STALE_TARGET; a refusal's last_error stands).
  if (mode_ == Mode::kRunning && have_target_ && !moving_ && stale(current_, now_ns)) {
    out_.status = configuration_t::STALE_TARGET;
  }
  if (!rate_set) rate_ = configuration_rate(published_, held_, dt_s);
  if (!commanded_) rate_.setZero();

  publish_tick(now_ns);
}

bool Daemon::stale(const ReceivedTarget& t, std::int64_t now_ns) const noexcept {
  // The one rule, on arrival and while held: delayed in transit beyond the
  // sender's clock offset, or received longer than target_timeout_s ago.
  return t.transit_us > timeout_ns_ / 1000 || saturating_sub(now_ns, t.receive_mono_ns) > timeout_ns_;
}

void Daemon::handle_configuration_target(const ReceivedConfigurationTarget& t) noexcept {
  drop_search();  // the goal is this configuration now, not a searched pose's answer
  out_.target_seq = t.seq;
  out_.target_utime = t.utime;
  out_.target_receive_utime = wall_utime();
  have_target_ = false;  // the pose stream's staleness does not apply to a configuration goal
  newest_refused_ = kNoRefusal;  // a new newest target: tick() records its refusal, if it is refused
  char text[kMaxErrorLength + 1];
  Configuration q = t.q;
  bool ok = true;
  for (int i = 0; i < kNumSegments && ok; ++i) {
    if (!std::isfinite(q[i].theta) || !std::isfinite(q[i].phi) || !std::isfinite(q[i].length) || q[i].theta < 0.0) {
      std::snprintf(text, sizeof text, "configuration target %lld refused: segment %d is not finite or has theta < 0",
                    static_cast<long long>(t.seq), i + 1);
      out_.status = configuration_t::INVALID_TARGET;
      ++counters_.targets_rejected;
      ok = false;
    }
    q[i].phi = wrap_to_pi(q[i].phi);
  }
  if (const int i = ok ? first_segment_beyond_limits(config_.robot, q, 0.0) : -1; i >= 0) {
    const SegmentLimits& l = config_.robot.segments[i];
    std::snprintf(text, sizeof text,
                  "configuration target %lld refused: segment %d (theta %.4g rad, length %.4g m) is outside its "
                  "limits (theta_max %.4g, length [%.4g, %.4g])",
                  static_cast<long long>(t.seq), i + 1, q[i].theta, q[i].length, l.theta_max, l.length_min,
                  l.length_max);
    out_.status = configuration_t::NO_SOLUTION_IN_LIMITS;
    ++counters_.targets_unreachable;
    ok = false;
  }
  if (ok && actuator_limit_violated(q, "the configuration target", text, sizeof text)) {
    out_.status = configuration_t::NO_SOLUTION_IN_LIMITS;
    ++counters_.targets_unreachable;
    ok = false;
  }
  if (!ok) {
    refused_now_ = true;
    set_error(text);
    return;
  }
  // Its pose, for the errors of what is published on the way there.
  std::array<Frame, kNumSegments + 1> tips;
  forward_kinematics(q.data(), kNumSegments, tips.data());
  current_pose_.p_BT = tips[kNumSegments].p;
  current_pose_.q_BT = Eigen::Quaterniond(tips[kNumSegments].R);
  have_last_solve_ = have_second_solve_ = false;
  have_stream_goal_ = false;  // a configuration goal is at rest
  if (config_.daemon.motion.any_cap()) {
    goal_ = q;
    moving_ = true;  // slewed below, within the caps
  } else {
    held_ = q;
    moving_ = false;
    out_.status = configuration_t::OK;
    out_.position_error = out_.orientation_error = 0.0;
  }
}

void Daemon::handle_target(std::int64_t now_ns) noexcept {
  ReceivedTarget t;
  if (mailbox_.read(&t) && t.receive_mono_ns >= enabled_at_ns_) {  // the newest target since the last tick
    have_target_ = true;
    newest_refused_ = kNoRefusal;  // a new newest target: tick() records its refusal, if it is refused
    current_ = t;
    new_arrival_ = true;
    arrival_ns_ = t.receive_mono_ns;
    out_.target_seq = t.seq;
    out_.target_utime = t.utime;
    out_.target_receive_utime = t.receive_utime;
    current_pose_.p_BT = Vec3(t.position[0], t.position[1], t.position[2]);
    current_pose_.q_BT = Eigen::Quaterniond(t.orientation[0], t.orientation[1], t.orientation[2], t.orientation[3]);
    if (stale(t, now_ns)) {
      // Refused (delayed in transit, or received too long ago): an accepted
      // goal being moved to is still completed.
      out_.status = configuration_t::STALE_TARGET;
      char text[kMaxErrorLength + 1];
      std::snprintf(text, sizeof text,
                    "target %lld refused: %.3g s late (delayed in transit beyond the sender's clock offset, or "
                    "received too long ago; daemon.target_timeout_s = %.3g s)",
                    static_cast<long long>(t.seq),
                    std::max(static_cast<double>(t.transit_us) * 1e-6,
                             static_cast<double>(saturating_sub(now_ns, t.receive_mono_ns)) * 1e-9),
                    config_.daemon.target_timeout_s);
      refused_now_ = true;
      set_error(text);
      hold(current_pose_);
    } else {
      out_.solve_start_utime = wall_utime();
      const bool predict = have_last_solve_ && same_configuration(held_, last_solve_answer_);
      const Configuration* before_previous = predict ? &last_solve_from_ : nullptr;
      const Configuration* before_that = predict && have_second_solve_ ? &second_solve_from_ : nullptr;
      const SolveResult r = solver_.solve(current_pose_, held_, before_previous, before_that);
      if (n_solve_ < solve_us_.size()) solve_us_[n_solve_++] = static_cast<double>(r.solve_ns) * 1e-3;
      if (search_ && r.budget_cut) {
        BackgroundSearch::Job job;
        job.target = current_pose_;
        job.previous = held_;
        job.has_before_previous = before_previous != nullptr;
        job.has_before_that = before_that != nullptr;
        if (before_previous) job.before_previous = *before_previous;
        if (before_that) job.before_that = *before_that;
        out_.solve_ns = static_cast<std::int32_t>(std::clamp<std::int64_t>(r.solve_ns, 0, INT32_MAX));
        search_off_tick(job);
      } else {
        take_solve(r, held_, predict);
      }
    }
  }
}

void Daemon::take_solve(const SolveResult& r, const Configuration& from, bool predicted) noexcept {
  const MotionLimits& motion = config_.daemon.motion;
  have_last_solve_ = r.status == SolveStatus::kOk;
  have_second_solve_ = have_last_solve_ && predicted;  // this solve started from the last one's answer
  if (have_last_solve_) {
    second_solve_from_ = last_solve_from_;
    last_solve_from_ = from;
    last_solve_answer_ = r.configuration;
  }
  out_.solve_ns = static_cast<std::int32_t>(std::clamp<std::int64_t>(r.solve_ns, 0, INT32_MAX));
  if (r.status == SolveStatus::kOk)
    out_.certificate = static_cast<std::int8_t>((r.certificate.kkt ? configuration_t::CERTIFIED_KKT : 0) |
                                                (r.certificate.minimal ? configuration_t::CERTIFIED_MINIMAL : 0) |
                                                (r.certificate.global_stage ? configuration_t::GLOBAL_STAGE : 0));
  // An accepted target replaces the goal; a refused one leaves it.
  switch (r.status) {
    case SolveStatus::kOk:
      if (motion.max_goal_distance > 0.0 && r.cost > motion.max_goal_distance) {
        // Far beyond any step a stream makes: a target in the wrong frame or units.
        char text[kMaxErrorLength + 1];
        std::snprintf(text, sizeof text,
                      "target refused: its solution is J = %.4g from the current configuration, beyond "
                      "daemon.motion.max_goal_distance = %.4g (wrong frame or units?)",
                      r.cost, motion.max_goal_distance);
        refuse(configuration_t::TARGET_TOO_FAR, &counters_.targets_too_far, text);
      } else if (char why[kMaxErrorLength + 1]; actuator_limit_violated(
                     r.configuration,
                     "the least-change solution (refused by the command-path guard; the solver should not give "
                     "this: please report it)",
                     why, sizeof why)) {
        // The solver searches within the actuator limits; this guards the
        // command path all the same: an answer outside them is never sent.
        refuse(configuration_t::NO_SOLUTION_IN_LIMITS, &counters_.targets_unreachable, why);
      } else if (!motion.any_cap()) {
        held_ = r.configuration;
        moving_ = false;
        out_.status = configuration_t::OK;
        out_.position_error = r.position_error;
        out_.orientation_error = r.orientation_error;
      } else {
        // Moved to below, from the last published configuration. A
        // stream's goals advance: their rate, from the last goal a few
        // ticks back, lets the motion follow them exactly within the caps.
        goal_rate_.setZero();
        if (have_stream_goal_ && moving_ && motion_time_s_ - stream_goal_time_s_ > 0.0 &&
            counters_.ticks - stream_goal_tick_ <= kStreamGoalTicks)
          goal_rate_ = configuration_rate(goal_, r.configuration, motion_time_s_ - stream_goal_time_s_);
        goal_ = r.configuration;
        accepted_now_ = true;
        have_stream_goal_ = true;
        stream_goal_tick_ = counters_.ticks;
        stream_goal_time_s_ = motion_time_s_;
        moving_ = true;
      }
      break;
    case SolveStatus::kOutOfReach:
    case SolveStatus::kNoSolutionInLimits:
      refuse(r.status == SolveStatus::kOutOfReach ? configuration_t::OUT_OF_REACH
                                                  : configuration_t::NO_SOLUTION_IN_LIMITS,
             &counters_.targets_unreachable, r.reason);
      break;
    case SolveStatus::kInvalid:
      out_.status = configuration_t::INVALID_TARGET;
      ++counters_.targets_rejected;
      refused_now_ = true;
      set_error(r.reason);
      out_.position_error = out_.orientation_error = 0.0;  // no pose to measure against
      break;
    case SolveStatus::kBudgetExceeded:
      refuse(configuration_t::BUDGET_EXCEEDED, &counters_.solves_over_budget, r.reason);
      break;
    case SolveStatus::kSearchStopped:  // not a proof that the target is unreachable
      refuse(configuration_t::SEARCH_STOPPED, &counters_.solves_over_budget, r.reason);
      break;
    case SolveStatus::kInternalError:
      refuse(configuration_t::INTERNAL_ERROR, &counters_.targets_rejected, r.reason);
      break;
  }
}

void Daemon::search_off_tick(const BackgroundSearch::Job& job) noexcept {
  BackgroundSearch::Job j = job;
  j.generation = ++search_generation_;
  searching_ = true;
  search_queued_ = !search_->submit(j);  // busy with an older target's: this one starts after it
  if (search_queued_) queued_job_ = j;
  out_.status = configuration_t::SEARCHING;
  ++counters_.solves_over_budget;
  refused_now_ = true;  // not accepted yet: a goal being moved to stands
  hold(current_pose_);
}

void Daemon::drop_search() noexcept {
  ++search_generation_;
  searching_ = search_queued_ = false;
}

bool Daemon::collect_search() noexcept {
  if (!search_) return false;
  SolveResult r;
  BackgroundSearch::Job j;
  if (!search_->take(&r, &j)) return false;
  if (search_queued_) {  // the newest target's search starts now
    search_queued_ = false;
    search_->submit(queued_job_);
  }
  if (!searching_ || j.generation != search_generation_ || mode_ != Mode::kRunning) return false;
  searching_ = false;
  newest_refused_ = kNoRefusal;  // its answer decides, as if this tick had solved it
  take_solve(r, j.previous, j.has_before_previous);
  return true;
}

void Daemon::refuse(std::int8_t status, std::int64_t* counter, const char* why) noexcept {
  out_.status = status;
  ++*counter;
  refused_now_ = true;
  set_error(why);
  hold(current_pose_);
}

void Daemon::publish_tick(std::int64_t now_ns) noexcept {
  out_.utime = wall_utime();
  out_.tick = counters_.ticks;
  write_configuration(held_, rate_, &out_);
  if (!all_finite(out_)) {  // never publish a non-finite number, and never jump: hold the last command
    held_ = published_;
    rate_.setZero();
    moving_ = false;
    fault("internal: a non-finite configuration was computed; holding the last published one");
    out_.status = configuration_t::FAULT;
    out_.position_error = out_.orientation_error = 0.0;
    write_configuration(held_, rate_, &out_);
  }
  published_ = held_;
  publish_encoded(config_.daemon.channel_configuration, out_);
  if (config_.actuators.count > 0 && commanded_) {  // nothing a driver could act on before the measured start
    ActuatorValues v;
    actuator_forward(config_.actuators, config_.robot, held_, &v);
    std::copy(v.length.begin(), v.length.begin() + v.count, actuators_out_.length.begin());
    std::copy(v.displacement.begin(), v.displacement.begin() + v.count, actuators_out_.displacement.begin());
    for (int j = 0; j < v.count; ++j) actuators_out_.velocity[j] = actuator_row(config_.actuators.actuators[j]).dot(rate_);
    actuators_out_.utime = out_.utime;
    actuators_out_.tick = out_.tick;
    actuators_out_.target_seq = out_.target_seq;
    actuators_out_.status = out_.status;
    publish_encoded(config_.daemon.channel_actuators, actuators_out_);
  }
  if (now_ns >= next_status_ns_) {
    publish_status(now_ns);
    next_status_ns_ += status_period_ns_;
    if (next_status_ns_ <= now_ns) next_status_ns_ = now_ns + status_period_ns_;
  }
}

bool Daemon::actuator_limit_violated(const Configuration& q, const char* what, char* text, std::size_t size) const noexcept {
  ActuatorValues v;
  actuator_forward(config_.actuators, config_.robot, q, &v);
  const int j = first_actuator_beyond_limits(config_.actuators, v);
  if (j < 0) return false;
  const Actuator& a = config_.actuators.actuators[j];
  const bool low = v.displacement[j] < a.displacement_min;
  std::snprintf(text, size,
                "%s puts %s at displacement %.4g m, beyond displacement_%s = %.4g m", what, a.name.data(),
                v.displacement[j], low ? "min" : "max", low ? a.displacement_min : a.displacement_max);
  return true;
}

std::int64_t Daemon::phase_shift_ns(std::int64_t deadline_ns) noexcept {
  if (config_.daemon.tick_phase != TickPhase::kFollowTargets || !new_arrival_) return 0;  // holds when targets stop
  new_arrival_ = false;
  return phase_.on_arrival(arrival_ns_, deadline_ns);
}

void Daemon::publish_status(std::int64_t now_ns) noexcept {
  status_.utime = wall_utime();
  status_.uptime_us = (now_ns - start_ns_) / 1000;
  status_.ticks = counters_.ticks;
  status_.missed_ticks = counters_.missed_ticks;
  status_.targets_received = targets_received();
  status_.targets_rejected = counters_.targets_rejected;
  status_.targets_unreachable = counters_.targets_unreachable;
  status_.decode_failures = decode_failures();
  status_.targets_out_of_order = targets_out_of_order();
  status_.solves_over_budget = counters_.solves_over_budget;
  status_.targets_too_far = counters_.targets_too_far;
  status_.mode = mode_status(mode_);
  status_.mode_transitions = mode_transitions_;
  status_.commands_received = commands_received();
  status_.actuator_states_received = actuator_states_received();
  status_.reloads = reloads();
  status_.reload_failures = reload_failures();
  if (reload_error_fresh_.load(std::memory_order_acquire)) {
    set_error(reload_error_text_);
    reload_error_fresh_.store(false, std::memory_order_release);
  }
  const std::int64_t foreign = foreign_messages();
  if (foreign > status_.foreign_messages) {
    char text[kMaxErrorLength + 1];
    const std::int64_t id = foreign_instance_id_.load(std::memory_order_relaxed);
    if (spoofed_id_.exchange(false, std::memory_order_relaxed))
      std::snprintf(text, sizeof text,
                    "another publisher on our channels sends messages with our own instance_id %lld that this daemon "
                    "did not send (spoofed or replayed): consumers cannot tell them apart; find and stop it",
                    static_cast<long long>(instance_.id));
    else
      std::snprintf(text, sizeof text, "another publisher on our channels (%s %lld): pin consumers to instance_id %lld",
                    id ? "pcc-ikd instance_id" : "not a pcc-ikd, instance_id", static_cast<long long>(id),
                    static_cast<long long>(instance_.id));
    set_error(text);
  }
  status_.foreign_messages = foreign;
  status_.foreign_instance_id = foreign_instance_id_.load(std::memory_order_relaxed);
  const double window_s = static_cast<double>(now_ns - window_start_ns_) * 1e-9;
  status_.rate_hz = window_s > 0.0 ? static_cast<double>(window_ticks_ - 1) / window_s : 0.0;
  status_.jitter_p50_us = percentile(scratch_, jitter_us_, n_jitter_, 0.50);
  status_.jitter_p99_us = percentile(scratch_, jitter_us_, n_jitter_, 0.99);
  status_.jitter_max_us = n_jitter_ ? *std::max_element(jitter_us_.begin(), jitter_us_.begin() + static_cast<long>(n_jitter_)) : 0.0;
  status_.solve_p50_us = percentile(scratch_, solve_us_, n_solve_, 0.50);
  status_.solve_p99_us = percentile(scratch_, solve_us_, n_solve_, 0.99);
  status_.solve_max_us = n_solve_ ? *std::max_element(solve_us_.begin(), solve_us_.begin() + static_cast<long>(n_solve_)) : 0.0;
  n_jitter_ = n_solve_ = 0;
  window_start_ns_ = now_ns;
  window_ticks_ = 1;
  publish_encoded(config_.daemon.channel_status, status_);
}

void Daemon::run(const std::atomic<bool>& stop, std::atomic<bool>* reload_flag) {
  // Timer slack makes the kernel coalesce wake-ups late by up to 50 us by
  // default: ask for exact ones.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  // Warm up outside the loop: LCM sets its sockets up lazily on the first
  // publish and receive, and the first solve pays for page faults.
  receive(0);
  {
    publish_encoded(config_.daemon.channel_configuration, out_);
    TargetPose home;
    std::array<Frame, kNumSegments + 1> f;
    forward_kinematics(held_.data(), kNumSegments, f.data());
    home.p_BT = f[kNumSegments].p;
    home.q_BT = Eigen::Quaterniond(f[kNumSegments].R);
    (void)solver_.solve(home, held_);
  }
  std::thread receiver([&] {
    // When the loop is SCHED_FIFO, the receive side runs one priority below
    // it: above ordinary work (so targets are not delayed), below the tick (so
    // a flood cannot compete with it).
    int policy = SCHED_OTHER;
    sched_param p{};
    pthread_getschedparam(pthread_self(), &policy, &p);
    if (policy == SCHED_FIFO && p.sched_priority > 1) {
      p.sched_priority -= 1;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    }
    while (!stop.load(std::memory_order_relaxed)) {
      receive(20);
      log_transitions();
      if (reload_flag && reload_flag->exchange(false)) reload();
      collect_reload();
    }
    log_transitions();
  });
  TickClock clock(period_ns_, monotonic_ns() + period_ns_);
  std::int64_t late = 0, missed = 0, last_deadline = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    if (!clock.wait(monotonic_ns, &late, &missed)) continue;  // EINTR: check stop
    counters_.missed_ticks += missed;
    // The motion step is sized by the time since the last deadline (the phase
    // follower and missed deadlines change it), not by the nominal period.
    const std::int64_t deadline = clock.deadline_ns();
    tick(deadline + late, late, last_deadline > 0 ? static_cast<double>(deadline - last_deadline) * 1e-9 : 0.0);
    last_deadline = deadline;
    clock.shift(phase_shift_ns(clock.deadline_ns()));
  }
  receiver.join();
}

}  // namespace pcc
