# Sourced by scripts/setup.sh and scripts/test.sh (with ROOT set): every CMake
# build they start (the presets, the Python wheel, the install checks'
# consumers) compiles through ccache when it is installed (setup.sh installs
# it). Paths are made relative to the clone, so a second clone, or the next
# run in a fresh one, reuses what the first compiled. PCC_NO_CCACHE=1: the
# compiler alone (a cold build, as on a machine that never built pcc-ik).
if [ "${PCC_NO_CCACHE:-0}" != 1 ] && command -v ccache >/dev/null 2>&1; then
  export CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache
  export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=true
fi
