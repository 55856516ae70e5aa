// Reads an uploaded mesh file into {positions: Float32Array (#V*3), indices: Uint32Array (#F*3)}
// for previewing and painting per-vertex weights. Vertex order follows the file (OFF, OBJ, PLY;
// STL: exact duplicate positions welded in order of first appearance; GLB: primitives concatenated)
// so that painted weights line up with the vertices icomp reads. Errors name the file.

const dec = new TextDecoder();

export const MESH_EXTENSIONS = ['off', 'obj', 'ply', 'stl', 'glb'];

export function extensionOf(name) { const m = /\.([^./]+)$/.exec(name); return m ? m[1].toLowerCase() : ''; }

export function parseMesh(name, bytes) {
  const ext = extensionOf(name);
  const fail = (msg) => { throw new Error(`${name}: ${msg}`); };
  let r;
  if (ext === 'off') r = parseOff(bytes, fail);
  else if (ext === 'obj') r = parseObj(bytes, fail);
  else if (ext === 'ply') r = parsePly(bytes, fail);
  else if (ext === 'stl') r = parseStl(bytes, fail);
  else if (ext === 'glb') r = parseGlb(bytes, fail);
  else fail(`cannot preview .${ext} files (supported: ${MESH_EXTENSIONS.join(', ')})`);
  const nV = r.positions.length / 3;
  if (!nV) fail('has no vertices');
  if (!r.indices.length) fail('has no faces');
  for (let i = 0; i < r.indices.length; ++i) {
    if (r.indices[i] >= nV) fail(`face ${Math.floor(i / 3)} refers to vertex ${r.indices[i]}, but there are only ${nV} vertices`);
  }
  for (let i = 0; i < r.positions.length; ++i) if (!Number.isFinite(r.positions[i])) fail(`vertex ${Math.floor(i / 3)} has a non-finite coordinate`);
  return r;
}

function tokens(bytes) {
  return dec.decode(bytes).replace(/#[^\n]*/g, ' ').split(/\s+/).filter(Boolean);
}

function fan(poly, out) { for (let k = 1; k + 1 < poly.length; ++k) out.push(poly[0], poly[k], poly[k + 1]); }

function parseOff(bytes, fail) {
  const t = tokens(bytes);
  if (!/^[A-Z]*OFF$/.test(t[0] ?? '')) fail('does not start with OFF');
  let p = 1;
  const nV = Number(t[p++]), nF = Number(t[p++]); p++;
  if (!Number.isInteger(nV) || !Number.isInteger(nF) || nV < 0 || nF < 0) fail('has a bad vertex/face count line');
  if (p + nV * 3 > t.length) fail(`declares ${nV} vertices but the file ends early`);
  const positions = new Float32Array(nV * 3);
  for (let i = 0; i < nV * 3; ++i) positions[i] = Number(t[p++]);
  const idx = [];
  for (let f = 0; f < nF; ++f) {
    const n = Number(t[p++]);
    if (!Number.isInteger(n) || n < 3 || p + n > t.length) fail(`face ${f} is malformed or the file ends early`);
    const poly = [];
    for (let k = 0; k < n; ++k) {
      const v = Number(t[p++]);
      if (!Number.isInteger(v) || v < 0) fail(`face ${f} has a bad vertex index ${t[p - 1]}`);
      poly.push(v);
    }
    fan(poly, idx);
  }
  return { positions, indices: Uint32Array.from(idx) };
}

function parseObj(bytes, fail) {
  const lines = dec.decode(bytes).split('\n');
  const pos = [], idx = [];
  lines.forEach((line, ln) => {
    const t = line.trim().split(/\s+/);
    if (t[0] === 'v') pos.push(Number(t[1]), Number(t[2]), Number(t[3]));
    else if (t[0] === 'f') {
      const nv = pos.length / 3;
      const poly = t.slice(1).map((s) => {
        const i = parseInt(s, 10);
        if (!Number.isInteger(i) || i === 0) fail(`line ${ln + 1}: bad face index ${s}`);
        return i < 0 ? nv + i : i - 1;
      });
      if (poly.length < 3) fail(`line ${ln + 1}: a face needs 3 vertices`);
      fan(poly, idx);
    }
  });
  return { positions: Float32Array.from(pos), indices: Uint32Array.from(idx) };
}

function parsePly(bytes, fail) {
  const headEnd = findHeaderEnd(bytes);
  if (headEnd < 0) fail('has no end_header');
  const header = dec.decode(bytes.subarray(0, headEnd)).split('\n').map((l) => l.trim());
  if (header[0] !== 'ply') fail('does not start with ply');
  const format = header.find((l) => l.startsWith('format'))?.split(/\s+/)[1];
  const elements = [];
  for (const l of header) {
    const t = l.split(/\s+/);
    if (t[0] === 'element') elements.push({ name: t[1], count: Number(t[2]), props: [] });
    else if (t[0] === 'property') elements.at(-1)?.props.push(t[1] === 'list' ? { list: true, countType: t[2], type: t[3], name: t[4] } : { type: t[1], name: t[2] });
  }
  const vtx = elements.find((e) => e.name === 'vertex'), face = elements.find((e) => e.name === 'face');
  if (!vtx || !face) fail('needs vertex and face elements');
  const xyz = ['x', 'y', 'z'].map((n) => vtx.props.findIndex((p) => p.name === n));
  if (xyz.some((i) => i < 0)) fail('vertex element lacks x, y or z');
  const positions = new Float32Array(vtx.count * 3), idx = [];
  if (format === 'ascii') {
    const t = dec.decode(bytes.subarray(headEnd)).split(/\s+/).filter(Boolean);
    let p = 0;
    for (const e of elements) for (let i = 0; i < e.count; ++i) {
      for (const [k, prop] of e.props.entries()) {
        if (prop.list) {
          const n = Number(t[p++]), vals = t.slice(p, p + n).map(Number); p += n;
          if (e === face && (prop.name === 'vertex_indices' || prop.name === 'vertex_index')) fan(vals, idx);
        } else {
          const v = Number(t[p++]);
          if (e === vtx && xyz.includes(k)) positions[i * 3 + xyz.indexOf(k)] = v;
        }
      }
    }
    if (p > t.length) fail('ends early');
  } else if (format === 'binary_little_endian') {
    const dv = new DataView(bytes.buffer, bytes.byteOffset + headEnd, bytes.byteLength - headEnd);
    const SIZE = { char: 1, uchar: 1, int8: 1, uint8: 1, short: 2, ushort: 2, int16: 2, uint16: 2, int: 4, uint: 4, int32: 4, uint32: 4, float: 4, float32: 4, double: 8, float64: 8 };
    const read = (type, o) => {
      switch (type) {
        case 'char': case 'int8': return dv.getInt8(o); case 'uchar': case 'uint8': return dv.getUint8(o);
        case 'short': case 'int16': return dv.getInt16(o, true); case 'ushort': case 'uint16': return dv.getUint16(o, true);
        case 'int': case 'int32': return dv.getInt32(o, true); case 'uint': case 'uint32': return dv.getUint32(o, true);
        case 'float': case 'float32': return dv.getFloat32(o, true); case 'double': case 'float64': return dv.getFloat64(o, true);
        default: fail(`unknown property type ${type}`);
      }
    };
    let o = 0;
    try {
      for (const e of elements) for (let i = 0; i < e.count; ++i) {
        for (const [k, prop] of e.props.entries()) {
          if (prop.list) {
            const n = read(prop.countType, o); o += SIZE[prop.countType];
            const vals = [];
            for (let j = 0; j < n; ++j) { vals.push(read(prop.type, o)); o += SIZE[prop.type]; }
            if (e === face && (prop.name === 'vertex_indices' || prop.name === 'vertex_index')) fan(vals, idx);
          } else {
            const v = read(prop.type, o); o += SIZE[prop.type];
            if (e === vtx && xyz.includes(k)) positions[i * 3 + xyz.indexOf(k)] = v;
          }
        }
      }
    } catch (e) { if (e instanceof RangeError) fail('ends early'); throw e; }
  } else fail(`PLY format ${format} is not supported for preview`);
  return { positions, indices: Uint32Array.from(idx) };
}

function findHeaderEnd(bytes) {
  const key = 'end_header';
  const limit = Math.min(bytes.length, 65536);
  const s = dec.decode(bytes.subarray(0, limit));
  const i = s.indexOf(key);
  if (i < 0) return -1;
  let b = new TextEncoder().encode(s.slice(0, i + key.length)).length;
  if (bytes[b] === 13) b++;
  if (bytes[b] === 10) b++;
  return b;
}

function parseStl(bytes, fail) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const binary = bytes.length >= 84 && 84 + 50 * dv.getUint32(80, true) === bytes.length;
  const tri = [];
  if (binary) {
    const n = dv.getUint32(80, true);
    for (let t = 0; t < n; ++t) for (let k = 0; k < 3; ++k) for (let i = 0; i < 3; ++i) tri.push(dv.getFloat32(84 + 50 * t + 12 + 12 * k + 4 * i, true));
  } else {
    const text = dec.decode(bytes);
    if (!/^\s*solid/.test(text)) fail('is neither a binary STL (size does not match its triangle count) nor an ASCII STL');
    const re = /vertex\s+(\S+)\s+(\S+)\s+(\S+)/g;
    let m;
    while ((m = re.exec(text))) tri.push(Number(m[1]), Number(m[2]), Number(m[3]));
    if (tri.length % 9) fail('has a facet without 3 vertices');
  }
  const key = new Map(), pos = [], idx = [];
  for (let i = 0; i < tri.length; i += 3) {
    const k = `${tri[i]},${tri[i + 1]},${tri[i + 2]}`;
    let v = key.get(k);
    if (v === undefined) { v = pos.length / 3; key.set(k, v); pos.push(tri[i], tri[i + 1], tri[i + 2]); }
    idx.push(v);
  }
  return { positions: Float32Array.from(pos), indices: Uint32Array.from(idx) };
}

function parseGlb(bytes, fail) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.length < 20 || dv.getUint32(0, true) !== 0x46546c67) fail('is not a binary glTF (GLB)');
  const jsonLen = dv.getUint32(12, true);
  let gltf;
  try { gltf = JSON.parse(dec.decode(bytes.subarray(20, 20 + jsonLen))); } catch (e) { fail(`has a bad JSON chunk: ${e.message}`); }
  const binStart = 20 + jsonLen + 8;
  const SIZES = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 };
  const readAccessor = (i) => {
    const a = gltf.accessors?.[i];
    if (!a) fail(`accessor ${i} is missing`);
    const bv = gltf.bufferViews?.[a.bufferView];
    if (!bv) fail(`accessor ${i} has no buffer view`);
    const n = SIZES[a.type], stride = bv.byteStride || 0, out = [];
    const Ctor = { 5121: Uint8Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array }[a.componentType];
    if (!Ctor) fail(`accessor ${i} has unsupported component type ${a.componentType}`);
    const base = binStart + (bv.byteOffset ?? 0) + (a.byteOffset ?? 0), elem = Ctor.BYTES_PER_ELEMENT;
    for (let e = 0; e < a.count; ++e) for (let c = 0; c < n; ++c) {
      const o = base + e * (stride || n * elem) + c * elem;
      if (o + elem > bytes.length) fail(`accessor ${i} runs past the end of the file`);
      out.push(elem === 4 ? (Ctor === Float32Array ? dv.getFloat32(o, true) : dv.getUint32(o, true)) : elem === 2 ? dv.getUint16(o, true) : dv.getUint8(o));
    }
    return out;
  };
  const pos = [], idx = [];
  for (const mesh of gltf.meshes ?? []) for (const prim of mesh.primitives ?? []) {
    if ((prim.mode ?? 4) !== 4) continue;
    const o = pos.length / 3, p = readAccessor(prim.attributes.POSITION);
    pos.push(...p);
    const ind = prim.indices !== undefined ? readAccessor(prim.indices) : Array.from({ length: p.length / 3 }, (_, k) => k);
    for (const v of ind) idx.push(v + o);
  }
  return { positions: Float32Array.from(pos), indices: Uint32Array.from(idx) };
}
