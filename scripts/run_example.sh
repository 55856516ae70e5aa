#!/usr/bin/env bash
# Sets up the machine, builds the icomp command and runs the main job on the built-in example:
# writes the example creature collection (once), inspects it, builds the kit (§4 contours, §5.1
# common loops, §5.2 joint ARAP refinement, §6 capped components with connectors; STL, 3MF and GLB
# per component, distortion heat maps) and assembles two random chimeras from it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
launcher=(); command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build/native" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$root/build/native" --target icomp_cli -j "$(nproc)"
icomp="$root/build/native/native_cli/icomp"
out="$root/out"
collection="$out/example-collection"
[ -e "$collection/collection.json" ] || "$icomp" example "$collection"
"$icomp" inspect "$collection"
kit="$out/example-kit"
"$icomp" build "$collection" --out "$kit"   # a previous kit there is replaced
for seed in 1 2; do
  "$icomp" assemble "$kit" --random "$seed" --out "$out/chimera-$seed.glb" --force
done
cat <<MSG

Done.
  collection  $collection   (meshes, label files, collection.json)
  kit         $kit   (kit.json, report.json, components/*.stl|.3mf|.glb, heatmaps/*.glb)
  chimeras    $out/chimera-1.glb $out/chimera-2.glb   (any glTF viewer)
  page        node web/serve.mjs --mount /kits/=$out   then open
              http://127.0.0.1:8080/web/index.html?kit=/kits/example-kit/
MSG
