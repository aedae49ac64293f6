#!/usr/bin/env bash
# The README's set-up from zero: each README command in a bare Debian 12 of
# its own (debootstrap's minbase: no compiler, no Python, no CMake), with a
# clone of this repository's HEAD and nothing beside the clone, run as root in
# a clean environment. A maintainer's check, not part of the test command (the
# test command from nothing takes about 30 minutes on 2 cores): it proves that
# scripts/main.sh and scripts/test.sh each install everything they need, and
# that the main job runs again on what the first run left.
# Usage: scripts/from_zero.sh [--test] [DIR]
#   DIR: where the bare systems go (default /var/tmp/pcc-ik-bare, made anew)
#   --test: also scripts/test.sh, in a second bare system
# Needs root, and network access to deb.debian.org and PyPI; installs debootstrap.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUN_TESTS=0
if [ "${1:-}" = --test ]; then RUN_TESTS=1; shift; fi
DIR="${1:-/var/tmp/pcc-ik-bare}"
[ "$(id -u)" -eq 0 ] || { echo "from_zero.sh: needs root (debootstrap, chroot)" >&2; exit 2; }
command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null

MOUNTED=()
cleanup() { for r in "${MOUNTED[@]}"; do umount -R "$r" 2>/dev/null || true; done; }
trap cleanup EXIT

# make_bare NAME: a fresh minbase Debian 12 in DIR/NAME with the clone in /root/src/pcc-ik.
make_bare() {
  local r="$DIR/$1"
  if [ -e "$r" ]; then
    umount -R "$r" 2>/dev/null || true
    rm -rf --one-file-system "$r"
  fi
  mkdir -p "$DIR"
  echo "[from-zero] debootstrap bookworm (minbase) into $r"
  debootstrap --variant=minbase bookworm "$r" http://deb.debian.org/debian >"$r.debootstrap.log" 2>&1 ||
    { tail -20 "$r.debootstrap.log" >&2; exit 1; }
  # The root a mount point of its own, as on a machine: unshare's private
  # mount namespaces (the install check hides the clone) and ip netns exec
  # remount it.
  mount --bind "$r" "$r"
  mount -t proc proc "$r/proc"
  mount --rbind /sys "$r/sys"
  mount --rbind /dev "$r/dev"
  MOUNTED+=("$r")
  cp /etc/resolv.conf "$r/etc/resolv.conf"
  # Behind a TLS-inspecting proxy the host's extra CA certificates (and
  # pip's pointer to the bundle) belong to the network, not to the project:
  # without them PyPI is refused. Where the host has none, nothing is copied.
  if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
    echo "[from-zero] trusting the host's extra CA certificates (the network's proxy)"
    mkdir -p "$r/usr/local/share/ca-certificates"
    cp /usr/local/share/ca-certificates/*.crt "$r/usr/local/share/ca-certificates/"
    if [ -f /etc/pip.conf ]; then cp /etc/pip.conf "$r/etc/pip.conf"; fi
    chroot "$r" /bin/sh -c 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq ca-certificates >/dev/null && update-ca-certificates >/dev/null'
  fi
  mkdir -p "$r/root/src"
  git clone -q "$ROOT" "$r/root/src/pcc-ik"
  echo "[from-zero] clone of $(git -C "$ROOT" rev-parse --short HEAD) in $r/root/src/pcc-ik (nothing beside it)"
}

status=0
# run NAME COMMAND: COMMAND in the clone of bare system NAME, clean environment.
run() {
  local t0=$SECONDS
  echo "[from-zero] $1: $2"
  if chroot "$DIR/$1" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 TERM=dumb /bin/bash -c "cd /root/src/pcc-ik && $2"; then
    echo "[from-zero] $1: $2: passed in $((SECONDS - t0)) s"
  else
    echo "[from-zero] $1: $2: FAILED after $((SECONDS - t0)) s"
    status=1
  fi
}

make_bare main
run main "bash scripts/main.sh"
run main "bash scripts/main.sh"  # again, on what the first run installed and built
if ((RUN_TESTS)); then
  make_bare test
  run test "bash scripts/test.sh"
fi
exit $status
