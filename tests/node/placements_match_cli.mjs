// The page places each component of a pick where `icomp assemble` does (issue #37, item 8): the
// page reads kit.json with web/lib/kit.js parseKit and places every slot's holder with planAssembly
// (viewer.js setPick: holder.matrix = placement.transform, column-major); icomp places them with
// assembly/assemble.hpp place_components, and `icomp assemble --json` prints its placements (per
// component, the 4x4 transform row-major). On each kit and pick checked here:
//   - the page's rule says a pick assembles (pickAssembles) exactly when icomp assembles it;
//   - for a pick that assembles: the same components placed, each one's transform within TOLERANCE
//     entry by entry (1e-9; mm for the translation), no problem reported by the page, and
//     every seam's gap (seamGaps) within TOLERANCE of icomp's, with the same closes_cycle;
//   - for a pick that does not: the page reports a problem and places no part away from the part
//     it places first (the root); a pick whose slots fall into several groups places the root's
//     group exactly where icomp places that group picked alone;
//   - every component GLB's nodes carry no transform of their own (the holder's is the whole
//     placement).
// Picks: every all-from-one-mesh pick (per group of the slot graph where it has several), picks
// drawn by the page's randomAssemblingPick, icomp's own --random picks, and picks of any component
// per slot (where slots are optional or components lack a cap, many of these do not assemble).
//
// usage: node placements_match_cli.mjs <icomp> <work dir>
//          the generated kits: 3 creatures (a tree of slots), 3 chairs (cycles, §7.2), and the
//          creatures' kit cut into three groups of slots (head|neck and tail|torso taken out,
//          every slot optional: icomp build refuses a collection whose slot graph falls apart,
//          slot_graph_disconnected, but reads and assembles such a kit)
//        node placements_match_cli.mjs <icomp> <work dir> --kit KIT [--data DIR]
//          one kit; with --data (the collection KIT was built from): exit 77 (skipped) when DIR
//          is absent, and when KIT has no kit.json the kit is built from DIR into the work dir
// Prints one line per kit and a summary; exit 0 when every check passes, 1 otherwise.
import { execFileSync, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { kitFileMap, parseKit, planAssembly, pickAssembles, randomAssemblingPick, seamGaps } from '../../web/lib/kit.js';

const TOLERANCE = 1e-9;
const RANDOM_PICKS = 30;      // drawn by the page's randomAssemblingPick
const CLI_RANDOM_PICKS = 20;  // icomp assemble --random 1..20
const ANY_PICKS = 30;         // any component (or none, in an optional slot) per slot

const args = process.argv.slice(2);
const [icomp, work] = args;
const option = (name) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : undefined; };
if (!icomp || !work || args.slice(2).some((a, i) => i % 2 === 0 && a !== '--kit' && a !== '--data')) {
  console.error('usage: placements_match_cli.mjs <icomp> <work dir> [--kit KIT [--data DIR]]');
  process.exit(2);
}
const data = option('--data');
if (data !== undefined && !fs.existsSync(data)) { console.log(`skipped: no ${data} (../shared/data)`); process.exit(77); }
fs.mkdirSync(work, { recursive: true });
const out = path.join(work, 'chimera.stl');

let failures = 0;
const fail = (msg) => { if (failures < 40) console.log(`FAIL ${msg}`); ++failures; };
const run = (argv) => execFileSync(icomp, argv, { stdio: ['ignore', 'pipe', 'pipe'], maxBuffer: 1 << 28 }).toString();

// The kit as the page opens a folder: every file, by its path inside the kit.
function pageKit(dir) {
  const set = [];
  const walk = (d) => {
    for (const e of fs.readdirSync(path.join(dir, d), { withFileTypes: true })) {
      const rel = d ? `${d}/${e.name}` : e.name;
      if (e.isDirectory()) walk(rel);
      else set.push({ name: rel, bytes: fs.readFileSync(path.join(dir, rel)) });
    }
  };
  walk('');
  return parseKit(kitFileMap(set));
}

// A GLB's JSON chunk: its nodes must not move the geometry (the page adds the GLB's scene to the
// slot's holder, whose matrix is the placement).
function glbNodeTransforms(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (dv.getUint32(0, true) !== 0x46546c67 || dv.getUint32(16, true) !== 0x4e4f534a) return ['not a GLB with a JSON chunk'];
  const json = JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + dv.getUint32(12, true))));
  const identity = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
  const moved = [];
  for (const [i, n] of (json.nodes ?? []).entries()) {
    if (n.matrix && n.matrix.some((x, k) => x !== identity[k])) moved.push(`node ${i} matrix`);
    if (n.translation && n.translation.some((x) => x !== 0)) moved.push(`node ${i} translation`);
    if (n.rotation && (n.rotation[0] || n.rotation[1] || n.rotation[2] || n.rotation[3] !== 1)) moved.push(`node ${i} rotation`);
    if (n.scale && n.scale.some((x) => x !== 1)) moved.push(`node ${i} scale`);
  }
  return moved;
}

// The kit's slot graph in groups (connected pieces), each a list of slot indices.
function slotGroups(kit) {
  const group = kit.slots.map(() => -1), groups = [];
  for (const s of kit.slots) {
    if (group[s.index] >= 0) continue;
    const g = [s.index];
    group[s.index] = groups.length;
    for (let q = 0; q < g.length; ++q)
      for (const b of kit.borders) {
        const t = b.slotA === g[q] ? b.slotB : b.slotB === g[q] ? b.slotA : -1;
        if (t >= 0 && group[t] < 0) { group[t] = groups.length; g.push(t); }
      }
    groups.push(g);
  }
  return groups;
}

// icomp assemble on a pick (per slot a component index or null): {ok, json | message}.
function cliAssemble(dir, kit, pick) {
  const text = kit.slots.filter((s) => pick[s.index] != null).map((s) => `${s.name}=${kit.components[pick[s.index]].mesh}`).join(',');
  const r = spawnSync(icomp, ['assemble', dir, '--pick', text, '--out', out, '--force', '--json'], { maxBuffer: 1 << 28 });
  if (r.status === 0) return { ok: true, json: JSON.parse(r.stdout.toString()) };
  if (r.status !== 1) throw new Error(`icomp assemble --pick ${text}: exit ${r.status}: ${r.stderr}`);
  return { ok: false, message: r.stderr.toString().trim() };
}

const rowMajor = (m) => [0, 1, 2, 3].flatMap((r) => [0, 1, 2, 3].map((c) => m[c * 4 + r]));
const label = (kit, pick) => kit.slots.filter((s) => pick[s.index] != null).map((s) => `${s.name}=${kit.components[pick[s.index]].mesh}`).join(',') || '(nothing)';

// Compares the page's placements with icomp's, component by component (each is placed once; the
// order they are listed in moves nothing); returns the largest difference of a transform entry.
function comparePlacements(kit, pick, placements, cli, what) {
  const ours = placements.map((p) => kit.components[p.component].id), theirs = cli.placements.map((p) => p.component);
  if ([...ours].sort().join('\n') !== [...theirs].sort().join('\n')) { fail(`${what}: the page places ${ours.join(', ')}; icomp ${theirs.join(', ')}`); return Infinity; }
  const at = new Map(cli.placements.map((p) => [p.component, p.transform]));
  let worst = 0;
  placements.forEach((p, i) => {
    const a = rowMajor(p.transform), b = at.get(ours[i]);
    for (let k = 0; k < 16; ++k) worst = Math.max(worst, Math.abs(a[k] - b[k]));
  });
  if (!(worst <= TOLERANCE)) fail(`${what}: a transform entry differs by ${worst}`);
  return worst;
}

function checkKit(name, dir) {
  const kit = pageKit(dir);
  const stats = { name, picks: 0, refused: 0, placement: 0, gap: 0, groups: slotGroups(kit).length, by: {} };
  for (const c of kit.components) {
    const moved = glbNodeTransforms(kit.files.get(c.glb));
    if (moved.length) fail(`${name}: ${c.glb}: ${moved.join(', ')} (the page would move it again)`);
  }
  const seen = new Set();
  const check = (pick, source) => {
    const key = pick.join(',');
    if (seen.has(key)) return;
    seen.add(key);
    const what = `${name}, ${source} pick ${label(kit, pick)}`;
    const cli = cliAssemble(dir, kit, pick);
    const page = planAssembly(kit, pick);
    if (pickAssembles(kit, pick) !== cli.ok) {
      fail(`${what}: the page says it ${pickAssembles(kit, pick) ? 'assembles' : 'does not assemble'}, icomp ${cli.ok ? 'assembles it' : `refuses it: ${cli.message}`}`);
      return;
    }
    if (!cli.ok) {
      ++stats.refused;
      if (!page.problems.length) fail(`${what}: icomp refuses it (${cli.message}); the page reports no problem`);
      // What the page does show: the root's group, placed as icomp places that group alone.
      const root = page.placements.filter((p) => !p.via);
      if (root.length > 1) fail(`${what}: the page places ${root.length} parts as roots (${root.map((p) => kit.slots[p.slot].name).join(', ')})`);
      const alone = kit.slots.map((s) => (page.placements.some((p) => p.slot === s.index) ? pick[s.index] : null));
      if (page.placements.length && pickAssembles(kit, alone)) {
        const sub = cliAssemble(dir, kit, alone);
        if (!sub.ok) fail(`${what}: icomp refuses the root's group alone: ${sub.message}`);
        else stats.placement = Math.max(stats.placement, comparePlacements(kit, alone, page.placements, sub.json, `${what} (the root's group)`));
      }
      return;
    }
    ++stats.picks;
    const kind = source.replace(/ \d+$/, '');
    stats.by[kind] = (stats.by[kind] ?? 0) + 1;
    if (page.problems.length) fail(`${what}: the page reports ${page.problems.join('; ')}`);
    stats.placement = Math.max(stats.placement, comparePlacements(kit, pick, page.placements, cli.json, what));
    const gaps = new Map(seamGaps(kit, page.placements).map((g) => [kit.borders[g.border].name, g]));
    if (gaps.size !== cli.json.seams.length) fail(`${what}: the page measures ${gaps.size} seams, icomp ${cli.json.seams.length}`);
    for (const s of cli.json.seams) {
      const g = gaps.get(s.border);
      if (!g) { fail(`${what}: the page measures no seam ${s.border}`); continue; }
      const d = Math.abs(g.gapMm - s.gap_mm);
      stats.gap = Math.max(stats.gap, d);
      if (!(d <= TOLERANCE) || g.closesCycle !== s.closes_cycle) fail(`${what}: seam ${s.border}: page ${g.gapMm} mm (closes a cycle: ${g.closesCycle}), icomp ${s.gap_mm} mm (${s.closes_cycle})`);
    }
  };

  // Every all-from-one-mesh pick; where the slot graph has several groups, one per group too (the
  // whole pick fills them all and does not assemble).
  const groups = slotGroups(kit);
  for (const mesh of new Set(kit.components.map((c) => c.mesh))) {
    const whole = kit.slots.map((s) => s.components.find((ci) => kit.components[ci].mesh === mesh) ?? null);
    check(whole, 'one-mesh');
    if (groups.length > 1) for (const g of groups) check(whole.map((c, s) => (g.includes(s) ? c : null)), 'one-mesh group');
  }
  let state = 0x9e3779b9;  // a fixed sequence, so a failure repeats
  const random = () => { state = (Math.imul(state, 1664525) + 1013904223) >>> 0; return state / 2 ** 32; };
  for (let i = 0; i < RANDOM_PICKS; ++i) check(randomAssemblingPick(kit, random), 'random');
  for (let seed = 1; seed <= CLI_RANDOM_PICKS; ++seed) {
    const j = JSON.parse(run(['assemble', dir, '--random', String(seed), '--out', out, '--force', '--json']));
    const pick = kit.slots.map((s) => (s.name in j.pick ? s.components.find((ci) => kit.components[ci].mesh === j.pick[s.name]) ?? null : null));
    check(pick, `icomp --random ${seed}`);
  }
  for (let i = 0; i < ANY_PICKS; ++i) {
    const pick = kit.slots.map((s) => {
      const options = [...s.components, ...(s.optional ? [null] : [])];
      return options[Math.floor(random() * options.length)];
    });
    if (pick.some((c) => c != null)) check(pick, 'any');
  }
  console.log(`${name}: ${kit.slots.length} slots in ${stats.groups} group(s), ${kit.borders.length} borders, ${kit.components.length} components: ` +
              `${stats.picks} picks placed (${Object.entries(stats.by).map(([k, n]) => `${n} ${k}`).join(', ')}), max |page - icomp| ${stats.placement.toExponential(2)} (transform entry), ` +
              `${stats.gap.toExponential(2)} mm (seam gap); ${stats.refused} picks refused by both`);
  return stats;
}

// The creatures' kit cut into groups: the borders taken out (and every component's frame on them),
// every slot optional so that each group's picks assemble on their own.
function cutKit(from, to, borders) {
  fs.rmSync(to, { recursive: true, force: true });
  fs.cpSync(from, to, { recursive: true });
  const m = JSON.parse(fs.readFileSync(path.join(to, 'kit.json'), 'utf8'));
  for (const b of borders) if (!m.borders.some((x) => x.name === b)) throw new Error(`${from}: no border ${b} to take out`);
  m.borders = m.borders.filter((b) => !borders.includes(b.name));
  for (const s of m.slots) s.optional = true;
  for (const c of m.components) c.connections = (c.connections ?? []).filter((k) => !borders.includes(k.border));
  fs.writeFileSync(path.join(to, 'kit.json'), JSON.stringify(m, null, 2));
}

const all = [];
const kitOption = option('--kit');
if (kitOption !== undefined) {
  let dir = kitOption;
  if (!fs.existsSync(path.join(dir, 'kit.json'))) {
    if (data === undefined) { console.error(`${dir} holds no kit.json`); process.exit(1); }
    dir = path.join(work, 'kit');
    if (!fs.existsSync(path.join(dir, 'kit.json'))) {
      console.log(`${kitOption} holds no kit.json: building ${data} into ${dir}`);
      fs.rmSync(dir, { recursive: true, force: true });
      run(['build', data, '--out', dir, '--threads', '2']);
    }
  }
  all.push(checkKit(path.basename(path.resolve(dir)), dir));
} else {
  const build = (name, exampleArgs) => {
    const input = path.join(work, name), dir = path.join(work, `${name}-kit`);
    fs.rmSync(input, { recursive: true, force: true });
    fs.rmSync(dir, { recursive: true, force: true });
    run(['example', input, ...exampleArgs]);
    run(['build', input, '--out', dir, '--threads', '2']);
    return dir;
  };
  const creatures = build('creatures', ['--count', '3']);
  const chairs = build('chairs', ['--kind', 'chairs', '--count', '3']);
  const cut = path.join(work, 'creatures-in-groups-kit');
  cutKit(creatures, cut, ['head|neck', 'tail|torso']);
  all.push(checkKit('creatures', creatures), checkKit('chairs', chairs));
  const grouped = checkKit('creatures in groups', cut);
  all.push(grouped);
  if (grouped.groups !== 3) fail(`creatures in groups: ${grouped.groups} groups of slots, expected 3`);
  if (!grouped.refused) fail('creatures in groups: no pick filled several groups');
}
const picks = all.reduce((n, s) => n + s.picks, 0), refused = all.reduce((n, s) => n + s.refused, 0);
console.log(`${picks} picks placed as icomp places them (max ${Math.max(...all.map((s) => s.placement)).toExponential(2)}), ${refused} refused by both; ${failures} failures`);
process.exit(failures === 0 && picks > 0 ? 0 : 1);
