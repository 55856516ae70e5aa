#!/usr/bin/env node
// Node checks of the page's pure modules (web/lib): zip writer/reader, kit parsing and assembly
// planning, mesh parsing for painting. No browser.   node tests/browser/lib_test.mjs
import { deflateRawSync } from 'node:zlib';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createIcompServer, defaultMounts, listen } from '../../web/serve.mjs';
import { crc32, writeZip, readZip } from '../../web/lib/zip.js';
import { kitFileMap, parseKit, planAssembly, combinations, pickAssembles, randomAssemblingPick, multiply, invert, IDENTITY, seamGaps, DEFAULT_CLEARANCE_MM } from '../../web/lib/kit.js';
import { parseMesh } from '../../web/lib/meshparse.js';
import { kitFileSet, cycleKitFileSet, NECK_HEIGHT, fixtureComponents, writeStl, writeGlb } from './fixture_kit.mjs';

const enc = new TextEncoder();
const checks = [];
const check = (name, ok, detail) => checks.push({ name, ok: !!ok, ...(ok ? {} : { detail }) });
const throwsWith = (fn, re) => { try { fn(); return false; } catch (e) { return re.test(e.message) ? true : e.message; } };
const close = (a, b, tol = 1e-9) => a.length === b.length && a.every((x, i) => Math.abs(x - b[i]) <= tol);
const apply = (M, [x, y, z]) => [0, 1, 2].map((i) => M[i] * x + M[4 + i] * y + M[8 + i] * z + M[12 + i]);

// ---- zip
check('CRC-32 of "123456789" is the standard check value 0xCBF43926', crc32(enc.encode('123456789')) === 0xcbf43926);
const files = [{ name: 'a.txt', bytes: enc.encode('hello') }, { name: 'dir/b.bin', bytes: Uint8Array.from({ length: 1000 }, (_, i) => (i * 7) & 255) }, { name: 'empty', bytes: new Uint8Array() }];
const back = await readZip(writeZip(files));
check('STORED zip round-trips names and bytes', back.length === 3 && back.every((f, i) => f.name === files[i].name && Buffer.compare(Buffer.from(f.bytes), Buffer.from(files[i].bytes)) === 0));
{
  // hand-built DEFLATE entry (method 8), as written by common zip tools
  const data = enc.encode('kit '.repeat(500)), comp = deflateRawSync(data), name = enc.encode('kit.txt');
  const z = new Uint8Array(30 + name.length + comp.length + 46 + name.length + 22), dv = new DataView(z.buffer);
  dv.setUint32(0, 0x04034b50, true); dv.setUint16(8, 8, true); dv.setUint32(14, crc32(data), true);
  dv.setUint32(18, comp.length, true); dv.setUint32(22, data.length, true); dv.setUint16(26, name.length, true);
  z.set(name, 30); z.set(comp, 30 + name.length);
  const cd = 30 + name.length + comp.length;
  dv.setUint32(cd, 0x02014b50, true); dv.setUint16(cd + 10, 8, true); dv.setUint32(cd + 16, crc32(data), true);
  dv.setUint32(cd + 20, comp.length, true); dv.setUint32(cd + 24, data.length, true); dv.setUint16(cd + 28, name.length, true);
  z.set(name, cd + 46);
  const e = cd + 46 + name.length;
  dv.setUint32(e, 0x06054b50, true); dv.setUint16(e + 8, 1, true); dv.setUint16(e + 10, 1, true);
  dv.setUint32(e + 12, 46 + name.length, true); dv.setUint32(e + 16, cd, true);
  const r = await readZip(z);
  check('DEFLATE entries are inflated', r.length === 1 && new TextDecoder().decode(r[0].bytes) === 'kit '.repeat(500));
  z[30 + name.length + 3] ^= 0xff;
  let msg = '';
  try { await readZip(z, 'broken.zip'); } catch (err) { msg = err.message; }
  check('a damaged entry is reported with the archive name', /^broken\.zip: /.test(msg), msg);
}

// ---- kit
check('4x4 inverse: M · M^-1 = I', (() => { const M = [0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 2, 0, 5, -3, 7, 1]; return close(multiply(M, invert(M)), IDENTITY, 1e-12); })());
const kit = parseKit(kitFileMap(kitFileSet().map((f) => ({ name: `mykit/${f.name}`, bytes: f.bytes }))));
check('folder prefix is stripped and the fixture parses: 3 slots, 2 borders, 6 components', kit.slots.length === 3 && kit.borders.length === 2 && kit.components.length === 6);
check('combinations = product of components per slot = 8', combinations(kit) === 8);
{
  // every combination: each neighbour's border frame must land on its parent's (mating caps coincide)
  let worst = 0;
  const comps = kit.slots.map((s) => s.components);
  for (const t of comps[0]) for (const h of comps[1]) for (const l of comps[2]) {
    const { placements, problems } = planAssembly(kit, [t, h, l]);
    if (problems.length || placements[0].slot !== 0) { worst = Infinity; break; }
    const T = new Map(placements.map((p) => [p.slot, p.transform]));
    for (const b of kit.borders) {
      const A = multiply(T.get(b.slotA), kit.components[[t, h, l][b.slotA]].connections.get(b.index).frame);
      const B = multiply(T.get(b.slotB), kit.components[[t, h, l][b.slotB]].connections.get(b.index).frame);
      worst = Math.max(worst, ...A.map((x, i) => Math.abs(x - B[i])));
    }
  }
  check('all 8 assemblies: root = torso (most borders), border frames coincide (1e-9)', worst < 1e-9, worst);
  const { placements } = planAssembly(kit, [0, 3, 5]);
  const head = fixtureComponents()[3];
  const bottom = apply(placements.find((p) => p.slot === 1).transform, [0, 0, 0]);
  check('round head (frame = identity) lands with its neck on the blocky torso top (0, 60, 0)', close(bottom, [0, 60, 0], 1e-9) && head.id === 'round/head', bottom);
  const same = planAssembly(kit, [0, 2, 4]).placements;
  check('components of one mesh (blocky, shared coordinates) assemble in place: all transforms = I', same.every((p) => close(p.transform, IDENTITY, 1e-9)), same);
}
{
  // An optional slot, and a component without a cap towards it: counted picks = picks that assemble.
  const k = parseKit(kitFileMap(kitFileSet()));
  const leaf = k.borders[0].slotA === 0 ? k.borders[0].slotB : k.borders[0].slotA;
  k.slots[leaf].optional = true;
  const lacking = k.slots[0].components[0];
  k.components[lacking].connections.delete(k.borders[0].index);
  const options = k.slots.map((s) => [...s.components, ...(s.optional ? [null] : [])]);
  let assembling = 0;
  const walk = (s, pick) => {
    if (s === k.slots.length) { assembling += pickAssembles(k, pick) ? 1 : 0; return; }
    for (const c of options[s]) walk(s + 1, [...pick, c]);
  };
  walk(0, []);
  const brute = (() => {  // by hand: the component without the cap takes only the empty slot
    let n = 0;
    const seen = k.slots.map((s) => s.components.length);
    for (const c of k.slots[0].components) n += (c === lacking ? 1 : seen[leaf] + 1) * seen.filter((_, s) => s !== 0 && s !== leaf).reduce((a, b) => a * b, 1);
    return n;
  })();
  check('optional slot: combinations = picks that assemble = the count by hand', combinations(k) === assembling && assembling === brute, { combinations: combinations(k), assembling, brute });
  let seq = 0.37;
  const random = () => (seq = (seq * 9301 + 0.49297) % 1);
  check('random picks assemble', Array.from({ length: 50 }, () => randomAssemblingPick(k, random)).every((p) => pickAssembles(k, p)));
}
{
  const m = JSON.parse(new TextDecoder().decode(kitFileSet()[0].bytes));
  const bad = (mutate) => { const k = structuredClone(m); mutate(k); const map = kitFileMap(kitFileSet()); map.set('kit.json', enc.encode(JSON.stringify(k))); return () => parseKit(map); };
  check('unknown slot reference is named', throwsWith(bad((k) => { k.components[2].slot = 'tail'; }), /component "blocky\/head"\.slot refers to slot "tail"/) === true);
  check('a frame that is not 16 numbers is named', throwsWith(bad((k) => { k.components[0].connections[0].frame = [1, 2]; }), /blocky\/torso.*frame for border torso\|head/) === true);
  check('wrong format is rejected', throwsWith(bad((k) => { k.format = 'other'; }), /"format"/) === true);
  check('no kit.json among the files says what to choose', throwsWith(() => kitFileMap([{ name: 'x.glb', bytes: new Uint8Array() }]), /no kit\.json/) === true);
  const tree = structuredClone(m);
  tree.components.find((c) => c.id === 'round/head').connections = [];
  const map = kitFileMap(kitFileSet()); map.set('kit.json', enc.encode(JSON.stringify(tree)));
  const r = planAssembly(parseKit(map), [0, 3, 4]);
  check('a missing frame leaves that slot unplaced and is reported', r.placements.length === 2 && /torso\|head: round\/head/.test(r.problems[0]), r);
  check('kit-level heat maps are found per mesh', kit.heatmaps.get('blocky') === 'heatmaps/blocky.glb' && !kit.heatmaps.has('round'));
}

// ---- seam gaps (icomp's assembly/seam_gap.hpp)
{
  // The fixture's slot graph is a tree: every border of every pick closes.
  const picks = [];
  for (const t of kit.slots[0].components) for (const h of kit.slots[1].components) for (const l of kit.slots[2].components) picks.push([t, h, l]);
  let worst = 0, seams = 0, cycles = 0;
  for (const pick of picks) for (const g of seamGaps(kit, planAssembly(kit, pick).placements)) { worst = Math.max(worst, g.gapMm); seams++; cycles += g.closesCycle; }
  check('tree fixture: all 8 picks, both seams close (gap 0 to 1e-9 mm), none closes a cycle', seams === 16 && cycles === 0 && worst <= 1e-9, { seams, cycles, worst });
  check('a kit.json without clearance_mm reads as icomp\'s default clearance, 0.15 mm', kit.clearanceMm === DEFAULT_CLEARANCE_MM && DEFAULT_CLEARANCE_MM === 0.15);

  // The cycle fixture: head|legs closes the cycle, and opens by |neck(torso) − neck(head's mesh)|.
  const cycleKit = (files) => parseKit(kitFileMap(files));
  const ck = cycleKit(cycleKitFileSet());
  let off = 0, closing = 0;
  for (const pick of picks) {
    const gaps = seamGaps(ck, planAssembly(ck, pick).placements);
    const last = gaps.find((g) => ck.borders[g.border].name === 'head|legs');
    const expected = Math.abs(NECK_HEIGHT[ck.components[pick[0]].mesh] - NECK_HEIGHT[ck.components[pick[1]].mesh]);
    closing += gaps.length === 3 && gaps.filter((g) => g.closesCycle).length === 1 && last.closesCycle;
    off = Math.max(off, Math.abs(last.gapMm - expected), ...gaps.filter((g) => g !== last).map((g) => g.gapMm));
  }
  check('cycle fixture: head|legs closes the cycle in all 8 picks; its gap is 4 mm where torso and head come from different meshes, else 0 (1e-9)', closing === 8 && off <= 1e-9, { closing, off });

  // One frame moved by a known translation on the closing border opens the all-blocky pick by its length.
  const mk = cycleKit(cycleKitFileSet({ move: [0.3, 0.4, 1.2], clearanceMm: 1.25 }));   // |(0.3, 0.4, 1.2)| = 1.3
  const gaps = seamGaps(mk, planAssembly(mk, [0, 2, 4]).placements);
  const g = gaps.find((x) => mk.borders[x.border].name === 'head|legs');
  check('a frame moved by (0.3, 0.4, 1.2) on the closing border: gap 1.3 mm (1e-9), over the kit\'s 1.25 mm clearance', Math.abs(g.gapMm - 1.3) <= 1e-9 && g.overClearance && gaps.filter((x) => x.overClearance).length === 1, gaps);
  check('a clearance_mm that is not a number is named', throwsWith(() => cycleKit(cycleKitFileSet({ clearanceMm: 'loose' })), /kit\.json: "clearance_mm" is not a number/) === true);
}

// ---- mesh parsing (vertex order must match the file for painted weights)
{
  const off = parseMesh('q.off', enc.encode('OFF\n# quad\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n'));
  check('OFF: quad fans into 2 triangles, vertex order kept', off.positions.length === 12 && Array.from(off.indices).join() === '0,1,2,0,2,3');
  const obj = parseMesh('q.obj', enc.encode('v 0 0 0\nv 1 0 0\nv 1 1 0\ng part\nf 1/1 2/2 3/3\nf -3 -1 -2\n'));
  check('OBJ: slashes and negative indices', Array.from(obj.indices).join() === '0,1,2,0,2,1');
  const ply = parseMesh('t.ply', enc.encode('ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n'));
  check('PLY ascii', ply.positions.length === 9 && ply.indices.length === 3);
  const geo = fixtureComponents()[0].geo;
  const stl = parseMesh('box.stl', writeStl(geo, 'box'));
  check('binary STL welds a closed box back to 8 vertices / 12 faces', stl.positions.length === 24 && stl.indices.length === 36);
  const glb = parseMesh('box.glb', writeGlb(geo, { name: 'box' }));
  check('GLB: flat-shaded box has 36 vertices / 12 faces', glb.positions.length === 108 && glb.indices.length === 36);
  check('bad OFF index is reported with the file and face', throwsWith(() => parseMesh('bad.off', enc.encode('OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n')), /^bad\.off: face 0 refers to vertex 9/) === true);
  check('unsupported format is named', throwsWith(() => parseMesh('x.3ds', new Uint8Array(4)), /x\.3ds: cannot preview \.3ds/) === true);
}

// ---- serve.mjs
{
  const dir = mkdtempSync(join(tmpdir(), 'icomp-serve-'));
  writeFileSync(join(dir, 'icomp.wasm'), new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0]));
  writeFileSync(join(dir, 'icomp.mjs'), 'export default 1;\n');
  const server = createIcompServer(defaultMounts(dir));
  const base = await listen(server, 0);
  const get = async (path, method = 'GET') => { const r = await fetch(base + path, { method, redirect: 'manual' }); return { status: r.status, type: r.headers.get('content-type'), coep: r.headers.get('cross-origin-embedder-policy'), location: r.headers.get('location') }; };
  check('serve: listens on 127.0.0.1 only', server.address().address === '127.0.0.1', server.address());
  check('serve: .wasm is application/wasm', (await get('/wasm/icomp.wasm')).type === 'application/wasm');
  check('serve: .mjs is JavaScript, HEAD works', /^text\/javascript/.test((await get('/wasm/icomp.mjs', 'HEAD')).type));
  check('serve: three.js and the page are served', (await get('/three/build/three.module.js')).status === 200 && (await get('/web/index.html')).status === 200);
  check('serve: / redirects to the page', (await get('/')).location === '/web/index.html');
  check('serve: COOP/COEP headers (cross-origin isolation)', (await get('/web/index.html')).coep === 'require-corp');
  check('serve: no escape from a mount (encoded ..)', (await get('/wasm/%2e%2e/%2e%2e/package.json')).status === 404 && (await get('/web/..%2f..%2fpackage.json')).status >= 400);
  server.close();
  rmSync(dir, { recursive: true, force: true });
}

const ok = checks.every((c) => c.ok);
console.log(JSON.stringify({ test: 'lib', ok, passed: checks.filter((c) => c.ok).length, total: checks.length, failed: checks.filter((c) => !c.ok) }, null, 1));
process.exitCode = ok ? 0 : 1;
