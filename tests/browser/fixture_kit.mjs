// A tiny, valid icomp kit written by hand (no icomp code involved), for testing the page's
// kit-opening path before the wasm module exists: 3 slots (torso, head, legs), 2 borders
// (torso|head, torso|legs), 2 source meshes. "blocky" is laid out like a real kit (all its
// components in that mesh's coordinates, plus a whole-mesh heat map heatmaps/blocky.glb); "round"
// stores every component in its OWN local coordinates (and carries COLOR_0), so only correct use of
// the connection frames stacks its parts on the others. Its borders carry connectors of different
// kinds (FIXTURE_CONNECTORS), and report.json the print heights they would fit from.
// Pure ES module (browser, worker and node). kitFileSet() -> [{name, bytes}].
import { writeZip } from '../../web/lib/zip.js';

const enc = new TextEncoder();

// ---- matrices (column-major, as in kit.json) ----
const T = (x, y, z) => [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1];
const RX = (deg) => { const a = deg * Math.PI / 180, c = Math.round(Math.cos(a) * 1e12) / 1e12, s = Math.round(Math.sin(a) * 1e12) / 1e12;
  return [1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0, 0, 1]; };
const mul = (a, b) => { const r = new Array(16).fill(0);
  for (let c = 0; c < 4; ++c) for (let i = 0; i < 4; ++i) for (let k = 0; k < 4; ++k) r[c * 4 + i] += a[k * 4 + i] * b[c * 4 + k];
  return r; };

// ---- welded meshes {V: [[x,y,z]], F: [[i,j,k]]}, triangles oriented outwards (convex parts) ----
function orientOutwards(V, F, centre) {
  return F.map(([a, b, c]) => {
    const u = V[b].map((x, i) => x - V[a][i]), v = V[c].map((x, i) => x - V[a][i]);
    const n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    const m = [0, 1, 2].map((i) => (V[a][i] + V[b][i] + V[c][i]) / 3 - centre[i]);
    return n[0] * m[0] + n[1] * m[1] + n[2] * m[2] >= 0 ? [a, b, c] : [a, c, b];
  });
}
function prism(bottom, top) {     // two rings of equal length -> closed convex prism / frustum
  const n = bottom.length, V = [...bottom, ...top];
  const centre = [0, 1, 2].map((i) => V.reduce((s, p) => s + p[i], 0) / V.length);
  const F = [];
  for (let i = 0; i < n; ++i) { const j = (i + 1) % n; F.push([i, j, n + j], [i, n + j, n + i]); }
  for (let i = 1; i + 1 < n; ++i) { F.push([0, i, i + 1], [n, n + i, n + i + 1]); }
  return { V, F: orientOutwards(V, F, centre) };
}
function box([x0, y0, z0], [x1, y1, z1]) {
  return prism([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]], [[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]]);
}
function frustumY(y0, y1, [hx0, hz0], [hx1, hz1]) {
  return prism([[-hx0, y0, -hz0], [hx0, y0, -hz0], [hx0, y0, hz0], [-hx0, y0, hz0]],
               [[-hx1, y1, -hz1], [hx1, y1, -hz1], [hx1, y1, hz1], [-hx1, y1, hz1]]);
}
function octagonalPrismY(r, y0, y1) {
  const ring = (y) => Array.from({ length: 8 }, (_, i) => [r * Math.cos(i * Math.PI / 4 + Math.PI / 8), y, r * Math.sin(i * Math.PI / 4 + Math.PI / 8)]);
  return prism(ring(y0), ring(y1));
}
function sphere(c, r, rings = 10, sectors = 16) {
  const V = [[c[0], c[1], c[2] - r]], F = [];
  for (let i = 1; i < rings; ++i) {
    const phi = Math.PI * i / rings - Math.PI / 2;
    for (let j = 0; j < sectors; ++j) {
      const th = 2 * Math.PI * j / sectors;
      V.push([c[0] + r * Math.cos(phi) * Math.cos(th), c[1] + r * Math.cos(phi) * Math.sin(th), c[2] + r * Math.sin(phi)]);
    }
  }
  V.push([c[0], c[1], c[2] + r]);
  const ring = (i, j) => 1 + (i - 1) * sectors + (j % sectors), top = V.length - 1;
  for (let j = 0; j < sectors; ++j) {
    F.push([0, ring(1, j), ring(1, j + 1)], [top, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    for (let i = 1; i + 1 < rings; ++i) F.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)], [ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
  }
  return { V, F: orientOutwards(V, F, c) };
}
function merge(...parts) {
  const V = [], F = [];
  for (const p of parts) { const o = V.length; V.push(...p.V); F.push(...p.F.map((f) => f.map((i) => i + o))); }
  return { V, F };
}
function volume({ V, F }) {
  let s = 0;
  for (const [a, b, c] of F) {
    const [p, q, r] = [V[a], V[b], V[c]];
    s += p[0] * (q[1] * r[2] - q[2] * r[1]) - p[1] * (q[0] * r[2] - q[2] * r[0]) + p[2] * (q[0] * r[1] - q[1] * r[0]);
  }
  return s / 6;
}

// ---- writers ----
const heatColour = (t) => {       // blue -> white -> red, t in [0,1], like icomp's heat maps
  t = Math.min(1, Math.max(0, t));
  return t < 0.5 ? [2 * t, 2 * t, 1] : [1, 2 - 2 * t, 2 - 2 * t];
};

// Flat-shaded GLB (one node, one primitive), optional per-welded-vertex heat values -> COLOR_0.
export function writeGlb(mesh, { name, colour = [0.8, 0.8, 0.8, 1], heat = null }) {
  const n = mesh.F.length * 3;
  const pos = new Float32Array(n * 3), nrm = new Float32Array(n * 3), col = heat ? new Float32Array(n * 3) : null;
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  mesh.F.forEach(([a, b, c], t) => {
    const [p, q, r] = [mesh.V[a], mesh.V[b], mesh.V[c]];
    const u = q.map((x, i) => x - p[i]), v = r.map((x, i) => x - p[i]);
    let nn = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    const len = Math.hypot(...nn) || 1; nn = nn.map((x) => x / len);
    [a, b, c].forEach((vi, k) => {
      const o = (t * 3 + k) * 3;
      for (let i = 0; i < 3; ++i) {
        pos[o + i] = mesh.V[vi][i]; nrm[o + i] = nn[i];
        min[i] = Math.min(min[i], pos[o + i]); max[i] = Math.max(max[i], pos[o + i]);
      }
      if (col) col.set(heatColour(heat[vi]), o);
    });
  });
  const views = [pos, nrm, ...(col ? [col] : [])];
  const bin = new Uint8Array(views.reduce((s, a) => s + a.byteLength, 0));
  const bufferViews = []; let off = 0;
  for (const a of views) { bin.set(new Uint8Array(a.buffer), off); bufferViews.push({ buffer: 0, byteOffset: off, byteLength: a.byteLength, target: 34962 }); off += a.byteLength; }
  const accessors = [
    { bufferView: 0, componentType: 5126, count: n, type: 'VEC3', min: min.map(Math.fround), max: max.map(Math.fround) },
    { bufferView: 1, componentType: 5126, count: n, type: 'VEC3' },
  ];
  const attributes = { POSITION: 0, NORMAL: 1 };
  if (col) { accessors.push({ bufferView: 2, componentType: 5126, count: n, type: 'VEC3' }); attributes.COLOR_0 = 2; }
  const gltf = {
    asset: { version: '2.0', generator: 'icomp browser-test fixture' }, scene: 0, scenes: [{ nodes: [0] }],
    nodes: [{ mesh: 0, name }], meshes: [{ name, primitives: [{ attributes, material: 0 }] }],
    materials: [{ name: `${name}-material`, pbrMetallicRoughness: { baseColorFactor: colour, metallicFactor: 0, roughnessFactor: 0.7 } }],
    accessors, bufferViews, buffers: [{ byteLength: bin.byteLength }],
  };
  let json = enc.encode(JSON.stringify(gltf));
  const jsonPad = (4 - json.length % 4) % 4, binPad = (4 - bin.length % 4) % 4;
  const total = 12 + 8 + json.length + jsonPad + 8 + bin.length + binPad;
  const out = new Uint8Array(total), dv = new DataView(out.buffer);
  dv.setUint32(0, 0x46546c67, true); dv.setUint32(4, 2, true); dv.setUint32(8, total, true);
  dv.setUint32(12, json.length + jsonPad, true); dv.setUint32(16, 0x4e4f534a, true);
  out.set(json, 20); out.fill(0x20, 20 + json.length, 20 + json.length + jsonPad);
  const b = 20 + json.length + jsonPad;
  dv.setUint32(b, bin.length + binPad, true); dv.setUint32(b + 4, 0x004e4942, true); out.set(bin, b + 8);
  return out;
}

export function writeStl(mesh, name) {
  const out = new Uint8Array(84 + 50 * mesh.F.length), dv = new DataView(out.buffer);
  out.set(enc.encode(`icomp fixture ${name}`.slice(0, 80)));
  dv.setUint32(80, mesh.F.length, true);
  mesh.F.forEach(([a, b, c], t) => {
    const o = 84 + 50 * t, [p, q, r] = [mesh.V[a], mesh.V[b], mesh.V[c]];
    const u = q.map((x, i) => x - p[i]), v = r.map((x, i) => x - p[i]);
    const nn = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]], len = Math.hypot(...nn) || 1;
    [nn.map((x) => x / len), p, q, r].forEach((vec, k) => vec.forEach((x, i) => dv.setFloat32(o + 12 * k + 4 * i, x, true)));
  });
  return out;
}

export function write3mf(mesh) {
  const verts = mesh.V.map(([x, y, z]) => `<vertex x="${+x.toFixed(6)}" y="${+y.toFixed(6)}" z="${+z.toFixed(6)}"/>`).join('');
  const tris = mesh.F.map(([a, b, c]) => `<triangle v1="${a}" v2="${b}" v3="${c}"/>`).join('');
  const model = '<?xml version="1.0" encoding="UTF-8"?>\n<model unit="millimeter" xml:lang="en-US" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">' +
    `<resources><object id="1" type="model"><mesh><vertices>${verts}</vertices><triangles>${tris}</triangles></mesh></object></resources>` +
    '<build><item objectid="1"/></build></model>\n';
  return writeZip([
    { name: '[Content_Types].xml', bytes: enc.encode('<?xml version="1.0" encoding="UTF-8"?>\n<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>\n') },
    { name: '_rels/.rels', bytes: enc.encode('<?xml version="1.0" encoding="UTF-8"?>\n<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>\n') },
    { name: '3D/3dmodel.model', bytes: enc.encode(model) },
  ]);
}

export function writeOff(mesh) {
  return enc.encode(`OFF\n${mesh.V.length} ${mesh.F.length} 0\n` + mesh.V.map((p) => p.map((x) => +x.toFixed(6)).join(' ')).join('\n') +
                    '\n' + mesh.F.map((f) => `3 ${f.join(' ')}`).join('\n') + '\n');
}

// ---- the kit ----
// Border frames: common loop in the xy-plane, +z from slot_a (torso) into slot_b (head / legs).
const NECK_LOOP = [[-12, -12, 0], [12, -12, 0], [12, 12, 0], [-12, 12, 0]];
const HIP_LOOP = [[-30, -18, 0], [30, -18, 0], [30, 18, 0], [-30, 18, 0]];

export const SLOT_COLOURS = { blocky: [0.85, 0.62, 0.42, 1], round: [0.55, 0.7, 0.86, 1] };

export function fixtureComponents() {
  // Each component lives in its own coordinates; the frames say where its borders are.
  return [
    { mesh: 'blocky', slot: 'torso', geo: box([-40, 0, -25], [40, 60, 25]),
      frames: { neck: mul(T(0, 60, 0), RX(-90)), hip: RX(90) } },
    { mesh: 'round', slot: 'torso', geo: octagonalPrismY(34, 0, 64),
      frames: { neck: mul(T(0, 64, 0), RX(-90)), hip: RX(90) } },
    { mesh: 'blocky', slot: 'head', geo: box([-18, 60, -18], [18, 96, 18]),
      frames: { neck: mul(T(0, 60, 0), RX(-90)) } },
    // stored with its neck at the origin and +z as "up": the frame is the identity
    { mesh: 'round', slot: 'head', geo: sphere([0, 0, 22], 22), frames: { neck: T(0, 0, 0) } },
    { mesh: 'blocky', slot: 'legs', geo: merge(box([-35, -50, -15], [-10, 0, 15]), box([10, -50, -15], [35, 0, 15])),
      frames: { hip: RX(90) } },
    // stored upside down (legs pointing +y, hip at the origin)
    { mesh: 'round', slot: 'legs', geo: frustumY(0, 45, [30, 20], [16, 12]), frames: { hip: RX(-90) } },
  ].map((c) => ({ ...c, id: `${c.mesh}/${c.slot}`, stem: `components/${c.mesh}_${c.slot}` }));
}
const BORDER_NAMES = { neck: 'torso|head', hip: 'torso|legs' };

// Connectors (kit.json borders[].connector and the connections' roles, docs/kit-format.md): the neck
// has a keyed peg (male on the torso), the hip a magnet pair (north on slot_a's side, the torso);
// cycleKitFileSet turns the hip into a pin and leaves head|legs without a connector.
export const FIXTURE_CONNECTORS = {
  'torso|head': { kind: 'peg', size_mm: 4, length_mm: 0 },
  'torso|legs': { kind: 'magnet', size_mm: 5, length_mm: 2 },
};
const roleOf = (connector, slot, slotA, maleSlot) => {
  if (!connector) return 'none';
  if (connector.kind === 'pin') return 'pin_hole';
  if (connector.kind === 'magnet') return slot === slotA ? 'magnet_north' : 'magnet_south';
  return slot === maleSlot ? 'male' : 'female';
};
// report.json's print heights as `icomp build` writes them (made-up numbers, consistent with the
// rule of build_types.hpp kit_print_heights): per border the height each kind would fit from.
export const FIXTURE_PRINT_HEIGHT_MM = 120;
const FITS = {
  'torso|head': { magnet: 72, peg: 96, pin: 60, prism: 150 },
  'torso|legs': { magnet: 100, peg: 165, pin: 110, prism: 210 },
  'head|legs': { magnet: 140, peg: 260, pin: 150, prism: null },
};
function fixtureReport(kit, components) {
  const fits = kit.borders.map((b) => FITS[b.name]);
  const keyed = Math.max(...fits.map((f) => Math.min(f.prism ?? Infinity, f.peg ?? Infinity)));
  const any = Math.max(...fits.map((f) => Math.min(f.prism ?? Infinity, f.peg ?? Infinity, f.pin ?? Infinity)));
  const asJson = (x) => (Number.isFinite(x) ? x : null);
  return {
    generator: 'icomp browser-test fixture', components,
    borders: kit.borders.map((b) => ({
      name: b.name, meshes: 2, has_connector: !!b.connector, connector_kind: b.connector?.kind ?? '', connector_size_mm: b.connector?.size_mm ?? 0,
      connector_misses: b.connector ? [] : ['prism: needs 9.4 mm of room, the cap has 3.2 mm', 'peg: needs 6.1 mm of room, the cap has 3.2 mm', 'pin: the thinnest wall is 0.4 mm'],
      fits_from_print_height_mm: FITS[b.name],
    })),
    print_height_mm: FIXTURE_PRINT_HEIGHT_MM,
    connector_print_heights_mm: { every_border_keyed: asJson(keyed), every_border_connected: asJson(any) },
  };
}
const reportFile = (kit, components) => ({ name: 'report.json', bytes: enc.encode(JSON.stringify(fixtureReport(kit, components)) + '\n') });

export function kitFileSet() {
  const comps = fixtureComponents();
  const files = [];
  const heatOf = (c) => { const ys = c.geo.V.map((p) => p[1]), lo = Math.min(...ys), hi = Math.max(...ys);
    return c.geo.V.map((p) => (p[1] - lo) / (hi - lo || 1)); };
  const components = comps.map((c) => {
    // "round" carries its heat map as COLOR_0; "blocky" has the whole-mesh heat map below
    const heat = c.mesh === 'round' ? heatOf(c) : null;
    files.push({ name: `${c.stem}.glb`, bytes: writeGlb(c.geo, { name: c.id, colour: SLOT_COLOURS[c.mesh], heat }) });
    files.push({ name: `${c.stem}.stl`, bytes: writeStl(c.geo, c.id) });
    files.push({ name: `${c.stem}.3mf`, bytes: write3mf(c.geo) });
    return {
      id: c.id, mesh: c.mesh, slot: c.slot,
      files: { stl: `${c.stem}.stl`, glb: `${c.stem}.glb`, '3mf': `${c.stem}.3mf` },
      volume_mm3: Math.round(volume(c.geo) * 1000) / 1000,
      connections: Object.entries(c.frames).map(([border, frame]) => ({ border: BORDER_NAMES[border], role: roleOf(FIXTURE_CONNECTORS[BORDER_NAMES[border]], c.slot, 'torso', 'torso'), frame })),
    };
  });
  const blocky = merge(...comps.filter((c) => c.mesh === 'blocky').map((c) => c.geo));
  files.push({ name: 'heatmaps/blocky.glb', bytes: writeGlb(blocky, { name: 'blocky', heat: heatOf({ geo: blocky }).map((t) => 0.8 * t) }) });
  const kit = {
    format: 'icomp-kit', version: 1, units: 'mm', name: 'fixture',
    slots: [{ name: 'torso', label: 'torso', instance: '', optional: false },
            { name: 'head', label: 'head', instance: '', optional: false },
            { name: 'legs', label: 'leg', instance: '', optional: false }],
    borders: [{ name: 'torso|head', slot_a: 'torso', slot_b: 'head', common_loop: NECK_LOOP, male_slot: 'torso', connector: FIXTURE_CONNECTORS['torso|head'] },
              { name: 'torso|legs', slot_a: 'torso', slot_b: 'legs', common_loop: HIP_LOOP, male_slot: '', connector: FIXTURE_CONNECTORS['torso|legs'] }],
    meshes: [{ name: 'blocky' }, { name: 'round' }],
    components,
  };
  files.unshift({ name: 'kit.json', bytes: enc.encode(JSON.stringify(kit, null, 1) + '\n') });
  files.push(reportFile(kit, comps.length));
  return files;
}

// The fixture with a cycle: a third border, head|legs (a square loop), posed at T(0, 30, 0) in each
// mesh's own assembly, so a chimera of one mesh closes it. The torsos' necks differ (blocky at
// y = 60, round at y = 64) while their hips agree, so with the head on the other mesh's torso the
// border closing the cycle opens by exactly 4 mm. `move` translates blocky/legs' head|legs frame
// (in the border frame); `clearanceMm` is written as kit.json's clearance_mm.
export const NECK_HEIGHT = { blocky: 60, round: 64 };
export function cycleKitFileSet({ move = null, clearanceMm = undefined } = {}) {
  const files = kitFileSet();
  const kit = JSON.parse(new TextDecoder().decode(files[0].bytes));
  // the hip joined by a pin here, and the border closing the cycle without a connector
  const hip = kit.borders.find((b) => b.name === 'torso|legs');
  hip.connector = { kind: 'pin', size_mm: 1.75, length_mm: 8 };
  for (const k of kit.components) for (const con of k.connections) if (con.border === 'torso|legs') con.role = 'pin_hole';
  kit.borders.push({ name: 'head|legs', slot_a: 'head', slot_b: 'legs', common_loop: [[-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0]], male_slot: '', connector: null });
  const comps = fixtureComponents();
  for (const c of comps.filter((x) => x.slot !== 'torso')) {
    const torso = comps.find((t) => t.mesh === c.mesh && t.slot === 'torso');
    const on = c.slot === 'head' ? 'neck' : 'hip';
    const placed = mul(torso.frames[on], invertRigid(c.frames[on]));   // where its own mesh's torso puts it
    let frame = mul(invertRigid(placed), T(0, 30, 0));
    if (move && c.id === 'blocky/legs') frame = mul(frame, T(...move));
    kit.components.find((k) => k.id === c.id).connections.push({ border: 'head|legs', role: 'none', frame });
  }
  if (clearanceMm !== undefined) kit.clearance_mm = clearanceMm;
  kit.name = 'fixture-cycle';
  files[0] = { name: 'kit.json', bytes: enc.encode(JSON.stringify(kit, null, 1) + '\n') };
  files[files.findIndex((f) => f.name === 'report.json')] = reportFile(kit, comps.length);
  return files;
}

// A whole-mesh collection matching the kit (for the mock module's exampleCollection): each source
// mesh as an OFF with LPSB-style labels (label name line, then 1-based face indices).
export function fixtureCollection() {
  const comps = fixtureComponents();
  const files = [];
  for (const mesh of ['blocky', 'round']) {
    const parts = comps.filter((c) => c.mesh === mesh);
    const placedParts = parts.map((c) => {
      // put each part where the fixture assembly puts it, so the mesh looks like one figure
      const place = c.slot === 'torso' ? null : c.slot;
      let geo = c.geo;
      if (place) {
        const torso = comps.find((t) => t.mesh === mesh && t.slot === 'torso');
        const Tm = mul(torso.frames[c.slot === 'head' ? 'neck' : 'hip'], invertRigid(c.frames[c.slot === 'head' ? 'neck' : 'hip']));
        geo = { V: geo.V.map(([x, y, z]) => [0, 1, 2].map((i) => Tm[i] * x + Tm[4 + i] * y + Tm[8 + i] * z + Tm[12 + i])), F: geo.F };
      }
      return { slot: c.slot, geo };
    });
    const all = merge(...placedParts.map((p) => p.geo));
    files.push({ name: `${mesh}.off`, bytes: writeOff(all) });
    let f0 = 0;
    const labels = placedParts.map((p) => {
      const ids = p.geo.F.map((_, i) => f0 + i + 1); f0 += p.geo.F.length;
      return `${p.slot === 'legs' ? 'leg' : p.slot}\n${ids.join(' ')}`;
    }).join('\n') + '\n';
    files.push({ name: `${mesh}_labels.txt`, bytes: enc.encode(labels) });
  }
  files.push({ name: 'collection.json', bytes: enc.encode(JSON.stringify({ name: 'fixture', meshes: ['blocky.off', 'round.off'] }) + '\n') });
  return files;
}

function invertRigid(m) {   // rotation + translation only
  const R = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
  const t = [m[12], m[13], m[14]];
  const Rt = [R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8]];
  const ti = [0, 1, 2].map((i) => -(Rt[i] * t[0] + Rt[3 + i] * t[1] + Rt[6 + i] * t[2]));
  return [Rt[0], Rt[1], Rt[2], 0, Rt[3], Rt[4], Rt[5], 0, Rt[6], Rt[7], Rt[8], 0, ti[0], ti[1], ti[2], 1];
}
