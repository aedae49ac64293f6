#include "instance.hpp"

#include "daemon.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <functional>
#include <stdexcept>

namespace pcc {

Instance make_instance() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "unknown-host");
  const std::int64_t start = wall_utime();
  Instance in;
  in.name = std::string(host) + ":" + std::to_string(getpid()) + ":" + std::to_string(start);
  // splitmix64 of the name's hash: well spread, and positive (0 means "not a pcc-ikd").
  std::uint64_t z = std::hash<std::string>{}(in.name) + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  in.id = static_cast<std::int64_t>(z >> 1) | 1;
  return in;
}

std::string route_interface(const std::string& group, const std::string& route_table) {
  in_addr dst{};
  if (inet_pton(AF_INET, group.c_str(), &dst) != 1) return "";
  std::istringstream table(route_table);
  std::string line, best;
  std::getline(table, line);  // the header
  long best_prefix = -1;
  unsigned long best_metric = 0;
  while (std::getline(table, line)) {
    std::istringstream row(line);
    std::string iface;
    unsigned long destination = 0, gateway = 0, flags = 0, refcnt = 0, use = 0, metric = 0, mask = 0;
    row >> iface >> std::hex >> destination >> gateway >> flags >> std::dec >> refcnt >> use >> metric >> std::hex >> mask;
    if (!row || !(flags & 0x1)) continue;  // RTF_UP
    // The kernel's hex words are addresses in network byte order, as dst is.
    if ((dst.s_addr & mask) != (destination & mask)) continue;
    const long prefix = __builtin_popcountl(mask);
    if (prefix > best_prefix || (prefix == best_prefix && metric < best_metric)) {
      best = iface, best_prefix = prefix, best_metric = metric;
    }
  }
  return best;
}

void check_local_route(const LcmUrl& url) {
  if (url.provider != "udpm") return;
  // LCM joins the group on the interface that the route to it names (the
  // main table; /proc/net/route needs no netlink socket, so the unit's
  // RestrictAddressFamilies=AF_INET AF_INET6 holds).
  std::ifstream f("/proc/self/net/route");  // not /proc/net: the unit's ProcSubset=pid hides it
  const std::string table((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string iface = route_interface(url.group, table);
  const std::string fix = "ip link set lo multicast on && ip route add " + url.group + "/32 dev lo";
  if (iface.empty())
    throw std::runtime_error("daemon.local_only: no route to the LCM group " + url.group +
                             "; route it through loopback: " + fix);
  if (iface != "lo")
    throw std::runtime_error("daemon.local_only: the route to the LCM group " + url.group + " goes out through " +
                             iface + ", so other hosts could send targets; route it through loopback: " + fix +
                             " (or set daemon.local_only: false to accept that)");
}

}  // namespace pcc
