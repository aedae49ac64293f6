// Who this daemon is on the bus, and that its bus stays on this host.
#pragma once

#include <pcc/config.hpp>

#include <cstdint>
#include <string>

namespace pcc {

/// A daemon's identity: `id` goes into every configuration_t and status_t (a
/// consumer pins to it), `name` ("host:pid:start_utime") into status_t.
struct Instance {
  std::int64_t id = 0;  // > 0
  std::string name;
};

/// Built once at start-up from the host name, the pid and the start time.
Instance make_instance();

/// With daemon.local_only, a udpm group must be routed through loopback:
/// otherwise LCM joins it on the interface of the default route, and any host
/// on that network can send targets (LCM has no authentication). Throws
/// std::runtime_error naming the route and the one-line fix. memq passes.
void check_local_route(const LcmUrl& url);

/// The interface of the most specific up route to `group` in a
/// /proc/net/route table ("" when none matches).
std::string route_interface(const std::string& group, const std::string& route_table);

}  // namespace pcc
