#!/usr/bin/env bash
# Sets up the machine, builds the icomp command and runs the main job on the built-in example:
# generates the example creature collection (once) and inspects it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
launcher=(); command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build/native" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$root/build/native" --target icomp_cli -j "$(nproc)"
icomp="$root/build/native/native_cli/icomp"
collection="$root/out/example-collection"
[ -e "$collection/collection.json" ] || "$icomp" example "$collection"
"$icomp" inspect "$collection"
echo "example collection: $collection (meshes + labels + collection.json)"
