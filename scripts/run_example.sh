#!/usr/bin/env bash
# Sets up the machine, builds the icomp command and runs the main job on the built-in example:
# writes the example creature collection (once), inspects it, builds a printable kit from it and
# assembles a random chimera.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
launcher=(); command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build/native" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$root/build/native" --target icomp_cli -j "$(nproc)"
icomp="$root/build/native/native_cli/icomp"
out="$root/out"
collection="$out/example-collection" kit="$out/example-kit" chimera="$out/chimera.glb"
[ -e "$collection/collection.json" ] || "$icomp" example "$collection"
"$icomp" inspect "$collection"
"$icomp" build "$collection" --out "$kit"
"$icomp" assemble "$kit" --random "$(date +%s)" --out "$chimera" --force
cat <<MSG

Done.
  collection  $collection   (meshes, label files, collection.json)
  kit         $kit          (kit.json, report.json, components/*.stl|.glb|.3mf, heatmaps/*.glb)
  chimera     $chimera
View the kit in the browser configurator: scripts/test.sh wasm (once), then
  node web/serve.mjs --mount /kits/=$out   and open  http://127.0.0.1:8080/web/index.html?kit=/kits/example-kit/
or open $chimera in any glTF viewer.
MSG
