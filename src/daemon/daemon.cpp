#include "daemon.hpp"

#include <pcc/kinematics.hpp>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <ctime>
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

bool all_finite(const configuration_t& m) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(m.theta[i]) || !std::isfinite(m.phi[i]) || !std::isfinite(m.length[i])) return false;
  return std::isfinite(m.position_error) && std::isfinite(m.orientation_error);
}

void write_configuration(const Configuration& q, configuration_t* m) {
  for (int i = 0; i < 3; ++i) {
    m->theta[i] = q[i].theta;
    m->phi[i] = q[i].phi;
    m->length[i] = q[i].length;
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

Daemon::Daemon(const Config& config, lcm::LCM& lcm, Instance instance)
    : config_(config),
      lcm_(lcm),
      instance_(std::move(instance)),
      solver_(config.robot, with_budget(config), config.actuators),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.daemon.rate_hz))),
      status_period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.daemon.status_rate_hz))),
      timeout_ns_(static_cast<std::int64_t>(std::llround(config.daemon.target_timeout_s * 1e9))),
      sender_clock_(timeout_ns_ / 1000),
      held_(config.robot.initial),
      phase_(period_ns_, static_cast<std::int64_t>(config.daemon.tick_phase_margin_us * 1e3)) {
  if (!lcm_.good()) throw std::runtime_error("LCM is not usable (lcm_url '" + config.daemon.lcm_url + "')");
  lcm::Subscription* targets =
      lcm_.subscribe(literal_channel(config_.daemon.channel_target), &Daemon::on_target, this);
  if (!targets) throw std::runtime_error("cannot subscribe to '" + config_.daemon.channel_target + "'");
  // The receive thread drains continuously; the queue only absorbs bursts
  // while it is descheduled. LCM drops the *newest* message when the queue is
  // full, which would leave the loop on an old target until the next one: make
  // it deep enough for a 20 000 /s flood through a 2 s stall.
  targets->setQueueCapacity(50000);
  // Our own channels, to see whoever else publishes on them.
  for (const std::string* ch : {&config_.daemon.channel_configuration, &config_.daemon.channel_status})
    if (!lcm_.subscribe(literal_channel(*ch), &Daemon::on_own_channel, this))
      throw std::runtime_error("cannot subscribe to '" + *ch + "'");

  out_ = configuration_t{};  // the generated structs do not initialise their fields
  status_ = status_t{};
  out_.tick = 0;
  out_.target_seq = out_.target_utime = out_.target_receive_utime = out_.solve_start_utime = -1;
  out_.status = configuration_t::NO_TARGET;
  write_configuration(held_, &out_);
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
  actuators_out_.instance_id = instance_.id;
  for (int j = 0; j < config_.actuators.count; ++j)
    status_.actuator_names += std::string(j ? "," : "") + config_.actuators.actuators[j].name.data();
  buffer_.resize(4096 + 16 * static_cast<std::size_t>(config_.actuators.count));
  status_.last_error.reserve(kMaxErrorLength + 1);
  status_.last_error.clear();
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
  // decode() checks the type fingerprint and the length.
  if (decoded_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    decode_failures_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  targets_received_.fetch_add(1, std::memory_order_relaxed);
  switch (judge_seq(have_stream_, stream_seq_, stream_utime_, decoded_.seq, decoded_.utime)) {
    case SeqVerdict::kOutOfOrder:  // a late copy: an answer to it would step back in time
      out_of_order_.fetch_add(1, std::memory_order_relaxed);
      return;
    case SeqVerdict::kRestart:
      sender_clock_.reset();
      break;
    case SeqVerdict::kAccept:
      break;
  }
  have_stream_ = true;
  stream_seq_ = decoded_.seq;
  stream_utime_ = decoded_.utime;
  t.utime = decoded_.utime;
  t.seq = decoded_.seq;
  t.transit_us = sender_clock_.on_target(t.utime, t.receive_utime);
  std::memcpy(t.position, decoded_.position, sizeof t.position);
  std::memcpy(t.orientation, decoded_.orientation, sizeof t.orientation);
  mailbox_.write(t);
}

void Daemon::on_own_channel(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  const int n = static_cast<int>(rbuf->data_size);
  std::int64_t id = 0;  // 0: not a pcc-ikd message (wrong type, garbage)
  if (channel == config_.daemon.channel_configuration) {
    if (peer_configuration_.decode(rbuf->data, 0, n) >= 0) id = peer_configuration_.instance_id;
  } else if (peer_status_.decode(rbuf->data, 0, n) >= 0) {
    id = peer_status_.instance_id;
    if (id != instance_.id) foreign_name_.assign(peer_status_.instance, 0, 4000);
  }
  if (id == instance_.id) return;  // our own, looped back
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
}

void Daemon::tick(std::int64_t now_ns, std::int64_t lateness_ns) noexcept {
  const MotionLimits& motion = config_.daemon.motion;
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

  ReceivedTarget t;
  if (mailbox_.read(&t)) {  // the newest target since the last tick
    have_target_ = true;
    current_ = t;
    new_arrival_ = true;
    arrival_ns_ = t.receive_mono_ns;
    out_.target_seq = t.seq;
    out_.target_utime = t.utime;
    out_.target_receive_utime = t.receive_utime;
    current_pose_.p_BT = Vec3(t.position[0], t.position[1], t.position[2]);
    current_pose_.q_BT = Eigen::Quaterniond(t.orientation[0], t.orientation[1], t.orientation[2], t.orientation[3]);
    const bool stale = t.transit_us > timeout_ns_ / 1000 || saturating_sub(now_ns, t.receive_mono_ns) > timeout_ns_;
    if (stale) {
      out_.status = configuration_t::STALE_TARGET;
      moving_ = false;
      hold(current_pose_);
    } else {
      out_.solve_start_utime = wall_utime();
      const bool predict = have_last_solve_ && same_configuration(held_, last_solve_answer_);
      const SolveResult r = solver_.solve(current_pose_, held_, predict ? &last_solve_from_ : nullptr,
                                          predict && have_second_solve_ ? &second_solve_from_ : nullptr);
      have_last_solve_ = r.status == SolveStatus::kOk;
      have_second_solve_ = have_last_solve_ && predict;  // this solve started from the last one's answer
      if (have_last_solve_) {
        second_solve_from_ = last_solve_from_;
        last_solve_from_ = held_;
        last_solve_answer_ = r.configuration;
      }
      out_.solve_ns = static_cast<std::int32_t>(std::clamp<std::int64_t>(r.solve_ns, 0, INT32_MAX));
      if (r.status == SolveStatus::kOk)
        out_.certificate = static_cast<std::int8_t>((r.certificate.kkt ? configuration_t::CERTIFIED_KKT : 0) |
                                                    (r.certificate.minimal ? configuration_t::CERTIFIED_MINIMAL : 0) |
                                                    (r.certificate.global_stage ? configuration_t::GLOBAL_STAGE : 0));
      if (n_solve_ < solve_us_.size()) solve_us_[n_solve_++] = static_cast<double>(r.solve_ns) * 1e-3;
      moving_ = false;  // a new target replaces the goal, or stops the slew when it fails
      switch (r.status) {
        case SolveStatus::kOk:
          if (motion.max_goal_distance > 0.0 && r.cost > motion.max_goal_distance) {
            // Far beyond any step a stream makes: a target in the wrong frame or units.
            out_.status = configuration_t::TARGET_TOO_FAR;
            ++counters_.targets_too_far;
            char text[kMaxErrorLength + 1];
            std::snprintf(text, sizeof text,
                          "target refused: its solution is J = %.4g from the current configuration, beyond "
                          "daemon.motion.max_goal_distance = %.4g (wrong frame or units?)",
                          r.cost, motion.max_goal_distance);
            set_error(text);
            hold(current_pose_);
          } else if (char why[kMaxErrorLength + 1]; actuator_limit_violated(r.configuration, why, sizeof why)) {
            // The solver searches within the actuator limits; this guards the
            // command path all the same: an answer outside them is never sent.
            out_.status = configuration_t::NO_SOLUTION_IN_LIMITS;
            ++counters_.targets_unreachable;
            set_error(why);
            hold(current_pose_);
          } else if (!motion.any_cap()) {
            held_ = r.configuration;
            out_.status = configuration_t::OK;
            out_.position_error = r.position_error;
            out_.orientation_error = r.orientation_error;
          } else {
            goal_ = r.configuration;  // slewed to below, from the last published configuration
            moving_ = true;
          }
          break;
        case SolveStatus::kOutOfReach:
        case SolveStatus::kNoSolutionInLimits:
          out_.status = r.status == SolveStatus::kOutOfReach ? configuration_t::OUT_OF_REACH
                                                             : configuration_t::NO_SOLUTION_IN_LIMITS;
          ++counters_.targets_unreachable;
          set_error(r.reason);
          hold(current_pose_);
          break;
        case SolveStatus::kInvalid:
          out_.status = configuration_t::INVALID_TARGET;
          ++counters_.targets_rejected;
          set_error(r.reason);
          out_.position_error = out_.orientation_error = 0.0;  // no pose to measure against
          break;
        case SolveStatus::kBudgetExceeded:
          out_.status = configuration_t::BUDGET_EXCEEDED;
          ++counters_.solves_over_budget;
          set_error(r.reason);
          hold(current_pose_);
          break;
      }
    }
  } else if (have_target_ && out_.status != configuration_t::STALE_TARGET &&
             saturating_sub(now_ns, current_.receive_mono_ns) > timeout_ns_) {
    out_.status = configuration_t::STALE_TARGET;  // the stream stopped: keep holding, say so
    moving_ = false;
  }
  if (moving_) {  // one capped step along the straight line in (b, L) towards the goal
    const SlewStep step = slew_step(held_, goal_, motion, static_cast<double>(period_ns_) * 1e-9, &config_.actuators);
    held_ = step.q;
    moving_ = !step.arrived;
    out_.status = step.arrived ? configuration_t::OK : configuration_t::MOVING;
    hold(current_pose_);  // the errors of what is published
  }

  out_.utime = wall_utime();
  out_.tick = counters_.ticks;
  write_configuration(held_, &out_);
  if (!all_finite(out_)) {  // never publish a non-finite number
    held_ = config_.robot.initial;
    out_.position_error = out_.orientation_error = 0.0;
    out_.status = configuration_t::INVALID_TARGET;
    set_error("internal: non-finite configuration replaced by robot.initial");
    write_configuration(held_, &out_);
  }
  publish_encoded(config_.daemon.channel_configuration, out_);
  if (config_.actuators.count > 0) {
    ActuatorValues v;
    actuator_forward(config_.actuators, config_.robot, held_, &v);
    std::copy(v.length.begin(), v.length.begin() + v.count, actuators_out_.length.begin());
    std::copy(v.displacement.begin(), v.displacement.begin() + v.count, actuators_out_.displacement.begin());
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

bool Daemon::actuator_limit_violated(const Configuration& q, char* text, std::size_t size) const noexcept {
  ActuatorValues v;
  actuator_forward(config_.actuators, config_.robot, q, &v);
  const int j = first_actuator_beyond_limits(config_.actuators, v);
  if (j < 0) return false;
  const Actuator& a = config_.actuators.actuators[j];
  const bool low = v.displacement[j] < a.displacement_min;
  std::snprintf(text, size,
                "the least-change solution puts %s at displacement %.4g m, beyond displacement_%s = %.4g m "
                "(refused by the command-path guard; the solver should not give this: please report it)",
                a.name.data(), v.displacement[j], low ? "min" : "max", low ? a.displacement_min : a.displacement_max);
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
  const std::int64_t foreign = foreign_messages();
  if (foreign > status_.foreign_messages) {
    char text[kMaxErrorLength + 1];
    const std::int64_t id = foreign_instance_id_.load(std::memory_order_relaxed);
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

void Daemon::run(const std::atomic<bool>& stop) {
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
    while (!stop.load(std::memory_order_relaxed)) receive(20);
  });
  TickClock clock(period_ns_, monotonic_ns() + period_ns_);
  std::int64_t late = 0, missed = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    if (!clock.wait(monotonic_ns, &late, &missed)) continue;  // EINTR: check stop
    counters_.missed_ticks += missed;
    tick(clock.deadline_ns() + late, late);
    clock.shift(phase_shift_ns(clock.deadline_ns()));
  }
  receiver.join();
}

}  // namespace pcc
