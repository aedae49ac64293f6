#!/usr/bin/env bash
# daemon.local_only in a network namespace of its own, whose only way out is a
# dummy interface with the default route (as a robot PC on a lab network):
# pcc-ikd refuses to start and names the fix; with the LCM group routed through
# loopback it starts; with local_only false it starts and warns.
# Usage: local_only_netns.sh PCC_IKD CONFIG     (exit 77: skipped, no netns here)
set -u
ikd="$1" config="$2"
ns="pccik-test-$$"
ip netns add "$ns" 2>/dev/null || { echo "cannot create a network namespace (not root?): skipped"; exit 77; }
trap 'ip netns del "$ns"' EXIT
# ip netns exec needs a mount namespace over a root that is a mount point (a
# chroot's is not): where it cannot enter, the test cannot run here.
if ! why=$(ip netns exec "$ns" true 2>&1); then
  echo "cannot enter a network namespace here ($why): skipped"; exit 77
fi
# A veth pair with both ends inside the namespace and TEST-NET-2
# (documentation) addresses: nothing leaves the namespace.
ip -n "$ns" link set lo up
ip -n "$ns" link add d0 type veth peer name d1
ip -n "$ns" link set d0 up multicast on
ip -n "$ns" link set d1 up
ip -n "$ns" addr add 198.51.100.2/24 dev d0
ip -n "$ns" route add default via 198.51.100.1 dev d0
url="udpm://239.255.76.67:7732?ttl=0"
fail=0
out=$(ip netns exec "$ns" "$ikd" --config "$config" --lcm-url "$url" 2>&1); rc=$?
if [ $rc = 1 ] && grep -q "goes out through d0" <<<"$out" && grep -q "ip route add 239.255.76.67/32 dev lo" <<<"$out"; then
  echo "ok   refused with the route through d0 (exit 1, the fix named)"
else
  echo "FAIL not refused with the route through d0 (exit $rc): $out"; fail=1
fi
lenient=$(mktemp /tmp/pcc-lenient.XXXXXX.yaml)
sed 's/local_only: true/local_only: false/' "$config" > "$lenient"
grep -q "local_only: false" "$lenient" || { echo "FAIL the config has no 'local_only: true' to turn off"; exit 1; }
out=$(ip netns exec "$ns" timeout --preserve-status -s TERM 1 "$ikd" --config "$lenient" --lcm-url "$url" 2>&1); rc=$?
if [ $rc = 0 ] && grep -q "local_only is false" <<<"$out"; then
  echo "ok   local_only: false starts there, with a warning"
else
  echo "FAIL local_only: false (exit $rc): $out"; fail=1
fi
rm -f "$lenient"
ip -n "$ns" link set lo multicast on
ip -n "$ns" route add 239.255.76.67/32 dev lo
out=$(ip netns exec "$ns" timeout --preserve-status -s TERM 1 "$ikd" --config "$config" --lcm-url "$url" 2>&1); rc=$?
if [ $rc = 0 ] && grep -q "stopped after" <<<"$out"; then
  echo "ok   starts once the group is routed through loopback"
else
  echo "FAIL with the loopback route (exit $rc): $out"; fail=1
fi
exit $fail
