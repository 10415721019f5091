#!/bin/sh
# A real mouse drag of a cloth particle, from the X server: xdotool presses the left button on
# a particle of the paused viewer, moves up in steps and releases; the viewer's own screenshot
# while the button is held is docs/viewer-xdotool-drag.png. Run from the repository root with
# a built `tryon` (TRYON=path, default target/release/tryon) on a display (DISPLAY, e.g. under
# `Xvfb :7 -screen 0 1600x960x24`). The drag starts on particle PARTICLE (default 465, the
# middle of sheet:900, in front), as in the test app_xdotool_drag_moves_the_cloth_under_xvfb in
# tests/gpu.rs, which checks that the particle moved up.
set -eu
TRYON=${TRYON:-target/release/tryon}
tmp=$(mktemp -d)
particle=${PARTICLE:-465}
cat > "$tmp/script.txt" <<SCRIPT
wait-jobs 120
camera front
wait 3
pause
wait 0.5
state $tmp/s0.json $particle
wait 6
screenshot docs/viewer-xdotool-drag.png window
wait 4
state $tmp/s1.json $particle
quit
SCRIPT
TRYON_SCRIPT="$tmp/script.txt" "$TRYON" view --garment sheet:900 &
pid=$!
while [ ! -s "$tmp/s0.json" ]; do sleep 0.2; done
sleep 0.3
# the particle's place in the window, from the state file
xy=$(python3 -c "import json,sys; p=json.load(open('$tmp/s0.json'))['positions'][0]['screen']; print(int(p[0]), int(p[1]))")
x=${xy% *}; y=${xy#* }
win=$(xdotool search --sync --name tryon | head -n 1)
xdotool mousemove --window "$win" "$x" "$y"; sleep 0.4
xdotool mousedown 1
for k in 1 2 3 4 5 6 7 8 9 10 11 12; do
  sleep 0.15
  xdotool mousemove --window "$win" "$x" $((y - 10 * k))
done
sleep 6
xdotool mouseup 1
wait $pid
python3 - "$tmp" <<'PY'
import json, sys
d = sys.argv[1]
a = json.load(open(d + "/s0.json"))["positions"][0]["position"]
b = json.load(open(d + "/s1.json"))["positions"][0]["position"]
print(f"particle moved from {a} to {b} (up {100 * (b[1] - a[1]):.1f} cm)")
PY
