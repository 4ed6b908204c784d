#!/usr/bin/env bash
# Checks the Debian 12 packages vslcuts builds against (and any given as arguments, e.g. clang
# for the sanitizer and fuzz runs of scripts/test.sh). As root it installs what is missing;
# otherwise it prints the exact apt-get line and fails.
set -euo pipefail
pkgs=(build-essential cmake pkg-config libembree-dev libflann-dev liblz4-dev libopenexr-dev libglm-dev
      libtinygltf-dev nlohmann-json3-dev libstb-dev libtbb-dev libcli11-dev libgtest-dev
      libbenchmark-dev pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib "$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
  echo "deps.sh: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
else
  echo "deps.sh: missing Debian packages. Run:" >&2
  echo "  sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
