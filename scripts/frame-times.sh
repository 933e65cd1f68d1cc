#!/usr/bin/env bash
# Measures how live the window stays on a real-recording size: the release binary under Xvfb
# opens a 1,500-frame recording (synth --real-like), θt is changed twice while the sphere is
# orbited with the mouse, and the app logs every frame interval (HANDEYE_FRAME_LOG). Prints the
# frame intervals while a calculation ran, the longest calculation, and the CPU an idle window
# uses. The numbers go to docs/PERFORMANCE.md; this is a measurement, not a test.
set -euo pipefail
cd "$(dirname "$0")/.."
for tool in xvfb-run openbox xdotool; do
  command -v "$tool" >/dev/null || { echo "frame-times: needs $tool" >&2; exit 1; }
done
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
target/release/handeye synth --real-like --duration 55 --out "$work/rec" >/dev/null
frames=$(($(grep -c . "$work/rec/eye.csv") - 1))
log="$work/frames.csv"
cat >"$work/drive.sh" <<DRIVE
#!/usr/bin/env bash
set -euo pipefail
unset DBUS_SESSION_BUS_ADDRESS
export HOME="$work" XDG_RUNTIME_DIR="$work" HANDEYE_FRAME_LOG="$log"
openbox >/dev/null 2>&1 &
target/release/handeye gui >"$work/app.log" 2>&1 &
app=\$!
wid=\$(timeout 90 xdotool search --sync --onlyvisible --name "handeye: hand-eye calibration" | head -1)
xdotool windowmove "\$wid" 0 0 windowsize "\$wid" 1280 720
xdotool windowactivate --sync "\$wid"
sleep 3
typed() { xdotool key --clearmodifiers "\$1"; sleep 0.5; xdotool key --clearmodifiers ctrl+a
  xdotool type --delay 10 "\$2"; sleep 0.2; xdotool key Return; }
typed ctrl+l "$work/rec/hand.csv"; sleep 1
xdotool key --clearmodifiers ctrl+a; xdotool type --delay 10 "$work/rec/eye.csv"; xdotool key Return
sleep 25
orbit() { xdotool mousemove 660 300 mousedown 1
  for i in \$(seq 1 80); do xdotool mousemove_relative -- 3 1; sleep 0.04; done
  xdotool mouseup 1; }
for theta in 20 8; do typed ctrl+1 "\$theta"; orbit; sleep 12; done
# The same orbit with nothing calculating: what drawing alone costs.
orbit
# Idle: no input for 6 s; the CPU the process uses meanwhile.
xdotool mousemove 1200 700; sleep 2
t0=\$(awk '{print \$14+\$15}' /proc/\$app/stat); sleep 6; t1=\$(awk '{print \$14+\$15}' /proc/\$app/stat)
echo "idle_cpu_percent \$(( (t1 - t0) * 100 / \$(getconf CLK_TCK) / 6 ))" >"$work/idle.txt"
xdotool key --clearmodifiers ctrl+q
for i in \$(seq 1 40); do kill -0 \$app 2>/dev/null || break; sleep 0.5; done
DRIVE
chmod +x "$work/drive.sh"
xvfb-run -a -s "-screen 0 1280x720x24" "$work/drive.sh"
echo "recording: $frames eye frames"
cat "$work/idle.txt"
# Column 1: interval between frames; 2: time the app spent building the frame; 3: whether a
# calculation ran; 4: eframe's CPU time of the previous frame (building, tessellating and
# submitting; the rest of the interval is the GPU, here Mesa's software one); 5: the Table 1
# rows of the current request on screen.
for busy in 1 0; do
  for column in 1 2 4; do
    awk -F, -v c=$column -v b=$busy 'NR > 1 && $3 == b { print $c }' "$log" | sort -n >"$work/sel.txt"
    n=$(wc -l <"$work/sel.txt")
    pick() { sed -n "$(( ($1 * n + 99) / 100 ))p" "$work/sel.txt"; }
    what=$(case $column in 1) echo "frame interval";; 2) echo "frame build time";; *) echo "eframe CPU per frame";; esac)
    when=$([ $busy = 1 ] && echo "while calculating" || echo "with nothing calculating")
    echo "$what $when ($n frames): median $(pick 50) ms, p95 $(pick 95) ms, max $(tail -1 "$work/sel.txt") ms"
  done
done
awk -F, 'NR > 1 && $3 == 1 { busy += $1 } END { printf "time spent calculating (summed frame intervals): %.1f s\n", busy / 1000 }' "$log"
# Each stretch of calculation (the opening, then each θt change): how long until the first
# Table 1 row of the new request was on screen (vq comes first), and until the stretch ended,
# counted from the stretch's first frame (its own interval is idle time before the request).
awk -F, 'function report() {
    if (first < 0) printf "calculation: no row, done after %.2f s\n", t / 1000
    else printf "calculation: first row after %.2f s, all done after %.2f s\n", first / 1000, t / 1000 }
  NR > 1 { if ($3 == 1) { if (!run) { run = 1; t = 0; first = -1 } else t += $1; if ($5 > 0 && first < 0) first = t }
  else if (run) { run = 0; report() } }
  END { if (run) report() }' "$log"
cp "$log" target/frame-times.csv
