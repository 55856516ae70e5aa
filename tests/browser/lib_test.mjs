#!/usr/bin/env node
// Node checks of the page's pure modules (web/lib): zip writer/reader (and other tools opening its archives), kit parsing and assembly
// planning, mesh parsing for painting, hostile mesh and kit files, the page's server (web/serve.mjs)
// and hostile requests to it. No browser.   node tests/browser/lib_test.mjs
// Prints one JSON summary (checks that cannot run here are listed under "skipped"); exit 1 on a failure.
import { deflateRawSync } from 'node:zlib';
import { Worker } from 'node:worker_threads';
import { chmodSync, existsSync, mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, symlinkSync, writeFileSync } from 'node:fs';
import { execFileSync, spawn } from 'node:child_process';
import { request } from 'node:http';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createIcompServer, defaultMounts, listen } from '../../web/serve.mjs';
import { crc32, writeZip, readZip } from '../../web/lib/zip.js';
import { kitFileMap, parseKit, planAssembly, combinations, pickAssembles, randomAssemblingPick, firstAssemblingPick, multiply, invert, IDENTITY, seamGaps, DEFAULT_CLEARANCE_MM,
         connectorText, mmText, seamConnectors, insertsSummary, printHeights, readKitReport, pickHash, pickFromHash, slotWords } from '../../web/lib/kit.js';
import { parseMesh, binaryFileProblem } from '../../web/lib/meshparse.js';
import { userFacingText, isStagingName } from '../../web/lib/names.js';
import { BuildProgress, BUILD_STAGES, bytesText } from '../../web/lib/progress.js';
import { kitFileSet, cycleKitFileSet, NECK_HEIGHT, fixtureComponents, writeStl, writeGlb, write3mf } from './fixture_kit.mjs';
import { checkWithZipTools, zipToolsAccept } from './zip_tools.mjs';

const enc = new TextEncoder();
const checks = [];
const check = (name, ok, detail) => checks.push({ name, ok: !!ok, ...(ok ? {} : { detail }) });
const skipped = [];   // checks that could not run here (not counted as passed): {name, reason}
const skip = (name, reason) => skipped.push({ name, reason });
const throwsWith = (fn, re) => { try { fn(); return false; } catch (e) { return re.test(e.message) ? true : e.message; } };
const close = (a, b, tol = 1e-9) => a.length === b.length && a.every((x, i) => Math.abs(x - b[i]) <= tol);
const apply = (M, [x, y, z]) => [0, 1, 2].map((i) => M[i] * x + M[4 + i] * y + M[8 + i] * z + M[12 + i]);

// ---- zip
check('CRC-32 of "123456789" is the standard check value 0xCBF43926', crc32(enc.encode('123456789')) === 0xcbf43926);
const files = [{ name: 'a.txt', bytes: enc.encode('hello') }, { name: 'dir/b.bin', bytes: Uint8Array.from({ length: 1000 }, (_, i) => (i * 7) & 255) }, { name: 'empty', bytes: new Uint8Array() },
               { name: 'components/part.stl', bytes: enc.encode('solid part\n'.repeat(400)) }, { name: 'components/part.3mf', bytes: write3mf(fixtureComponents()[0].geo) }, { name: 'naïve ü.txt', bytes: enc.encode('utf-8 name') }];
const written = writeZip(files);
const back = readZip(written);
check('zip round-trips names, bytes and order (deflated and stored entries)', back.length === files.length && back.every((f, i) => f.name === files[i].name && Buffer.compare(Buffer.from(f.bytes), Buffer.from(files[i].bytes)) === 0), back.map((f) => f.name));
{
  // The writer's archives must open in other tools; the 3MF (a zip) rides inside stored.
  const dir = mkdtempSync(join(tmpdir(), 'icomp-zip-'));
  const path = join(dir, 'page.zip');
  writeFileSync(path, written);
  const r = checkWithZipTools(path);
  if (r.unzip.missing) skip('zip: unzip -t accepts the writer\'s archive', r.unzip.missing);
  check('zip: Python zipfile opens the writer\'s archive, testzip() is None, names as written, the 3MF inside opens too',
    !r.python.error && r.python.bad === null && r.python.names.join('|') === files.map((f) => f.name).join('|') && r.python.nested['components/part.3mf']?.bad === null, r.python);
  if (!r.unzip.missing) check('zip: unzip -t accepts the writer\'s archive (exit 0)', r.unzip.status === 0, r.unzip);
  // The #37 archive: a central-directory size 12 bytes too large. Both tools must refuse it, or the checks above prove nothing.
  const broken = written.slice(), dv = new DataView(broken.buffer), e = broken.length - 22;
  dv.setUint32(e + 12, dv.getUint32(e + 12, true) + 12, true);
  writeFileSync(join(dir, 'broken.zip'), broken);
  const rb = checkWithZipTools(join(dir, 'broken.zip'));
  check('zip: the tools refuse an archive whose central-directory size is 12 bytes too large (issue #37)', !zipToolsAccept(rb, files.map((f) => f.name)) && !!rb.python.error && (rb.unzip.missing || rb.unzip.status !== 0), rb);
  rmSync(dir, { recursive: true, force: true });
}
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
  const r = readZip(z);
  check('DEFLATE entries are inflated', r.length === 1 && new TextDecoder().decode(r[0].bytes) === 'kit '.repeat(500));
  z[30 + name.length + 3] ^= 0xff;
  let msg = '';
  try { readZip(z, 'broken.zip'); } catch (err) { msg = err.message; }
  check('a damaged entry is reported with the archive and entry names', /^broken\.zip: kit\.txt: /.test(msg), msg);
  const stored = writeZip([{ name: 'image.png', bytes: enc.encode('PNG-like bytes, stored as they are') }]);
  stored[30 + 'image.png'.length] ^= 0xff;   // its first data byte: damage to a stored entry shows only in its CRC
  msg = '';
  try { readZip(stored, 'stored.zip'); } catch (err) { msg = err.message; }
  check('a damaged stored entry is caught by its CRC-32 (fflate does not check it)', msg === 'stored.zip: image.png: CRC mismatch (damaged archive)', msg);
  msg = '';
  try { readZip(enc.encode('PK, but not a zip archive at all; some padding to pass 22 bytes'), 'text.zip'); } catch (err) { msg = err.message; }
  check('a file that is not a zip is named as such', /^text\.zip: not a zip archive/.test(msg), msg);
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
  // the first components do not assemble here (the first torso has no cap towards the optional slot)
  const opening = firstAssemblingPick(k), plain = parseKit(kitFileMap(kitFileSet()));
  check('the pick a kit opens with assembles: the first components when they do, else every slot filled where that can be, with the first that fits',
    !pickAssembles(k, k.slots.map((s) => s.components[0])) && pickAssembles(k, opening) && opening.every((c) => c !== null) && opening[0] !== lacking &&
    firstAssemblingPick(plain).join() === plain.slots.map((s) => s.components[0]).join(), { opening });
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
  // A pick whose slots fall into two groups (torso|legs taken out, every slot optional): icomp
  // refuses it (the picked slots do not join into one object); the page places the root's group
  // only, never the legs as a second root at identity on top of the torso.
  const apart = structuredClone(m);
  apart.borders = apart.borders.filter((b) => b.name !== 'torso|legs');
  for (const s of apart.slots) s.optional = true;
  for (const c of apart.components) c.connections = c.connections.filter((con) => con.border !== 'torso|legs');
  const am = kitFileMap(kitFileSet()); am.set('kit.json', enc.encode(JSON.stringify(apart)));
  const ak = parseKit(am), both = planAssembly(ak, [0, 3, 4]), legsAlone = planAssembly(ak, [null, null, 4]);
  check('slots in two groups: the root\'s group placed, the other named as not placed (icomp refuses the pick)',
    !pickAssembles(ak, [0, 3, 4]) && both.placements.map((p) => ak.slots[p.slot].name).join() === 'torso,head' &&
    both.problems.length === 1 && /^legs not placed: no placed part joins it to torso/.test(both.problems[0]), both);
  check('slots in two groups: one group picked alone assembles, its root at identity',
    pickAssembles(ak, [null, null, 4]) && legsAlone.placements.length === 1 && close(legsAlone.placements[0].transform, IDENTITY) && !legsAlone.problems.length, legsAlone);
  // A border closing a cycle where one side has no frame: placed through the others, and reported.
  const cm = JSON.parse(new TextDecoder().decode(cycleKitFileSet()[0].bytes));
  const legs = cm.components.find((c) => c.id === 'blocky/legs');
  legs.connections = legs.connections.filter((con) => con.border !== 'head|legs');
  const cmap = kitFileMap(cycleKitFileSet()); cmap.set('kit.json', enc.encode(JSON.stringify(cm)));
  const ckit = parseKit(cmap), open = planAssembly(ckit, [0, 2, 4]);
  check('a cycle\'s closing border without a frame on one side: every part placed, the border reported',
    !pickAssembles(ckit, [0, 2, 4]) && open.placements.length === 3 && open.problems.length === 1 && /^border head\|legs: blocky\/legs has no usable connection frame/.test(open.problems[0]), open);
  check('kit-level heat maps are found per mesh', kit.heatmaps.get('blocky') === 'heatmaps/blocky.glb' && !kit.heatmaps.has('round'));
}

// ---- names of the choices: the mesh kit.json gives, else the GLB's stem without the slot
{
  const files = kitFileMap(kitFileSet());
  const m = JSON.parse(new TextDecoder().decode(files.get('kit.json')));
  const named = parseKit(files).components.map((c) => c.name);
  for (const c of m.components) delete c.mesh;
  const unnamed = new Map(files).set('kit.json', enc.encode(JSON.stringify(m)));
  const fromStem = parseKit(unnamed).components.map((c) => `${c.name}<${c.id}`);
  check('component names: the mesh from kit.json (blocky, round), else the GLB stem without "_<slot>"',
    named.join() === 'blocky,round,blocky,round,blocky,round' &&
    parseKit(unnamed).components.every((c, i) => c.name === m.components[i].files.glb.split('/').pop().replace(/\.glb$/, '').replace(/_(torso|head|legs)$/, '')) &&
    !fromStem.some((x) => /_(torso|head|legs)</.test(x)), { named, fromStem });
}

// ---- slot names in words (aria labels)
{
  const cases = [['leg.back_left', 'back-left leg'], ['arm.right', 'right arm'], ['head', 'head'], ['earhorn.left', 'left earhorn'], ['front_paw', 'front paw'],
                 ['leg.2', 'leg 2'], ['antenna.top_front_right', 'top-front-right antenna'], ['wing_tip.left', 'left wing tip']];
  const got = cases.map(([name]) => slotWords(name));
  check('slotWords: leg.back_left -> "back-left leg", arm.right -> "right arm", head -> "head", and more', got.every((g, i) => g === cases[i][1]), got);
  const fromKit = [{ name: 'leg.front_left', label: 'leg', instance: 'front_left' }, { name: 'l.arm.right', label: 'l.arm', instance: 'right' },
                   { name: 'legs', label: 'leg', instance: 0 }, { name: 'tail', label: 'tail', instance: '' }].map(slotWords);
  check('slotWords of a parsed slot uses its label and instance (a label with a dot; no instance: the name)',
    fromKit.join('|') === 'front-left leg|right l.arm|legs|tail', fromKit);
}

// ---- one progress bar over the build's stages (lib/progress.js)
{
  const p = new BuildProgress(BUILD_STAGES), seen = [];
  const reports = [['collection', 0.1], ['collection', 1], ['contours', 0], ['contour flow: head|torso', 0.5], ['contours', 0.5], ['common loops', 0],
                   ['refinement', 0], ['joint refinement', 0.5], ['refinement', 0], ['seams', 0], ['not a stage', 0.9], ['components', 0.8], ['components', 1]];
  for (const [stage, f] of reports) seen.push(p.update(stage, f).overall);
  const total = BUILD_STAGES.reduce((n, s) => n + s.weight, 0), share = (k) => BUILD_STAGES.slice(0, k).reduce((n, s) => n + s.weight, 0) / total;
  check('BuildProgress: the stages\' fractions map onto one bar that never goes back and ends at 1 (stage 2 at 0.5 = its start + half its share)',
    seen.every((x, i) => !i || x >= seen[i - 1]) && Math.abs(seen.at(-1) - 1) < 1e-12 && Math.abs(seen[4] - (share(1) + share(2)) / 2) < 1e-12 &&
    seen[3] === seen[2] && seen[8] === seen[7] && seen[10] === seen[9], seen);
  check('BuildProgress: a sub-stage is found inside its stage, an unknown stage in none',
    p.update('contour flow: a|b', 0).index === 1 && p.update('not a stage', 0).index === -1, null);
  const again = new BuildProgress(BUILD_STAGES);
  again.update('seams', 1);
  check('BuildProgress: a run that starts again (a mesh left out) keeps the bar where it was', again.update('contours', 0).overall === share(6), again.overall);
  check('bytesText: 840 KB, 12.4 MB', bytesText(840e3) === '840 KB' && bytesText(12.4e6) === '12.4 MB', [bytesText(840e3), bytesText(12.4e6)]);
}

// ---- the pick in the URL (#pick=slot:mesh,…)
{
  const k = parseKit(kitFileMap(kitFileSet()));
  const first = k.slots.map((s) => s.components[0]);
  const round = k.slots.map((s) => s.components.find((c) => k.components[c].mesh === 'round'));
  check('pickHash names each slot with its mesh: pick=torso:round,head:round,legs:round', pickHash(k, round) === 'pick=torso:round,head:round,legs:round', pickHash(k, round));
  const every = [];
  for (const t of k.slots[0].components) for (const h of k.slots[1].components) for (const l of k.slots[2].components) every.push([t, h, l]);
  check('pickFromHash(pickHash(pick)) is the pick, for all 8 picks, from any starting pick',
    every.every((p) => { const r = pickFromHash(k, `#${pickHash(k, p)}`, first); return r.problems.length === 0 && r.pick.join() === p.join(); }));
  const r = pickFromHash(k, '#view=1&pick=head:round,tail:x,legs:nosuch,torso', first);
  check('pickFromHash: a slot it does not name keeps its pick; a missing slot, mesh or component is a problem, in words',
    r.pick.join() === [first[0], round[1], first[2]].join() &&
    r.problems.join('|') === 'slot "tail" is not in this kit|legs has no component from mesh "nosuch"|"torso" names no component (expected torso:<mesh>)', r);
  check('pickFromHash: no "pick=" in the hash gives null', pickFromHash(k, '#other=1', first) === null && pickFromHash(k, '', first) === null);
  const opt = parseKit(kitFileMap(kitFileSet()));
  opt.slots[2].optional = true;
  opt.slots[0].name = 'bo,dy:1';   // separators inside a name are percent-encoded
  const empty = [first[0], first[1], null];
  const hash = pickHash(opt, empty), back = pickFromHash(opt, hash, first);
  check('an empty optional slot is "legs:" and comes back empty; names with "," and ":" round-trip encoded',
    hash === 'pick=bo%2Cdy%3A1:blocky,head:blocky,legs:' && back.pick.join() === empty.join() && !back.problems.length, { hash, back });
  check('a required slot cannot be emptied by a link', pickFromHash(k, '#pick=torso:', first).problems[0] === 'torso cannot be left empty');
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

// ---- connectors (kit.json borders[].connector, roles) and print heights (report.json)
{
  check('mmText: at most two decimals, no trailing zeros', [4, 1.75, 0.5, 2.004, 12.3456].map(mmText).join() === '4,1.75,0.5,2,12.35');
  const texts = [{ kind: 'prism', sizeMm: 6, lengthMm: 0 }, { kind: 'peg', sizeMm: 4, lengthMm: 0 }, { kind: 'pin', sizeMm: 1.75, lengthMm: 8 },
                 { kind: 'magnet', sizeMm: 5, lengthMm: 2 }, null, { kind: 'prism', sizeMm: null, lengthMm: 0 }].map(connectorText);
  check('connectorText: "prism 6 mm", "peg 4 mm", "pin 1.75 × 8 mm", "magnet 5 × 2 mm", "none", a legacy "prism"',
    texts.join('|') === 'prism 6 mm|peg 4 mm|pin 1.75 × 8 mm|magnet 5 × 2 mm|none|prism', texts);
  const kit = parseKit(kitFileMap(kitFileSet())), ck = parseKit(kitFileMap(cycleKitFileSet()));
  check('fixture borders read their connectors: peg 4 mm, magnet 5 × 2 mm; cycle fixture: peg, pin 1.75 × 8 mm, none',
    kit.borders.map((b) => connectorText(b.connector)).join('|') === 'peg 4 mm|magnet 5 × 2 mm' &&
    ck.borders.map((b) => connectorText(b.connector)).join('|') === 'peg 4 mm|pin 1.75 × 8 mm|none', [kit.borders, ck.borders].map((k) => k.map((b) => b.connector)));
  const m = JSON.parse(new TextDecoder().decode(kitFileSet()[0].bytes));
  const withManifest = (mutate) => { const k = structuredClone(m); mutate(k); const map = kitFileMap(kitFileSet()); map.set('kit.json', enc.encode(JSON.stringify(k))); return map; };
  const legacy = parseKit(withManifest((k) => { for (const b of k.borders) delete b.connector; }));
  check('a kit.json from before connector kinds: a prism where male_slot is set, none where it is empty',
    legacy.borders.map((b) => connectorText(b.connector)).join('|') === 'prism|none', legacy.borders.map((b) => b.connector));
  check('an unknown connector kind is named, as icomp refuses it', throwsWith(() => parseKit(withManifest((k) => { k.borders[1].connector.kind = 'glue'; })),
    /kit\.json: borders\[1\] \(torso\|legs\)\.connector: kind "glue" is not prism, peg, pin or magnet/) === true);
  check('a connector size that is not a number ≥ 0 is named', throwsWith(() => parseKit(withManifest((k) => { k.borders[0].connector.size_mm = -1; })),
    /borders\[0\] \(torso\|head\)\.connector: "size_mm" must be a number ≥ 0/) === true);

  // what the chimera needs inserted
  const all = (k, pick) => seamConnectors(k, planAssembly(k, pick).placements);
  const s1 = all(kit, [0, 2, 4]);
  check('seamConnectors: both seams, the neck keyed (no insert), the hip a magnet per cap, torso N and legs S to the seam (their roles)',
    s1.length === 2 && s1[0].text === 'peg 4 mm' && s1[0].insert === null && s1[0].roles.join() === 'male,female' &&
    s1[1].insert?.kind === 'magnet' && s1[1].insert.count === 2 && s1[1].insert.poles.map((p) => `${p.slot} ${p.pole}`).join() === 'torso N,legs S', s1);
  const flipped = parseKit(withManifest((k) => { for (const c of k.components) for (const con of c.connections) if (con.border === 'torso|legs') con.role = con.role === 'magnet_north' ? 'magnet_south' : 'magnet_north'; }));
  check('the poles come from the components\' roles (swapped roles: torso S, legs N)', all(flipped, [0, 2, 4])[1].insert.poles.map((p) => p.pole).join() === 'S,N');
  const s2 = all(ck, [1, 3, 5]);
  check('cycle fixture: three seams; the pin seam inserts 1 pin 1.75 × 8 mm, the none seam nothing',
    s2.map((x) => x.text).join('|') === 'peg 4 mm|pin 1.75 × 8 mm|none' && s2[1].insert?.text === '1 pin 1.75 × 8 mm' && s2[1].roles.join() === 'pin_hole,pin_hole' && s2[2].insert === null, s2);
  const sum = insertsSummary([...s1, ...s1, ...s2]);
  check('insertsSummary groups alike inserts: 4 magnets 5 × 2 mm, 1 pin 1.75 × 8 mm', sum.magnets === 4 && sum.pins === 1 &&
    sum.items.map((i) => i.text).join('|') === '4 magnets 5 × 2 mm|1 pin 1.75 × 8 mm', sum);
  const opt = parseKit(kitFileMap(kitFileSet()));
  opt.slots[2].optional = true;
  check('a seam towards an empty optional slot is not listed', all(opt, [0, 2, null]).map((x) => x.name).join() === 'torso|head');

  // report.json's print heights
  const p1 = printHeights(kit.report, kit), p2 = printHeights(ck.report, ck);
  check('printHeights (fixture report.json): built for 120 mm, every seam keyed from 165 mm, joined from 110 mm, no seam without a connector',
    p1?.builtForMm === 120 && p1.keyedMm === 165 && p1.connectedMm === 110 && p1.unconnected.length === 0, p1);
  check('printHeights (cycle fixture): keyed from 260 mm, joined from 150 mm; head|legs (none) fits prism never (null), peg 260, pin 150, magnet 140 mm, with its misses',
    p2?.keyedMm === 260 && p2.connectedMm === 150 && p2.unconnected.length === 1 && p2.unconnected[0].name === 'head|legs' &&
    JSON.stringify(p2.unconnected[0].fits) === '{"prism":null,"peg":260,"pin":150,"magnet":140}' && p2.unconnected[0].misses.length === 3, p2);
  const noReport = parseKit(kitFileMap(kitFileSet().filter((f) => f.name !== 'report.json')));
  check('no report.json: kit.report is null, printHeights is null', noReport.report === null && printHeights(noReport.report, noReport) === null);
  check('a report.json that is not JSON, or says nothing about print heights, gives null (no error)',
    readKitReport(enc.encode('{oops')) === null && readKitReport(new Uint8Array([0xff, 0xfe])) === null &&
    printHeights(readKitReport(enc.encode('{"total_seconds": 3}')), kit) === null);
  check('kit print heights that are null (not even at 16 times) stay null; a report without them leaves them undefined',
    (() => { const r = printHeights({ print_height_mm: 80, connector_print_heights_mm: { every_border_keyed: null, every_border_connected: 95 } }, kit);
             const o = printHeights({ print_height_mm: 80 }, kit);
             return r.keyedMm === null && r.connectedMm === 95 && o.builtForMm === 80 && o.keyedMm === undefined && o.connectedMm === undefined; })());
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
  // binary bytes where text is expected: named as such, never quoted
  const png = Uint8Array.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0, 0, 0, 13, 0x49, 0x48, 0x44, 0x52, 0, 0, 0, 1, 0, 0, 0, 1, 8, 6, 0, 0, 0]);
  const said = ['a.off', 'a.obj', 'a.ply', 'a_labels.txt', 'c.json', 'a.stl', 'a.glb'].map((n) => binaryFileProblem(n, png));
  check('binaryFileProblem: a PNG as OFF, OBJ, PLY, labels, JSON, STL, GLB is named a PNG image, not the format', said.join('|') ===
    'a binary file (a PNG image), not an OFF text file|a binary file (a PNG image), not an OBJ text file|a binary file (a PNG image), not a PLY file|' +
    'a binary file (a PNG image), not a label text file|a binary file (a PNG image), not a JSON text file|a PNG image, not an STL file|a PNG image, not a GLB file', said);
  const noise = Uint8Array.from({ length: 4000 }, (_, i) => (i * 7919 + 13) % 256);
  const latin1 = Uint8Array.from([...enc.encode('# cr'), 0xe9, 0xe9, ...enc.encode(' par un outil\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n')]);
  const plyHead = enc.encode('ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n');
  const binPly = new Uint8Array(plyHead.length + 49); binPly.set(plyHead);
  check('binaryFileProblem: bytes without a known start are "a binary file"; text, Latin-1 comments, a binary PLY body and a binary STL pass',
    binaryFileProblem('n.off', noise) === 'a binary file, not an OFF text file' && binaryFileProblem('ok.off', enc.encode('OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n')) === null &&
    binaryFileProblem('l.obj', latin1) === null && binaryFileProblem('b.ply', binPly) === null && binaryFileProblem('box.stl', writeStl(geo, 'box')) === null &&
    binaryFileProblem('box.glb', writeGlb(geo, { name: 'box' })) === null);
  check('parseMesh says the same for a PNG renamed .off', throwsWith(() => parseMesh('picture.off', png), /^picture\.off: is a binary file \(a PNG image\), not an OFF text file$/) === true);
}

// ---- the engine's words with the user's file names (lib/names.js)
{
  const said = userFacingText('/input-2/bad.off:10: face 3 has index 7; input-1: no mesh has labels; /input-12/input-1.off: found \'\ufffdPNG\u001a\'');
  check('userFacingText: staged paths become file names, the staging folder "the uploaded files", unprintable characters "?"',
    said === "bad.off:10: face 3 has index 7; the uploaded files: no mesh has labels; input-1.off: found '?PNG?'", said);
  check('isStagingName: input-3 is the staging folder, input-3.off, creatures and my-input-3 are not',
    isStagingName('input-3') && !isStagingName('input-3.off') && !isStagingName('creatures') && !isStagingName('my-input-3'));
}

// ---- hostile files: a thrown Error "<file>: what is wrong" within 2 s, never a hang, an
// out-of-memory (each runs in a worker with a 512 MB heap) or a RangeError
{
  const LIB = new URL('../../web/lib/', import.meta.url).href;
  const WORKER = new URL('./hostile_parse_worker.mjs', import.meta.url);
  const runHostile = (data) => new Promise((done) => {
    const w = new Worker(WORKER, { workerData: { libDir: LIB, ...data }, resourceLimits: { maxOldGenerationSizeMb: 512 } });
    const timer = setTimeout(() => { w.terminate(); done({ hang: true }); }, 20000);
    w.once('message', (m) => { clearTimeout(timer); w.terminate(); done(m); });
    w.once('error', (e) => { clearTimeout(timer); done({ crashed: `${e.code ?? e.name}: ${e.message}` }); });
  });
  const hostile = async (name, data, ...res) => {
    const r = await runHostile(data);
    const ok = r.thrown && r.thrown.type === 'Error' && res.every((re) => re.test(r.thrown.message)) && r.ms < 2000;
    check(name, ok, r);
  };
  const mesh = (name, bytes) => ({ kind: 'mesh', name, bytes });
  const geo = fixtureComponents()[0].geo;

  const off = (body) => enc.encode(`OFF\n${body}`);
  await hostile('hostile mesh: OFF header claims 10^12 vertices, 29 bytes follow', mesh('huge.off', enc.encode('OFF\n1000000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n   ')),
    /^huge\.off: /, /1000000000000 vertices/);
  await hostile('hostile mesh: OFF vertex `nan 0 0`', mesh('nan.off', off('3 1 0\nnan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n')), /^nan\.off: /, /vertex 0 has a non-finite coordinate/);
  const stl = writeStl(geo, 'box'), faces = geo.F.length;
  const stlMore = stl.slice(); new DataView(stlMore.buffer).setUint32(80, faces + 100, true);
  const stlFewer = stl.slice(); new DataView(stlFewer.buffer).setUint32(80, faces - 2, true);
  await hostile('hostile mesh: binary STL header claims 100 triangles more than it holds', mesh('more.stl', stlMore), /^more\.stl: /, new RegExp(`header claims ${faces + 100} triangles but the file holds ${faces}`));
  await hostile('hostile mesh: binary STL header claims 2 triangles fewer than it holds', mesh('fewer.stl', stlFewer), /^fewer\.stl: /, new RegExp(`header claims ${faces - 2} triangles but the file holds ${faces}`));
  const solidStl = stlMore.slice(); solidStl.set(enc.encode('solid box'), 0);
  await hostile('hostile mesh: binary STL starting "solid" with a wrong triangle count', mesh('solid.stl', solidStl), /^solid\.stl: /, /header claims \d+ triangles but the file holds/);
  {
    const head = 'ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n';
    const h = enc.encode(head), b = new Uint8Array(h.length + 36 + 4 + 12), dv = new DataView(b.buffer);
    b.set(h); [0, 0, 0, 1, 0, 0, 0, 1, 0].forEach((x, i) => dv.setFloat32(h.length + 4 * i, x, true));
    dv.setUint32(h.length + 36, 0xffffffff, true); [0, 1, 2].forEach((x, i) => dv.setInt32(h.length + 40 + 4 * i, x, true));
    await hostile('hostile mesh: binary PLY face list claims 2^32-1 items', mesh('list.ply', b), /^list\.ply: /, /claims 4294967295 items/);
    const big = enc.encode(head.replace('element vertex 3', 'element vertex 1000000000000'));
    const b2 = new Uint8Array(big.length + 52); b2.set(big);
    await hostile('hostile mesh: binary PLY header claims 10^12 vertices', mesh('verts.ply', b2), /^verts\.ply: /, /vertex claims 1000000000000 items/);
    const empty = enc.encode(head.replace('element vertex 3', 'element junk 1000000000000000\nelement vertex 3').replace('property list uint int', 'property list uchar int'));
    const b3 = new Uint8Array(empty.length + 36 + 13), d3 = new DataView(b3.buffer);
    b3.set(empty); [0, 0, 0, 1, 0, 0, 0, 1, 0].forEach((x, i) => d3.setFloat32(empty.length + 4 * i, x, true));
    b3[empty.length + 36] = 3; [0, 1, 2].forEach((x, i) => d3.setInt32(empty.length + 37 + 4 * i, x, true));
    const r3 = await runHostile(mesh('junk.ply', b3));
    check('hostile mesh: binary PLY with an element of 10^15 items and no properties reads at once', r3.thrown === null && r3.ms < 2000, r3);
    const ascii = enc.encode('ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n');
    await hostile('hostile mesh: ASCII PLY header claims 10^12 vertices', mesh('ascii.ply', ascii), /^ascii\.ply: /, /vertex claims 1000000000000 items/);
  }
  {
    const glb = writeGlb(geo, { name: 'box' }), dv = new DataView(glb.buffer);
    const binHead = 20 + dv.getUint32(12, true);
    dv.setUint32(binHead, dv.getUint32(binHead, true) + (1 << 20), true);
    await hostile('hostile mesh: GLB BIN chunk length runs 1 MiB past the end of the file', mesh('past.glb', glb), /^past\.glb: /, /BIN chunk data length \(\d+ bytes\) runs past the end of the file/);
    const g2 = writeGlb(geo, { name: 'box' }), d2 = new DataView(g2.buffer), jl = d2.getUint32(12, true);
    const gltf = JSON.parse(new TextDecoder().decode(g2.subarray(20, 20 + jl)));
    gltf.accessors[0].count = 1e12;
    const j = enc.encode(JSON.stringify(gltf).padEnd(Math.ceil((JSON.stringify(gltf).length) / 4) * 4, ' ')), rest = g2.subarray(20 + jl);
    const g3 = new Uint8Array(20 + j.length + rest.length), d3 = new DataView(g3.buffer);
    g3.set(g2.subarray(0, 20)); g3.set(j, 20); g3.set(rest, 20 + j.length);
    d3.setUint32(8, g3.length, true); d3.setUint32(12, j.length, true);
    await hostile('hostile mesh: GLB accessor claims 10^12 vertices', mesh('count.glb', g3), /^count\.glb: /, /accessor 0 \(1000000000000 items\) runs past the end of the BIN chunk/);
  }
  for (const ext of ['off', 'obj', 'ply', 'stl', 'glb']) await hostile(`hostile mesh: an empty .${ext} file`, mesh(`empty.${ext}`, new Uint8Array()), new RegExp(`^empty\\.${ext}: is an empty file`));
  for (const ext of ['off', 'obj', 'ply', 'stl', 'glb']) await hostile(`hostile mesh: 5 MB of zero bytes as .${ext}`, mesh(`zeros.${ext}`, new Uint8Array(5 << 20)), new RegExp(`^zeros\\.${ext}: \\S`));

  const m = JSON.parse(new TextDecoder().decode(kitFileSet()[0].bytes));
  const kitWith = (bytes) => { const map = kitFileMap(kitFileSet()); map.set('kit.json', bytes); return { kind: 'kit', files: [...map] }; };
  const json = (mutate) => { const k = structuredClone(m); mutate(k); return enc.encode(JSON.stringify(k)); };
  const deep = '['.repeat(20000) + ']'.repeat(20000);
  await hostile('hostile kit: kit.json nested 20,000 arrays deep', kitWith(enc.encode(deep)), /^kit\.json: JSON nested deeper than 64 levels/);
  await hostile('hostile kit: a kit.json field nested 20,000 arrays deep', kitWith(enc.encode(JSON.stringify(m).replace(/^\{/, `{"extras": ${deep}, `))), /^kit\.json: JSON nested deeper than 64 levels/);
  for (const [what, path] of [['../../../etc/passwd', '../../../etc/passwd'], ['/etc/passwd', '/etc/passwd'], ['components/../../x.glb', 'components/../../x.glb']]) {
    await hostile(`hostile kit: component file ${what}`, kitWith(json((k) => { k.components[0].files.glb = path; })),
      /^kit\.json: component "blocky\/torso" names the file/, /not a path inside the kit folder/);
  }
  await hostile('hostile kit: component file /etc/passwd, fetched by URL (?kit=): refused before fetching', { kind: 'kitPaths', bytes: json((k) => { k.components[1].files.stl = '/etc/passwd'; }) },
    /^kit\.json: component "[^"]+" names the file "\/etc\/passwd", which is not a path inside the kit folder/);
  {
    const bad = json((k) => { k.slots[0].label = 'TORSO_LABEL'; });
    const i = new TextDecoder().decode(bad).indexOf('TORSO_LABEL');
    bad[i] = 0xff; bad[i + 1] = 0xfe;
    await hostile('hostile kit: kit.json that is not UTF-8', kitWith(bad), /^kit\.json is not UTF-8 text/);
  }
  await hostile('hostile kit: 21 optional slots (2^21 fillings to count)', kitWith(json((k) => {
    for (let s = 0; s < 21; ++s) k.slots.push({ name: `extra${s}`, optional: true });
  })), /^kit\.json: 21 optional slots/);
}

// ---- no dangling references: every repository path the page's and these tests' sources name
// exists (docs/…, bench/…, web/…; web/README.md's lib/… paths are under web/), and a section
// quoted after a docs page ("docs/architecture.md, \"The wasm module's API\"") is a heading there.
{
  const REPO = fileURLToPath(new URL('../../', import.meta.url));
  const sources = [...['web', 'web/lib', 'tests/browser', 'tests/browser/mock_wasm'].flatMap((d) => readdirSync(join(REPO, d)).filter((f) => /\.(m?js|html|css|md)$/.test(f)).map((f) => `${d}/${f}`))];
  const missing = [], sections = [];
  let named = 0;
  for (const src of sources) {
    const text = readFileSync(join(REPO, src), 'utf8');
    const inWeb = src === 'web/README.md';
    for (const m of text.matchAll(/(?<![\w/.-])((?:docs|notes|bench|scripts|tests|web|toolchain|native_cli|include|wasm|src)\/[\w./-]*[\w-]\.(?:md|mjs|js|hpp|cpp|sh|txt|json|html)|lib\/[\w-]+\.js)(?![\w/])/g)) {
      const path = m[1].startsWith('lib/') ? (inWeb ? `web/${m[1]}` : null) : m[1];
      if (!path || /^wasm\/icomp\.m?js$/.test(path)) continue;   // the URL /wasm/icomp.mjs, not a path
      named++;
      if (!existsSync(join(REPO, path))) missing.push(`${src}: ${path}`);
    }
    for (const m of text.matchAll(/(docs\/[\w-]+\.md),? "([^"]+)"/g)) {
      sections.push(m[0]);
      const doc = existsSync(join(REPO, m[1])) ? readFileSync(join(REPO, m[1]), 'utf8') : '';
      if (!doc.split('\n').some((line) => /^#+ /.test(line) && line.replace(/^#+ /, '').trim() === m[2].replace(/\s*\n\s*(?:\/\/)?\s*/g, ' '))) missing.push(`${src}: ${m[1]} has no heading "${m[2]}"`);
    }
  }
  check(`no dangling references in the page and its tests: ${named} paths and ${sections.length} sections named, all exist`, named > 20 && sections.length > 0 && !missing.length, { missing, sources });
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
  check('serve: three.js, fflate and the page are served', (await get('/three/build/three.module.js')).status === 200 && /^text\/javascript/.test((await get('/node_modules/fflate/esm/browser.js')).type ?? '') &&
    (await get('/web/index.html')).status === 200);
  check('serve: / redirects to the page', (await get('/')).location === '/web/index.html');
  check('serve: COOP/COEP headers (cross-origin isolation)', (await get('/web/index.html')).coep === 'require-corp');
  check('serve: no escape from a mount (encoded ..)', (await get('/wasm/%2e%2e/%2e%2e/package.json')).status === 404 && (await get('/web/..%2f..%2fpackage.json')).status >= 400);
  // Host header (DNS rebinding): node's fetch cannot set Host, node:http can.
  const port = server.address().port;
  const hostStatus = async (host) => (await rawGet(port, '/web/index.html', host)).status;
  for (const [what, host] of [['Host: evil.example', 'evil.example'], ['Host: evil.example:PORT', `evil.example:${port}`], ['Host: 127.0.0.1.evil.example', '127.0.0.1.evil.example'], ['no Host header', null]]) {
    const st = await hostStatus(host);
    check(`serve: a request with ${what} is refused (403)`, st === 403, st);
  }
  const served = await Promise.all([`localhost:${port}`, `[::1]:${port}`, '127.0.0.1', 'LocalHost'].map(hostStatus));
  check('serve: Host: localhost:PORT, [::1]:PORT, 127.0.0.1 and LocalHost are served', served.every((st) => st === 200), served);
  // A client that leaves before the answer (a page reload) must not leave the file open: the old
  // stream.pipe left 15 of 40 open until garbage collection.
  if (!existsSync('/proc/self/fd')) skip('serve: 40 requests the client drops at once leave no file open', 'no /proc/self/fd here');
  else {
    const fds = () => readdirSync('/proc/self/fd').length, open0 = fds();
    for (let i = 0; i < 40; ++i) {
      await new Promise((done) => {
        const req = request({ host: '127.0.0.1', port, path: '/three/build/three.module.js', agent: false, headers: { Host: `127.0.0.1:${port}` } });
        const timer = setTimeout(() => { req.destroy(); done(); }, 2000);
        req.on('error', () => { clearTimeout(timer); done(); });
        req.on('socket', (sock) => sock.on('connect', () => setImmediate(() => { clearTimeout(timer); req.destroy(); done(); })));
        req.end();
      });
    }
    await new Promise((ok) => setTimeout(ok, 300));
    check('serve: 40 requests the client drops at once leave no file open', fds() <= open0, { before: open0, after: fds() });
  }
  server.close();
  rmSync(dir, { recursive: true, force: true });
}
{
  // Hostile files in a --mount folder, against `node web/serve.mjs` in a child process (a crash or
  // a hang is then a failed check, not this test's end). As root the child runs as nobody, so that
  // a chmod 000 file is unreadable to it; when that cannot be arranged the check says skipped.
  const root = process.getuid?.() === 0;
  const dir = mkdtempSync(join(tmpdir(), 'icomp-serve-hostile-'));
  const m = join(dir, 'm');
  mkdirSync(join(m, 'kit', 'index.html'), { recursive: true });       // a folder named index.html
  mkdirSync(join(m, 'real'), { recursive: true });
  mkdirSync(join(dir, 'outside-dir'));
  writeFileSync(join(m, 'ok.txt'), 'ok\n');
  writeFileSync(join(m, 'real', 'inner.txt'), 'inner\n');
  writeFileSync(join(dir, 'outside.txt'), 'OUTSIDE SECRET\n');
  writeFileSync(join(dir, 'outside-dir', 'f.txt'), 'OUTSIDE SECRET\n');
  writeFileSync(join(m, 'secret.bin'), 'SECRET\n');
  chmodSync(join(m, 'secret.bin'), 0o000);
  symlinkSync(join(dir, 'outside.txt'), join(m, 'out.txt'));
  symlinkSync('/etc/passwd', join(m, 'passwd'));
  symlinkSync(join(dir, 'outside-dir'), join(m, 'outdir'));
  symlinkSync('ok.txt', join(m, 'in.txt'));
  symlinkSync('real', join(m, 'indir'));
  let fifo = false;
  try { execFileSync('mkfifo', [join(m, 'pipe.txt')]); fifo = true; } catch { /* no mkfifo */ }
  for (const d of [dir, m, join(m, 'kit'), join(m, 'real'), join(dir, 'outside-dir')]) chmodSync(d, 0o755);
  // A server that died is started again before the next case (and counted), so each case is judged alone.
  let child = null, deaths = 0, dropped = false;
  const dead = () => !child?.port || child.proc.exitCode !== null || child.proc.signalCode !== null;
  const live = async () => {
    if (!dead() && (await rawGet(child.port, '/m/ok.txt')).body !== 'ok\n') {   // dying: wait for its exit
      await new Promise((ok) => { child.proc.once('exit', ok); child.proc.kill('SIGKILL'); setTimeout(ok, 3000); });
      child.port = 0;
    }
    if (dead()) {
      if (child) { deaths++; child.proc?.kill(); }
      child = await startServer(['--port', '0', '--wasm-dir', dir, '--mount', `/m/=${m}`], root ? { uid: 65534, gid: 65534 } : {});
      dropped = !!child.dropped;
    }
    return child.port;
  };
  const at = async (path, method) => rawGet(await live(), path, undefined, method);
  const alive = async () => { await new Promise((ok) => setTimeout(ok, 50)); return !dead() && (await rawGet(child.port, '/m/ok.txt')).body === 'ok\n'; };
  await live();
  if (!child.port) check('serve (child): starts', false, child);
  else {
    const refused = (r) => [403, 404].includes(r.status) && !/SECRET|root:/.test(r.body ?? '');
    const dirIndex = await at('/m/kit/');
    check('serve: a folder named index.html in a mounted folder: 404/500, and the next request is answered', [404, 500].includes(dirIndex.status) && await alive(), dirIndex);
    const direct = await at('/m/kit/index.html');
    check('serve: a request naming that index.html folder itself: 404/500, still alive', [404, 500].includes(direct.status) && await alive(), direct);
    await live();
    if (root && !dropped) skip('serve: an unreadable (chmod 000) file gives 500/403/404, and the next request is answered', 'running as root and the server could not be started as nobody: root reads chmod 000 files');
    else {
      const r = await at('/m/secret.bin');
      check('serve: an unreadable (chmod 000) file gives 500/403/404, and the next request is answered', [403, 404, 500].includes(r.status) && !/SECRET/.test(r.body ?? '') && await alive(), r);
    }
    if (fifo) {
      const r = await at('/m/pipe.txt');
      check('serve: a FIFO in a mounted folder: 404 at once (never waits for a writer), still alive', r.status === 404 && await alive(), r);
    } else skip('serve: a FIFO in a mounted folder: 404 at once (never waits for a writer), still alive', 'mkfifo not available');
    for (const [what, path] of [['a link to a file outside the mount', '/m/out.txt'], ['a link to /etc/passwd', '/m/passwd'], ['a file in a linked folder outside the mount', '/m/outdir/f.txt']]) {
      const r = await at(path);
      check(`serve: ${what} is refused (403/404)`, refused(r) && await alive(), r);
    }
    const inLink = await at('/m/in.txt'), inDir = await at('/m/indir/inner.txt');
    check('serve: links that stay inside the mount are served (a file link, a folder link)', inLink.status === 200 && inLink.body === 'ok\n' && inDir.status === 200 && inDir.body === 'inner\n', { inLink, inDir });
    const head = await at('/m/ok.txt', 'HEAD');
    check('serve: HEAD of a mounted file: 200, Content-Length, no body', head.status === 200 && head.headers['content-length'] === '3' && head.body === '', head);
    check('serve (child): never exited during the hostile requests', deaths === 0 && !dead(), { deaths, stderr: child.stderr?.().slice(0, 300) });
  }
  child.proc?.kill();
  rmSync(dir, { recursive: true, force: true });
}

const ok = checks.every((c) => c.ok);
console.log(JSON.stringify({ test: 'lib', ok, passed: checks.filter((c) => c.ok).length, total: checks.length, failed: checks.filter((c) => !c.ok), skipped }, null, 1));
process.exitCode = ok ? 0 : 1;

// One request through node:http (it can set Host; host null: no Host header at all). Never throws:
// a connection error or no answer within 3 s is a status of its own.
function rawGet(port, path, host = `127.0.0.1:${port}`, method = 'GET') {
  return new Promise((done) => {
    const req = request({ host: '127.0.0.1', port, path, method, setHost: false, headers: host === null ? {} : { Host: host } }, (res) => {
      let body = '';
      res.setEncoding('utf8');
      res.on('data', (d) => { body += d; });
      res.on('end', () => { clearTimeout(timer); done({ status: res.statusCode, headers: res.headers, body: body.slice(0, 200) }); });
      res.on('error', (e) => { clearTimeout(timer); done({ status: `response error: ${e.message}` }); });
    });
    const timer = setTimeout(() => { req.destroy(); done({ status: 'no answer within 3 s' }); }, 3000);
    req.on('error', (e) => { clearTimeout(timer); done({ status: `connection error: ${e.code ?? e.message}` }); });
    req.end();
  });
}

// `node web/serve.mjs ARGS` (as uid/gid when given and allowed); resolves with its port once it prints its URL.
function startServer(args, ids) {
  const SERVE = fileURLToPath(new URL('../../web/serve.mjs', import.meta.url));
  const attempt = (opts) => new Promise((done) => {
    let out = '', err = '', proc;
    try { proc = spawn(process.execPath, [SERVE, ...args], { stdio: ['ignore', 'pipe', 'pipe'], ...opts }); } catch (e) { done({ error: e.message }); return; }
    const timer = setTimeout(() => done({ proc, error: 'no URL printed within 10 s', stderr: () => err }), 10000);
    proc.on('error', (e) => { clearTimeout(timer); done({ error: e.message }); });
    proc.stderr.on('data', (d) => { err += d; });
    proc.stdout.on('data', (d) => {
      out += d;
      const mm = /http:\/\/127\.0\.0\.1:(\d+)\//.exec(out);
      if (mm) { clearTimeout(timer); done({ proc, port: Number(mm[1]), dropped: !!opts.uid, stderr: () => err }); }
    });
    proc.on('exit', (code) => { clearTimeout(timer); done({ proc, error: `exited ${code}`, stderr: () => err }); });
  });
  return attempt(ids).then((r) => (r.port || !ids.uid ? r : (r.proc?.kill(), attempt({}))));
}

