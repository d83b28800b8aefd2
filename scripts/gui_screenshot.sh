#!/usr/bin/env bash
# Screenshots of the desktop window for the README: the Tune and Simulate steps of a session
# made by the headless pipeline, rendered by the release GUI under Xvfb with Mesa's software
# OpenGL (no GPU needed). The window saves its own PNG (egui's screenshot command) and quits.
#
#   scripts/gui_screenshot.sh            # writes docs/gui-tune.png and docs/gui-simulate.png
#
# Needs Xvfb (`apt-get install xvfb`; run as root it installs it) and Mesa's DRI drivers
# (libgl1-mesa-dri). Rerun it after changing the GUI.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v Xvfb >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb libgl1-mesa-dri >/dev/null
  else
    echo "error: Xvfb is needed (apt-get install xvfb)" >&2
    exit 2
  fi
fi

cargo build --release --features gui --locked
bin="${CARGO_TARGET_DIR:-target}/release/softpid"
work="$(mktemp -d)"
trap 'kill "${xvfb_pid:-0}" 2>/dev/null || true; rm -rf "$work"' EXIT

# A session with every step done, from the headless pipeline.
"$bin" run --session-out "$work/session.json" >/dev/null

display=":$((90 + RANDOM % 9))"
Xvfb "$display" -screen 0 1360x900x24 -nolisten tcp &
xvfb_pid=$!
sleep 1
export DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1 WINIT_UNIX_BACKEND=x11
unset WAYLAND_DISPLAY

mkdir -p docs
"$bin" gui "$work/session.json" --step tune --screenshot docs/gui-tune.png --screenshot-delay 2
"$bin" gui "$work/session.json" --step simulate --live --screenshot docs/gui-simulate.png \
  --screenshot-delay 4
ls -l docs/gui-tune.png docs/gui-simulate.png
