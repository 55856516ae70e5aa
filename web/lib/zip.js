// Minimal ZIP support for kits: a STORED (uncompressed) writer with CRC-32, and a reader for
// STORED and DEFLATE entries (DEFLATE through the platform's DecompressionStream). Runs in
// browsers, workers and node (no imports).

const CRC_TABLE = (() => {
  const t = new Uint32Array(256);
  for (let n = 0; n < 256; ++n) {
    let c = n;
    for (let k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    t[n] = c >>> 0;
  }
  return t;
})();

export function crc32(bytes) {
  let c = 0xffffffff;
  for (let i = 0; i < bytes.length; ++i) c = CRC_TABLE[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

// files: [{name, bytes: Uint8Array}] -> Uint8Array of a zip archive (all entries STORED).
// Names are stored as UTF-8 (flag bit 11). A fixed DOS date keeps the output deterministic.
export function writeZip(files) {
  const enc = new TextEncoder();
  const DOS_TIME = 0, DOS_DATE = (2016 - 1980) << 9 | 1 << 5 | 1;   // 2016-01-01 00:00
  const entries = files.map((f) => {
    const bytes = f.bytes instanceof Uint8Array ? f.bytes : new Uint8Array(f.bytes);
    return { name: enc.encode(f.name.replace(/^\/+/, '')), bytes, crc: crc32(bytes) };
  });
  let size = 22;
  for (const e of entries) size += 30 + e.name.length + e.bytes.length + 46 + e.name.length;
  if (size > 0xffffffff || entries.length > 0xffff) throw new Error('zip: archive too large (no ZIP64 support)');
  const out = new Uint8Array(size), dv = new DataView(out.buffer);
  let p = 0;
  const u16 = (v) => { dv.setUint16(p, v, true); p += 2; }, u32 = (v) => { dv.setUint32(p, v >>> 0, true); p += 4; };
  for (const e of entries) {
    e.offset = p;
    u32(0x04034b50); u16(20); u16(0x0800); u16(0); u16(DOS_TIME); u16(DOS_DATE);
    u32(e.crc); u32(e.bytes.length); u32(e.bytes.length); u16(e.name.length); u16(0);
    out.set(e.name, p); p += e.name.length;
    out.set(e.bytes, p); p += e.bytes.length;
  }
  const cdStart = p;
  for (const e of entries) {
    u32(0x02014b50); u16(20); u16(20); u16(0x0800); u16(0); u16(DOS_TIME); u16(DOS_DATE);
    u32(e.crc); u32(e.bytes.length); u32(e.bytes.length); u16(e.name.length); u16(0); u16(0);
    u16(0); u16(0); u32(0); u32(e.offset);
    out.set(e.name, p); p += e.name.length;
  }
  u32(0x06054b50); u16(0); u16(0); u16(entries.length); u16(entries.length);
  u32(p - cdStart); u32(cdStart); u16(0);
  return out;
}

async function inflateRaw(bytes) {
  if (typeof DecompressionStream === 'undefined') throw new Error('zip: this browser cannot inflate DEFLATE entries');
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate-raw'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

// Uint8Array of a zip archive -> [{name, bytes}] (directories skipped). Errors name the archive.
export async function readZip(bytes, archiveName = 'archive.zip') {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const fail = (msg) => { throw new Error(`${archiveName}: ${msg}`); };
  let eocd = -1;
  for (let i = bytes.length - 22; i >= Math.max(0, bytes.length - 22 - 0xffff); --i) {
    if (dv.getUint32(i, true) === 0x06054b50) { eocd = i; break; }
  }
  if (eocd < 0) fail('not a zip archive (no end-of-central-directory record)');
  const count = dv.getUint16(eocd + 10, true);
  let p = dv.getUint32(eocd + 16, true);
  const dec = new TextDecoder();
  const files = [];
  for (let i = 0; i < count; ++i) {
    if (p + 46 > bytes.length || dv.getUint32(p, true) !== 0x02014b50) fail(`central directory entry ${i} is corrupt`);
    const method = dv.getUint16(p + 10, true), crc = dv.getUint32(p + 16, true);
    const csize = dv.getUint32(p + 20, true), usize = dv.getUint32(p + 24, true);
    const nlen = dv.getUint16(p + 28, true), xlen = dv.getUint16(p + 30, true), clen = dv.getUint16(p + 32, true);
    const local = dv.getUint32(p + 42, true);
    const name = dec.decode(bytes.subarray(p + 46, p + 46 + nlen));
    p += 46 + nlen + xlen + clen;
    if (name.endsWith('/')) continue;
    if (local + 30 > bytes.length || dv.getUint32(local, true) !== 0x04034b50) fail(`${name}: local header is corrupt`);
    const start = local + 30 + dv.getUint16(local + 26, true) + dv.getUint16(local + 28, true);
    if (start + csize > bytes.length) fail(`${name}: entry runs past the end of the archive`);
    const raw = bytes.subarray(start, start + csize);
    let data;
    if (method === 0) data = raw.slice();
    else if (method === 8) data = await inflateRaw(raw);
    else fail(`${name}: unsupported compression method ${method}`);
    if (data.length !== usize || crc32(data) !== crc) fail(`${name}: CRC or size mismatch (damaged archive)`);
    files.push({ name, bytes: data });
  }
  return files;
}
