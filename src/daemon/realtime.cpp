#include "realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace pcc {

void apply_realtime(int priority, bool lock_memory, int cpu) {
  // Each setting is applied only when asked for, and failing is an error.
  if (lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    throw std::runtime_error(std::string("daemon.realtime.lock_memory: mlockall failed: ") + std::strerror(errno) +
                             " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)");
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      throw std::runtime_error("daemon.realtime.cpu = " + std::to_string(cpu) +
                               ": sched_setaffinity failed: " + std::strerror(errno));
  }
  if (priority > 0) {
    sched_param p{};
    p.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
      throw std::runtime_error("daemon.realtime.priority = " + std::to_string(priority) +
                               ": sched_setscheduler(SCHED_FIFO) failed: " + std::strerror(errno) +
                               " (needs CAP_SYS_NICE or LimitRTPRIO)");
  }
}

}  // namespace pcc
