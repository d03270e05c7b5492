#!/usr/bin/env bash
# Installs everything Aria needs on a fresh Debian machine: system packages
# (when run as root) and a virtual environment in .venv with the package.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  libegl1 libegl-mesa0 libgl1-mesa-dri libgl1   # headless OpenGL through EGL (llvmpipe)
  xvfb xauth xdotool                            # a real window in tests
  espeak-ng                                     # phonemes for lyrics other than Italian (run as a program)
  libfluidsynth3 timgm6mb-soundfont             # FluidSynth and a small General MIDI soundfont
)
# a real MIDI system for tests (JACK's dummy driver, no hardware); without
# its recommends, which would pull in the Qt of qjackctl
APT_NO_RECOMMENDS=(jackd2)
installed() {   # "dpkg -s" also answers for a package removed with its config files left
  [ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null)" = "install ok installed" ]
}
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  missing=()
  for p in "${APT_PACKAGES[@]}"; do
    installed "$p" || missing+=("$p")
  done
  bare=()
  for p in "${APT_NO_RECOMMENDS[@]}"; do
    installed "$p" || bare+=("$p")
  done
  if [ $((${#missing[@]} + ${#bare[@]})) -gt 0 ]; then
    apt-get update -qq
  fi
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
  if [ ${#bare[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${bare[@]}" >/dev/null
  fi
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e '.[test,synth]'
