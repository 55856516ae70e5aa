#!/usr/bin/env bash
# Sets up the machine, builds the icomp command and runs the main job on the built-in example:
# writes the example creature collection (once), inspects it, and runs §4 contour optimization,
# §5.1 common loops and §5.2 joint ARAP refinement with and without §4 (icomp eval), writing a
# distortion heat map per creature.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
launcher=(); command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build/native" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$root/build/native" --target icomp_cli -j "$(nproc)"
icomp="$root/build/native/native_cli/icomp"
out="$root/out"
collection="$out/example-collection" heatmaps="$out/example-heatmaps"
[ -e "$collection/collection.json" ] || "$icomp" example "$collection"
"$icomp" inspect "$collection"
rm -rf "$heatmaps.previous"; [ -d "$heatmaps" ] && mv "$heatmaps" "$heatmaps.previous"
"$icomp" eval "$collection" --heatmap "$heatmaps"
rm -rf "$heatmaps.previous"
cat <<MSG

Done.
  collection  $collection   (meshes, label files, collection.json)
  heat maps   $heatmaps/*.glb   (deformed creatures, per-vertex ARAP distortion as colour; any glTF viewer)
MSG
