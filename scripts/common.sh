# Shared by scripts/demo and scripts/test: install what is missing, configure, build.
# Idempotent and quiet when everything is already there.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="$ROOT/build"

# Debian 12 packages the build needs. Adding a dependency: add it here and in
# the top-level CMakeLists.txt.
BUILD_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libopencv-dev libceres-dev libtinygltf-dev nlohmann-json3-dev libstb-dev
  libglm-dev libapriltag-dev libosmesa6-dev libcli11-dev libtomlplusplus-dev libpugixml-dev libtbb-dev
  libgtest-dev libgmock-dev libbenchmark-dev ffmpeg libsdl2-dev
)
# What only the tests use: headless Chromium opens report.html; Snakemake runs
# `mocap batch` (slurm-wlm + munge: its test on a real one-node Slurm); Xvfb, xdotool
# and ImageMagick's import drive `mocap play --window`; Blender (with NumPy, which its glTF
# importer and tests/tools/blender_pose.py need) opens a retargeted rig.
TEST_PACKAGES=(chromium snakemake slurm-wlm munge blender python3-numpy xvfb xdotool imagemagick)

log() { printf 'mocap: %s\n' "$*" >&2; }

ensure_packages() {
  local missing=()
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    log "missing packages: ${missing[*]} (run as root, or: sudo apt-get install ${missing[*]})"
    exit 2
  fi
  log "installing ${missing[*]}"
  apt-get update -qq >/dev/null
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# The Khronos glTF validator (npm) that the tests run on our GLB output.
ensure_npm_tools() {
  local dir="$ROOT/tests/tools"
  [ -f "$dir/package.json" ] || return 0
  # Node may come from Debian (nodejs + npm) or elsewhere (nodesource ships npm inside nodejs).
  if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    ensure_packages nodejs npm
  fi
  if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules" ]; then
    log "installing test tools (npm ci in tests/tools)"
    (cd "$dir" && npm ci --silent --no-audit --no-fund >/dev/null)
    touch "$dir/node_modules"
  fi
}

configure_and_build() {
  if [ ! -f "$BUILD/build.ninja" ]; then
    cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_MESSAGE_LOG_LEVEL=WARNING >/dev/null
  fi
  # Two jobs: the machines this runs on have two cores and the test build is large.
  ninja -C "$BUILD" --quiet -j "${MOCAP_JOBS:-2}"
}
