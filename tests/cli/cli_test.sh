#!/usr/bin/env bash
# End-to-end tests of the icomp command, one ctest entry per case:
#   cli_test.sh <case> <path to icomp> <work dir> <source dir>
# Cases build on each other through the work dir (ctest FIXTURES order them).
set -euo pipefail
case_name=$1 icomp=$2 work=$3 src=$4
mkdir -p "$work"
example="$work/example" kit="$work/kit"
expect_exit() {  # expected-code command...
  local want=$1; shift
  set +e; "$@" >"$work/last.out" 2>"$work/last.err"; local got=$?; set -e
  if [ "$got" != "$want" ]; then
    echo "expected exit $want, got $got: $*"; cat "$work/last.out" "$work/last.err"; exit 1
  fi
}
admesh_check() {  # components-dir: every STL passes admesh -e (check only, never repair)
  command -v admesh >/dev/null || { echo "admesh is not installed (scripts/setup.sh installs it)"; exit 1; }
  local f line
  for f in "$1"/*.stl; do
    admesh -e "$f" > "$work/admesh.txt"
    # (-e does not count parts; manifold-3d checks each file is one closed solid.)
    for line in "Total disconnected facets\s*:\s*0\s+0" "Degenerate facets\s*:\s*0\b" "Backwards edges\s*:\s*0\b"; do
      grep -qE "$line" "$work/admesh.txt" || { echo "admesh -e $f: expected '$line'"; cat "$work/admesh.txt"; exit 1; }
    done
  done
}
# The kit's own invariant, from outside: every all-from-one-mesh pick of a mesh giving every slot
# and 100 random picks assemble; report.json's coverage counts the components written.
names_not_indices() {  # file...: what icomp told names meshes, slots, borders and edges, never by an internal number
  # (An edge given by its two vertices, "edge 15-9130", is the mesh's own numbering.)
  if grep -HniP '\b(mesh|slot|border|edge|component|loop) #?[0-9]+\b(?![-–])' "$@"; then
    echo "a message above names a mesh, slot, border, edge or component by an internal number"; return 1
  fi
}

assembles_every_pick() {  # kit-dir
  local picks seed
  picks=$(node -e '
    const k = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
    const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
    if (r.coverage.components !== k.components.length) throw new Error("coverage counts " + r.coverage.components + " of " + k.components.length + " components");
    if (!(r.coverage.ratio > 0 && r.coverage.ratio <= 1)) throw new Error("coverage ratio " + r.coverage.ratio);
    // Without optional slots every pick of one component per slot assembles: the count is the
    // product. With them it is exactly the picks assemble accepts (test_assembly.cpp counts those
    // by brute force), at most the product with an empty choice per optional slot.
    const per_slot = k.slots.map(s => k.components.filter(c => c.slot === s.name).length + (s.optional ? 1 : 0));
    const product = per_slot.reduce((a, b) => a * b, 1);
    if (k.slots.every(s => !s.optional) ? r.combinations !== product : !(r.combinations > 0 && r.combinations <= product))
      throw new Error(r.combinations + " combinations; per slot " + per_slot.join(" x ") + " = " + product);
    // A mesh giving every non-optional slot: the pick of all it gives (its optional slots too).
    for (const m of k.meshes.map(x => x.name)) {
      const gives = s => k.components.some(c => c.mesh === m && c.slot === s.name);
      if (k.slots.every(s => s.optional || gives(s))) console.log(k.slots.filter(gives).map(s => s.name + "=" + m).join(","));
    }' "$1")
  # Each pick's seams (assemble --json) kept, and checked at once: every border of every pick,
  # those closing a cycle of the slot graph (§7.2) too, closes to 0.05 mm.
  rm -rf "$work/seams"; mkdir -p "$work/seams"
  local n=0
  if [ -n "$picks" ]; then
    while read -r pick; do
      n=$((n + 1)); "$icomp" assemble "$1" --pick "$pick" --out "$work/own.stl" --force --json > "$work/seams/$n.json"
    done <<< "$picks"
  fi
  for seed in $(seq 1 100); do
    n=$((n + 1)); "$icomp" assemble "$1" --random "$seed" --out "$work/random.stl" --force --json > "$work/seams/$n.json"
  done
  node -e '
    const fs = require("fs"), dir = process.argv[1];
    let worst = 0, closing = 0, seams = 0;
    for (const f of fs.readdirSync(dir)) {
      const a = JSON.parse(fs.readFileSync(dir + "/" + f));
      for (const s of a.seams) {
        seams++; closing += s.closes_cycle ? 1 : 0; worst = Math.max(worst, s.gap_mm);
        if (!(s.gap_mm <= 0.05)) throw new Error(f + ": seam " + s.border + " gapes " + s.gap_mm + " mm");
      }
    }
    console.log(seams + " seams (" + closing + " closing a cycle), the widest " + worst.toExponential(2) + " mm");' "$work/seams"
  [ -n "$picks" ] || { echo "$1: no mesh gives every slot: no all-from-one-mesh pick"; }
  echo "$1: $(grep -c . <<< "$picks") all-from-one-mesh picks and 100 random picks assemble"
}
case "$case_name" in
  example)
    rm -rf "$example"
    "$icomp" example "$example" --count 4
    expect_exit 1 "$icomp" example "$example" --count 4        # refuses to overwrite
    grep -q "already holds" "$work/last.err"
    "$icomp" inspect "$example"
    rm -rf "$work/nested"
    "$icomp" example "$work/nested/deeper/creatures" --count 2    # missing parents are created
    [ -s "$work/nested/deeper/creatures/collection.json" ] ;;
  chairs)
    # The second example: armchairs whose arms touch seat and back, so the slots form two cycles.
    rm -rf "$work/chairs"
    "$icomp" example "$work/chairs" --kind chairs --count 3 | grep -q "wrote 3 chairs"
    "$icomp" inspect "$work/chairs" > "$work/chairs_inspect.txt"
    grep -q "8 slots, 9 borders" "$work/chairs_inspect.txt"
    grep -q "slot graph: 1 component(s), 2 cycle(s)" "$work/chairs_inspect.txt"
    "$icomp" inspect "$work/chairs" --json | node -e '
      const j = JSON.parse(require("fs").readFileSync(0));
      if (j.graph.cycles.length !== 2 || j.graph.is_tree) throw new Error("cycles: " + JSON.stringify(j.graph));'
    grep -q "the build closes it (§7.2)" "$work/chairs_inspect.txt"
    # §7.2: the kit closes both cycles; every component passes the validators, every seam of the
    # all-from-one-chair picks and 100 random ones closes.
    rm -rf "$work/chairs_kit"
    "$icomp" build "$work/chairs" --out "$work/chairs_kit" > "$work/chairs_build.txt"
    grep -q "cycle closed (§7.2): " "$work/chairs_build.txt"
    node "$src/tests/node/check_components.mjs" --genus 0 "$work/chairs_kit/components" | tail -1
    assembles_every_pick "$work/chairs_kit"
    expect_exit 2 "$icomp" example "$work/chairs_x" --kind sofas
    expect_exit 2 "$icomp" example "$work/chairs_x" --kind chairs --messy
    grep -q "creatures only" "$work/last.err" ;;
  usage)
    expect_exit 2 "$icomp"
    expect_exit 2 "$icomp" frobnicate
    expect_exit 2 "$icomp" build
    expect_exit 2 "$icomp" build "$example" --out "$work/x" --alpha nope
    expect_exit 2 "$icomp" build "$example" --out "$work/x" --pose-weight -1
    expect_exit 2 "$icomp" build "$example" --out "$work/x" --fold-rounds 1.5
    expect_exit 2 "$icomp" assemble "$kit" --out "$work/x.glb"
    expect_exit 1 "$icomp" inspect "$work/does-not-exist"
    grep -q "does-not-exist" "$work/last.err" ;;
  eval)
    "$icomp" eval "$example" --json > "$work/eval.json"
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
      if (r.meshes.length !== 4) throw new Error("expected 4 meshes, got " + r.meshes.length);
      for (const m of r.meshes)
        if (!(m.arap_energy_with >= 0 && m.arap_energy_without >= 0)) throw new Error(m.name + ": bad energies");
      console.log("total improvement " + r.total.improvement_percent.toFixed(1) + "%");' "$work/eval.json" ;;
  build)
    "$icomp" build "$example" --out "$kit"
    for f in kit.json report.json; do [ -s "$kit/$f" ] || { echo "missing $f"; exit 1; }; done
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      for (const k of ["meshes","borders","components","stages","total_seconds","peak_memory_mb","combinations"])
        if (!(k in r)) throw new Error("report.json lacks " + k);
      for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);
      for (const c of r.components) if (!c.watertight) throw new Error(c.id + " not watertight");
      // Every warning is an object saying its kind, severity and message (and what it concerns).
      const warnings = [...r.warnings, ...r.borders.flatMap(b => b.warnings)];
      for (const w of warnings)
        if (typeof w !== "object" || !w.kind || !w.severity || !w.message) throw new Error("a warning without kind, severity or message: " + JSON.stringify(w));
      for (const b of r.borders) for (const w of b.warnings) if (w.border !== b.name) throw new Error("a warning of " + b.name + " names border " + w.border);
      console.log(r.components.length + " components, " + r.combinations + " combinations, " + warnings.length + " warnings");' "$kit"
    # A folder that is neither empty nor a kit is refused; a previous kit is replaced.
    mkdir -p "$work/precious" && echo keep > "$work/precious/notes.txt"
    expect_exit 1 "$icomp" build "$example" --out "$work/precious"
    grep -q keep "$work/precious/notes.txt" ;;
  deterministic)
    "$icomp" build "$example" --out "$work/kit2" --threads 2
    (cd "$kit" && find . -type f ! -name report.json | sort | xargs sha256sum) > "$work/a.sum"
    (cd "$work/kit2" && find . -type f ! -name report.json | sort | xargs sha256sum) > "$work/b.sum"
    diff "$work/a.sum" "$work/b.sum" ;;
  validate)
    node "$src/tests/node/check_components.mjs" --genus 0 "$kit/components"
    admesh_check "$kit/components" ;;
  connectors)
    # Kinds chosen per border: pins everywhere, a magnet on the neck, none on the tail; the kit says
    # so, assemble lists the pins to cut and the magnets to fit, and bad choices are refused.
    [ -d "$example" ] || "$icomp" example "$example" --count 4
    printf '{"connector": {"kind": "pin", "magnet_diameter": 3, "magnet_thickness": 1, "borders": {"tail|torso": "none", "head|neck": "magnet"}}}' > "$work/kinds.json"
    rm -rf "$work/kinds_kit"
    "$icomp" build "$example" --out "$work/kinds_kit" --options "$work/kinds.json" | tee "$work/kinds.txt"
    grep -q "^connectors: " "$work/kinds.txt"
    "$icomp" assemble "$work/kinds_kit" --random 5 --out "$work/kinds.stl" --force --json > "$work/kinds_assemble.json"
    node -e '
      const fs = require("fs"), dir = process.argv[1];
      const k = JSON.parse(fs.readFileSync(dir + "/kit.json")), r = JSON.parse(fs.readFileSync(dir + "/report.json"));
      const a = JSON.parse(fs.readFileSync(process.argv[2]));
      const kind = (name) => { const b = k.borders.find(b => b.name === name); return b.connector ? b.connector.kind : "none"; };
      if (kind("tail|torso") !== "none") throw new Error("tail|torso: " + kind("tail|torso"));
      if (kind("head|neck") !== "magnet") throw new Error("head|neck: " + kind("head|neck"));
      for (const b of k.borders) {
        if (!["pin", "none", "magnet"].includes(kind(b.name))) throw new Error(b.name + ": " + kind(b.name) + " was not asked for");
        if (b.male_slot !== "") throw new Error(b.name + ": a male slot without a keyed connector");
      }
      for (const c of k.components) for (const x of c.connections) {
        const want = kind(x.border) === "pin" ? "pin_hole" : kind(x.border) === "none" ? "none"
          : (c.slot === k.borders.find(b => b.name === x.border).slot_a ? "magnet_north" : "magnet_south");
        if (x.role !== want) throw new Error(c.id + " on " + x.border + ": role " + x.role + ", not " + want);
      }
      for (const b of r.borders) {
        if ((b.connector_kind || "none") !== kind(b.name)) throw new Error(b.name + ": report and kit disagree");
        for (const kk of ["prism", "peg", "pin", "magnet"]) if (!(kk in b.fits_from_print_height_mm)) throw new Error(b.name + ": no height for " + kk);
      }
      if (!("every_border_keyed" in r.connector_print_heights_mm)) throw new Error("no kit print heights");
      // One pin per pin seam of the chimera, two magnets per magnet seam, nothing else.
      const expected = a.seams.filter(s => ["pin", "magnet"].includes(kind(s.border)));
      if (a.inserts.length !== expected.length) throw new Error(a.inserts.length + " inserts for " + expected.length + " seams");
      for (const i of a.inserts) {
        const b = k.borders.find(b => b.name === i.border);
        if (i.kind !== b.connector.kind || i.count !== (i.kind === "pin" ? 1 : 2) || i.diameter_mm !== b.connector.size_mm)
          throw new Error("insert " + JSON.stringify(i));
        if (i.kind === "pin" && !(i.length_mm === b.connector.length_mm && i.length_mm > 0)) throw new Error("pin " + JSON.stringify(i));
        if (i.kind === "magnet" && i.facing_seam[b.slot_a] !== "north") throw new Error("magnet " + JSON.stringify(i));
      }
      console.log(a.inserts.length + " inserts: " + a.inserts.map(i => i.border + " " + i.kind).join(", "));' "$work/kinds_kit" "$work/kinds_assemble.json"
    "$icomp" assemble "$work/kinds_kit" --random 5 --out "$work/kinds.stl" --force | grep -q "x .* long, .* filament\|magnets for"
    # Every pin border's printed pin: named in kit.json, its diameter and length, a closed genus-0 solid.
    python3 -c '
import json, struct, sys
d = sys.argv[1]; k = json.load(open(d + "/kit.json")); n = 0
for b in k["borders"]:
    c = b["connector"]
    if not c or c["kind"] != "pin":
        assert not c or "printed_pin" not in c, b["name"]
        continue
    f = c["printed_pin"]; assert sorted(f) == ["3mf", "glb", "stl"], f
    raw = open(d + "/" + f["stl"], "rb").read(); t = struct.unpack_from("<I", raw, 80)[0]
    pts = [struct.unpack_from("<3f", raw, 84 + 50 * i + 12 + 12 * j) for i in range(t) for j in range(3)]
    r = max((x * x + y * y) ** 0.5 for x, y, z in pts); z0 = min(p[2] for p in pts); z1 = max(p[2] for p in pts)
    assert abs(2 * r - c["size_mm"]) < 1e-4 and abs(z1 - z0 - c["length_mm"]) < 1e-4, (b["name"], 2 * r, z1 - z0, c)
    n += 1
assert n > 0, "no pin border"
print("printed pins: %d, each its border'"'"'s diameter and length" % n)' "$work/kinds_kit"
    node "$src/tests/node/check_components.mjs" --genus 0 "$work/kinds_kit/pins"
    # A kind that is none, and a border the collection lacks, are refused with the words and names.
    expect_exit 2 "$icomp" build "$example" --out "$work/kinds_bad" --connector wedge
    grep -q "must be one of auto|prism|peg|pin|magnet|none" "$work/last.err"
    printf '{"connector": {"borders": {"tail|head": "pin"}}}' > "$work/kinds_bad.json"
    expect_exit 1 "$icomp" build "$example" --out "$work/kinds_bad" --options "$work/kinds_bad.json"
    grep -q 'no border "tail|head"' "$work/last.err" ;;
  assemble)
    rm -f "$work/chimera.glb" "$work/chimera.stl"
    "$icomp" assemble "$kit" --random 3 --out "$work/chimera.glb"
    # One node per component: as many nodes as the kit has slots (every slot of the example is filled).
    node -e '
      const fs = require("fs"); const b = fs.readFileSync(process.argv[1]);
      const gltf = JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString());
      const kit = JSON.parse(fs.readFileSync(process.argv[2] + "/kit.json"));
      if (gltf.nodes.length !== kit.slots.length) throw new Error(gltf.nodes.length + " nodes for " + kit.slots.length + " slots");
      for (const n of gltf.nodes) if (!kit.slots.some(s => s.name === n.name)) throw new Error("node " + n.name + " is no slot");
      console.log("chimera.glb: " + gltf.nodes.length + " nodes");' "$work/chimera.glb" "$kit"
    node -e 'const v=require(process.argv[2]);v.validateBytes(new Uint8Array(require("fs").readFileSync(process.argv[1])),{format:"glb"}).then(r=>{if(r.issues.numErrors)throw new Error(JSON.stringify(r.issues.messages));console.log("chimera.glb: 0 errors")})' "$work/chimera.glb" "$src/node_modules/gltf-validator"
    slot=$(node -e 'const k=JSON.parse(require("fs").readFileSync(process.argv[1]+"/kit.json"));console.log(k.slots[0].name)' "$kit")
    expect_exit 1 "$icomp" assemble "$kit" --pick "$slot=nosuchmesh" --out "$work/bad.stl"
    grep -q nosuchmesh "$work/last.err"
    expect_exit 1 "$icomp" assemble "$kit" --random 3 --out "$work/chimera.glb"   # exists: refused
    "$icomp" assemble "$kit" --random 4 --out "$work/chimera.stl"
    # --json: one object on stdout, a seam per border between two picked slots; the example's slot
    # graph is a tree, so every seam closes to rounding.
    for seed in 4 5 6; do
      "$icomp" assemble "$kit" --random "$seed" --out "$work/chimera.stl" --force --json > "$work/assemble.json"
      python3 -c '
import json, sys
r = json.load(open(sys.argv[1])); kit = json.load(open(sys.argv[2] + "/kit.json"))
for key in ("kit", "out", "pick", "clearance_mm", "seams", "max_seam_gap_mm"):
    assert key in r, "no " + key
assert r["clearance_mm"] == kit["clearance_mm"], r["clearance_mm"]
want = [b["name"] for b in kit["borders"] if b["slot_a"] in r["pick"] and b["slot_b"] in r["pick"]]
assert [s["border"] for s in r["seams"]] == want, (r["seams"], want)
for s in r["seams"]:
    b = next(b for b in kit["borders"] if b["name"] == s["border"])
    assert s["slots"] == [b["slot_a"], b["slot_b"]], s
    assert s["closes_cycle"] is False and s["over_clearance"] is False and 0 <= s["gap_mm"] < 1e-11, s
assert r["max_seam_gap_mm"] == max(s["gap_mm"] for s in r["seams"])
print("assemble --json: %d seams, largest gap %.3g mm" % (len(r["seams"]), r["max_seam_gap_mm"]))' "$work/assemble.json" "$kit"
      cp "$work/assemble.json" "$work/assemble.$seed.json"
    done
    # Interference and stability (#35) against manifold-3d and a support polygon recomputed in node.
    node "$src/tests/node/check_interference.mjs" "$kit" "$work"/assemble.[456].json
    python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
s = r["stability"]
assert isinstance(s["stands"], bool) and s["contacts"] > 0 and s["volume_mm3"] > 0, s
assert (s["margin_mm"] > 0) == s["stands"] and (s["tips_side"] == "") == s["stands"], s
rep = json.load(open(sys.argv[2] + "/report.json"))["stability"]
assert rep["samples"] == 10000 and 0 <= rep["standing"] <= rep["samples"], rep
print("stability: this pick %s (margin %.2f mm); %d of %d random picks stand" % ("stands" if s["stands"] else "tips " + s["tips_side"], s["margin_mm"], rep["standing"], rep["samples"]))' "$work/assemble.6.json" "$kit"
    # A bad pick with --json: the same message on stderr, nothing on stdout.
    expect_exit 1 "$icomp" assemble "$kit" --pick "$slot=nosuchmesh" --out "$work/bad.stl" --json
    grep -q nosuchmesh "$work/last.err"
    [ ! -s "$work/last.out" ] || { echo "assemble --json printed on a bad pick:"; cat "$work/last.out"; exit 1; } ;;
  plate)
    # Print plates (#35): every component of the example kit on 120 mm beds, then one chimera's on
    # the default bed; each 3MF read by an independent reader (Python's zipfile and ElementTree)
    # and by check_components.mjs (manifold-3d: every object a closed solid).
    rm -f "$work"/plate*.3mf
    parts=$(node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json")).components.length)' "$kit")
    "$icomp" plate "$kit" --all --bed 120x120 --gap 3 --out "$work/plate_all.3mf" --json > "$work/plate.json"
    python3 "$src/tests/cli/check_plate_3mf.py" "$work/plate_all.3mf" "$kit" 120 120 3 "$parts"
    python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
assert r["plates"] >= 2 and len(r["parts"]) == int(sys.argv[2]), (r["plates"], len(r["parts"]))
on_cap = sum(p["rests_on"] != "surface" for p in r["parts"])
assert on_cap > 0, "no part rests on a cap"
print("plate --all: %d parts on %d plates, %d on a cap" % (len(r["parts"]), r["plates"], on_cap))' "$work/plate.json" "$parts"
    node "$src/tests/node/check_components.mjs" --genus 0 "$work/plate_all.3mf"
    "$icomp" plate "$kit" --random 3 --out "$work/plate_pick.3mf"
    slots=$(node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json")).slots.length)' "$kit")
    python3 "$src/tests/cli/check_plate_3mf.py" "$work/plate_pick.3mf" "$kit" 220 220 3 "$slots"
    # Refusals: a bed smaller than a part (named), a malformed bed, a file that is not .3mf, an
    # existing file without --force (kept as it was).
    expect_exit 1 "$icomp" plate "$kit" --all --bed 10x10 --out "$work/plate_small.3mf"
    grep -q "more than the 10.0 x 10.0 mm bed" "$work/last.err"
    [ ! -e "$work/plate_small.3mf" ]
    expect_exit 2 "$icomp" plate "$kit" --all --bed 120 --out "$work/plate_bad.3mf"
    grep -q "WIDTHxDEPTH" "$work/last.err"
    expect_exit 2 "$icomp" plate "$kit" --all --out "$work/plate.stl"
    expect_exit 2 "$icomp" plate "$kit" --all --random 3 --out "$work/plate_two.3mf"
    before=$(sha256sum < "$work/plate_pick.3mf")
    expect_exit 1 "$icomp" plate "$kit" --random 4 --out "$work/plate_pick.3mf"
    [ "$(sha256sum < "$work/plate_pick.3mf")" = "$before" ] ;;
  messy)
    # The messy example (a creature without its tail and with its head touching its torso at one
    # vertex, one without its neck, one whose ears are labelled head and front legs fused, one with
    # a surplus ear patch, all turned, scaled and moved at random): inspect
    # says it can be built, build writes a kit keeping tail, neck and ears as slots (the surplus
    # patch joins the head, and that creature still gives both ears), messages name things by name,
    # and every counted pick assembles.
    rm -rf "$work/messy" "$work/messy_kit"
    "$icomp" example "$work/messy" --messy --count 5
    "$icomp" inspect "$work/messy" > "$work/messy_inspect.txt"
    grep -q "the collection can be built" "$work/messy_inspect.txt"
    grep -q "creature_04.off has 3 (merged the unmatched 24-face patch into 'head')" "$work/messy_inspect.txt"
    "$icomp" build "$work/messy" --out "$work/messy_kit" --threads 2 > "$work/messy_build.txt" 2>&1
    grep -q "^coverage " "$work/messy_build.txt"
    names_not_indices "$work/messy_inspect.txt" "$work/messy_build.txt" "$work/messy_kit/report.json"
    node -e '
      const k = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
      for (const s of ["tail", "neck", "ear.left", "ear.right"]) if (!k.slots.some(x => x.name === s)) throw new Error("no " + s + " slot");
      for (const s of ["ear.left", "ear.right", "head"]) if (!k.components.some(c => c.mesh === "creature_04" && c.slot === s)) throw new Error("creature_04 gives no " + s);
      // Creature 3 has its front legs fused into one patch: it gives its back legs and its torso.
      for (const s of ["torso", "leg.back_left", "leg.back_right"]) if (!k.components.some(c => c.mesh === "creature_03" && c.slot === s)) throw new Error("creature_03 gives no " + s);
      for (const s of ["leg.front_left", "leg.front_right"]) if (!k.slots.find(x => x.name === s).optional) throw new Error(s + " is not optional");
      // The inspect prediction is what build wrote (no stage dropped a component here).
      const predicted = require("fs").readFileSync(process.argv[2], "utf8").match(/kit \(before any stage runs\): (\d+) components/);
      if (!predicted || Number(predicted[1]) !== k.components.length) throw new Error("inspect predicted " + (predicted && predicted[1]) + ", build wrote " + k.components.length);
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      for (const c of r.components) if (!c.watertight) throw new Error(c.id + " not watertight");
      for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);' "$work/messy_kit" "$work/messy_inspect.txt"
    grep -q "creature_02.off passes through itself" "$work/messy_inspect.txt"
    # Creature 1's head touches its torso at one vertex across the neck: inspect names the repair,
    # and report.json keeps the same finding (every collection finding with its kind).
    pinch=$(grep -o "creature_01.off: neck met vertex [0-9]* twice" "$work/messy_inspect.txt")
    [ -n "$pinch" ]
    grep -q "note(s) on the collection" "$work/messy_build.txt"
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      for (const p of r.collection) if (!p.kind) throw new Error("a collection finding without a kind: " + p.message);
      const pinch = r.collection.filter(p => p.kind === "pinch_repaired" && p.mesh === "creature_01.off");
      if (pinch.length !== 1 || !process.argv[2].includes("vertex " + pinch[0].vertex + " ")) throw new Error("report.json: " + JSON.stringify(pinch) + ", inspect: " + process.argv[2]);' "$work/messy_kit" "$pinch"
    assembles_every_pick "$work/messy_kit"
    # The same with labels no frame hint knows: the frame comes from the shape (the note says so),
    # and the kit has as many components, under the new names, and assembles.
    rm -rf "$work/messy_unknown" "$work/messy_unknown_kit"
    "$icomp" example "$work/messy_unknown" --messy --unknown-names --count 5
    "$icomp" inspect "$work/messy_unknown" > "$work/messy_unknown_inspect.txt"
    grep -q "frame: up from shape\|frame: up from the side the reference rests on" "$work/messy_unknown_inspect.txt"
    "$icomp" build "$work/messy_unknown" --out "$work/messy_unknown_kit" --threads 2 > "$work/messy_unknown_build.txt" 2>&1
    names_not_indices "$work/messy_unknown_inspect.txt" "$work/messy_unknown_build.txt" "$work/messy_unknown_kit/report.json"
    node -e '
      const named = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
      const k = JSON.parse(require("fs").readFileSync(process.argv[2] + "/kit.json"));
      const labels = new Set(k.slots.map(s => s.name.split(".")[0]));
      for (const l of ["corpus", "caput", "collum", "crus", "cauda", "auris"]) if (!labels.has(l)) throw new Error("no " + l + " slot");
      if (k.components.length !== named.components.length) throw new Error(k.components.length + " components, " + named.components.length + " with the usual names");' "$work/messy_kit" "$work/messy_unknown_kit"
    assembles_every_pick "$work/messy_unknown_kit" ;;
  inspect_agrees)
    # inspect says "can be built" (exit 0) exactly when build writes a kit: on collections that
    # build (three creatures, the messy five, a single creature: a kit of its own parts), and on
    # ones the collection itself refuses (a label holding a control character; a labels file short
    # of a line; a mesh sharing no label with the others).
    agree() {  # name collection-dir
      local ic=0 bc=0
      "$icomp" inspect "$2" > "$work/agree_$1.inspect.txt" 2>&1 || ic=$?
      rm -rf "$work/agree_$1_kit"
      "$icomp" build "$2" --out "$work/agree_$1_kit" --threads 2 > "$work/agree_$1.build.txt" 2>&1 || bc=$?
      echo "$1: inspect $ic, build $bc"
      [ "$ic" = "$bc" ] || { cat "$work/agree_$1.inspect.txt" "$work/agree_$1.build.txt"; return 1; }
      if [ "$bc" = 0 ]; then
        grep -q "the collection can be built" "$work/agree_$1.inspect.txt"
        [ -s "$work/agree_$1_kit/kit.json" ]
      else
        [ ! -e "$work/agree_$1_kit/kit.json" ]
      fi
      names_not_indices "$work/agree_$1.inspect.txt" "$work/agree_$1.build.txt"
    }
    fresh() { rm -rf "$work/agree_$1"; "$icomp" example "$work/agree_$1" --count "$2" ${3:-} > /dev/null; rm -f "$work/agree_$1/collection.json"; }
    fresh good 3; agree good "$work/agree_good"
    fresh messy 5 --messy; agree messy "$work/agree_messy"
    fresh one 1; agree one "$work/agree_one"
    fresh control 3; sed -i '1s/^/\x1b/' "$work/agree_control/creature_01_labels.txt"; agree control "$work/agree_control"
    fresh short 3; sed -i '$d' "$work/agree_short/creature_02_labels.txt"; agree short "$work/agree_short"
    fresh stranger 3; sed -i -E 's/^[a-z]+$/x&/' "$work/agree_stranger/creature_02_labels.txt"; agree stranger "$work/agree_stranger" ;;
  fourleg)
    # The 13 FourLeg animals of ../shared/data, end to end, every component checked.
    data="$src/../shared/data/lpsb/FourLeg"
    [ -d "$data" ] || { echo "skipped: no ../shared/data"; exit 77; }
    rm -rf "$work/fourleg"
    "$icomp" build "$data" --out "$work/fourleg" 2>&1 | tee "$work/fourleg.build.txt"
    names_not_indices "$work/fourleg.build.txt" "$work/fourleg/report.json"
    assembles_every_pick "$work/fourleg"
    node "$src/tests/node/check_connected_borders.mjs" "$work/fourleg"
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      const k = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
      // The neck (3 animals lack it) and the tail (4 lack it) are slots; every animal gives its legs and ears.
      for (const s of ["neck", "tail"]) if (!k.slots.some(x => x.name === s)) throw new Error("no " + s + " slot");
      if (!(r.components.length > 13 * 8)) throw new Error(r.components.length + " components, fewer than the 104 with neck and tail merged");
      for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);
      for (const b of r.borders) if (!(b.seam_normal_angle_deg_after < b.seam_normal_angle_deg_before)) throw new Error(b.name + ": C1 did not lower the seam angle");
      for (const c of r.components) if (!c.watertight) throw new Error(c.id + " not watertight");
      // No cap crosses the surface of a part it seals (parts the deformation folded through
      // themselves aside: they do not bound the cap, see folded_components).
      for (const b of r.borders) if (!Number.isInteger(b.cap_crossings)) throw new Error(b.name + ": no cap_crossings in report.json");
      console.log("cap crossings: " + r.borders.map(b => b.name + " " + b.cap_crossings +
        (b.cap_crossings ? " (<= " + b.cap_crossing_from_rim_mm.toFixed(3) + " mm from the rim)" : "")).join(", "));
      for (const b of r.borders) if (b.cap_crossings !== 0) throw new Error(b.name + ": a cap crosses a part " + b.cap_crossing_from_rim_mm + " mm inside its rim");
      for (const x of [...r.components, ...r.meshes]) if (!Number.isInteger(x.self_crossings)) throw new Error((x.id || x.name) + ": no self_crossings");
      // The fold guard: plain 5.2 folds the animals at 2,780 edges (legs swung into legs); holding
      // the pose of the parts that crossed, each mesh keeping its best round, leaves 7; 7.1 folds
      // more (23), the same guard on it leaves 10, blending back near those folds 7, and relaxing
      // 383 where its torso passed through itself 2 (391, leg against torso: two parts, measured).
      const g = r.fold_guard_crossings;
      console.log("fold guard: new crossings per round " + g.join(" -> ") + ", kept round " + r.fold_guard_kept +
        "; after 7.1 " + r.fold_guard_c1_crossings.join(" -> "));
      // (Should plain 5.2 stop folding FourLeg, nothing here fails: the rule of the guard and its pose
      // weights have tests of their own on generated meshes that fold by construction, test_deform.)
      if (!(g[0] > 1000)) console.log("note: plain 5.2 folds FourLeg at " + g[0] + " edges only (measured 2,155)");
      if (!(g[r.fold_guard_kept] <= 0.05 * g[0])) throw new Error("the fold guard kept " + g[r.fold_guard_kept] + " of " + g[0] + " crossings");
      for (let i = 0; i < g.length; ++i) if (g[i] < g[r.fold_guard_kept]) throw new Error("the fold guard did not keep its best round");
      const total_deformed = r.meshes.reduce((s, m) => s + m.self_crossings, 0);
      if (!(total_deformed < 50)) throw new Error("the deformed meshes cross themselves at " + total_deformed + " edges (measured 2)");
      // The FourLeg inputs cross themselves nowhere, so the final count is the least the guard on 7.1 (and the relaxation after it) reached.
      for (const m of r.meshes) if (m.input_self_crossings !== 0) throw new Error(m.name + ": the input passes through itself");
      if (total_deformed !== Math.min(...r.fold_guard_c1_crossings)) throw new Error("the report counts " + total_deformed + " crossings, the guard kept " + Math.min(...r.fold_guard_c1_crossings));
      for (const m of r.meshes) if (m.fold_pose_weight > 0 && m.fold_guarded_slots.length === 0) throw new Error(m.name + ": pose weight but no slot");
      const folded = m => m.filter(x => x.self_crossings > 0).map(x => (x.id || x.name) + " " + x.self_crossings).join(", ");
      console.log("deformed meshes passing through themselves: " + (folded(r.meshes) || "none"));
      // 383 passed its torso through itself at 5 edges after the guard (single vertices pushed
      // through their neighbours): relaxed there, and then no part of the kit crosses itself.
      const relaxed = r.meshes.filter(m => m.relaxed_vertices > 0);
      console.log("relaxed: " + (relaxed.map(m => m.name + " " + m.relaxed_vertices + " vertices, at most " + m.relax_max_move_rel.toExponential(2) + " of its diagonal").join(", ") || "none"));
      if (relaxed.length === 0) console.log("note: no mesh needed relaxing (relax_part_folds has its own test, test_deform)");
      for (const m of relaxed) if (!(m.relax_max_move_rel < 0.005)) throw new Error(m.name + ": relaxing moved a vertex " + m.relax_max_move_rel + " of its diagonal (measured 0.0021)");
      if (folded(r.components)) throw new Error("components passing through themselves: " + folded(r.components));' "$work/fourleg"
    node "$src/tests/node/check_components.mjs" --genus 0 "$work/fourleg/components"
    admesh_check "$work/fourleg/components"
    # §7.4: the 4 most compatible animals deform less in a kit of their own than they did in the
    # kit of all 13 (mean ARAP energy per mesh, report.json).
    "$icomp" subset "$data" -k 4 --threads 2 --json --out "$work/fourleg-subset-4.json" --force > "$work/fourleg-subset.json"
    rm -rf "$work/fourleg4"
    "$icomp" build "$work/fourleg-subset-4.json" --allow-outside --threads 2 --out "$work/fourleg4" > /dev/null 2>&1
    node -e '
      const fs = require("fs");
      const j = JSON.parse(fs.readFileSync(process.argv[1]));
      const all = JSON.parse(fs.readFileSync(process.argv[2] + "/report.json")), four = JSON.parse(fs.readFileSync(process.argv[3] + "/report.json"));
      const energy = (r, m) => r.meshes.find(x => x.name === m).arap_energy;
      const mean = (r) => j.subset.reduce((s, m) => s + energy(r, m), 0) / j.subset.length;
      console.log("subset " + j.subset.join(", ") + " (largest D_shape " + j.max_d_shape.toPrecision(4) + ", " + j.nodes + " nodes): mean ARAP energy " +
        mean(four).toPrecision(4) + " in their own kit, " + mean(all).toPrecision(4) + " in the kit of all 13");
      if (!j.optimal || j.subset.length !== 4) throw new Error("no optimal subset of 4");
      if (!(mean(four) < mean(all))) throw new Error("the subset deforms no less in its own kit");' \
      "$work/fourleg-subset.json" "$work/fourleg" "$work/fourleg4"
    # #35: interference and stability of 50 random FourLeg chimeras against manifold-3d.
    for seed in $(seq 1 50); do
      "$icomp" assemble "$work/fourleg" --random "$seed" --out "$work/fourleg-chimera.stl" --force --json > "$work/fourleg-assemble.$seed.json"
    done
    node "$src/tests/node/check_interference.mjs" "$work/fourleg" "$work"/fourleg-assemble.*.json ;;
  fold_example)
    # The built-in example as the README builds it (6 creatures, no ../shared/data): plain 5.2
    # folds some creatures through themselves and 7.1 folds thin ears and tails; the fold guard
    # (pose weight on the parts that crossed, then blending 7.1 back near what still folds) leaves
    # no deformed mesh crossing itself.
    rm -rf "$work/example6" "$work/kit6"
    "$icomp" example "$work/example6"
    "$icomp" build "$work/example6" --out "$work/kit6"
    # #34: every border whose cap has room for a pin's hole carries a connector (the tail's small
    # cap a peg: the key of a small peg stays four clearances deep).
    node "$src/tests/node/check_connected_borders.mjs" "$work/kit6"
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      const g = r.fold_guard_crossings, c = r.fold_guard_c1_crossings;
      console.log("fold guard: 5.2 " + g.join(" -> ") + ", kept round " + r.fold_guard_kept + "; 7.1 " + c.join(" -> "));
      if (r.meshes.length !== 6) throw new Error(r.meshes.length + " meshes, expected 6");
      if (!(g[0] > 0)) console.log("note: plain 5.2 no longer folds the example (the guard has its own tests, test_deform)");
      if (g[r.fold_guard_kept] !== 0) throw new Error("the guard on 5.2 left " + g[r.fold_guard_kept] + " crossings (measured 82 -> 0)");
      if (!(c[0] > 0)) console.log("note: 7.1 no longer folds the example (the guard has its own tests, test_deform)");
      if (c[c.length - 1] !== 0) throw new Error("the guard on 7.1 left " + c[c.length - 1] + " crossings (measured 12 -> 0)");
      for (const m of r.meshes) if (m.self_crossings !== 0) throw new Error(m.name + " passes through itself at " + m.self_crossings + " edges");
      for (const m of r.meshes) if (!(m.c1_blend >= 0 && m.c1_blend <= 1) || (m.c1_blend < 1) !== (m.c1_blended_slots.length > 0))
        throw new Error(m.name + ": c1_blend " + m.c1_blend + " with slots " + m.c1_blended_slots);
      console.log("7.1 blended back: " + (r.meshes.filter(m => m.c1_blend < 1).map(m => m.name + " " + m.c1_blend + " " + m.c1_blended_slots.join("/")).join(", ") || "none"));
      for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);
      for (const b of r.borders) if (!(b.seam_normal_angle_deg_after < b.seam_normal_angle_deg_before)) throw new Error(b.name + ": 7.1 did not lower the seam angle");
      // creature_03 ear surface turns in over its cap at the rim (the cap crossed it 5 times, 0.26 mm
      // inside the rim): sealing relaxes that crease, and then no cap crosses any part and no part
      // passes through itself.
      const unfolded = r.borders.filter(b => b.unfolded_vertices > 0);
      console.log("unfolded: " + (unfolded.map(b => b.name + " " + b.unfolded_vertices + " vertices, at most " + b.unfold_max_move_mm.toFixed(3) + " mm").join(", ") || "none"));
      if (unfolded.length === 0) console.log("note: no border needed unfolding (unfolding_moves has its own test, test_components)");
      for (const b of unfolded) if (!(b.unfold_max_move_mm < 1.5)) throw new Error(b.name + ": unfolding moved a vertex " + b.unfold_max_move_mm + " mm (measured 0.93)");
      for (const b of r.borders) if (b.cap_crossings !== 0) throw new Error(b.name + ": its cap crosses a part at " + b.cap_crossings + " places");
      for (const x of r.components) if (x.self_crossings !== 0) throw new Error(x.id + " passes through itself at " + x.self_crossings + " edges");' "$work/kit6"
    # The relaxed parts too: closed oriented genus-0 solids (manifold-3d, gltf-validator), and admesh.
    node "$src/tests/node/check_components.mjs" --genus 0 "$work/kit6/components" | tail -1
    admesh_check "$work/kit6/components" ;;
  eval_fourleg)
    # The paper's Fig. 25 on the 13 FourLeg animals: §4 lowers the ARAP energy for most meshes.
    data="$src/../shared/data/lpsb/FourLeg"
    [ -d "$data" ] || { echo "skipped: no ../shared/data"; exit 77; }
    "$icomp" eval "$data" --json --threads 2 > "$work/eval_fourleg.json"
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
      if (r.meshes.length !== 13) throw new Error("expected 13 meshes, got " + r.meshes.length);
      const better = r.meshes.filter(m => m.arap_energy_with < m.arap_energy_without).length;
      for (const m of r.meshes) console.log(m.name, m.arap_energy_without.toFixed(6), m.arap_energy_with.toFixed(6), m.improvement_percent.toFixed(1) + "%");
      console.log("total " + r.total.improvement_percent.toFixed(1) + "%, " + better + " of 13 meshes lower with §4");
      if (!(2 * better > r.meshes.length)) throw new Error("§4 lowers the energy for only " + better + " of 13 meshes");
      if (!(r.total.improvement_percent > 0)) throw new Error("§4 raises the total energy");' "$work/eval_fourleg.json" ;;
  pose_fourleg)
    # FourLeg with the pose term everywhere (--pose-weight) instead of the fold guard: the plain
    # energy lets legs swing about their rims into each other (2,155 edges through faces over the
    # 13 deformed animals, most of them leg through leg); with the term the parts keep where they
    # pointed (230).
    data="$src/../shared/data/lpsb/FourLeg"
    [ -d "$data" ] || { echo "skipped: no ../shared/data"; exit 77; }
    rm -rf "$work/posed"
    "$icomp" build "$data" --out "$work/posed" --pose-weight 0.03 --fold-rounds 0 --no-connectors --threads 2
    node -e '
      const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
      if (r.components.length !== r.coverage.components) throw new Error(r.components.length + " components, coverage says " + r.coverage.components);
      for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);
      for (const c of r.components) if (!c.watertight) throw new Error(c.id + " not watertight");
      const total = r.meshes.reduce((s, m) => s + m.self_crossings, 0);
      console.log("deformed meshes passing through themselves: " + r.meshes.filter(m => m.self_crossings > 0).map(m => m.name + " " + m.self_crossings).join(", ") + "; total " + total);
      if (!(total < 500)) throw new Error("with the pose term the deformed meshes still cross themselves at " + total + " edges");' "$work/posed" ;;
  lpsb)
    # The other Labeled-PSB categories of ../shared/data (Human, Ant, Chair, Bust), end to end with
    # the default label policy: every component watertight and accepted by manifold-3d, loops
    # common. (No genus check: Human 5.off's head region has a handle, so its head part has one.)
    [ -d "$src/../shared/data/lpsb" ] || { echo "skipped: no ../shared/data"; exit 77; }
    for category in Human Ant Chair Bust; do
      rm -rf "$work/$category"
      "$icomp" inspect "$src/../shared/data/lpsb/$category" > "$work/$category.inspect.txt" 2>&1
      "$icomp" build "$src/../shared/data/lpsb/$category" --out "$work/$category" --threads 2 2>&1 | tee "$work/$category.build.txt"
      names_not_indices "$work/$category.inspect.txt" "$work/$category.build.txt" "$work/$category/report.json"
      node -e '
        const r = JSON.parse(require("fs").readFileSync(process.argv[1] + "/report.json"));
        if (r.components.length === 0) throw new Error("no components");
        for (const b of r.borders) if (!(b.max_loop_mismatch_rel <= 1e-6)) throw new Error(b.name + " mismatch " + b.max_loop_mismatch_rel);
        for (const c of r.components) if (!c.watertight) throw new Error(c.id + " not watertight");
        // A part passes through itself only where its input mesh already did (the user geometry,
        // kept: Bust 302 at 142 edges, Human 6 at 5), at no more edges than that mesh had
        // (measured: 302 parts 64, 6 parts 3); what the deformation added is relaxed or cut apart.
        const input = new Map(r.meshes.map(m => [m.name, m.input_self_crossings]));
        const parts = new Map();
        for (const c of r.components) parts.set(c.mesh, (parts.get(c.mesh) || 0) + c.self_crossings);
        // Since labels some meshes lack keep their slots, Bust 304 (clean input) has one small part
        // folded through itself at 2 edges: allowed only when report.json says so for that part.
        for (const [mesh, n] of parts)
          if (n > 0 && !(n <= input.get(mesh))) {
            const told = r.components.filter(c => c.mesh === mesh && c.self_crossings > 0)
              .every(c => r.warnings.some(w => w.kind === "component_self_crossing" && w.mesh === mesh && w.slot === c.slot));
            if (!told) throw new Error(mesh + ": its parts pass through themselves at " + n + " edges, its input at " + input.get(mesh) + ", and report.json does not say which");
            console.log("note: " + mesh + ": its parts pass through themselves at " + n + " edges (input " + input.get(mesh) + "), reported");
          }
        console.log("parts passing through themselves: " + ([...parts].filter(([, n]) => n > 0).map(([mesh, n]) => mesh + " " + n + " (input " + input.get(mesh) + ")").join(", ") || "none"));' "$work/$category"
      node "$src/tests/node/check_components.mjs" "$work/$category/components" | tail -1
      assembles_every_pick "$work/$category"
      [ "$category" != Ant ] || node "$src/tests/node/check_connected_borders.mjs" "$work/$category"
    done
    # Chair: its arms touch seat and back (a cycle, §7.2): the arm slots are in the kit.
    node -e '
      const k = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
      for (const slot of ["arm.left", "arm.right"])
        if (!k.components.some(c => c.slot === slot)) throw new Error("no component in slot " + slot);' "$work/Chair" ;;
  subset)
    # §7.4 on a generated collection: the pair matrix computed in 1 shard, in 7 shards run as
    # background processes, and in memory gives the same bytes; a lost shard is named and a rerun
    # of all 7 computes only it; the subset's manifest builds.
    rm -rf "$work/creatures" "$work/d1" "$work/d7"
    "$icomp" example "$work/creatures" --count 5 --seed 3 > /dev/null
    "$icomp" dissim "$work/creatures" --shard 1/1 --out "$work/d1" > /dev/null
    for i in 1 2 3 4 5 6 7; do "$icomp" dissim "$work/creatures" --shard $i/7 --out "$work/d7" > "$work/d7.$i.out" 2>&1 & done
    wait
    ls "$work/d7" | sort > "$work/d7.files"
    diff "$work/d7.files" <(for i in 1 2 3 4 5 6 7; do echo "dissim-$i-of-7.json"; done)
    for d in d1 d7; do
      "$icomp" subset "$work/creatures" -k 3 --dissim "$work/$d" --json --out "$work/subset-3.json" --force > "$work/$d.subset.json"
    done
    "$icomp" subset "$work/creatures" -k 3 --json --out "$work/subset-3.json" --force > "$work/memory.subset.json"
    cmp "$work/d1.subset.json" "$work/d7.subset.json"
    cmp "$work/d1.subset.json" "$work/memory.subset.json"
    node -e '
      const j = JSON.parse(require("fs").readFileSync(process.argv[1]));
      const D = j.matrix.d_shape, n = D.length;
      if (n !== 5 || j.subset.length !== 3 || !j.optimal) throw new Error("subset " + JSON.stringify(j.subset));
      // Brute force over the printed matrix: no 3 meshes have a smaller largest pair.
      let best = Infinity;
      for (let a = 0; a < n; ++a) for (let b = a + 1; b < n; ++b) for (let c = b + 1; c < n; ++c)
        best = Math.min(best, Math.max(D[a][b], D[a][c], D[b][c]));
      if (best !== j.max_d_shape) throw new Error("max D_shape " + j.max_d_shape + ", brute force " + best);
      for (let a = 0; a < n; ++a) { if (D[a][a] !== 0) throw new Error("diagonal");
        for (let b = 0; b < n; ++b) if (D[a][b] !== D[b][a] || !(D[a][b] >= 0)) throw new Error("not symmetric"); }' "$work/d1.subset.json"
    "$icomp" inspect "$work/subset-3.json" > "$work/subset.inspect.txt"
    grep -q "3 meshes" "$work/subset.inspect.txt"
    # Shard 3 lost: named, with the command that brings it back; nothing is recomputed.
    rm "$work/d7/dissim-3-of-7.json"
    expect_exit 1 "$icomp" subset "$work/creatures" -k 3 --dissim "$work/d7" --out "$work/subset-3.json" --force
    grep -q "pairs are in no shard" "$work/last.err"
    grep -q "of shard 3/7" "$work/last.err"
    touch -d "2001-01-01" "$work"/d7/*.json
    for i in 1 2 3 4 5 6 7; do "$icomp" dissim "$work/creatures" --shard $i/7 --out "$work/d7" > "$work/d7.$i.out" 2>&1; done
    [ "$(grep -l "already" "$work"/d7.*.out | wc -l)" = 6 ] || { cat "$work"/d7.*.out; exit 1; }
    grep -q "written to" "$work/d7.3.out"
    [ "$(find "$work/d7" -name '*.json' -newermt 2002-01-01 | wc -l)" = 1 ]
    "$icomp" subset "$work/creatures" -k 3 --dissim "$work/d7" --json --out "$work/subset-3.json" --force > "$work/d7.subset.json"
    cmp "$work/d1.subset.json" "$work/d7.subset.json"
    # A file of the user's in a shard's place is kept, not overwritten.
    rm -rf "$work/d2"; mkdir "$work/d2"
    echo "my notes" > "$work/d2/dissim-1-of-2.json"
    expect_exit 1 "$icomp" dissim "$work/creatures" --shard 1/2 --out "$work/d2"
    grep -q "is not shard 1/2 of this collection" "$work/last.err"
    [ "$(cat "$work/d2/dissim-1-of-2.json")" = "my notes" ]
    expect_exit 1 "$icomp" subset "$work/creatures" -k 3 --dissim "$work/d2"   # and subset names it
    grep -q "d2/dissim-1-of-2.json: not a JSON object" "$work/last.err"
    # Shards of another collection are refused by fingerprint.
    rm -rf "$work/other"
    "$icomp" example "$work/other" --count 5 --seed 4 > /dev/null
    expect_exit 1 "$icomp" subset "$work/other" -k 3 --dissim "$work/d1"
    grep -q "computed from another collection" "$work/last.err"
    expect_exit 1 "$icomp" subset "$work/creatures" -k 6
    expect_exit 2 "$icomp" dissim "$work/creatures" --shard 8/7 --out "$work/d7"
    expect_exit 1 "$icomp" subset "$work/creatures" -k 3 --out "$work/subset-3.json"   # exists, no --force
    grep -q "exists; use --force" "$work/last.err"
    # The subset builds, and its kit holds exactly its meshes.
    rm -rf "$work/kit3"
    "$icomp" build "$work/subset-3.json" --out "$work/kit3" > /dev/null 2>&1
    node -e '
      const k = JSON.parse(require("fs").readFileSync(process.argv[1] + "/kit.json"));
      const j = JSON.parse(require("fs").readFileSync(process.argv[2]));
      if (JSON.stringify(k.meshes.map(m => m.name).sort()) !== JSON.stringify([...j.subset].sort()))
        throw new Error("kit meshes " + JSON.stringify(k.meshes.map(m => m.name)) + ", subset " + JSON.stringify(j.subset));' "$work/kit3" "$work/d1.subset.json" ;;
  *) echo "unknown case $case_name"; exit 2 ;;
esac
echo "cli.$case_name: ok"
