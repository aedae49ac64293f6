#!/usr/bin/env bash
# The README's set-up from zero: each README command in a bare Debian 12 of
# its own (debootstrap's minbase: no compiler, no Python, no CMake), with a
# clone of this repository's HEAD and nothing beside the clone, run as root in
# a clean environment. A maintainer's check, not part of the test command (all
# of it, with --test, takes about 26 minutes on 2 cores): it proves that
# scripts/main.sh and scripts/test.sh each install everything they need, and
# that the main job runs again on what the first run left; and that the .deb
# installs with apt on a bare system and runs there.
# Usage: scripts/from_zero.sh [--test | --deb FILE] [DIR]
#   DIR: where the bare systems go (default /var/tmp/pcc-ik-bare, made anew)
#   --test: also scripts/test.sh, in a second bare system, then `apt install`
#           of the .deb that it built, in a third
#   --deb FILE: only the last: FILE installed with apt in a bare system
# Needs root, and network access to deb.debian.org and PyPI; installs debootstrap.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { echo "from_zero.sh: $1 (usage: scripts/from_zero.sh [--test | --deb FILE] [DIR])" >&2; exit 2; }
RUN_TESTS=0 DEB=""
if [ "${1:-}" = --test ]; then RUN_TESTS=1; shift; fi
if [ "${1:-}" = --deb ]; then
  [ $# -ge 2 ] && [ -f "$2" ] || usage "--deb needs a .deb file"
  DEB="$(realpath "$2")"
  shift 2
fi
case "${1:-}" in -*) usage "unknown option '$1'" ;; esac
[ $# -le 1 ] || usage "one DIR at most"
DIR="${1:-/var/tmp/pcc-ik-bare}"
[ "$(id -u)" -eq 0 ] || { echo "from_zero.sh: needs root (debootstrap, chroot)" >&2; exit 2; }
command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null

MOUNTED=()
cleanup() { for r in "${MOUNTED[@]}"; do umount -R "$r" 2>/dev/null || true; done; }
trap cleanup EXIT

# make_bare NAME [noclone]: a fresh minbase Debian 12 in DIR/NAME with the
# clone in /root/src/pcc-ik (none with noclone).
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
  [ "${2:-}" = noclone ] && return
  mkdir -p "$r/root/src"
  git clone -q "$ROOT" "$r/root/src/pcc-ik"
  echo "[from-zero] clone of $(git -C "$ROOT" rev-parse --short HEAD) in $r/root/src/pcc-ik (nothing beside it)"
}

# in_bare NAME COMMAND: COMMAND as root in bare system NAME, in an empty environment.
in_bare() {
  chroot "$DIR/$1" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 TERM=dumb /bin/bash -c "$2"
}

status=0
# run NAME COMMAND: COMMAND in the clone of bare system NAME.
run() {
  local t0=$SECONDS
  echo "[from-zero] $1: $2"
  if in_bare "$1" "cd /root/src/pcc-ik && $2"; then
    echo "[from-zero] $1: $2: passed in $((SECONDS - t0)) s"
  else
    echo "[from-zero] $1: $2: FAILED after $((SECONDS - t0)) s"
    status=1
  fi
}

# deb_check FILE: FILE installed with apt (its Depends from Debian) in a bare
# system without the clone, then what a user runs first: the CLI, the
# configuration check, and the daemon for a second on the conffile.
deb_check() {
  make_bare deb noclone
  cp "$1" "$DIR/deb/root/"
  local t0=$SECONDS deb="/root/$(basename "$1")"
  echo "[from-zero] deb: apt-get install $deb"
  local fk='{"segments": [{"theta": 0.3, "phi": 0.1, "length": 0.12}, {"theta": 0.2, "phi": -1.0, "length": 0.12}, {"theta": 0.1, "phi": 2.0, "length": 0.09}]}'
  if in_bare deb "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $deb >/dev/null &&
      pcc-ik --version && echo '$fk' | pcc-ik fk | grep -q '\"position\"' &&
      pcc-ikd --config /etc/pcc-ik/pcc-ik.yaml --check-config >/dev/null &&
      timeout --preserve-status -s TERM 1 pcc-ikd --config /etc/pcc-ik/pcc-ik.yaml --lcm-url memq:// 2>&1 | grep 'stopped after'"; then
    echo "[from-zero] deb: installed with apt, pcc-ik fk, pcc-ikd --check-config and a run on the conffile: passed in $((SECONDS - t0)) s"
  else
    echo "[from-zero] deb: FAILED after $((SECONDS - t0)) s"
    status=1
  fi
}

if [ -n "$DEB" ]; then
  deb_check "$DEB"
  exit $status
fi
make_bare main
run main "bash scripts/main.sh"
run main "bash scripts/main.sh"  # again, on what the first run installed and built
if ((RUN_TESTS)); then
  make_bare test
  run test "bash scripts/test.sh"
  built=("$DIR"/test/root/src/pcc-ik/build/package/*.deb)
  if [ -f "${built[0]}" ]; then deb_check "${built[0]}"; else echo "[from-zero] deb: test.sh built no .deb"; status=1; fi
fi
exit $status
