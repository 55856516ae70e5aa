#!/usr/bin/env bash
# `icomp assemble KIT --random SEED --json` (reading the kit, placing the chimera, its seam gaps,
# stability and every pair's interference) timed per chimera, as a user or the page's engine pays
# it. #35 asks for at most 1 s on a FourLeg chimera.
# usage: bench/bench_assemble.sh ICOMP KIT_DIR [CHIMERAS]   (prints one JSON object)
set -euo pipefail
icomp=$1 kit=$2 count=${3:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
times=()
for seed in $(seq 1 "$count"); do
  start=$EPOCHREALTIME
  "$icomp" assemble "$kit" --random "$seed" --out "$work/chimera.stl" --force --json > "$work/$seed.json"
  times+=("$start:$EPOCHREALTIME")
done
python3 - "$kit" "$work" "${times[@]}" <<'PY'
import json, statistics, sys
kit, work = sys.argv[1], sys.argv[2]
times = [float(t.split(":")[1]) - float(t.split(":")[0]) for t in sys.argv[3:]]
parts = [len(json.load(open("%s/%d.json" % (work, i + 1)))["placements"]) for i in range(len(times))]
print(json.dumps({"name": "assemble_json", "kit": kit, "chimeras": len(times),
                  "seconds": {"median": statistics.median(times), "max": max(times), "runs": times},
                  "components_per_chimera": statistics.median(parts), "target_seconds": 1.0}))
PY
