// The bindings build the same kit as the native CLI from the same files: the built-in example
// (3 creatures, seed 1) is written by the wasm module, built natively by `icomp build` and in wasm
// by buildKit, and the two kits compared.
//   with §4 contour optimization off and on: same slots, borders, components, connector roles and
//   triangle counts; every STL corner within STL_TOLERANCE of the print height (where a cap took
//   the other diagonal of a near-cocircular quad, each corner's nearest corner); every connector
//   frame and common-loop coordinate (doubles in kit.json) within the test's own tolerance.
//   Natively Eigen's SIMD is off (CMakeLists.txt, ICOMP_EIGEN_SIMD), so both builds run the same
//   arithmetic up to the C libraries' (glibc against musl). With SIMD the kits parted by 8.6e-9 of
//   the print height with §4 (its contour flow amplifies last-bit differences about 1e8-fold) and,
//   before §5.2 fitted each mesh back onto its rest pose, by 4.6e-5 along the meshes' free rigid
//   drift. With §4 the two builds once parted at the flow's first step (3.4e-2 of the print
//   height): coincident contour vertices made closest-segment near-ties that each build broke its
//   own way; SegmentTree now treats distances within 1e-13 as ties (spatial/aabb_tree.hpp).
// usage: node kit_matches_cli.mjs <icomp.mjs> <native icomp executable> <work dir>
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [modulePath, cli, work] = process.argv.slice(2);
// Of the print height. STL corners are float32, so two doubles a hair apart can round one step
// apart: one step of a coordinate below 128 mm is at most 7.6e-6 mm, 9.5e-8 of the 80 mm height
// (measured: 6e-9, one step of a coordinate between 4 and 8 mm).
const STL_TOLERANCE = 1e-7;

const { default: createIcomp } = await import(pathToFileURL(modulePath).href);
const icomp = await createIcomp();
fs.rmSync(work, { recursive: true, force: true });
const input = path.join(work, 'input');
fs.mkdirSync(input, { recursive: true });
const collection = await icomp.exampleCollection(3, 1);
for (const f of collection) fs.writeFileSync(path.join(input, f.name), f.bytes);

function nativeKit(name, flags) {
  const out = path.join(work, name);
  execFileSync(cli, ['build', input, '--out', out, ...flags], { stdio: ['ignore', 'ignore', 'pipe'] });
  const files = new Map();
  const walk = (dir) => {
    for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
      const p = path.join(dir, e.name);
      if (e.isDirectory()) walk(p);
      else files.set(path.relative(out, p).split(path.sep).join('/'), new Uint8Array(fs.readFileSync(p)));
    }
  };
  walk(out);
  return files;
}
async function wasmKit(options) {
  const kit = await icomp.buildKit(collection, JSON.stringify(options), () => true);
  return new Map(Array.from(kit, (f) => [f.name, f.bytes]));
}
const json = (files, name) => JSON.parse(new TextDecoder().decode(files.get(name)));
function stlVertices(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const triangles = view.getUint32(80, true), out = new Float64Array(triangles * 9);
  for (let t = 0; t < triangles; ++t)
    for (let k = 0; k < 9; ++k) out[t * 9 + k] = view.getFloat32(84 + t * 50 + 12 + k * 4, true);
  return out;
}
// Largest distance from a corner of `a` to the nearest corner of `b` (flat xyz arrays), by a sweep
// over corners sorted by x.
function nearestCornerDistance(a, b) {
  const order = Array.from({ length: b.length / 3 }, (_, i) => i).sort((i, j) => b[3 * i] - b[3 * j]);
  const xs = order.map((i) => b[3 * i]);
  let worst = 0;
  for (let i = 0; i < a.length; i += 3) {
    let best = Infinity;
    let lo = 0, hi = xs.length;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (xs[mid] < a[i]) lo = mid + 1; else hi = mid; }
    for (let dir of [-1, 1])
      for (let k = dir < 0 ? lo - 1 : lo; k >= 0 && k < xs.length && Math.abs(xs[k] - a[i]) < best; k += dir) {
        const j = 3 * order[k];
        best = Math.min(best, Math.hypot(b[j] - a[i], b[j + 1] - a[i + 1], b[j + 2] - a[i + 2]));
      }
    worst = Math.max(worst, best);
  }
  return worst;
}
function countReordered(a, b) {
  let n = 0;
  for (let t = 0; t < a.length; t += 9) {
    let d = 0;
    for (let k = 0; k < 9; ++k) d = Math.max(d, Math.abs(a[t + k] - b[t + k]));
    if (d > 1e-3) ++n;
  }
  return n;
}
const structure = (kit) => ({
  slots: kit.slots,
  borders: kit.borders.map((b) => b.name ?? b),
  components: kit.components.map((c) => `${c.id} ${c.mesh} ${c.slot}`).sort(),
});

// Same slots, borders, components, connector roles and triangle counts; returns the largest
// difference of an STL corner (stl) and of a connector frame entry or common-loop coordinate
// (exact), relative to the print height.
function compareKits(native, wasm) {
  const a = json(native, 'kit.json'), b = json(wasm, 'kit.json');
  assert.deepEqual(structure(b), structure(a));
  const height = 80;  // the default print height (mm)
  let worst = 0, exact = 0, flipped = 0;
  a.borders.forEach((border, i) => {
    const other = b.borders[i].common_loop;
    assert.equal(other.length, border.common_loop.length, `${border.name}: common loop size`);
    border.common_loop.forEach((p, k) => p.forEach((x, d) => { exact = Math.max(exact, Math.abs(x - other[k][d]) / height); }));
  });
  const byId = new Map(b.components.map((c) => [c.id, c]));
  for (const ca of a.components) {
    const cb = byId.get(ca.id);
    assert.deepEqual(cb.connections.map((c) => `${c.border} ${c.role}`), ca.connections.map((c) => `${c.border} ${c.role}`), ca.id);
    for (let i = 0; i < ca.connections.length; ++i)
      for (let k = 0; k < 16; ++k) exact = Math.max(exact, Math.abs(ca.connections[i].frame[k] - cb.connections[i].frame[k]) / (k >= 12 ? height : 1));
    const va = stlVertices(native.get(ca.files.stl)), vb = stlVertices(wasm.get(cb.files.stl));
    assert.equal(vb.length, va.length, `${ca.id}: triangle count`);
    // Corner by corner, except that a cap's triangulation may take the other diagonal of a
    // (near-)cocircular quad: then every corner of either file must lie on a corner of the other.
    let inOrder = 0;
    for (let i = 0; i < va.length; ++i) inOrder = Math.max(inOrder, Math.abs(va[i] - vb[i]) / height);
    if (inOrder > STL_TOLERANCE) {
      const one = nearestCornerDistance(va, vb), other = nearestCornerDistance(vb, va);
      flipped += countReordered(va, vb);
      worst = Math.max(worst, one / height, other / height);
    } else {
      worst = Math.max(worst, inOrder);
    }
  }
  console.log(`largest difference of the print height over ${a.components.length} components: STL corners ` +
              `${worst.toExponential(2)} (${flipped} triangles with their corners in another place: a different diagonal), ` +
              `connector frames and common loops ${exact.toExponential(2)}`);
  return { stl: worst, exact };
}

// #9 asks for 1e-9. Measured 3.4e-12 without §4 and 1.1e-12 with it.
test('without §4: the same kit, STL within one float32 step, frames and loops within 1e-9 of the print height', async () => {
  const d = compareKits(nativeKit('native-no-contour', ['--no-contour-optimization']), await wasmKit({ contour_optimization: false }));
  assert.ok(d.stl <= STL_TOLERANCE, `STL ${d.stl}`);
  assert.ok(d.exact <= 1e-9, `frames and loops ${d.exact}`);
});

test('with §4: the same kit, STL within one float32 step, frames and loops within 1e-9 of the print height', async () => {
  const d = compareKits(nativeKit('native', []), await wasmKit({}));
  assert.ok(d.stl <= STL_TOLERANCE, `STL ${d.stl}`);
  assert.ok(d.exact <= 1e-9, `frames and loops ${d.exact}`);
});

// The page's questions about one chimera (KitSession: report, randomFittingPick, plates) get the
// answers the CLI gives: `icomp assemble --json` and `icomp plate` on the same kit.
test('KitSession answers as icomp assemble --json and icomp plate do', () => {
  const out = path.join(work, 'native-session');
  const files = [...nativeKit('native-session', []).entries()].map(([name, bytes]) => ({ name, bytes }));
  const session = new icomp.KitSession(files);
  const cliJson = (args) => JSON.parse(execFileSync(cli, args, { encoding: 'utf8' }));
  let worst = 0;
  for (let seed = 1; seed <= 4; ++seed) {
    const cliReport = cliJson(['assemble', out, '--random', String(seed), '--out', path.join(work, `chimera-${seed}.stl`), '--force', '--json']);
    const report = JSON.parse(session.report(JSON.stringify(cliReport.pick)));
    assert.deepEqual(report.pick, cliReport.pick);
    assert.deepEqual(report.placements.map((p) => p.component), cliReport.placements.map((p) => p.component));
    report.placements.forEach((p, i) => p.transform.forEach((x, k) => { worst = Math.max(worst, Math.abs(x - cliReport.placements[i].transform[k])); }));
    assert.equal(report.stability.stands, cliReport.stability.stands);
    assert.ok(Math.abs(report.stability.margin_mm - cliReport.stability.margin_mm) < 1e-6);
    assert.deepEqual(report.interference.map((o) => `${o.a} ${o.b} ${o.interferes}`), cliReport.interference.map((o) => `${o.a} ${o.b} ${o.interferes}`));
    assert.deepEqual(report.seams.map((s) => s.border), cliReport.seams.map((s) => s.border));
  }
  assert.ok(worst < 1e-9, `placements differ by ${worst}`);
  // A random pick that fits and stands, confirmed by the CLI.
  const fitting = JSON.parse(session.randomFittingPick(1, 300));
  assert.ok(fitting.tries >= 1 && fitting.tries <= 300);
  if (fitting.pick !== null) {
    const pick = Object.entries(fitting.pick).map(([s, m]) => `${s}=${m}`).join(',');
    const check = cliJson(['assemble', out, '--pick', pick, '--out', path.join(work, 'fitting.stl'), '--force', '--json']);
    assert.equal(check.stability.stands, true);
    assert.ok(check.interference.every((o) => !o.interferes));
  }
  console.log(`KitSession: placements within ${worst.toExponential(2)} mm of icomp assemble's; a fitting pick after ${fitting.tries} tries` +
              (fitting.pick === null ? ' (none found)' : ''));
  // The plates: the same objects and placements as icomp plate's, and the independent reader agrees.
  const wasmPlate = path.join(work, 'plate-wasm.3mf'), cliPlate = path.join(work, 'plate-cli.3mf');
  fs.writeFileSync(wasmPlate, session.plates('', 120, 120, 3));
  execFileSync(cli, ['plate', out, '--all', '--bed', '120x120', '--gap', '3', '--out', cliPlate, '--force']);
  const items = (file) => [...fs.readFileSync(file).toString('latin1').matchAll(/<item objectid="(\d+)" transform="([^"]+)"/g)]
    .map((m) => [m[1], m[2].split(' ').map(Number)]);
  const a = items(wasmPlate), b = items(cliPlate);
  assert.equal(a.length, JSON.parse(fs.readFileSync(path.join(out, 'kit.json'), 'utf8')).components.length);
  assert.deepEqual(a.map((x) => x[0]), b.map((x) => x[0]));
  let plateWorst = 0;
  a.forEach(([, m], i) => m.forEach((x, k) => { plateWorst = Math.max(plateWorst, Math.abs(x - b[i][1][k])); }));
  assert.ok(plateWorst < 1e-6, `plate transforms differ by ${plateWorst}`);
  const parts = a.length;
  execFileSync('python3', [path.join(path.dirname(new URL(import.meta.url).pathname), '../cli/check_plate_3mf.py'), wasmPlate, out, '120', '120', '3', String(parts)],
               { stdio: 'inherit' });
});
