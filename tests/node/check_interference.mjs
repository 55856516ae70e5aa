// Independent check of `icomp assemble --json`'s interference list and stability (issue #35):
//   node check_interference.mjs <kit dir> <assemble json>...
// For each chimera, every pair of its placed components (the kit's STL files, moved by the
// placements the JSON gives) is intersected with manifold-3d, and
//   - the verdicts agree: icomp lists a pair as interfering exactly when manifold-3d's common volume
//     is over 1 mm³, with a band of ±10 % around that threshold where either verdict is accepted;
//   - where both volumes are over 1 mm³ they agree within 10 %;
//   - where the kit's report.json has the build's sibling table, two siblings (slots sharing a
//     placed neighbour) are listed there exactly when manifold-3d finds them interfering (same band);
//   - the centre of mass (recomputed from the placed STL triangles) agrees within 0.01 mm, and a
//     chimera stands upright (icomp: stands, tilt 0) exactly when the centre's projection lies in
//     the support polygon recomputed here from the lowest points.
// Prints a summary line; exit code 0 iff every check passes on at least one chimera.
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import Module from 'manifold-3d';

const wasm = await Module();
wasm.setup();
const { Manifold, Mesh } = wasm;

function readStl(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const n = dv.getUint32(80, true);
  if (84 + 50 * n !== bytes.length) throw new Error(`binary STL of ${n} triangles should be ${84 + 50 * n} bytes`);
  const positions = new Float32Array(9 * n), triangles = new Uint32Array(3 * n);
  for (let t = 0; t < n; ++t) {
    for (let k = 0; k < 9; ++k) positions[9 * t + k] = dv.getFloat32(84 + 50 * t + 12 + 4 * k, true);
    for (let k = 0; k < 3; ++k) triangles[3 * t + k] = 3 * t + k;
  }
  return { positions, triangles };
}

const [kitDir, ...files] = process.argv.slice(2);
if (!kitDir || files.length === 0) { console.error('usage: check_interference.mjs <kit dir> <assemble json>...'); process.exit(2); }
const kit = JSON.parse(readFileSync(join(kitDir, 'kit.json'), 'utf8'));
const stlOf = new Map(kit.components.map((c) => [c.id, c.files.stl]));
const cache = new Map();
function solid(id) {
  if (!cache.has(id)) {
    const { positions, triangles } = readStl(readFileSync(join(kitDir, stlOf.get(id))));
    const mesh = new Mesh({ numProp: 3, vertProperties: positions, triVerts: triangles });
    mesh.merge();
    cache.set(id, { manifold: new Manifold(mesh), positions });
  }
  return cache.get(id);
}
// Row-major 4×4 → manifold's column-major Mat4.
const affine = (m) => [0, 1, 2, 3].flatMap((c) => [m[c], m[4 + c], m[8 + c], m[12 + c]]);

// The build's sibling table (report.json sibling_interference, when the kit has one): two placed
// slots sharing a placed neighbour interfere exactly when (neighbour, one, other) is listed. A
// table estimated from random picks (samples > 0) lists only the triples those picks met.
let report = null;
try { report = JSON.parse(readFileSync(join(kitDir, 'report.json'), 'utf8')); } catch { /* a kit without a report */ }
const table = report?.sibling_interference?.interfering_triples && !(report.sibling_interference.samples > 0)
  ? new Set(report.sibling_interference.interfering_triples.map(([h, a, b]) => [h, ...[a, b].sort()].join(' ')))
  : null;
const neighbours = new Map(kit.slots.map((s) => [s.name, new Set()]));
for (const b of kit.borders) { neighbours.get(b.slot_a).add(b.slot_b); neighbours.get(b.slot_b).add(b.slot_a); }
const slotOf = new Map(kit.components.map((c) => [c.id, c.slot]));
let siblingPairs = 0;

let failures = 0, pairs = 0, interfering = 0, chimeras = 0, worstRel = 0, stands = 0, settled = 0;
const fail = (msg) => { console.log('FAIL ' + msg); ++failures; };
for (const file of files) {
  const j = JSON.parse(readFileSync(file, 'utf8'));
  ++chimeras;
  const placed = j.placements.map((p) => ({ id: p.component, m: solid(p.component).manifold.transform(affine(p.transform)), t: p.transform }));
  const listed = new Map(j.interference.map((o) => [o.a + ' ' + o.b, o]));
  for (let a = 0; a < placed.length; ++a)
    for (let b = a + 1; b < placed.length; ++b) {
      ++pairs;
      const ours = listed.get(placed[a].id + ' ' + placed[b].id);
      const theirs = Manifold.intersection(placed[a].m, placed[b].m).volume();
      const ourVolume = ours ? ours.volume_mm3 : 0, ourVerdict = ours ? ours.interferes : false;
      const where = `${file}: ${placed[a].id} and ${placed[b].id}`;
      if (theirs > 1) ++interfering;
      const nearThreshold = Math.abs(theirs - 1) <= 0.1;
      if (ourVerdict !== theirs > 1 && !nearThreshold) fail(`${where}: icomp says ${ourVerdict ? '' : 'not '}interfering (${ourVolume.toFixed(3)} mm³), manifold-3d ${theirs.toFixed(3)} mm³`);
      if (table) {
        const sa = slotOf.get(placed[a].id), sb = slotOf.get(placed[b].id);
        const hubs = placed.filter((h) => neighbours.get(slotOf.get(h.id)).has(sa) && neighbours.get(slotOf.get(h.id)).has(sb));
        if (hubs.length) {
          ++siblingPairs;
          const listedInTable = hubs.some((h) => table.has([h.id, ...[placed[a].id, placed[b].id].sort()].join(' ')));
          if (listedInTable !== theirs > 1 && !nearThreshold)
            fail(`${where}: the build's sibling table says ${listedInTable ? '' : 'not '}interfering, manifold-3d ${theirs.toFixed(3)} mm³`);
        }
      }
      if (theirs > 1 && ourVolume > 1) {
        const rel = Math.abs(ourVolume - theirs) / theirs;
        worstRel = Math.max(worstRel, rel);
        if (rel > 0.1) fail(`${where}: volume ${ourVolume.toFixed(3)} mm³, manifold-3d ${theirs.toFixed(3)} mm³`);
      }
    }
  // Centre of mass from manifold-3d's volumes and the placed STL vertices' triangle fans.
  let volume = 0;
  const moment = [0, 0, 0];
  let lowest = Infinity;
  const points = [];
  for (const p of placed) {
    const { positions } = solid(p.id);
    const t = p.t;
    const at = (k) => [0, 1, 2].map((r) => t[4 * r] * positions[3 * k] + t[4 * r + 1] * positions[3 * k + 1] + t[4 * r + 2] * positions[3 * k + 2] + t[4 * r + 3]);
    for (let tri = 0; tri < positions.length / 9; ++tri) {
      const [x, y, z] = [at(3 * tri), at(3 * tri + 1), at(3 * tri + 2)];
      const v = (x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0]) + x[2] * (y[0] * z[1] - y[1] * z[0])) / 6;
      volume += v;
      for (let c = 0; c < 3; ++c) moment[c] += v * (x[c] + y[c] + z[c]) / 4;
    }
    for (let k = 0; k < positions.length / 3; ++k) { const q = at(k); points.push(q); lowest = Math.min(lowest, q[1]); }
  }
  const com = moment.map((m) => m / volume);
  const d = Math.hypot(...com.map((c, i) => c - j.stability.centre_of_mass_mm[i]));
  if (!(d < 0.01)) fail(`${file}: centre of mass ${com.map((c) => c.toFixed(3))}, icomp ${j.stability.centre_of_mass_mm.map((c) => c.toFixed(3))}`);
  // Support polygon in (z, x), gift wrapping over the contact points (independent of icomp's hull).
  const contact = points.filter((q) => q[1] <= lowest + 0.5).map((q) => [q[2], q[0]]);
  const c = [com[2], com[0]];
  const hull = [];
  if (contact.length >= 3) {
    let start = contact.reduce((best, q) => (q[0] < best[0] || (q[0] === best[0] && q[1] < best[1]) ? q : best));
    let p = start;
    do {
      hull.push(p);
      let next = contact[0] === p ? contact[1] : contact[0];
      for (const q of contact) {
        const cross = (next[0] - p[0]) * (q[1] - p[1]) - (next[1] - p[1]) * (q[0] - p[0]);
        if (cross < 0 || (cross === 0 && Math.hypot(q[0] - p[0], q[1] - p[1]) > Math.hypot(next[0] - p[0], next[1] - p[1]))) next = q;
      }
      p = next;
    } while (p !== start && hull.length <= contact.length);
  }
  const inside = hull.length >= 3 && hull.every((p, i) => {
    const q = hull[(i + 1) % hull.length];
    return (q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0]) > 0;
  });
  // Standing upright (no lean) is what this polygon decides; a chimera icomp lets lean onto
  // uneven feet must not stand upright here.
  const upright = j.stability.stands && j.stability.tilt_deg === 0;
  if (inside !== upright && Math.abs(j.stability.margin_mm) > 0.05)
    fail(`${file}: icomp says it ${j.stability.stands ? 'stands' : 'tips'} (leaning ${j.stability.tilt_deg}°, margin ${j.stability.margin_mm} mm), the recomputed upright polygon says ${inside ? 'stands' : 'does not stand'} upright`);
  if (inside) ++stands;
  if (j.stability.stands) ++settled;
}
console.log(`${chimeras} chimeras, ${pairs} pairs (${table ? siblingPairs + ' of them siblings, checked against the build\'s sibling table' : 'no sibling table'}): ${interfering} interfering by manifold-3d, volumes within ${(100 * worstRel).toFixed(1)} % where both > 1 mm³; ${stands} stand upright, ${settled} stand leaning at most 10°; ${failures} failures`);
process.exit(failures === 0 && chimeras > 0 ? 0 : 1);
