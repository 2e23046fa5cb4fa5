#!/usr/bin/env bash
# Smoke test of the workstation window: starts `ffp view` under Xvfb (Mesa software GL), drives it
# briefly with xdotool (drag to rotate, refine, MPR, window/level), saves screenshots, and fails if
# the app died or the screen stayed blank.
#
# Needs: xvfb, xdotool, imagemagick, libgl1-mesa-dri (see .ci/run). Usage:
#   scripts/gui_smoke.sh [path/to/ffp] [output dir]
set -euo pipefail
cd "$(dirname "$0")/.."

FFP=${1:-target/debug/ffp}
OUT=${2:-target/gui-smoke}
DISPLAY_NUM=${GUI_SMOKE_DISPLAY:-:99}
mkdir -p "$OUT"

if [[ ! -x "$FFP" ]]; then
    cargo build -p ffp
fi
for tool in Xvfb xdotool import; do
    command -v "$tool" >/dev/null || { echo "gui_smoke: $tool is missing (apt-get install xvfb xdotool imagemagick)"; exit 1; }
done

XVFB_PID=""
APP_PID=""
cleanup() {
    [[ -n "$APP_PID" ]] && kill "$APP_PID" 2>/dev/null || true
    [[ -n "$XVFB_PID" ]] && kill "$XVFB_PID" 2>/dev/null || true
}
trap cleanup EXIT

Xvfb "$DISPLAY_NUM" -screen 0 1280x800x24 -nolisten tcp >"$OUT/xvfb.log" 2>&1 &
XVFB_PID=$!
export DISPLAY=$DISPLAY_NUM
# Software GL is all there is under Xvfb.
export LIBGL_ALWAYS_SOFTWARE=1
for _ in $(seq 50); do
    xdotool getdisplaygeometry >/dev/null 2>&1 && break
    sleep 0.1
done

"$FFP" view phantom:shepp-logan:64 >"$OUT/app.log" 2>&1 &
APP_PID=$!

alive() {
    if ! kill -0 "$APP_PID" 2>/dev/null; then
        echo "gui_smoke: FAIL: the app exited ($1)"
        cat "$OUT/app.log"
        exit 1
    fi
}

# Wait for the window.
WIN=""
for _ in $(seq 100); do
    WIN=$(xdotool search --name "ffp workstation" 2>/dev/null | head -1 || true)
    [[ -n "$WIN" ]] && break
    alive "before its window appeared"
    sleep 0.2
done
[[ -n "$WIN" ]] || { echo "gui_smoke: FAIL: no window"; cat "$OUT/app.log"; exit 1; }
xdotool windowmove "$WIN" 0 0 windowsize "$WIN" 1280 800 2>/dev/null || true
# Without a window manager nothing gives the window keyboard focus: do it, or keys go nowhere.
xdotool windowfocus --sync "$WIN" 2>/dev/null || true
sleep 3
alive "after start"
import -window root "$OUT/projection.png"

# Drag in the projection view to rotate (left button), then let go.
xdotool mousemove 480 400 mousedown 1
for x in $(seq 480 12 600); do xdotool mousemove "$x" 420; sleep 0.03; done
xdotool mouseup 1
sleep 1
alive "after a drag"

# Refine (R), then window/level with the right button.
xdotool key r
sleep 3
alive "after refine"
import -window root "$OUT/refined.png"
xdotool mousemove 300 400 mousedown 3 mousemove 360 380 mouseup 3
sleep 0.5

# MPR (M), scroll a pane, back (M).
xdotool key m
sleep 2
xdotool mousemove 250 200 click 4 click 4 click 5
sleep 1
alive "in MPR"
import -window root "$OUT/mpr.png"
xdotool key m
sleep 0.5
alive "at the end"

# The screen must show something: a blank (one-colour) screenshot means nothing was drawn.
for shot in projection refined mpr; do
    colors=$(convert "$OUT/$shot.png" -format %k info:)
    if (( colors < 16 )); then
        echo "gui_smoke: FAIL: $shot.png has $colors colours (blank window?)"
        exit 1
    fi
done
echo "gui_smoke: ok (screenshots in $OUT)"
