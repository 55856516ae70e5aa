// Independent printability check of exported components (§6), run by ctest after the components
// doctest suite wrote its files:
//   node check_components.mjs [--genus N] <file or directory>...
// Every .stl, .glb and .3mf (directories are scanned, not recursively) must weld with manifold-3d's
// mesh.merge() into a manifold with status NoError and positive volume (and genus N when given);
// every .glb must also pass gltf-validator with 0 errors; every .3mf must be a zip whose entries
// match their CRC-32 and whose model is in millimetres, each of its objects checked on its own. Exit code 0 iff every file passes and at
// least one file was checked.
import { readFileSync, readdirSync, statSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join, extname } from 'node:path';
import Module from 'manifold-3d';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

const wasm = await Module();
wasm.setup();
const { Manifold, Mesh } = wasm;

// ---- readers (written here, independent of the C++ writers) ----

function readStl(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.length < 84) throw new Error('shorter than a binary STL header');
  const n = dv.getUint32(80, true);
  if (84 + 50 * n !== bytes.length) throw new Error(`binary STL of ${n} triangles should be ${84 + 50 * n} bytes, is ${bytes.length}`);
  const positions = new Float32Array(9 * n), triangles = new Uint32Array(3 * n);
  for (let t = 0; t < n; ++t) {
    for (let k = 0; k < 9; ++k) positions[9 * t + k] = dv.getFloat32(84 + 50 * t + 12 + 4 * k, true);
    for (let k = 0; k < 3; ++k) triangles[3 * t + k] = 3 * t + k;
  }
  return { positions, triangles };
}

function readGlb(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (dv.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB (magic)');
  const jsonLen = dv.getUint32(12, true);
  const json = JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + jsonLen)));
  const binStart = 20 + jsonLen + 8;
  const read = (index, what) => {
    const a = json.accessors[index], bv = json.bufferViews[a.bufferView];
    const comps = { SCALAR: 1, VEC3: 3 }[a.type];
    if (!comps) throw new Error(`${what}: accessor type ${a.type}`);
    const size = { 5121: 1, 5123: 2, 5125: 4, 5126: 4 }[a.componentType];
    const stride = bv.byteStride ?? comps * size;
    const base = binStart + (bv.byteOffset ?? 0) + (a.byteOffset ?? 0);
    const out = a.componentType === 5126 ? new Float32Array(a.count * comps) : new Uint32Array(a.count * comps);
    for (let i = 0; i < a.count; ++i)
      for (let c = 0; c < comps; ++c) {
        const at = base + i * stride + c * size;
        out[i * comps + c] = a.componentType === 5126 ? dv.getFloat32(at, true)
          : a.componentType === 5125 ? dv.getUint32(at, true)
          : a.componentType === 5123 ? dv.getUint16(at, true) : dv.getUint8(at);
      }
    return out;
  };
  // Every triangle primitive of every mesh, concatenated (components carry no node transforms).
  const pos = [], tri = [];
  let offset = 0;
  for (const mesh of json.meshes ?? [])
    for (const prim of mesh.primitives) {
      if ((prim.mode ?? 4) !== 4) continue;
      const p = read(prim.attributes.POSITION, 'POSITION');
      const idx = prim.indices !== undefined ? read(prim.indices, 'indices') : Uint32Array.from(p.keys()).subarray(0, p.length / 3);
      pos.push(p);
      tri.push(idx.map((i) => i + offset));
      offset += p.length / 3;
    }
  const concat = (parts, T) => { const out = new T(parts.reduce((s, x) => s + x.length, 0)); let o = 0; for (const x of parts) { out.set(x, o); o += x.length; } return out; };
  return { positions: concat(pos, Float32Array), triangles: concat(tri, Uint32Array) };
}

const crcTable = Array.from({ length: 256 }, (_, i) => { let c = i; for (let k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320 ^ (c >>> 1) : c >>> 1; return c >>> 0; });
function crc32(u8) { let c = 0xFFFFFFFF; for (const b of u8) c = crcTable[(c ^ b) & 0xFF] ^ (c >>> 8); return (c ^ 0xFFFFFFFF) >>> 0; }

// Entries of a zip through its central directory; only STORED (method 0) entries are accepted.
function readZip(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let eocd = -1;
  for (let i = bytes.length - 22; i >= 0 && i >= bytes.length - 22 - 65535; --i) if (dv.getUint32(i, true) === 0x06054b50) { eocd = i; break; }
  if (eocd < 0) throw new Error('zip: no end of central directory');
  const count = dv.getUint16(eocd + 10, true);
  let at = dv.getUint32(eocd + 16, true);
  const entries = new Map();
  for (let e = 0; e < count; ++e) {
    if (dv.getUint32(at, true) !== 0x02014b50) throw new Error('zip: bad central directory entry');
    const method = dv.getUint16(at + 10, true), crc = dv.getUint32(at + 16, true), size = dv.getUint32(at + 20, true);
    const nameLen = dv.getUint16(at + 28, true), extraLen = dv.getUint16(at + 30, true), commentLen = dv.getUint16(at + 32, true);
    const local = dv.getUint32(at + 42, true);
    const name = new TextDecoder().decode(bytes.subarray(at + 46, at + 46 + nameLen));
    if (method !== 0) throw new Error(`zip: ${name} is not STORED`);
    if (dv.getUint32(local, true) !== 0x04034b50) throw new Error(`zip: ${name} has no local header`);
    const start = local + 30 + dv.getUint16(local + 26, true) + dv.getUint16(local + 28, true);
    const data = bytes.subarray(start, start + size);
    if (crc32(data) !== crc) throw new Error(`zip: ${name} fails its CRC-32`);
    entries.set(name, data);
    at += 46 + nameLen + extraLen + commentLen;
  }
  return entries;
}

function read3mf(bytes) {
  const entries = readZip(bytes);
  for (const need of ['[Content_Types].xml', '_rels/.rels', '3D/3dmodel.model'])
    if (!entries.has(need)) throw new Error(`3mf: missing ${need}`);
  const xml = new TextDecoder().decode(entries.get('3D/3dmodel.model'));
  if (!/<model[^>]*\bunit="millimeter"/.test(xml)) throw new Error('3mf: model unit is not millimeter');
  // One solid per <object> (a print plate holds many), each indexing its own vertices.
  const objects = [...xml.matchAll(/<object\b[^>]*>([\s\S]*?)<\/object>/g)].map((o) => {
    const v = [...o[1].matchAll(/<vertex\s+x="([^"]+)"\s+y="([^"]+)"\s+z="([^"]+)"\s*\/>/g)].flatMap((m) => [+m[1], +m[2], +m[3]]);
    const t = [...o[1].matchAll(/<triangle\s+v1="(\d+)"\s+v2="(\d+)"\s+v3="(\d+)"\s*\/>/g)].flatMap((m) => [+m[1], +m[2], +m[3]]);
    if (!v.length || !t.length) throw new Error('3mf: an object without vertices or triangles');
    return { positions: Float32Array.from(v), triangles: Uint32Array.from(t) };
  });
  if (!objects.length) throw new Error('3mf: no objects');
  return objects;
}

function checkManifold({ positions, triangles }) {
  const mesh = new Mesh({ numProp: 3, vertProperties: positions, triVerts: triangles });
  mesh.merge();  // weld STL soup (and anything a lossy writer split)
  try {
    const m = new Manifold(mesh);
    const r = { status: m.status(), genus: m.genus(), volume: m.volume(), triangles: m.numTri() };
    m.delete();
    return r;
  } catch (e) {
    if (e?.name !== 'ManifoldError') throw e;
    return { status: e.code ?? e.message };
  }
}

// ---- main ----

const args = process.argv.slice(2);
let genus;
const inputs = [];
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--genus') genus = Number(args[++i]);
  else inputs.push(args[i]);
}
let failures = 0, missing = 0;
const files = inputs.flatMap((p) => {
  try {
    return statSync(p).isDirectory() ? readdirSync(p).sort().map((f) => join(p, f)) : [p];
  } catch (e) {
    console.log(`FAIL ${p}: ${e.code ?? e.message}`);
    ++missing;
    return [];
  }
}).filter((f) => ['.stl', '.glb', '.3mf'].includes(extname(f).toLowerCase()));

for (const file of files) {
  const problems = [];
  let result = {};
  try {
    const bytes = new Uint8Array(readFileSync(file));
    const ext = extname(file).toLowerCase();
    if (ext === '.glb') {
      const report = await validator.validateBytes(bytes, { uri: file, format: 'glb', maxIssues: 20 });
      if (report.issues.numErrors !== 0)
        problems.push(`gltf-validator: ${report.issues.numErrors} errors (${report.issues.messages.filter((m) => m.severity === 0).map((m) => `${m.code} ${m.pointer ?? ''}`).slice(0, 3).join('; ')})`);
    }
    const solids = ext === '.stl' ? [readStl(bytes)] : ext === '.glb' ? [readGlb(bytes)] : read3mf(bytes);
    solids.forEach((solid, i) => {
      const r = checkManifold(solid);
      const which = solids.length > 1 ? `object ${i + 1}: ` : '';
      if (r.status !== 'NoError') problems.push(`${which}manifold-3d status ${r.status}`);
      else {
        if (!(r.volume > 0)) problems.push(`${which}volume ${r.volume} is not positive`);
        if (genus !== undefined && r.genus !== genus) problems.push(`${which}genus ${r.genus}, expected ${genus}`);
      }
      result = solids.length > 1 ? { objects: solids.length, last: r } : r;
    });
  } catch (e) {
    problems.push(e.message);
  }
  if (problems.length) ++failures;
  console.log(`${problems.length ? 'FAIL' : 'ok  '} ${file} ${JSON.stringify(result)}${problems.length ? ' — ' + problems.join('; ') : ''}`);
}
if (!files.length) console.log('FAIL no .stl/.glb/.3mf files found in', inputs.join(' '));
console.log(`${files.length - failures} of ${files.length} files passed`);
process.exitCode = files.length && !failures && !missing ? 0 : 1;
