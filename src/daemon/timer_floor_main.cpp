// pcc-timer-floor: how late an idle fixed-rate loop wakes on this machine,
// measured the way pcc-ikd's loop runs (absolute CLOCK_MONOTONIC deadlines,
// timer slack 1 ns, the same real-time settings), with nothing to do on a
// tick. pcc-replay run --baseline runs it beside the daemon (or cyclictest,
// when installed) so that the daemon's jitter is read against the floor.
//   pcc-timer-floor --rate HZ --duration S [--priority P] [--cpu N]
// Prints one JSON object: {"tool", "rate_hz", "ticks", "missed", "lateness_us": {p50, p99, p99.9, max}}.
#include <sys/prctl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "daemon.hpp"
#include "realtime.hpp"
#include "tick_clock.hpp"

namespace {

double arg(int argc, char** argv, const char* name, double fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) {
      char* end = nullptr;
      const double v = std::strtod(argv[i + 1], &end);
      if (end == argv[i + 1] || *end != '\0' || !std::isfinite(v))
        throw std::invalid_argument(std::string(name) + " needs a number");
      return v;
    }
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) {
      std::puts("usage: pcc-timer-floor --rate HZ --duration S [--priority P] [--cpu N]");
      return 0;
    }
  double rate = 0, duration = 0;
  int priority = 0, cpu = -1;
  try {
    rate = arg(argc, argv, "--rate", 1000.0);
    duration = arg(argc, argv, "--duration", 5.0);
    priority = static_cast<int>(arg(argc, argv, "--priority", 0));
    cpu = static_cast<int>(arg(argc, argv, "--cpu", -1));
    if (!(rate >= 1 && rate <= 10000) || !(duration > 0 && duration <= 3600))
      throw std::invalid_argument("--rate must be in [1, 10000] Hz and --duration in (0, 3600] s");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcc-timer-floor: %s\n", e.what());
    return 2;
  }
  const std::size_t n = static_cast<std::size_t>(rate * duration);
  std::vector<double> lateness_us;
  lateness_us.reserve(n);
  try {
    pcc::apply_realtime(priority, false, cpu);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcc-timer-floor: %s\n", e.what());
    return 1;
  }
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  const std::int64_t period = static_cast<std::int64_t>(std::llround(1e9 / rate));
  pcc::TickClock clock(period, pcc::monotonic_ns() + period);
  std::int64_t late = 0, missed = 0, missed_total = 0;
  while (lateness_us.size() < n) {
    if (!clock.wait(pcc::monotonic_ns, &late, &missed)) continue;
    missed_total += missed;
    lateness_us.push_back(std::abs(static_cast<double>(late)) * 1e-3);
  }
  std::vector<double> s = lateness_us;
  std::sort(s.begin(), s.end());
  auto pct = [&](double p) { return s[std::min(s.size() - 1, static_cast<std::size_t>(p * static_cast<double>(s.size())))]; };
  std::printf("{\"tool\": \"pcc-timer-floor\", \"rate_hz\": %g, \"priority\": %d, \"ticks\": %zu, \"missed\": %lld, "
              "\"lateness_us\": {\"p50\": %.3f, \"p99\": %.3f, \"p99.9\": %.3f, \"max\": %.3f, \"n\": %zu}}\n",
              rate, priority, s.size(), static_cast<long long>(missed_total), pct(0.5), pct(0.99), pct(0.999), s.back(),
              s.size());
  return 0;
}
