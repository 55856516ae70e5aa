#!/usr/bin/env bash
# How a build grows with the collection (issue #36): CPU seconds and peak memory of
#   fourleg       the 13 FourLeg animals of ../shared/data (the reference)
#   creatures_N   a generated collection of N creatures (icomp example --count N), §4 with its
#                 default for large borders (each contour against its 8 most alike)
#   all_pairs_N   the same with the paper's every-pair §4 (--contour-neighbours 0), with --all-pairs
# all in one run, single-threaded, printed as one JSON document with the ratios to fourleg.
# Usage: bench/collection_scale.sh <icomp> <work dir> [--count N] [--all-pairs]
set -euo pipefail
icomp=$1 work=$2; shift 2
count=100 all_pairs=0
while (($#)); do
  case "$1" in
    --count) count=$2; shift 2 ;;
    --all-pairs) all_pairs=1; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="$here/../shared/data/lpsb/FourLeg"
mkdir -p "$work"
measure() {  # name command...: appends {"name", "cpu_s", "wall_s", "peak_mb"} to $work/rows
  local name=$1; shift
  /usr/bin/time -f "%U %S %e %M" -o "$work/$name.time" "$@" > "$work/$name.out" 2> "$work/$name.err" || {
    echo "$name failed:" >&2; tail -5 "$work/$name.err" >&2; exit 1; }
  read -r user sys wall kb < "$work/$name.time"
  local cpu; cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { print u + s }')
  echo "$name $cpu $wall $((kb / 1024))" >> "$work/rows"
  echo "$name: $cpu s CPU, $wall s, $((kb / 1024)) MB" >&2
}
rm -f "$work/rows"
[ -d "$data" ] || { echo "no ../shared/data/lpsb/FourLeg: the reference is missing" >&2; exit 1; }
measure fourleg "$icomp" build "$data" --out "$work/fourleg" --force
rm -rf "$work/creatures"
"$icomp" example "$work/creatures" --count "$count" > /dev/null
measure "creatures_$count" "$icomp" build "$work/creatures" --out "$work/kit_creatures" --force
if ((all_pairs)); then
  measure "all_pairs_$count" "$icomp" build "$work/creatures" --out "$work/kit_all_pairs" --force --contour-neighbours 0
fi
node -e '
  const fs = require("fs");
  const rows = fs.readFileSync(process.argv[1], "utf8").trim().split("\n").map(l => l.split(" "));
  const runs = rows.map(([name, cpu, wall, mb]) => ({name, cpu_s: +cpu, wall_s: +wall, peak_mb: +mb}));
  const ref = runs.find(r => r.name === "fourleg");
  for (const r of runs) r.cpu_ratio_to_fourleg = +(r.cpu_s / ref.cpu_s).toFixed(3);
  const report = name => JSON.parse(fs.readFileSync(process.argv[2] + "/" + name + "/report.json"));
  for (const r of runs) {
    const dir = r.name === "fourleg" ? "fourleg" : r.name.startsWith("creatures") ? "kit_creatures" : "kit_all_pairs";
    const rep = report(dir);
    r.meshes = rep.meshes.length;
    r.contour_seconds = (rep.stages.find(s => s.name === "contours") || {}).seconds;
    r.contour_objectives = [...new Set(rep.borders.map(b => b.contour_objective))];
  }
  console.log(JSON.stringify({benchmark: "collection_scale", threads: 1, runs}, null, 2));' "$work/rows" "$work"
