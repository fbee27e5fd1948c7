#!/usr/bin/env bash
# Installs the Debian packages the build and tests need. As root it installs
# what is missing with apt-get; otherwise it names the exact command to run.
#
#   scripts/ensure_deps.sh          what make test, make sim and make bench need
#   scripts/ensure_deps.sh --list   print those package names, one a line
#
# The list is the single source of truth: scripts/check_deps.py (part of
# make test) maps every system file the builds read to its package and fails
# if that package is not on this list (or pulled in by one that is).
set -euo pipefail

packages=(
  cmake ninja-build g++ libgtest-dev             # native build and GoogleTest suites
  gcc-arm-none-eabi binutils-arm-none-eabi       # the Cortex-M3 image and Due type-check
  libnewlib-arm-none-eabi                        # its C library (newlib-nano)
  libstdc++-arm-none-eabi-dev libstdc++-arm-none-eabi-newlib  # its C++ headers (<atomic>, ...) and libstdc++
  clang libclang-rt-14-dev                       # libFuzzer targets (Debian 12's clang is 14)
  python3 python3-venv                           # host tools and Python suites (.venv)
  bossa-cli                                      # bossac: flash.py's command line meets the real tool
)
# make bench (tools/bench.py) needs nothing more: its ARM emulator count
# uses arm-none-eabi-objdump (above); its Python packages are in requirements.txt.

list=0
if [ "${1:-}" = "--list" ]; then
  list=1
  shift
fi
if [ $# -gt 0 ]; then
  echo "ensure_deps: unknown argument '$1' (use no argument or --list)" >&2
  exit 2
fi
if [ $list -eq 1 ]; then
  printf '%s\n' "${packages[@]}"
  exit 0
fi

installed() { [ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null)" = "install ok installed" ]; }

missing=()
for p in "${packages[@]}"; do
  installed "$p" || missing+=("$p")
done
# A python3 of another origin (pyenv, a venv) is fine if it can make a venv.
if python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  kept=()
  for p in "${missing[@]}"; do
    case "$p" in python3|python3-venv) ;; *) kept+=("$p") ;; esac
  done
  missing=("${kept[@]}")
fi

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  echo "ensure_deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "ensure_deps: missing system packages: ${missing[*]}" >&2
  echo "  run: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
