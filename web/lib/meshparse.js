// Reads an uploaded mesh file into {positions: Float32Array (#V*3), indices: Uint32Array (#F*3)}
// for previewing and painting per-vertex weights. Vertex order follows the file (OFF, OBJ, PLY;
// STL: exact duplicate positions welded in order of first appearance; GLB: primitives concatenated)
// so that painted weights line up with the vertices icomp reads. Errors name the file.
// Hostile files: every count a header claims is checked against the bytes that follow before
// anything is allocated for it, so a bad file gives an Error "<file>: <what is wrong>" at once,
// never a hang, an out-of-memory or a RangeError.

const dec = new TextDecoder();

export const MESH_EXTENSIONS = ['off', 'obj', 'ply', 'stl', 'glb'];

export function extensionOf(name) { const m = /\.([^./]+)$/.exec(name); return m ? m[1].toLowerCase() : ''; }

// More than this many vertices or triangles (icomp's own glTF bound) is refused.
export const MAX_PREVIEW_ELEMENTS = 1e7;

// What a text format's file must be, by extension (PLY: its header; its body may be binary).
const TEXT_FORMATS = { off: 'an OFF text file', obj: 'an OBJ text file', ply: 'a PLY file', gltf: 'a glTF (JSON) text file', json: 'a JSON text file',
                       txt: 'a label text file', seg: 'a label text file' };
const MAGIC = [['\x89PNG\r\n\x1a\n', 'a PNG image'], ['\xff\xd8\xff', 'a JPEG image'], ['GIF8', 'a GIF image'], ['%PDF', 'a PDF document'],
               ['PK\x03\x04', 'a zip archive'], ['glTF', 'a GLB (binary glTF)'], ['\x1f\x8b', 'a gzip file'], ['RIFF', 'a RIFF (WebP, WAV, AVI) file'], ['\x7fELF', 'a program']];

// Null, or why the file is not the kind its extension says: "a binary file (a PNG image), not an
// OFF text file" for a text format starting like a known binary format or holding binary bytes (a
// NUL, or more than 1% control characters in its first 8 KiB; PLY: before "end_header"), and "a
// PNG image, not an STL file" for a binary format holding another known one. A file's bytes never
// go into the message: they are not text.
export function binaryFileProblem(name, bytes) {
  const ext = extensionOf(name), head = bytes.subarray(0, 8192);
  const starts = (magic) => magic.length <= head.length && [...magic].every((c, i) => head[i] === c.charCodeAt(0));
  const known = MAGIC.find(([magic]) => starts(magic))?.[1];
  if (TEXT_FORMATS[ext]) {
    const text = ext === 'ply' && starts('ply') ? head.subarray(0, Math.max(0, findHeaderEnd(head))) : head;
    let controls = 0, nul = false;
    for (const b of text) {
      if (b === 0) nul = true;
      else if ((b < 32 && b !== 9 && b !== 10 && b !== 11 && b !== 12 && b !== 13) || b === 127) ++controls;
    }
    if (!nul && controls <= text.length / 100 && !known) return null;
    return `a binary file${known ? ` (${known})` : ''}, not ${TEXT_FORMATS[ext]}`;
  }
  if ((ext === 'stl' || ext === 'glb') && known && !(ext === 'glb' && known.startsWith('a GLB'))) return `${known}, not ${ext === 'stl' ? 'an STL' : 'a GLB'} file`;
  return null;
}

export function parseMesh(name, bytes) {
  const ext = extensionOf(name);
  const fail = (msg) => { throw new Error(`${name}: ${msg}`); };
  if (!MESH_EXTENSIONS.includes(ext)) fail(`cannot preview .${ext} files (supported: ${MESH_EXTENSIONS.join(', ')})`);
  if (!bytes?.length) fail('is an empty file');
  const binary = binaryFileProblem(name, bytes);
  if (binary) fail(`is ${binary}`);
  try { return parseChecked(ext, bytes, fail); } catch (e) {
    if (e instanceof RangeError) fail(`cannot be read (${e.message})`);  // a bound missed below: still a message
    throw e;
  }
}

function parseChecked(ext, bytes, fail) {
  let r;
  if (ext === 'off') r = parseOff(bytes, fail);
  else if (ext === 'obj') r = parseObj(bytes, fail);
  else if (ext === 'ply') r = parsePly(bytes, fail);
  else if (ext === 'stl') r = parseStl(bytes, fail);
  else if (ext === 'glb') r = parseGlb(bytes, fail);
  const nV = r.positions.length / 3;
  if (!nV) fail('has no vertices');
  if (!r.indices.length) fail('has no faces');
  if (nV > MAX_PREVIEW_ELEMENTS || r.indices.length / 3 > MAX_PREVIEW_ELEMENTS) fail(`has more than ${MAX_PREVIEW_ELEMENTS} vertices or triangles`);
  for (let i = 0; i < r.indices.length; ++i) {
    if (r.indices[i] >= nV) fail(`face ${Math.floor(i / 3)} refers to vertex ${r.indices[i]}, but there are only ${nV} vertices`);
  }
  for (let i = 0; i < r.positions.length; ++i) if (!Number.isFinite(r.positions[i])) fail(`vertex ${Math.floor(i / 3)} has a non-finite coordinate`);
  return r;
}

function tokens(bytes) {
  return dec.decode(bytes).replace(/#[^\n]*/g, ' ').split(/\s+/).filter(Boolean);
}

function fan(poly, out, fail) {
  for (const v of poly) if (!Number.isInteger(v) || v < 0) fail(`a face has a bad vertex index ${String(v).slice(0, 30)}`);
  if (out.length / 3 + poly.length > MAX_PREVIEW_ELEMENTS) fail(`has more than ${MAX_PREVIEW_ELEMENTS} triangles`);
  for (let k = 1; k + 1 < poly.length; ++k) out.push(poly[0], poly[k], poly[k + 1]);
}

const count = (s) => (/^\d+$/.test(s ?? '') ? Number(s) : NaN);   // a non-negative integer token

function parseOff(bytes, fail) {
  const t = tokens(bytes);
  if (!/^[A-Z]*OFF$/.test(t[0] ?? '')) fail('does not start with OFF');
  let p = 1;
  const nV = count(t[p++]), nF = count(t[p++]); p++;
  if (!Number.isSafeInteger(nV) || !Number.isSafeInteger(nF)) fail(`has a bad vertex/face count line (${t.slice(1, 4).join(' ').slice(0, 60)})`);
  if (p + nV * 3 > t.length) fail(`header claims ${nV} vertices but the file holds only ${Math.max(0, t.length - p)} numbers after its header`);
  if (p + nV * 3 + nF * 4 > t.length) fail(`header claims ${nF} faces but the file holds only ${Math.max(0, t.length - p - nV * 3)} numbers after its vertices`);
  const positions = new Float32Array(nV * 3);
  for (let i = 0; i < nV * 3; ++i) positions[i] = Number(t[p++]);
  const idx = [];
  for (let f = 0; f < nF; ++f) {
    const n = count(t[p++]);
    if (!(n >= 3) || p + n > t.length) fail(`face ${f} is malformed or the file ends early`);
    const poly = [];
    for (let k = 0; k < n; ++k) {
      const v = Number(t[p++]);
      if (!Number.isInteger(v) || v < 0) fail(`face ${f} has a bad vertex index ${t[p - 1]}`);
      poly.push(v);
    }
    fan(poly, idx, fail);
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
        const v = i < 0 ? nv + i : i - 1;
        if (v < 0) fail(`line ${ln + 1}: face index ${s} is out of range (${nv} vertices so far)`);
        return v;
      });
      if (poly.length < 3) fail(`line ${ln + 1}: a face needs 3 vertices`);
      fan(poly, idx, fail);
    }
  });
  return { positions: Float32Array.from(pos), indices: Uint32Array.from(idx) };
}

const PLY_SIZE = { char: 1, uchar: 1, int8: 1, uint8: 1, short: 2, ushort: 2, int16: 2, uint16: 2, int: 4, uint: 4, int32: 4, uint32: 4, float: 4, float32: 4, double: 8, float64: 8 };

function parsePly(bytes, fail) {
  const headEnd = findHeaderEnd(bytes);
  if (headEnd < 0) fail('has no end_header');
  const header = dec.decode(bytes.subarray(0, headEnd)).split('\n').map((l) => l.trim());
  if (header[0] !== 'ply') fail('does not start with ply');
  const format = header.find((l) => l.startsWith('format'))?.split(/\s+/)[1];
  const elements = [];
  for (const l of header) {
    const t = l.split(/\s+/);
    if (t[0] === 'element') {
      const n = count(t[2]);
      if (!Number.isSafeInteger(n)) fail(`element ${t[1]} has a bad count ${String(t[2]).slice(0, 30)}`);
      elements.push({ name: t[1], count: n, props: [] });
    } else if (t[0] === 'property') {
      const prop = t[1] === 'list' ? { list: true, countType: t[2], type: t[3], name: t[4] } : { type: t[1], name: t[2] };
      for (const type of prop.list ? [prop.countType, prop.type] : [prop.type]) if (!PLY_SIZE[type]) fail(`unknown property type ${String(type).slice(0, 30)}`);
      if (!elements.length) fail('has a property before any element');
      elements.at(-1).props.push(prop);
    }
  }
  const vtx = elements.find((e) => e.name === 'vertex'), face = elements.find((e) => e.name === 'face');
  if (!vtx || !face) fail('needs vertex and face elements');
  const xyz = ['x', 'y', 'z'].map((n) => vtx.props.findIndex((p) => p.name === n && !p.list));
  if (xyz.some((i) => i < 0)) fail('vertex element lacks x, y or z');
  const isIndexList = (e, prop) => e === face && (prop.name === 'vertex_indices' || prop.name === 'vertex_index');
  const idx = [];
  let positions;
  if (format === 'ascii') {
    const t = dec.decode(bytes.subarray(headEnd)).split(/\s+/).filter(Boolean);
    // Every item takes at least one number per property: a count beyond that is refused before allocating.
    let need = 0;
    for (const e of elements) {
      need += e.count * e.props.length;
      if (need > t.length) fail(`element ${e.name} claims ${e.count} items but the file holds only ${t.length} numbers after its header`);
    }
    positions = new Float32Array(vtx.count * 3);
    let p = 0;
    for (const e of elements) for (let i = 0; i < (e.props.length ? e.count : 0); ++i) {   // an element without properties holds nothing
      for (const [k, prop] of e.props.entries()) {
        if (p >= t.length) fail(`ends early (in ${e.name} ${i})`);
        if (prop.list) {
          const n = count(t[p++]);
          if (!Number.isSafeInteger(n)) fail(`${e.name} ${i} has a bad list length ${String(t[p - 1]).slice(0, 30)}`);
          if (p + n > t.length) fail(`${e.name} ${i}: its list claims ${n} items but the file holds only ${t.length - p} numbers after it`);
          const vals = t.slice(p, p + n).map(Number); p += n;
          if (isIndexList(e, prop)) fan(vals, idx, fail);
        } else {
          const v = Number(t[p++]);
          if (e === vtx && xyz.includes(k)) positions[i * 3 + xyz.indexOf(k)] = v;
        }
      }
    }
  } else if (format === 'binary_little_endian') {
    const size = bytes.byteLength - headEnd;
    const dv = new DataView(bytes.buffer, bytes.byteOffset + headEnd, size);
    let need = 0;
    for (const e of elements) {
      need += e.count * e.props.reduce((n, prop) => n + PLY_SIZE[prop.list ? prop.countType : prop.type], 0);
      if (need > size) fail(`element ${e.name} claims ${e.count} items but only ${size} bytes follow the header`);
    }
    const read = (type, o) => {
      switch (type) {
        case 'char': case 'int8': return dv.getInt8(o); case 'uchar': case 'uint8': return dv.getUint8(o);
        case 'short': case 'int16': return dv.getInt16(o, true); case 'ushort': case 'uint16': return dv.getUint16(o, true);
        case 'int': case 'int32': return dv.getInt32(o, true); case 'uint': case 'uint32': return dv.getUint32(o, true);
        case 'float': case 'float32': return dv.getFloat32(o, true); default: return dv.getFloat64(o, true);
      }
    };
    positions = new Float32Array(vtx.count * 3);
    let o = 0;
    for (const e of elements) for (let i = 0; i < (e.props.length ? e.count : 0); ++i) {   // an element without properties holds nothing
      for (const [k, prop] of e.props.entries()) {
        const s = PLY_SIZE[prop.list ? prop.countType : prop.type];
        if (o + s > size) fail(`ends early (in ${e.name} ${i} of ${e.count})`);
        const v = read(prop.list ? prop.countType : prop.type, o); o += s;
        if (prop.list) {
          if (!(v >= 0)) fail(`${e.name} ${i} has a negative list length ${v}`);
          const s2 = PLY_SIZE[prop.type];
          if (o + v * s2 > size) fail(`${e.name} ${i}: its list claims ${v} items but only ${size - o} bytes follow`);
          const vals = new Array(v);
          for (let j = 0; j < v; ++j) { vals[j] = read(prop.type, o); o += s2; }
          if (isIndexList(e, prop)) fan(vals, idx, fail);
        } else if (e === vtx && xyz.includes(k)) positions[i * 3 + xyz.indexOf(k)] = v;
      }
    }
  } else fail(`PLY format ${String(format).slice(0, 40)} is not supported for preview`);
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
  const claimed = bytes.length >= 84 ? dv.getUint32(80, true) : -1;
  // As icomp reads STL: binary when the size matches the header's triangle count (some binary files
  // start with "solid" too), ASCII when the text starts with "solid", binary otherwise.
  const binaryProblem = () => {
    if (bytes.length < 84) return `truncated binary STL (${bytes.length} bytes, the header alone takes 84)`;
    const holds = Math.floor((bytes.length - 84) / 50);
    return holds === claimed ? null : `header claims ${claimed} triangles but the file holds ${holds}`;
  };
  let binary = claimed >= 0 && 84 + 50 * claimed === bytes.length;
  const tri = [];
  if (!binary) {
    let head = dec.decode(bytes.subarray(0, 512));
    if (head.charCodeAt(0) === 0xfeff) head = head.slice(1);
    if (/^\s*solid/.test(head)) {
      const text = dec.decode(bytes);
      const re = /vertex\s+(\S+)\s+(\S+)\s+(\S+)/g;
      let m;
      while ((m = re.exec(text))) {
        if (tri.length / 9 >= MAX_PREVIEW_ELEMENTS) fail(`has more than ${MAX_PREVIEW_ELEMENTS} triangles`);
        tri.push(Number(m[1]), Number(m[2]), Number(m[3]));
      }
      if (tri.length % 9) fail('has a facet without 3 vertices');
      if (!tri.length && bytes.length >= 84) fail(`is neither an ASCII STL (no facets) nor a binary STL (${binaryProblem()})`);
    } else {
      const problem = binaryProblem();
      if (problem) fail(problem);
      binary = true;   // a few bytes after the last whole triangle are tolerated, as icomp does
    }
  }
  if (binary) {
    if (claimed > MAX_PREVIEW_ELEMENTS) fail(`has more than ${MAX_PREVIEW_ELEMENTS} triangles`);
    for (let t = 0; t < claimed; ++t) for (let k = 0; k < 3; ++k) for (let i = 0; i < 3; ++i) tri.push(dv.getFloat32(84 + 50 * t + 12 + 12 * k + 4 * i, true));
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
  const declared = dv.getUint32(8, true);
  if (declared > bytes.length) fail(`GLB header gives a length of ${declared} bytes but the file has ${bytes.length}`);
  const size = Math.min(declared, bytes.length);
  const jsonLen = dv.getUint32(12, true);
  if (dv.getUint32(16, true) !== 0x4e4f534a) fail('GLB has no JSON chunk first');
  if (20 + jsonLen > size) fail(`JSON chunk length (${jsonLen} bytes) runs past the end of the file (${size} bytes)`);
  let gltf;
  try { gltf = JSON.parse(dec.decode(bytes.subarray(20, 20 + jsonLen))); } catch (e) { fail(`has a bad JSON chunk: ${e.message}`); }
  if (!gltf || typeof gltf !== 'object') fail('has a JSON chunk that is not an object');
  const binStart = 20 + jsonLen + 8;
  let binEnd = binStart;
  if (binStart <= size) {
    const binLen = dv.getUint32(20 + jsonLen, true);
    if (dv.getUint32(24 + jsonLen, true) === 0x004e4942) {
      if (binStart + binLen > size) fail(`BIN chunk data length (${binLen} bytes) runs past the end of the file (${size - binStart} bytes follow)`);
      binEnd = binStart + binLen;
    }
  }
  const SIZES = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 };
  const CTORS = { 5121: Uint8Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array };
  let total = 0;
  const readAccessor = (i) => {
    const a = Array.isArray(gltf.accessors) && Number.isInteger(i) ? gltf.accessors[i] : undefined;
    if (!a || typeof a !== 'object') fail(`accessor ${i} is missing`);
    const bv = Array.isArray(gltf.bufferViews) && Number.isInteger(a.bufferView) ? gltf.bufferViews[a.bufferView] : undefined;
    if (!bv || typeof bv !== 'object') fail(`accessor ${i} has no buffer view`);
    const n = SIZES[a.type], Ctor = CTORS[a.componentType];
    if (!n) fail(`accessor ${i} has unsupported type ${JSON.stringify(a.type)?.slice(0, 30)}`);
    if (!Ctor) fail(`accessor ${i} has unsupported component type ${a.componentType}`);
    const cnt = a.count, elem = Ctor.BYTES_PER_ELEMENT, stride = bv.byteStride || n * elem;
    const base = binStart + (bv.byteOffset ?? 0) + (a.byteOffset ?? 0);
    if (!Number.isSafeInteger(cnt) || cnt < 0) fail(`accessor ${i} has a bad count ${JSON.stringify(cnt)?.slice(0, 30)}`);
    if (!Number.isSafeInteger(base) || base < binStart || !Number.isSafeInteger(stride) || stride <= 0) fail(`accessor ${i} has a bad offset or stride`);
    if (cnt && base + (cnt - 1) * stride + n * elem > binEnd) fail(`accessor ${i} (${cnt} items) runs past the end of the BIN chunk`);
    total += cnt;
    if (total > 2 * MAX_PREVIEW_ELEMENTS) fail(`has more than ${MAX_PREVIEW_ELEMENTS} vertices or triangles`);
    const out = new Array(cnt * n);
    for (let e = 0; e < cnt; ++e) for (let c = 0; c < n; ++c) {
      const o = base + e * stride + c * elem;
      out[e * n + c] = elem === 4 ? (Ctor === Float32Array ? dv.getFloat32(o, true) : dv.getUint32(o, true)) : elem === 2 ? dv.getUint16(o, true) : dv.getUint8(o);
    }
    return out;
  };
  const pos = [], idx = [];
  for (const [mi, mesh] of (Array.isArray(gltf.meshes) ? gltf.meshes : []).entries()) {
    for (const [pi, prim] of (Array.isArray(mesh?.primitives) ? mesh.primitives : []).entries()) {
      if ((prim?.mode ?? 4) !== 4) continue;
      if (prim.attributes?.POSITION === undefined) fail(`mesh ${mi} primitive ${pi} has no POSITION`);
      const o = pos.length / 3, p = readAccessor(prim.attributes.POSITION), nv = p.length / 3;
      for (const x of p) pos.push(x);
      const ind = prim.indices !== undefined ? readAccessor(prim.indices) : Array.from({ length: nv }, (_, k) => k);
      for (const v of ind) {
        if (v >= nv) fail(`mesh ${mi} primitive ${pi} refers to vertex ${v}, but it has only ${nv} vertices`);
        idx.push(v + o);
      }
    }
  }
  return { positions: Float32Array.from(pos), indices: Uint32Array.from(idx) };
}
