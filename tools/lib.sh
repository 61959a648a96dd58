# Shared by tools/demo and tools/test: install what is missing, configure and build.
# Sourced, not run. Everything is idempotent and quiet when there is nothing to do.

ORTHOCAL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Debian 12 packages the build, tests and benchmarks need.
ORTHOCAL_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libceres-dev libopencv-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev
  pybind11-dev python3-dev python3-numpy
)

# Baselines that only the tests and compare use (tools/test installs them; a test skips with a
# message when one is absent): mrcal and the Python it runs in, PyYAML for the exports' readers,
# PIL as a second EXIF writer, ROS's camera_info parser, Chromium for the report pages, and
# clang-format for the style check (tools/format).
ORTHOCAL_TEST_PACKAGES=(mrcal python3-mrcal python3-opencv python3-yaml python3-pil clang-format
  python3-camera-calibration-parsers chromium)

# orthocal_install_deps [extra packages...]
orthocal_install_deps() {
  local missing=()
  local p
  for p in "${ORTHOCAL_PACKAGES[@]}" "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "orthocal: installing ${missing[*]}" >&2
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
      echo "orthocal: missing packages ${missing[*]}; run as root or install them" >&2
      return 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq >/dev/null
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# orthocal_build <build-dir> [extra cmake args...]
# Builds everything, or only the ninja targets in ORTHOCAL_BUILD_TARGETS (an array) when set:
# tools/demo builds `demo` (the CLI and the Python module), tools/test the rest too.
orthocal_build() {
  local dir="$1"
  shift
  local jobs
  jobs="$(nproc 2>/dev/null || echo 2)"
  local targets=("${ORTHOCAL_BUILD_TARGETS[@]+"${ORTHOCAL_BUILD_TARGETS[@]}"}")
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S "$ORTHOCAL_ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DORTHOCAL_WERROR=ON "$@" >/dev/null
  fi
  # ninja re-runs cmake by itself when a CMakeLists.txt changed.
  if ! ninja -C "$dir" -n "${targets[@]}" 2>/dev/null | grep -q '^ninja: no work to do'; then
    echo "orthocal: building in ${dir#"$ORTHOCAL_ROOT"/}/ (a first build takes a few minutes)" >&2
  fi
  if ! ninja -C "$dir" -j "$jobs" "${targets[@]}" >"$dir/ninja.log" 2>&1; then
    cat "$dir/ninja.log" >&2
    return 1
  fi
}

# orthocal_python_path <build-dir>: makes the Python module in <build-dir>/python importable by
# Debian's python3 (a .pth file in its site folder, as `pip install -e` would), when root and when
# the module was built. Says so once; quiet when it is already so.
orthocal_python_path() {
  local dir="$1" site pth
  ls "$dir"/python/orthocal*.so >/dev/null 2>&1 || return 0
  [ -x /usr/bin/python3 ] && [ "$(id -u)" -eq 0 ] || return 0
  site="$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])' 2>/dev/null)" || return 0
  pth="$site/orthocal.pth"
  if [ "$(cat "$pth" 2>/dev/null)" != "$dir/python" ]; then
    mkdir -p "$site" && echo "$dir/python" >"$pth" &&
      echo "orthocal: /usr/bin/python3 now imports orthocal from ${dir}/python ($pth)" >&2
  fi
  return 0
}
