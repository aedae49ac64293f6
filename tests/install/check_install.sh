#!/usr/bin/env bash
# Installed, not just built. Checks, in order:
#  1. `cmake --install` into a scratch prefix: the layout, and with the clone
#     hidden (a private mount namespace puts an empty tmpfs over it, so the
#     build tree and .venv are gone): pcc-ik and pcc-ikd run, the consumer
#     project and examples/send_target.cpp build against the prefix with
#     find_package(pcc_ik), the consumer runs, and send_target gets an OK
#     answer from the installed pcc-ikd over LCM.
#  2. The same consumer built with add_subdirectory() of the source tree.
#  3. The installed systemd unit: systemd-analyze verify, and the exposure
#     score of systemd-analyze security --offline=yes at most PCC_MAX_EXPOSURE.
#  4. The .deb (`package` preset, cpack -G DEB): name, Depends, conffiles,
#     layout; unpacked with dpkg-deb -x into a scratch root, with the clone
#     hidden: pcc-ikd --check-config, pcc-ik fk, and the unit's own
#     ExecStartPre and ExecStart lines (paths moved into the scratch root),
#     which start a daemon that answers send_target.
# Usage: tests/install/check_install.sh [BUILD_DIR]   (default build/release)
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD="${1:-$ROOT/build/release}"
MAX_EXPOSURE="${PCC_MAX_EXPOSURE:-2.0}"
URL="udpm://239.255.76.67:$((7693 + ${PCC_TEST_PORT_OFFSET:-0}))?ttl=0"  # a port of its own (moved per run: scripts/test.sh)
WORK="$(mktemp -d /tmp/pcc-install.XXXXXX)"
P="$WORK/prefix" R="$WORK/debroot"
passed=0 failed=0
ok() { echo "ok   $*"; passed=$((passed + 1)); }
bad() { echo "FAIL $*"; failed=$((failed + 1)); }
check() { local what="$1"; shift; if "$@" >"$WORK/last.log" 2>&1; then ok "$what"; else bad "$what"; sed 's/^/     | /' "$WORK/last.log" | tail -20; fi; }

# Runs a script with the clone hidden; falls back to a visible clone (and says
# so) where no mount namespace can be made (not root).
HIDE=1
unshare -m --propagation private true 2>/dev/null || HIDE=0
[ "$HIDE" = 1 ] || echo "NOTE: cannot make a mount namespace (not root?): the clone stays visible"
hidden() {
  if [ "$HIDE" = 1 ]; then
    unshare -m --propagation private bash -c 'mount -t tmpfs tmpfs "$1" && test ! -e "$1/CMakeLists.txt" && shift && exec bash "$@"' _ "$ROOT" "$@"
  else
    bash "$@"
  fi
}
# Starts pcc-ikd (the given command line) in the background, waits until
# send_target gets an OK answer, stops it with SIGTERM and expects exit 0.
cat > "$WORK/serve_and_ask.sh" <<'INNER'
set -u
client="$1"; shift
"$@" 2>"$WORK_DIR/daemon.log" & pid=$!
rc=1
# --enable: the installed /etc config has daemon.require_enable on.
for _ in 1 2 3; do "$client" "$URL" --enable && { rc=0; break; }; done
kill -TERM $pid; wait $pid; drc=$?
cat "$WORK_DIR/daemon.log"
[ $rc = 0 ] && [ $drc = 0 ]
INNER
export WORK_DIR="$WORK" URL

echo "== cmake --install $BUILD --prefix $P"
cmake --install "$BUILD" --prefix "$P" >"$WORK/install.log" || { cat "$WORK/install.log"; exit 1; }
layout_ok() {
  local f
  for f in bin/pcc-ik bin/pcc-ikd lib/libpcc_kinematics.a lib/libpcc_solver.a lib/libpcc_config.a lib/pcc-ik/liblcm.so.1 \
           include/pcc/solver.hpp include/pcc/configuration_t.hpp include/pcc-ik/lcm/lcm-cpp.hpp \
           share/pcc-ik/lcmtypes/pcc_target_pose_t.lcm share/pcc-ik/config/default.yaml etc/pcc-ik/pcc-ik.yaml \
           lib/systemd/system/pcc-ikd.service share/java/pcc_lcmtypes.jar lib/cmake/pcc_ik/pcc_ikConfig.cmake \
           lib/cmake/pcc_ik/pcc_ikConfigVersion.cmake lib/cmake/pcc_ik/pcc_ikTargets.cmake share/doc/pcc-ik/LICENSE; do
    [ -e "$1/$f" ] || { echo "missing: $f"; return 1; }
  done
  ! readelf -d "$1/bin/pcc-ikd" | grep -E 'R(UN)?PATH' | grep -q "$ROOT" || { echo "RPATH names the clone"; return 1; }
}
check "install layout (binaries, libraries, headers, .lcm, config, unit, jar, CMake package; no RPATH into the clone)" layout_ok "$P"
mkdir -p "$WORK/src" && cp -r "$ROOT/examples/consumer" "$ROOT/examples/send_target.cpp" "$WORK/src/"
# The README's C++ example, as printed there, reading the prefix's configuration.
sed -n '/^```cpp$/,/^```$/p' "$ROOT/README.md" | sed '1d;$d' | sed "s|/etc/pcc-ik/pcc-ik.yaml|$P/etc/pcc-ik/pcc-ik.yaml|" > "$WORK/src/readme_example.cpp"
cat > "$WORK/prefix_checks.sh" <<INNER
set -eu
"$P/bin/pcc-ik" --version
"$P/bin/pcc-ikd" --version
echo '{"segments": [{"theta": 0.3, "phi": 0.1, "length": 0.12}]}' | "$P/bin/pcc-ik" fk | grep -q '"position"'
"$P/bin/pcc-ikd" --config "$P/etc/pcc-ik/pcc-ik.yaml" --check-config
cmake -S "$WORK/src/consumer" -B "$WORK/consumer-build" -G Ninja -DCMAKE_PREFIX_PATH="$P" >/dev/null
cmake --build "$WORK/consumer-build"
"$WORK/consumer-build/consumer" "$P/share/pcc-ik/config/default.yaml"
c++ -std=c++17 -I"$P/include" -I/usr/include/eigen3 "$WORK/src/readme_example.cpp" -o "$WORK/readme_example" \
    "$P/lib/libpcc_config.a" "$P/lib/libpcc_solver.a" "$P/lib/libpcc_kinematics.a" -lyaml-cpp
test "\$("$WORK/readme_example" | wc -l)" = 3
bash "$WORK/serve_and_ask.sh" "$WORK/consumer-build/send_target" "$P/bin/pcc-ikd" --config "$P/etc/pcc-ik/pcc-ik.yaml" --lcm-url "$URL"
INNER
check "installed prefix with the clone hidden: binaries run, consumer and send_target build with find_package(pcc_ik) and run, the README example builds and runs, send_target answered OK" hidden "$WORK/prefix_checks.sh"

subproject() {
  cmake -S "$ROOT/examples/consumer" -B "$WORK/subproject-build" -G Ninja -DPCC_IK_SOURCE_DIR="$ROOT" >/dev/null &&
  cmake --build "$WORK/subproject-build" -j"$(nproc)" && "$WORK/subproject-build/consumer" "$ROOT/config/default.yaml"
}
check "consumer built with add_subdirectory() of the source tree (pcc:: ALIAS targets)" subproject

UNIT="$P/lib/systemd/system/pcc-ikd.service"
check "systemd-analyze verify pcc-ikd.service" systemd-analyze verify "$UNIT"
exposure_ok() {
  local score
  systemd-analyze security --offline=yes "$UNIT" > "$WORK/security.txt" 2>&1
  score=$(sed -n 's/.*Overall exposure level for pcc-ikd.service: \([0-9.]*\).*/\1/p' "$WORK/security.txt")
  echo "exposure $score (at most $MAX_EXPOSURE)"
  [ -n "$score" ] && awk -v s="$score" -v m="$MAX_EXPOSURE" 'BEGIN { exit !(s <= m) }'
}
check "systemd-analyze security --offline=yes: exposure at most $MAX_EXPOSURE" exposure_ok
grep -h "exposure" "$WORK/last.log" || true

echo "== Debian package (preset 'package')"
deb_build() {
  cd "$ROOT" && cmake --preset package >/dev/null && cmake --build --preset package -j"$(nproc)" >/dev/null &&
  (cd "$ROOT/build/package" && rm -f ./*.deb && cpack -G DEB >/dev/null)
}
check "cpack -G DEB" deb_build
VERSION=$(sed -n 's/^project(pcc_ik VERSION \([0-9.]*\).*/\1/p' "$ROOT/CMakeLists.txt")
DEB="$ROOT/build/package/pcc-ik_${VERSION}_amd64.deb"
deb_meta_ok() {
  [ -f "$DEB" ] || { echo "no $DEB"; ls "$ROOT/build/package"/*.deb; return 1; }
  local dep; dep=$(dpkg-deb -f "$DEB" Depends); echo "Depends: $dep"
  for d in libc6 libstdc++6 libyaml-cpp0.7 libglib2.0-0; do [[ "$dep" == *"$d"* ]] || { echo "Depends lacks $d"; return 1; }; done
  dpkg-deb --ctrl-tarfile "$DEB" | tar -xO ./conffiles | grep -qx /etc/pcc-ik/pcc-ik.yaml || { echo "no conffile"; return 1; }
  rm -rf "$R" && dpkg-deb -x "$DEB" "$R"
  local f
  for f in usr/bin/pcc-ik usr/bin/pcc-ikd lib/systemd/system/pcc-ikd.service etc/pcc-ik/pcc-ik.yaml \
           usr/share/java/pcc_lcmtypes.jar usr/include/pcc/solver.hpp usr/share/pcc-ik/lcmtypes/pcc_status_t.lcm; do
    [ -e "$R/$f" ] || { echo "missing in the .deb: $f"; return 1; }
  done
  ls "$R"/usr/lib/*/cmake/pcc_ik/pcc_ikConfig.cmake "$R"/usr/lib/*/pcc-ik/liblcm.so.1
  grep -q "^ExecStart=/usr/bin/pcc-ikd --config /etc/pcc-ik/pcc-ik.yaml$" "$R/lib/systemd/system/pcc-ikd.service" &&
  grep -q "^  require_enable: true" "$R/etc/pcc-ik/pcc-ik.yaml" &&
  # The docs the README links to, and the man pages.
  for f in $(grep -oE '\(docs/[a-z_]+\.(md|png)\)' "$ROOT/README.md" | tr -d '()' | sort -u); do
    [ -f "$R/usr/share/doc/pcc-ik/$f" ] || { echo "the README links to $f, which the .deb lacks"; return 1; }
  done &&
  grep -q "require_enable" "$R/usr/share/man/man1/pcc-ikd.1" && grep -q "workspace" "$R/usr/share/man/man1/pcc-ik.1"
}
check "$(basename "$DEB"): Depends, conffile /etc/pcc-ik/pcc-ik.yaml (require_enable on), /usr/bin, /lib/systemd/system, headers, CMake package, .lcm, jar, the README's docs, man pages" deb_meta_ok
# The unit's own command lines, with the paths moved into the scratch root.
unit_cmd() { sed -n "s/^$1=//p" "$R/lib/systemd/system/pcc-ikd.service" | sed "s| /etc/| $R/etc/|g; s|^/usr/|$R/usr/|"; }
cat > "$WORK/deb_checks.sh" <<INNER
set -eu
"$R/usr/bin/pcc-ikd" --config "$R/etc/pcc-ik/pcc-ik.yaml" --check-config
echo '{"segments": [{"theta": 0.3, "phi": 0.1, "length": 0.12}]}' | "$R/usr/bin/pcc-ik" fk | grep -q '"position"'
$(unit_cmd ExecStartPre)
LCM_DEFAULT_URL="$URL" bash "$WORK/serve_and_ask.sh" "$WORK/consumer-build/send_target" $(unit_cmd ExecStart)
INNER
check "unpacked .deb with the clone hidden: pcc-ikd --check-config, pcc-ik fk, the unit's ExecStartPre and ExecStart (answers send_target)" hidden "$WORK/deb_checks.sh"

echo "install checks: $passed passed, $failed failed"
[ "$failed" = 0 ] && rm -rf "$WORK"
[ "$failed" = 0 ]
