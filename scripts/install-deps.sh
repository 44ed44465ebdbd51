#!/usr/bin/env bash
# Installs every Debian 12 package relume builds or tests with. Idempotent: packages that are
# already installed are skipped, and apt is not touched at all when nothing is missing.
set -euo pipefail

required=(
  build-essential cmake pkg-config git
  libopencv-dev libyaml-cpp-dev libeigen3-dev nlohmann-json3-dev libcli11-dev
  libembree-dev libtbb-dev libceres-dev libflann-dev libglm-dev libassimp-dev
  libgtest-dev gnuplot-nox
)
# Optional nodes' packages (V4L2, libcamera, the X11 viewer and the Xvfb its test runs under, the
# ROS 1 bag libraries and the Python ones that write the test bags, Fast DDS and its type
# generator, Open3D for mesh fusion, PCL for point-cloud files): installed when the archive has
# them, never fatal; the build leaves out a node whose package is absent, and its tests skip.
optional=(libv4l-dev libcamera-dev libx11-dev xvfb
  librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libtf2-msgs-dev libtf2-dev
  python3-rosbag python3-sensor-msgs python3-geometry-msgs python3-tf2-msgs
  libfastrtps-dev fastddsgen
  libopen3d-dev libpcl-dev)

missing=()
for p in "${required[@]}" "${optional[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}" >&2
$SUDO apt-get update -q
req_missing=()
for p in "${missing[@]}"; do
  for r in "${required[@]}"; do [ "$p" = "$r" ] && req_missing+=("$p"); done
done
if [ ${#req_missing[@]} -gt 0 ]; then
  $SUDO apt-get install -y -q --no-install-recommends "${req_missing[@]}"
fi
for p in "${optional[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    $SUDO apt-get install -y -q --no-install-recommends "$p" ||
      echo "install-deps: optional package $p is unavailable; its node will not be built" >&2
  fi
done
