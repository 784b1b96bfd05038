#!/usr/bin/env bash
# Installs the Debian 12 packages tilerast builds against, only those that are missing.
# Idempotent: one line when everything is present. Needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  cmake g++ pkg-config
  libglm-dev libtinyobjloader-dev libstb-dev libtbb-dev
  libgtest-dev libbenchmark-dev libcli11-dev
  tmux            # the end-to-end terminal tests run the demo inside tmux
  # Mesa's llvmpipe through EGL (surfaceless): the side-by-side peer benchmark and its agreement
  # test (bench/peer); the build skips them cleanly when these are absent.
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libopengl-dev
)
# Extra groups, on request: TILERAST_EXTRA_PACKAGES="clang gnuplot" bash cmake/install-deps.sh
if [ -n "${TILERAST_EXTRA_PACKAGES:-}" ]; then
  read -r -a extra <<<"$TILERAST_EXTRA_PACKAGES"
  packages+=("${extra[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present" >&2
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
sudo_cmd=()
[ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
