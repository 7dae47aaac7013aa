#!/usr/bin/env bash
# Installs every Debian 12 package AVE needs to build, run and test.
# Non-interactive and idempotent: packages already present are left alone.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  # toolchain and test frameworks
  build-essential cmake ninja-build pkg-config git clang libclang-rt-14-dev lld
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  # bottom layer: geodesy, logging, CLI, JSON
  libgeographiclib-dev geographiclib-tools proj-data
  libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev libeigen3-dev
  # world model: OSM, terrain, geometry, glTF
  libosmium2-dev libprotozero-dev libexpat1-dev zlib1g-dev libbz2-dev
  libgdal-dev gdal-bin libgeos-dev libtinygltf-dev libstb-dev
  libcurl4-openssl-dev libssl-dev
  # reference tools the tests compare against
  osmium-tool nodejs
  # photos and the store
  libexiv2-dev libheif-dev libheif-examples libimage-exiftool-perl libsqlite3-dev sqlite3
  # rendering and the viewer: GL through libepoxy, EGL offscreen on Mesa (llvmpipe), GLFW, ImGui,
  # OpenCV image codecs; Xvfb for the window tests
  libepoxy-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgbm1 libglfw3-dev libimgui-dev libopencv-dev
  xvfb xauth
  # the daemon: device backends (HID sensor hubs, USB phones, capture rigs, GNSS), recording
  # compression, the service manager; umockdev and gpsd for the tests at the device boundary
  libhidapi-dev libusb-1.0-0-dev libcamera-dev libgps-dev libzstd-dev liblz4-dev libsystemd-dev
  umockdev libumockdev-dev gpsd systemd udev util-linux
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Some images ship a nodejs that bundles npm; Debian's separate npm package conflicts with it.
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages already installed"
fi

# tools/run_tests.sh reports this in its stage-time table (the README's test command runs both).
mkdir -p build && echo "$SECONDS" >build/.setup-seconds
