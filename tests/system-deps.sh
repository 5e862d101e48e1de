#!/bin/sh
# What the tests need beyond pip, installed only when missing (Debian/Ubuntu):
# node + npm (the Khronos glTF validator and three.js under node), Chromium
# (three.js and the editor in a headless browser), EGL + Mesa (headless
# OpenGL of the renderer); then the JavaScript test packages from the lock.
set -eu
cd "$(dirname "$0")"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=""
command -v node >/dev/null 2>&1 || need="$need nodejs"
command -v npm >/dev/null 2>&1 || need="$need npm"
[ -x /usr/bin/chromium ] || need="$need chromium"
if ! ldconfig -p | grep 'libEGL_mesa.so.0' >/dev/null; then
  need="$need libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
fi
if [ -n "$need" ]; then
  $SUDO apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $need
fi
npm ci --prefix js --no-audit --no-fund --loglevel=error
