// Reads an icomp kit (kit.json + component files, see docs/kit-format.md) into a resolved model
// and plans its assembly: root = slot with most borders (ties: slot order); a neighbour n across
// border b of a placed component c gets T_n = T_c · F_c,b · F_n,b^-1; and measures the seam gaps
// as icomp's assembly/seam_gap.hpp does; says which connector each seam has, what goes into it by
// hand, and what report.json says about print heights. No dependencies (pure JS).

const utf8 = new TextDecoder('utf-8', { fatal: true });

// As icomp reads kits (io/kit_io.hpp, io/gltf.hpp): kit.json must be UTF-8 JSON nested at most
// 64 levels deep, its component files relative paths inside the kit folder (no "..", ".", empty
// part or backslash, not absolute), and at most 20 of its slots optional (kMaxOptionalSlots).
export const MAX_JSON_DEPTH = 64;
export const MAX_OPTIONAL_SLOTS = 20;

export function isKitPath(p) {
  if (typeof p !== 'string' || !p || p[0] === '/') return false;
  return p.split('/').every((part) => part && part !== '.' && part !== '..' && !/[\\\0]/.test(part));
}

// Whether JSON text nests arrays/objects deeper than `limit` (strings skipped); no recursion.
export function jsonNestedDeeper(text, limit = MAX_JSON_DEPTH) {
  let depth = 0, inString = false;
  for (let i = 0; i < text.length; ++i) {
    const c = text.charCodeAt(i);
    if (inString) { if (c === 92) ++i; else if (c === 34) inString = false; }
    else if (c === 34) inString = true;
    else if (c === 91 || c === 123) { if (++depth > limit) return true; }
    else if (c === 93 || c === 125) --depth;
  }
  return false;
}

// kit.json bytes -> its JSON value; throws an Error naming the file (not UTF-8, too deep, not JSON).
export function readKitManifest(bytes, name = 'kit.json') {
  let text;
  try { text = utf8.decode(bytes); } catch { throw new Error(`${name} is not UTF-8 text`); }
  if (jsonNestedDeeper(text)) throw new Error(`${name}: JSON nested deeper than ${MAX_JSON_DEPTH} levels`);
  try { return JSON.parse(text); } catch (e) { throw new Error(`${name} is not valid JSON: ${e.message}`); }
}

function componentPathProblem(id, path) {
  const shown = path.length > 80 ? `${path.slice(0, 80)}…` : path;
  return `component ${JSON.stringify(String(id))} names the file ${JSON.stringify(shown)}, which is not a path inside the kit folder`;
}

// The files a kit.json names (component files, and heatmaps/<mesh>.glb where that is a path inside
// the kit), for fetching a kit over HTTP. A component file outside the kit folder is refused.
export function kitFilePaths(m, name = 'kit.json') {
  const paths = new Set();
  for (const [i, c] of (Array.isArray(m?.components) ? m.components : []).entries()) {
    if (!c?.files || typeof c.files !== 'object') continue;
    for (const p of Object.values(c.files)) {
      if (typeof p !== 'string') continue;
      if (!isKitPath(p)) throw new Error(`${name}: ${componentPathProblem(c.id ?? `component${i}`, p)}`);
      paths.add(p);
    }
  }
  for (const mesh of Array.isArray(m?.meshes) ? m.meshes : []) {
    const p = `heatmaps/${mesh?.name}.glb`;
    if (typeof mesh?.name === 'string' && isKitPath(p)) paths.add(p);
  }
  return [...paths];
}

function baseName(p) { return p.slice(p.lastIndexOf('/') + 1); }

// fileSet: [{name, bytes}] where names may carry a leading folder ("mykit/kit.json" from a folder
// picker). Returns Map(path relative to the folder holding kit.json -> bytes).
export function kitFileMap(fileSet) {
  const norm = fileSet.map((f) => ({ name: f.name.replace(/\\/g, '/').replace(/^\.?\/+/, ''), bytes: f.bytes }));
  const manifests = norm.filter((f) => baseName(f.name) === 'kit.json').sort((a, b) => a.name.length - b.name.length);
  if (!manifests.length) {
    throw new Error(`no kit.json among the ${norm.length} file(s) given (${norm.slice(0, 4).map((f) => f.name).join(', ')}${norm.length > 4 ? ', …' : ''}); ` +
                    'choose the folder written by `icomp build`, or kit.json together with its components/*.glb');
  }
  const prefix = manifests[0].name.slice(0, manifests[0].name.length - 'kit.json'.length);
  const map = new Map();
  for (const f of norm) {
    if (f.name.startsWith(prefix)) map.set(f.name.slice(prefix.length), f.bytes);
    else if (!map.has(f.name)) map.set(f.name, f.bytes);
  }
  return map;
}

// Finds a kit-relative path; falls back to a unique base-name match (files picked without folders).
export function lookupFile(files, path) {
  if (!path) return null;
  const clean = String(path).replace(/\\/g, '/').replace(/^\.?\/+/, '');
  if (files.has(clean)) return clean;
  const b = baseName(clean), hits = [...files.keys()].filter((k) => baseName(k) === b);
  return hits.length === 1 ? hits[0] : null;
}

// A kit.json written before kits recorded their connectors' clearance: icomp's default
// (ConnectorOptions::clearance, as Kit::clearance_mm reads it).
export const DEFAULT_CLEARANCE_MM = 0.15;

function isMatrix(a) { return Array.isArray(a) && a.length === 16 && a.every(Number.isFinite); }

// --- connectors (kit.json borders[].connector, docs/kit-format.md) -----------------------------
export const CONNECTOR_KINDS = Object.freeze(['prism', 'peg', 'pin', 'magnet']);
export const KEYED_KINDS = Object.freeze(['prism', 'peg']);

// A border's connector as Kit reads it (assembly/kit.hpp): null for none; a kit.json written before
// connectors had kinds has no "connector" and a prism wherever male_slot is set (its size unknown).
function borderConnector(b, where, fail) {
  if (!b || !('connector' in b)) return typeof b?.male_slot === 'string' && b.male_slot ? { kind: 'prism', sizeMm: null, lengthMm: 0 } : null;
  const c = b.connector;
  if (c === null) return null;
  if (typeof c !== 'object' || Array.isArray(c)) fail(`${where}.connector must be an object or null`);
  if (!CONNECTOR_KINDS.includes(c.kind)) fail(`${where}.connector: kind ${JSON.stringify(c.kind ?? null)} is not prism, peg, pin or magnet`);
  for (const k of ['size_mm', 'length_mm']) if (!(Number.isFinite(c[k]) && c[k] >= 0)) fail(`${where}.connector: "${k}" must be a number ≥ 0`);
  return { kind: c.kind, sizeMm: c.size_mm, lengthMm: c.length_mm };
}

// Millimetres as the page shows them: at most two decimals, no trailing zeros (4, 1.75, 0.5).
export function mmText(x) { return Number.isFinite(x) ? String(Math.round(x * 100) / 100) : '?'; }

// "peg 4 mm", "prism 6 mm", "pin 1.75 × 8 mm" (diameter × length), "magnet 5 × 2 mm" (diameter ×
// thickness), "none"; a prism of a kit from before connector kinds: "prism".
export function connectorText(c) {
  if (!c) return 'none';
  if (c.sizeMm == null) return c.kind;
  return c.kind === 'pin' || c.kind === 'magnet' ? `${c.kind} ${mmText(c.sizeMm)} × ${mmText(c.lengthMm)} mm` : `${c.kind} ${mmText(c.sizeMm)} mm`;
}

// What goes into a seam by hand: one pin (cut to length_mm, half in each cap) for a pin, a magnet in
// each cap for a magnet, the pole it turns to the seam from its component's role (magnet_north /
// magnet_south; a role that says neither: north on slot_a's side, as icomp writes them).
function seamInsert(kit, b, roleA, roleB) {
  const c = b.connector;
  if (c?.kind === 'pin') return { kind: 'pin', count: 1, sizeMm: c.sizeMm, lengthMm: c.lengthMm, text: `1 pin ${mmText(c.sizeMm)} × ${mmText(c.lengthMm)} mm` };
  if (c?.kind !== 'magnet') return null;
  const pole = (role, fallback) => (role === 'magnet_north' ? 'N' : role === 'magnet_south' ? 'S' : fallback);
  const poles = [{ slot: kit.slots[b.slotA].name, pole: pole(roleA, 'N') }, { slot: kit.slots[b.slotB].name, pole: pole(roleB, 'S') }];
  return { kind: 'magnet', count: 2, sizeMm: c.sizeMm, lengthMm: c.lengthMm, poles,
           text: `2 magnets ${mmText(c.sizeMm)} × ${mmText(c.lengthMm)} mm, ${poles.map((p) => `${p.slot}: ${p.pole} to the seam`).join(', ')}` };
}

// Per border whose two slots are both placed (placements from planAssembly), in kit order:
// {border, name, slotA, slotB, connector, text, roles: [slot_a side, slot_b side], insert}; insert is
// null for a keyed kind or none.
export function seamConnectors(kit, placements) {
  const at = new Map(placements.map((p) => [p.slot, p]));
  const out = [];
  for (const b of kit.borders) {
    const pa = at.get(b.slotA), pb = at.get(b.slotB);
    if (!pa || !pb) continue;
    const roles = [pa, pb].map((p) => kit.components[p.component].connections.get(b.index)?.role ?? null);
    out.push({ border: b.index, name: b.name, slotA: b.slotA, slotB: b.slotB, connector: b.connector, text: connectorText(b.connector),
               roles, insert: seamInsert(kit, b, roles[0], roles[1]) });
  }
  return out;
}

// The inserts of a whole chimera, alike ones counted together: {pins, magnets, items: [{kind,
// count, sizeMm, lengthMm, text}]}, e.g. "2 pins 1.75 × 8 mm", "4 magnets 5 × 2 mm".
export function insertsSummary(seams) {
  const items = new Map();
  for (const s of seams) {
    const i = s.insert;
    if (!i) continue;
    const key = `${i.kind} ${i.sizeMm} ${i.lengthMm}`;
    const it = items.get(key) ?? { kind: i.kind, count: 0, sizeMm: i.sizeMm, lengthMm: i.lengthMm };
    it.count += i.count;
    items.set(key, it);
  }
  const list = [...items.values()].map((it) => ({ ...it, text: `${it.count} ${it.kind}${it.count === 1 ? '' : 's'} ${mmText(it.sizeMm)} × ${mmText(it.lengthMm)} mm` }));
  const total = (kind) => list.filter((it) => it.kind === kind).reduce((n, it) => n + it.count, 0);
  return { pins: total('pin'), magnets: total('magnet'), items: list };
}

// report.json bytes -> its JSON value, or null (absent, not UTF-8, not JSON, too deep): the report
// only informs, so a kit opens without it.
export function readKitReport(bytes) {
  if (!bytes) return null;
  try { const r = readKitManifest(bytes, 'report.json'); return r && typeof r === 'object' && !Array.isArray(r) ? r : null; } catch { return null; }
}

// What report.json says about print heights (docs/kit-format.md): {builtForMm, keyedMm, connectedMm,
// unconnected: [{border, name, fits: {prism, peg, pin, magnet}, misses}]}; a height is a number,
// null (not even at 16 times the built height) or undefined (the report does not say). unconnected:
// the kit's borders without a connector for which the report estimates heights. null when the report
// says nothing about print heights.
export function printHeights(report, kit) {
  if (!report || typeof report !== 'object') return null;
  const height = (o, k) => (o && typeof o === 'object' && k in o ? (Number.isFinite(o[k]) ? o[k] : null) : undefined);
  const h = report.connector_print_heights_mm;
  const builtForMm = Number.isFinite(report.print_height_mm) && report.print_height_mm > 0 ? report.print_height_mm : undefined;
  const keyedMm = height(h, 'every_border_keyed'), connectedMm = height(h, 'every_border_connected');
  const byName = new Map((Array.isArray(report.borders) ? report.borders : []).filter((b) => b && typeof b.name === 'string').map((b) => [b.name, b]));
  const unconnected = [];
  for (const b of kit?.borders ?? []) {
    const r = byName.get(b.name);
    const f = r?.fits_from_print_height_mm;
    if (b.connector || !f || typeof f !== 'object' || !CONNECTOR_KINDS.some((k) => k in f)) continue;
    unconnected.push({ border: b.index, name: b.name, fits: Object.fromEntries(CONNECTOR_KINDS.map((k) => [k, height(f, k)])),
                       misses: Array.isArray(r.connector_misses) ? r.connector_misses.filter((m) => typeof m === 'string') : [] });
  }
  if (builtForMm === undefined && keyedMm === undefined && connectedMm === undefined && !unconnected.length) return null;
  return { builtForMm, keyedMm, connectedMm, unconnected };
}

// A component's name shown to the user when kit.json gives it no mesh: the stem of its GLB without
// the slot that icomp appends (components/<mesh>_<slot>.glb, docs/kit-format.md).
function fileStemName(path, slotName) {
  if (typeof path !== 'string') return null;
  const stem = baseName(path).replace(/\.[^.]+$/, ''), suffix = `_${slotName.replace(/[^A-Za-z0-9._-]/g, '_')}`;
  const name = stem.endsWith(suffix) ? stem.slice(0, -suffix.length) : stem;
  return name || null;
}

// Map(path -> bytes) -> resolved kit. Throws Error naming kit.json and the offending entry.
// deferred: kit paths not among `files` that the caller fetches when they are needed (the STL and
// 3MF files of a kit opened by URL, fetched on export); a component names them all the same.
export function parseKit(files, { deferred = new Set() } = {}) {
  const bytes = files.get('kit.json');
  if (!bytes) throw new Error('kit.json is missing');
  const m = readKitManifest(bytes);
  const fail = (msg) => { throw new Error(`kit.json: ${msg}`); };
  if (!m || typeof m !== 'object' || Array.isArray(m)) fail('top level must be an object');
  if (m.format !== 'icomp-kit') fail(`"format" is ${JSON.stringify(m.format)}, expected "icomp-kit"`);
  if (m.version !== 1) fail(`unsupported version ${JSON.stringify(m.version)} (this page reads version 1)`);
  for (const k of ['slots', 'borders', 'components']) if (!Array.isArray(m[k])) fail(`"${k}" must be an array`);

  const slots = m.slots.map((s, i) => {
    if (!s || typeof s.name !== 'string') fail(`slots[${i}] has no name`);
    return { index: i, name: s.name, label: s.label ?? s.name, instance: s.instance ?? 0, optional: !!s.optional, components: [] };
  });
  const optional = slots.filter((s) => s.optional).length;
  if (optional > MAX_OPTIONAL_SLOTS) fail(`${optional} optional slots; a kit can count its combinations with at most ${MAX_OPTIONAL_SLOTS}`);
  const slotIndex = (ref, where) => {
    const i = typeof ref === 'number' ? ref : slots.findIndex((s) => s.name === ref);
    if (!Number.isInteger(i) || i < 0 || i >= slots.length) fail(`${where} refers to slot ${JSON.stringify(ref)}, which is not in "slots"`);
    return i;
  };
  const borders = m.borders.map((b, i) => {
    const name = b?.name ?? `border${i}`;
    const slotA = slotIndex(b?.slot_a, `borders[${i}] (${name}).slot_a`), slotB = slotIndex(b?.slot_b, `borders[${i}] (${name}).slot_b`);
    if (slotA === slotB) fail(`border ${name} joins slot ${slots[slotA].name} to itself`);
    const loop = Array.isArray(b.common_loop) ? b.common_loop.filter((p) => Array.isArray(p) && p.length === 3 && p.every(Number.isFinite)) : [];
    return { index: i, name, slotA, slotB, commonLoop: loop, maleSlot: b.male_slot ?? null, connector: borderConnector(b, `borders[${i}] (${name})`, fail) };
  });
  const borderIndex = (ref, where) => {
    const i = typeof ref === 'number' ? ref : borders.findIndex((b) => b.name === ref);
    if (!Number.isInteger(i) || i < 0 || i >= borders.length) fail(`${where} refers to border ${JSON.stringify(ref)}, which is not in "borders"`);
    return i;
  };
  const later = (p) => (typeof p === 'string' && deferred.has(p) ? p : null);
  const components = m.components.map((c, i) => {
    const id = c?.id ?? `component${i}`;
    const where = `component ${JSON.stringify(id)}`;
    const slot = slotIndex(c?.slot, `${where}.slot`);
    const f = c.files ?? {};
    if (typeof f !== 'object' || Array.isArray(f)) fail(`${where}: "files" must be an object`);
    for (const p of Object.values(f)) if (typeof p === 'string' && !isKitPath(p)) fail(componentPathProblem(id, p));
    if (c.connections !== undefined && !Array.isArray(c.connections)) fail(`${where}: "connections" must be an array`);
    const glb = lookupFile(files, f.glb);
    if (!glb) fail(`${where}: its GLB ${JSON.stringify(f.glb ?? null)} is not among the files given`);
    const heatRef = f.heatmap ?? f.heatmap_glb ?? f.heat;
    const heat = lookupFile(files, heatRef);
    const connections = new Map();
    for (const [j, con] of (c.connections ?? []).entries()) {
      const b = borderIndex(con?.border, `${where}.connections[${j}]`);
      if (!isMatrix(con.frame)) fail(`${where}: the frame for border ${borders[b].name} must be 16 finite numbers (column-major 4x4)`);
      connections.set(b, { role: con.role ?? null, frame: con.frame.slice() });
    }
    const mesh = String(c.mesh ?? id);
    // shown to the user: the mesh as kit.json names it (its id, the source file's stem), else the GLB's stem
    const name = typeof c.mesh === 'string' && c.mesh ? c.mesh : fileStemName(f.glb, slots[slot].name) ?? mesh;
    const comp = {
      index: i, id: String(id), mesh, name, slot, volume: c.volume_mm3 ?? null, connections,
      glb, heat, stl: lookupFile(files, f.stl) ?? later(f.stl), threeMf: lookupFile(files, f['3mf']) ?? later(f['3mf']),
    };
    slots[slot].components.push(i);
    return comp;
  });
  for (const s of slots) if (!s.components.length && !s.optional) fail(`slot ${s.name} has no component`);
  // Per source mesh, the distortion heat map of the whole deformed mesh (`icomp build` writes
  // heatmaps/<mesh>.glb, in the same millimetre coordinates as that mesh's components).
  const heatmaps = new Map();
  for (const mesh of new Set(components.map((c) => c.mesh))) {
    const path = lookupFile(files, `heatmaps/${mesh}.glb`) ??
      [...files.keys()].find((k) => /heat/i.test(k) && baseName(k) === `${mesh}.glb`);
    if (path) heatmaps.set(mesh, path);
  }
  const degree = slots.map((s) => borders.filter((b) => b.slotA === s.index || b.slotB === s.index).length);
  if (m.clearance_mm !== undefined && !Number.isFinite(m.clearance_mm)) fail('"clearance_mm" is not a number');
  const clearanceMm = m.clearance_mm ?? DEFAULT_CLEARANCE_MM;
  const report = readKitReport(files.get(lookupFile(files, 'report.json')));
  return { manifest: m, units: m.units ?? 'mm', clearanceMm, slots, borders, components, degree, files, heatmaps, report };
}

// The rule of icomp's assembly/kit.hpp (count_combinations): a pick fills every non-optional slot
// and any optional ones, the filled slots are connected, and across every border between two
// filled slots both components have a frame (a torso from an animal without a tail has no tail
// cap, so the tail stays empty with it).
function fitsWith(kit, component, filled) {
  const c = kit.components[component];
  return kit.borders.every((b) => {
    if (b.slotA !== c.slot && b.slotB !== c.slot) return true;
    return !filled[b.slotA === c.slot ? b.slotB : b.slotA] || c.connections.has(b.index);
  });
}

function connected(kit, filled) {
  const start = filled.indexOf(true);
  if (start < 0) return false;
  const reached = new Set([start]), queue = [start];
  while (queue.length) {
    const s = queue.shift();
    for (const b of kit.borders) {
      const t = b.slotA === s ? b.slotB : b.slotB === s ? b.slotA : -1;
      if (t >= 0 && filled[t] && !reached.has(t)) { reached.add(t); queue.push(t); }
    }
  }
  return reached.size === filled.filter(Boolean).length;
}

// Every allowed set of filled slots with the components that fit each slot there.
function filledSets(kit) {
  const optional = kit.slots.filter((s) => s.optional).map((s) => s.index);
  const out = [];
  for (let mask = 0; mask < 2 ** optional.length; ++mask) {
    const filled = kit.slots.map((s) => !s.optional);
    optional.forEach((s, i) => { filled[s] = !!(mask & (1 << i)); });
    if (!connected(kit, filled)) continue;
    const choices = kit.slots.map((s) => (filled[s.index] ? s.components.filter((c) => fitsWith(kit, c, filled)) : []));
    out.push({ filled, choices, ways: choices.reduce((n, c, s) => (filled[s] ? n * c.length : n), 1) });
  }
  return out;
}

export function combinations(kit) {
  return filledSets(kit).reduce((n, set) => n + set.ways, 0);
}

// Whether a pick (per slot a component index or null) assembles under that rule.
export function pickAssembles(kit, pick) {
  const filled = kit.slots.map((s) => pick[s.index] != null);
  if (kit.slots.some((s) => !s.optional && !filled[s.index]) || !connected(kit, filled)) return false;
  return kit.slots.every((s) => !filled[s.index] || fitsWith(kit, pick[s.index], filled));
}

// The pick a kit opens with: every slot's first component when that assembles; else, of the sets of
// filled slots that assemble, one filling the most slots (ties: the first), each slot with its first
// component that fits there (a torso from an animal without a tail has no tail cap: the tail stays
// empty). null when no pick assembles.
export function firstAssemblingPick(kit) {
  const first = kit.slots.map((s) => s.components[0] ?? null);
  if (pickAssembles(kit, first)) return first;
  const count = (set) => set.filled.filter(Boolean).length;
  const best = filledSets(kit).filter((set) => set.ways > 0).reduce((a, b) => (!a || count(b) > count(a) ? b : a), null);
  return best ? kit.slots.map((s) => (best.filled[s.index] ? best.choices[s.index][0] : null)) : null;
}

// A uniformly random pick that assembles (random() in [0, 1)), or null when none does.
export function randomAssemblingPick(kit, random = Math.random) {
  const sets = filledSets(kit).filter((set) => set.ways > 0);
  let r = random() * sets.reduce((n, set) => n + set.ways, 0);
  const set = sets.find((x) => (r -= x.ways) < 0) ?? sets[sets.length - 1];
  if (!set) return null;
  return kit.slots.map((s) => (set.filled[s.index] ? set.choices[s.index][Math.floor(random() * set.choices[s.index].length)] : null));
}

// A slot's name in words, for labels read aloud: "leg.back_left" -> "back-left leg", "arm.right" ->
// "right arm", "head" -> "head", "front_paw" -> "front paw", "leg.2" -> "leg 2". A slot from
// parseKit gives its label and instance as kit.json records them (a label may hold a dot); a bare
// name splits at its last dot, as icomp joins label and instance.
export function slotWords(slot) {
  const name = typeof slot === 'string' ? slot : String(slot.name);
  const dot = name.lastIndexOf('.');
  const hasInstance = typeof slot === 'object' && typeof slot.instance === 'string' && slot.instance !== '';
  const label = hasInstance ? String(slot.label ?? name) : dot > 0 ? name.slice(0, dot) : name;
  const instance = hasInstance ? slot.instance : dot > 0 ? name.slice(dot + 1) : '';
  const words = (x) => x.split(/[_\s]+/).filter(Boolean);
  const what = words(label).join(' ') || name;
  if (!words(instance).length) return what;
  if (/^\d+$/.test(instance)) return `${what} ${instance}`;
  return `${words(instance).join('-')} ${what}`;
}

// --- a pick in the page's URL: #pick=head:384,leg.front_left:388,tail: (slot name : mesh, nothing
// after the colon for an empty optional slot); names are percent-encoded, so ',' ':' '&' stay apart.
export function pickHash(kit, pick) {
  const part = (s) => `${encodeURIComponent(s.name)}:${pick[s.index] == null ? '' : encodeURIComponent(kit.components[pick[s.index]].mesh)}`;
  return `pick=${kit.slots.map(part).join(',')}`;
}

// The pick a URL hash names, or null when the hash holds no "pick=". Slots it does not name keep
// their component in `base`; every entry that does not fit this kit is a problem (in words) and is
// skipped: a slot not in the kit, a mesh with no component in that slot, an empty required slot.
export function pickFromHash(kit, hash, base) {
  const field = String(hash).replace(/^#/, '').split('&').find((f) => f.startsWith('pick='));
  if (field === undefined) return null;
  const pick = base.slice(), problems = [];
  const decode = (x) => { try { return decodeURIComponent(x); } catch { return x; } };
  for (const entry of field.slice(5).split(',').filter(Boolean)) {
    const colon = entry.indexOf(':');
    const name = decode(colon < 0 ? entry : entry.slice(0, colon)), mesh = colon < 0 ? null : decode(entry.slice(colon + 1));
    const slot = kit.slots.find((s) => s.name === name);
    if (!slot) { problems.push(`slot "${name}" is not in this kit`); continue; }
    if (mesh === null) { problems.push(`"${name}" names no component (expected ${name}:<mesh>)`); continue; }
    if (mesh === '') {
      if (slot.optional) pick[slot.index] = null;
      else problems.push(`${name} cannot be left empty`);
      continue;
    }
    const c = slot.components.find((ci) => kit.components[ci].mesh === mesh);
    if (c === undefined) problems.push(`${name} has no component from mesh "${mesh}"`);
    else pick[slot.index] = c;
  }
  return { pick, problems };
}

// --- 4x4 column-major matrices (the kit.json convention) ---------------------------------------
export function multiply(a, b) {
  const r = new Array(16).fill(0);
  for (let c = 0; c < 4; ++c) for (let row = 0; row < 4; ++row) {
    let s = 0;
    for (let k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
    r[c * 4 + row] = s;
  }
  return r;
}

export function invert(m) {
  const inv = new Array(16);
  const [a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33] = m;
  const b00 = a00 * a11 - a01 * a10, b01 = a00 * a12 - a02 * a10, b02 = a00 * a13 - a03 * a10;
  const b03 = a01 * a12 - a02 * a11, b04 = a01 * a13 - a03 * a11, b05 = a02 * a13 - a03 * a12;
  const b06 = a20 * a31 - a21 * a30, b07 = a20 * a32 - a22 * a30, b08 = a20 * a33 - a23 * a30;
  const b09 = a21 * a32 - a22 * a31, b10 = a21 * a33 - a23 * a31, b11 = a22 * a33 - a23 * a32;
  const det = b00 * b11 - b01 * b10 + b02 * b09 + b03 * b08 - b04 * b07 + b05 * b06;
  if (!Number.isFinite(det) || Math.abs(det) < 1e-300) return null;
  const d = 1 / det;
  inv[0] = (a11 * b11 - a12 * b10 + a13 * b09) * d; inv[1] = (a02 * b10 - a01 * b11 - a03 * b09) * d;
  inv[2] = (a31 * b05 - a32 * b04 + a33 * b03) * d; inv[3] = (a22 * b04 - a21 * b05 - a23 * b03) * d;
  inv[4] = (a12 * b08 - a10 * b11 - a13 * b07) * d; inv[5] = (a00 * b11 - a02 * b08 + a03 * b07) * d;
  inv[6] = (a32 * b02 - a30 * b05 - a33 * b01) * d; inv[7] = (a20 * b05 - a22 * b02 + a23 * b01) * d;
  inv[8] = (a10 * b10 - a11 * b08 + a13 * b06) * d; inv[9] = (a01 * b08 - a00 * b10 - a03 * b06) * d;
  inv[10] = (a30 * b04 - a31 * b02 + a33 * b00) * d; inv[11] = (a21 * b02 - a20 * b04 - a23 * b00) * d;
  inv[12] = (a11 * b07 - a10 * b09 - a12 * b06) * d; inv[13] = (a00 * b09 - a01 * b07 + a02 * b06) * d;
  inv[14] = (a31 * b01 - a30 * b03 - a32 * b00) * d; inv[15] = (a20 * b03 - a21 * b01 + a22 * b00) * d;
  return inv;
}

export const IDENTITY = Object.freeze([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);

// pick: array (per slot) of a component index or null (optional slot left empty).
// Returns [{slot, component, transform: [16], via: {border, from: slot} | null}] in placement order,
// plus the problems met. Placed as icomp's place_components (assembly/assemble.hpp) places them: the
// root is the picked slot with the most borders (ties: slot order) at identity; a walk breadth
// first from it, each slot's borders in kit order, gives a picked neighbour n across border b of a
// placed c T_n = T_c · F_c,b · F_n,b^-1. A pick icomp refuses (pickAssembles false) is placed as far
// as that walk reaches, with a problem for what it does not: a missing frame leaves that neighbour
// unplaced rather than misplaced, and so are the slots that no placed part joins to the root (an
// empty optional slot between them, or a kit whose slot graph falls apart): never a second root at
// identity, which put the parts of another group on top of the root's.
export function planAssembly(kit, pick) {
  const chosen = kit.slots.map((s) => pick[s.index] ?? null);
  let root = -1;
  for (const s of kit.slots) if (chosen[s.index] !== null && (root < 0 || kit.degree[s.index] > kit.degree[root])) root = s.index;
  const result = [], problems = [];
  if (root < 0) return { placements: result, problems };
  const placed = new Map([[root, IDENTITY.slice()]]), broken = new Set();
  result.push({ slot: root, component: chosen[root], transform: IDENTITY.slice(), via: null });
  const queue = [root];
  while (queue.length) {
    const s = queue.shift(), c = kit.components[chosen[s]];
    for (const b of kit.borders) {
      if (b.slotA !== s && b.slotB !== s) continue;
      const t = b.slotA === s ? b.slotB : b.slotA;
      if (chosen[t] === null || placed.has(t)) continue;
      const n = kit.components[chosen[t]];
      const fc = c.connections.get(b.index)?.frame, fn = n.connections.get(b.index)?.frame;
      const fnInv = fn && invert(fn);
      if (!fc || !fnInv) {
        problems.push(`border ${b.name}: ${!fc ? c.id : n.id} has no usable connection frame`);
        broken.add(t);
        continue;
      }
      const T = multiply(multiply(placed.get(s), fc), fnInv);
      placed.set(t, T);
      result.push({ slot: t, component: chosen[t], transform: T, via: { border: b.index, from: s } });
      queue.push(t);
    }
  }
  // A border closing a cycle between two placed parts, one of them without a frame there (icomp
  // refuses that pick too; seamGaps cannot measure it).
  const tree = new Set(result.filter((p) => p.via).map((p) => p.via.border));
  for (const b of kit.borders) {
    if (tree.has(b.index) || !placed.has(b.slotA) || !placed.has(b.slotB)) continue;
    const lacking = [b.slotA, b.slotB].map((s) => kit.components[chosen[s]]).find((c) => !c.connections.has(b.index));
    if (lacking) problems.push(`border ${b.name}: ${lacking.id} has no usable connection frame`);
  }
  const away = kit.slots.filter((s) => chosen[s.index] !== null && !placed.has(s.index) && !broken.has(s.index)).map((s) => s.name);
  if (away.length) {
    problems.push(`${away.join(', ')} not placed: no placed part joins ${away.length === 1 ? 'it' : 'them'} to ${kit.slots[root].name} ` +
                  '(the picked slots do not join into one object)');
  }
  return { placements: result, problems };
}

// Per border whose two slots are both placed, in kit order: {border, slotA, slotB, closesCycle,
// gapMm, overClearance}. gapMm is the largest distance between the border's common loop mapped
// through each side, T_a · F_a,b and T_b · F_b,b (the frame origin stands in for a border without a
// loop); closesCycle: not a border planAssembly placed across (a cycle of the slot graph, §7.2);
// overClearance: gapMm > |kit.clearanceMm|, wider than the connectors' fit takes up.
export function seamGaps(kit, placements) {
  const at = new Map(placements.map((p) => [p.slot, p]));
  const tree = new Set(placements.filter((p) => p.via).map((p) => p.via.border));
  const out = [];
  for (const b of kit.borders) {
    const pa = at.get(b.slotA), pb = at.get(b.slotB);
    const fa = pa && kit.components[pa.component].connections.get(b.index)?.frame;
    const fb = pb && kit.components[pb.component].connections.get(b.index)?.frame;
    if (!fa || !fb) continue;
    const A = multiply(pa.transform, fa), B = multiply(pb.transform, fb);
    let gapMm = 0;
    for (const [x, y, z] of b.commonLoop.length ? b.commonLoop : [[0, 0, 0]]) {
      const d = [0, 1, 2].map((i) => (A[i] - B[i]) * x + (A[4 + i] - B[4 + i]) * y + (A[8 + i] - B[8 + i]) * z + (A[12 + i] - B[12 + i]));
      gapMm = Math.max(gapMm, Math.hypot(...d));
    }
    out.push({ border: b.index, slotA: b.slotA, slotB: b.slotB, closesCycle: !tree.has(b.index), gapMm,
               overClearance: gapMm > Math.abs(kit.clearanceMm) });
  }
  return out;
}
