#!/bin/bash
# Installs a built .deb into a fresh Debian bookworm (debootstrap, minbase) and
# runs what a user runs first: `hyperservo eval` on the shipped HPN-NC and the
# headless screenshots of every workbench page. Needs root and the network.
#
#   cd build && cpack -G DEB && sudo ../packaging/check-fresh-install.sh hyperservo_0.1.0_amd64.deb /tmp/freshroot
set -euo pipefail
deb=$(realpath "${1:?usage: check-fresh-install.sh PACKAGE.deb [ROOT_DIR]}")
root=${2:-/tmp/hyperservo-freshroot}

command -v debootstrap >/dev/null || { apt-get update && apt-get install -y debootstrap; }
if [ ! -x "$root/bin/bash" ]; then
  debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian
fi
cp /etc/resolv.conf "$root/etc/resolv.conf"
mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
trap 'umount "$root/proc" || true' EXIT
cp "$deb" "$root/root/hyperservo.deb"

chroot "$root" /bin/bash -euo pipefail -c '
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q /root/hyperservo.deb
  cd /root
  hyperservo eval --object apriltag --controller hpn --model /usr/share/hyperservo/models/apriltag_hpn.hsm \
    --trials 50 --seed 1 --out /root/eval --progress none
  unset DISPLAY
  rm -rf /root/shots
  hyperservo gui --headless --screenshot /root/shots
  for page in annotate servo train robot; do test -s /root/shots/$page.png || { echo "missing $page.png"; exit 1; }; done
  echo "fresh install: eval and headless screenshots work"
'
