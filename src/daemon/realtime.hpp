// The real-time settings of daemon.realtime, shared by pcc-ikd and
// pcc-timer-floor (which measures the timer floor under the same ones).
#pragma once

namespace pcc {

/// Applies each setting that is asked for (priority > 0: SCHED_FIFO; cpu >= 0:
/// affinity; lock_memory: mlockall); one that fails throws std::runtime_error
/// naming it, strerror and the capability it needs.
void apply_realtime(int priority, bool lock_memory, int cpu);

}  // namespace pcc
