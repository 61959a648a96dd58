# Shared by tools/demo and tools/test: install what is missing, configure and build.
# Sourced, not run. Everything is idempotent and quiet when there is nothing to do.

ORTHOCAL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Debian 12 packages the build, tests and benchmarks need.
ORTHOCAL_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libceres-dev libopencv-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev
)

# Baselines that only the tests and compare use (tools/test installs them; a test skips with a
# message when one is absent): mrcal and the Python it runs in.
ORTHOCAL_TEST_PACKAGES=(mrcal python3-mrcal python3-opencv python3-numpy)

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
orthocal_build() {
  local dir="$1"
  shift
  local jobs
  jobs="$(nproc 2>/dev/null || echo 2)"
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S "$ORTHOCAL_ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DORTHOCAL_WERROR=ON "$@" >/dev/null
  fi
  # ninja re-runs cmake by itself when a CMakeLists.txt changed.
  if ! ninja -C "$dir" -n 2>/dev/null | grep -q '^ninja: no work to do'; then
    echo "orthocal: building in ${dir#"$ORTHOCAL_ROOT"/}/ (a first build takes a few minutes)" >&2
  fi
  if ! ninja -C "$dir" -j "$jobs" >"$dir/ninja.log" 2>&1; then
    cat "$dir/ninja.log" >&2
    return 1
  fi
}
