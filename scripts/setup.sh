#!/usr/bin/env bash
# Installs everything icomp needs on a fresh Debian 12 machine. Idempotent: when every
# package is present it only checks and returns.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
apt_packages=(cmake g++ clang make libeigen3-dev libglm-dev libtinygltf-dev doctest-dev
              nlohmann-json3-dev libstb-dev emscripten nodejs chromium admesh ccache unzip python3)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo_cmd=""; [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get -o DPkg::Lock::Timeout=600 update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ ! -d "$here/node_modules/manifold-3d" ] || [ ! -d "$here/node_modules/three" ] \
   || [ ! -d "$here/node_modules/gltf-validator" ] || [ ! -d "$here/node_modules/playwright-core" ] \
   || [ ! -d "$here/node_modules/fflate" ]; then
  echo "setup: installing npm packages" >&2
  (cd "$here" && npm install --no-audit --no-fund --silent)
fi
