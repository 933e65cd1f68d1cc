#!/usr/bin/env bash
# Runs the release binary in a real window under Xvfb (software Vulkan) and saves a
# screenshot of the whole screen: `scripts/screenshot.sh [out.png] [seconds to wait]`.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/screenshot.png}
wait=${2:-10}
if [ "$(id -u)" = 0 ] && ! command -v xvfb-run >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb xauth mesa-vulkan-drivers libvulkan1 imagemagick
fi
cargo build --release
xvfb-run -a -s "-screen 0 1400x900x24" bash -c "
  target/release/handeye gui & pid=\$!
  sleep $wait
  import -window root '$out'
  kill \$pid
"
echo "wrote $out"
