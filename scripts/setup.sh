#!/usr/bin/env bash
# Idempotent set-up shared by scripts/main.sh and scripts/test.sh:
# installs missing Debian packages, creates .venv with pinned Python packages,
# then configures and builds the requested CMake preset.
# Usage: scripts/setup.sh [--packages-only] [preset [target...]]   (default
#   preset: release; targets: build only these, e.g. the main job's pcc-ik and
#   pcc-ikd; --packages-only: install what is missing, build nothing)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PACKAGES_ONLY=0
if [ "${1:-}" = --packages-only ]; then PACKAGES_ONLY=1; shift; fi  # what is installed, no build
PRESET="${1:-release}"
TARGETS=("${@:2}")

# dpkg-dev and file: cpack's dpkg-shlibdeps, and the file utility CPackDeb
# runs to find the ELF files (a bare Debian has neither); systemd:
# systemd-analyze for the unit checks; default-jdk-headless: the Java types
# jar for lcm-spy and its decode test.
APT_PACKAGES=(build-essential cmake ninja-build pkg-config python3-venv
              libeigen3-dev libyaml-cpp-dev libgtest-dev libbenchmark-dev nlohmann-json3-dev
              dpkg-dev file systemd default-jdk-headless iproute2)
# python3-dev: the headers that the pcc_ik module (python/) builds against.
# libclang-rt-14-dev: LLVM's FuzzedDataProvider.h, for the fuzz corpus replay
# tests of the release and sanitizer builds. The fuzz preset builds with clang
# and links libFuzzer (clang's runtime).
APT_PACKAGES+=(python3-dev libclang-rt-14-dev)
# ccache: rebuilds in a fresh clone reuse what an earlier one compiled (scripts/ccache_env.sh).
APT_PACKAGES+=(ccache)
if [ "$PRESET" = fuzz ]; then APT_PACKAGES+=(clang); fi
# The test command (PCC_TEST_DEPS=1) also needs a real browser for the test of
# `pcc-replay view --web` (Playwright drives Debian's chromium; no download).
if [ "${PCC_TEST_DEPS:-0}" = 1 ]; then APT_PACKAGES+=(chromium fonts-liberation); fi

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Python: the project's own virtual environment, pinned (LCM 1.5.3 ships liblcm,
# headers, lcm-gen and its CMake package inside the wheel).
PY="${PYTHON:-python3}"
if [ ! -x "$ROOT/.venv/bin/python" ]; then
  echo "[setup] creating .venv"
  "$PY" -m venv "$ROOT/.venv" || { rm -rf "$ROOT/.venv"; exit 1; }
fi
REQ="$ROOT/tools/requirements.txt"
STAMP="$ROOT/.venv/.requirements.sha256"
if [ ! -f "$STAMP" ] || ! sha256sum --status -c "$STAMP" 2>/dev/null; then
  echo "[setup] installing Python requirements and the pcc-replay package (tools/)"
  "$ROOT/.venv/bin/python" -m pip install -q --disable-pip-version-check -r "$REQ"
  "$ROOT/.venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps -e "$ROOT/tools"
  sha256sum "$REQ" "$ROOT/tools/pyproject.toml" > "$STAMP"
fi

# pcc-ikd refuses (daemon.local_only, the default) an LCM group whose route
# leaves this host; the demo, the tests and a robot PC route it through loopback.
LCM_GROUP=239.255.76.67
if ! ip route get "$LCM_GROUP" 2>/dev/null | grep -q " dev lo "; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "[setup] routing the LCM multicast group $LCM_GROUP through loopback (ip route add $LCM_GROUP/32 dev lo)"
    ip link set lo multicast on
    ip route replace "$LCM_GROUP/32" dev lo
  else
    echo "[setup] WARNING: $LCM_GROUP is not routed through loopback; as root: ip link set lo multicast on && ip route add $LCM_GROUP/32 dev lo" >&2
  fi
fi

cd "$ROOT"
if [ "$PACKAGES_ONLY" = 1 ]; then exit 0; fi
source "$ROOT/scripts/ccache_env.sh"
cmake --preset "$PRESET" >/dev/null
if ((${#TARGETS[@]})); then
  cmake --build --preset "$PRESET" -j"$(nproc)" --target "${TARGETS[@]}"
else
  cmake --build --preset "$PRESET" -j"$(nproc)"
fi
