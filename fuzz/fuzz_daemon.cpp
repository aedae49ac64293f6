// LCM decode plus Daemon::tick over memq://: arbitrary payloads (and encoded
// targets with arbitrary fields) on the target channel, now and then a foreign
// message on the configuration channel, ticks in between. Properties: every
// published configuration_t decodes and holds only finite numbers with a known
// status, and the counters add up (received + undecodable = sent).
#include <fuzzer/FuzzedDataProvider.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <vector>

#include "daemon.hpp"
#include "fuzz_support.hpp"

using namespace pcc;

namespace {

struct Recorder {
  std::vector<configuration_t> configs;
  int undecodable = 0;
  void on_config(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    configuration_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++undecodable;
      return;
    }
    configs.push_back(m);
  }
};

bool finite(const configuration_t& m) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(m.theta[i]) || !std::isfinite(m.phi[i]) || !std::isfinite(m.length[i])) return false;
  return std::isfinite(m.position_error) && std::isfinite(m.orientation_error);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  Config config = fuzz::bundled_config();
  config.daemon.lcm_url = "memq://";
  lcm::LCM lcm("memq://");
  Daemon daemon(config, lcm);
  Recorder rec;
  lcm.subscribe(config.daemon.channel_configuration, &Recorder::on_config, &rec);
  std::int64_t sent = 0, foreign = 0, ticks = 0;
  std::int64_t now_ns = monotonic_ns();
  while (in.remaining_bytes() > 0 && ticks < 64) {
    switch (in.ConsumeIntegralInRange<int>(0, 3)) {
      case 0: {  // raw bytes on the target channel
        const std::vector<std::uint8_t> bytes = in.ConsumeBytes<std::uint8_t>(in.ConsumeIntegralInRange<int>(0, 120));
        lcm.publish(config.daemon.channel_target, bytes.data(), static_cast<unsigned>(bytes.size()));
        ++sent;
        break;
      }
      case 1: {  // a well-formed target_pose_t with arbitrary fields
        target_pose_t m;
        m.utime = in.ConsumeIntegral<std::int64_t>();
        m.seq = in.ConsumeIntegral<std::int64_t>();
        for (double& x : m.position) x = in.ConsumeBool() ? in.ConsumeFloatingPoint<double>() : in.ConsumeFloatingPointInRange(-0.4, 0.4);
        for (double& x : m.orientation) x = in.ConsumeBool() ? in.ConsumeFloatingPoint<double>() : in.ConsumeFloatingPointInRange(-1.0, 1.0);
        std::vector<std::uint8_t> buf(m.getEncodedSize());
        m.encode(buf.data(), 0, static_cast<int>(buf.size()));
        lcm.publish(config.daemon.channel_target, buf.data(), static_cast<unsigned>(buf.size()));
        ++sent;
        break;
      }
      case 2: {  // a foreign message on our configuration channel
        const std::vector<std::uint8_t> bytes = in.ConsumeBytes<std::uint8_t>(in.ConsumeIntegralInRange<int>(0, 200));
        lcm.publish(config.daemon.channel_configuration, bytes.data(), static_cast<unsigned>(bytes.size()));
        ++foreign;
        break;
      }
      case 3: {  // a tick, at a time the input chooses (late, early, the same)
        while (lcm.handleTimeout(0) > 0) {
        }
        now_ns += in.ConsumeIntegralInRange<std::int64_t>(0, 2000000000LL);
        daemon.tick(now_ns, in.ConsumeIntegralInRange<std::int64_t>(-1000000, 1000000));
        ++ticks;
        break;
      }
    }
  }
  while (lcm.handleTimeout(0) > 0) {
  }
  PCC_FUZZ_CHECK(daemon.targets_received() + daemon.decode_failures() == sent, "received %lld + undecodable %lld != sent %lld",
                 static_cast<long long>(daemon.targets_received()), static_cast<long long>(daemon.decode_failures()),
                 static_cast<long long>(sent));
  PCC_FUZZ_CHECK(daemon.targets_out_of_order() <= daemon.targets_received(), "out of order > received");
  PCC_FUZZ_CHECK(daemon.foreign_messages() >= foreign, "foreign %lld < %lld",
                 static_cast<long long>(daemon.foreign_messages()), static_cast<long long>(foreign));
  PCC_FUZZ_CHECK(daemon.counters().ticks == ticks, "ticks");
  PCC_FUZZ_CHECK(rec.configs.size() >= static_cast<std::size_t>(ticks), "%zu answers for %lld ticks", rec.configs.size(),
                 static_cast<long long>(ticks));
  for (const configuration_t& m : rec.configs) {
    if (m.instance_id != daemon.instance().id) continue;  // the foreign messages, decoded by chance
    PCC_FUZZ_CHECK(finite(m), "a non-finite configuration_t was published (tick %lld)", static_cast<long long>(m.tick));
    // No commands or driver states are sent: never a mode's status (a FAULT
    // here would be an internal failure on some target).
    PCC_FUZZ_CHECK(m.status >= configuration_t::OK && m.status <= configuration_t::NO_SOLUTION_IN_LIMITS, "status %d",
                   int(m.status));
  }
  return 0;
}
