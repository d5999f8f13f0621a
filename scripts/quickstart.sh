#!/usr/bin/env bash
# Twinguard set-up and the two quick-start jobs, for a Debian 12 machine.
#
#   bash scripts/quickstart.sh run [SCENE.lua] [twinguard options]   set up, build, run a scene
#   bash scripts/quickstart.sh test                                  set up, build, run the tests
#                                                                    (then again under ASan and
#                                                                    UBSan, and the fuzz smoke check)
#   bash scripts/quickstart.sh setup                                 only install and build
#
# Installs the Debian packages the project needs when some are missing (needs root then),
# configures build/ with CMake and builds it. Idempotent and quiet when everything is there.
# Environment: BUILD_DIR (default build), BUILD_TYPE (default Release), JOBS (default nproc),
# SANITIZE=1 for the ASan+UBSan build (in build-asan unless BUILD_DIR is set), FUZZ=0 to skip
# the sanitized suite and the fuzz smoke check after the tests.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"

packages=(
  build-essential cmake pkg-config ccache
  libbullet-dev libeigen3-dev liburdfdom-dev libtinyxml-dev libassimp-dev liblua5.4-dev libedit-dev
  libpcl-dev libqhull-dev libopencv-dev libpng-dev
  libegl-dev libgl-dev libegl1-mesa-dev libgl1-mesa-dri
  libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libfcl-dev libnlopt-dev
  libopenmpi-dev openmpi-bin
  libcpp-httplib-dev chromium chromium-driver python3-selenium
  clang libclang-rt-14-dev
)

install_missing() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    echo "twinguard setup: missing Debian packages: ${missing[*]}" >&2
    echo "twinguard setup: run as root, or: sudo apt-get install -y ${missing[*]}" >&2
    exit 2
  fi
  echo "twinguard setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" > /tmp/twinguard-apt.log 2>&1 || {
    tail -n 30 /tmp/twinguard-apt.log >&2
    echo "twinguard setup: apt-get install failed (full log: /tmp/twinguard-apt.log)" >&2
    exit 2
  }
}

build() {
  local sanitize=OFF dir=${BUILD_DIR:-build}
  if [ "${SANITIZE:-0}" = 1 ]; then
    sanitize=ON
    dir=${BUILD_DIR:-build-asan}
  fi
  local jobs=${JOBS:-$(nproc)}
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" -DTWINGUARD_SANITIZE=$sanitize > "$dir.configure.log" 2>&1 || {
      cat "$dir.configure.log" >&2
      exit 2
    }
  fi
  cmake --build "$dir" -j "$jobs" > "$dir.build.log" 2>&1 || {
    grep -E "error|Error" "$dir.build.log" | head -n 40 >&2
    echo "twinguard setup: build failed (full log: $dir.build.log)" >&2
    exit 2
  }
  BUILT_DIR=$dir
}

cmd=${1:-run}
[ $# -gt 0 ] && shift
case "$cmd" in
  setup)
    install_missing
    build
    echo "twinguard setup: built $BUILT_DIR/twinguard"
    ;;
  run)
    install_missing
    build
    exec "$BUILT_DIR/twinguard" run "$@"
    ;;
  test)
    install_missing
    build
    (cd "$BUILT_DIR" && ctest --output-on-failure -j "${JOBS:-$(nproc)}" "$@")
    # Then, in a Clang build with ASan and UBSan (build-fuzz; FUZZ=0 skips both): the unit suite
    # again under the sanitizers, and the fuzz targets' smoke check, a fixed number of
    # executions each (docs/reliability.md says what they cost).
    if [ "${FUZZ:-1}" = 1 ]; then
      bash scripts/fuzz.sh --suite
      bash scripts/fuzz.sh --smoke
    fi
    ;;
  *)
    echo "usage: bash scripts/quickstart.sh run|test|setup [args]" >&2
    exit 2
    ;;
esac
