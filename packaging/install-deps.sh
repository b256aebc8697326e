#!/usr/bin/env bash
# Installs every Debian bookworm package HyperServo needs to build, test and run.
# Run as root (or with sudo). Safe to run again.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends \
  build-essential cmake ninja-build pkg-config ccache git ca-certificates \
  libeigen3-dev nlohmann-json3-dev libcli11-dev \
  libbullet-dev \
  libopencv-dev libopencv-contrib-dev \
  libtorch-dev libopenblas0-openmp \
  libosmesa6-dev \
  libapriltag-dev \
  qt6-base-dev qt6-charts-dev libqt6opengl6-dev libgl-dev \
  libgtest-dev libgmock-dev \
  libvisp-dev \
  xvfb xauth libx11-dev libxtst-dev \
  python3 python3-numpy clang-format clang-tidy
