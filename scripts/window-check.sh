#!/usr/bin/env bash
# Drives the release binary in a real window under Xvfb, as a technician would with no file
# dialog (no desktop portal): start, open a recording by typed paths, change θt and the codebook
# size, export by a typed path, quit; then checks the exported JSON against the inputs and the
# typed parameters. Screenshots of every step go to target/window-check/.
# `.ci/run` runs it; `scripts/window-check.sh` alone works too.
set -euo pipefail
cd "$(dirname "$0")/.."

need="xvfb-run xauth openbox xdotool import"
missing=""
for tool in $need; do command -v "$tool" >/dev/null 2>&1 || missing="$missing $tool"; done
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb xauth openbox xdotool \
      imagemagick mesa-vulkan-drivers libvulkan1 >/dev/null
  else
    echo "window-check: missing$missing (apt-get install xvfb xauth openbox xdotool imagemagick)" >&2
    exit 1
  fi
fi

cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
shots=target/window-check
rm -rf "$shots" && mkdir -p "$shots"
# A folder with a space, as users have: typed paths must survive it.
rec="$work/run 1"
mkdir -p "$rec" "$work/home" "$work/runtime"
chmod 700 "$work/runtime"
cp sample_data/tracker_camera/hand.csv sample_data/tracker_camera/eye.csv "$rec/"
out="$rec/result.json"

cat >"$work/drive.sh" <<DRIVE
#!/usr/bin/env bash
set -euo pipefail
say() { echo "window-check: \$*"; }
shot() { import -window root "$shots/\$1.png"; }
# No session bus, no portal: the app must offer its path field.
unset DBUS_SESSION_BUS_ADDRESS
export HOME="$work/home" XDG_DATA_HOME="$work/home/.local/share" XDG_CONFIG_HOME="$work/home/.config"
export XDG_RUNTIME_DIR="$work/runtime"
openbox >/dev/null 2>&1 &
target/release/handeye gui >"$work/app.log" 2>&1 &
app=\$!
wid=\$(timeout 90 xdotool search --sync --onlyvisible --name "handeye: hand-eye calibration" | head -1)
[ -n "\$wid" ] || { say "no window appeared"; cat "$work/app.log"; exit 1; }
xdotool windowmove "\$wid" 0 0 windowsize "\$wid" 1280 720
xdotool windowactivate --sync "\$wid"
sleep 4
shot 1-start
typed() { # keys to open the field, then the text, then Enter
  xdotool key --clearmodifiers "\$1"; sleep 0.7
  xdotool key --clearmodifiers ctrl+a; xdotool type --delay 12 "\$2"; sleep 0.3
  xdotool key Return; sleep 1
}
typed ctrl+l "$rec/hand.csv"
shot 2-hand-opened
# The field asks for the eye poses next, by itself.
xdotool key --clearmodifiers ctrl+a; xdotool type --delay 12 "$rec/eye.csv"; sleep 0.3
xdotool key Return
sleep 8
shot 3-recording
typed ctrl+1 "12.5"
typed ctrl+2 "80"
sleep 5
shot 4-parameters
for attempt in \$(seq 1 30); do
  typed ctrl+shift+s "$out"
  [ -s "$out" ] && break
  sleep 2
done
shot 5-exported
[ -s "$out" ] || { say "no export after 30 attempts"; cat "$work/app.log"; exit 1; }
xdotool key --clearmodifiers ctrl+q
for i in \$(seq 1 40); do kill -0 \$app 2>/dev/null || break; sleep 0.5; done
if kill -0 \$app 2>/dev/null; then say "Ctrl+Q did not quit"; kill \$app; exit 1; fi
wait \$app || { say "the app exited with an error"; cat "$work/app.log"; exit 1; }
DRIVE
chmod +x "$work/drive.sh"
xvfb-run -a -s "-screen 0 1280x720x24" "$work/drive.sh"

# The export: the typed parameters, the typed files by their SHA-256, a finite X.
fail() { echo "window-check: $*" >&2; cat "$out" >&2; exit 1; }
grep -q '"theta_t_deg": 12.5,' "$out" || fail "θt 12.5 is not in the export"
grep -q '"codebook": 80,' "$out" || fail "codebook 80 is not in the export"
grep -qE '"used": 80,?$' "$out" || fail "the export did not use 80 motions"
grep -qE '"time_offset": "auto",?$' "$out" || fail "the two clocks' offset was not estimated"
for file in hand eye; do
  sum=$(sha256sum "$rec/$file.csv" | cut -d' ' -f1)
  grep -q "\"sha256\": \"$sum\"" "$out" || fail "$file.csv's SHA-256 is not in the export"
  grep -q "\"path\": \".*run 1/$file.csv\"" "$out" || fail "$file.csv is not named in the export"
done
grep -q '"gripper_from_camera"' "$out" || fail "no gripper_from_camera in the export"
if grep -qiE '(nan|inf)[^o]' "$out"; then fail "a number in the export is not finite"; fi
echo "window-check: passed (screenshots in $shots/)"
