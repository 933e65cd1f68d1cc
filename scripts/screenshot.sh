#!/usr/bin/env bash
# Runs the release binary in a real window under Xvfb (software Vulkan) on the bundled tracker
# and camera recording and saves a screenshot of the whole screen:
# `scripts/screenshot.sh [out.png] [seconds to wait]`.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/screenshot.png}
wait=${2:-25}
if [ "$(id -u)" = 0 ] && ! command -v xvfb-run >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb xauth openbox xdotool \
    mesa-vulkan-drivers libvulkan1 imagemagick
fi
cargo build --release
home=$(mktemp -d)
trap 'rm -rf "$home"' EXIT
xvfb-run -a -s "-screen 0 1280x720x24" bash -c "
  export HOME='$home' XDG_RUNTIME_DIR='$home'
  openbox >/dev/null 2>&1 &
  target/release/handeye gui --hand sample_data/tracker_camera/hand.csv \
    --eye sample_data/tracker_camera/eye.csv & pid=\$!
  wid=\$(timeout 90 xdotool search --sync --onlyvisible --name 'handeye: hand-eye calibration' | head -1)
  xdotool windowmove \"\$wid\" 0 0 windowsize \"\$wid\" 1280 720
  sleep $wait
  import -window root '$out'
  kill \$pid
"
echo "wrote $out"
