// ZIP archives for kits, through fflate (npm): a writer (DEFLATE, or STORED for files that are
// compressed already) and a reader that also checks every entry's CRC-32, which fflate does not.
// Runs in browsers, workers and node: fflate is imported by its path in the repository, which
// web/serve.mjs serves at the same URL (an import map would not reach a worker).
import { unzipSync, zipSync } from '../../node_modules/fflate/esm/browser.js';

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

// Deflating a 3MF (itself a zip), a zip or an image again costs time and saves nothing.
const COMPRESSED = /\.(3mf|zip|png|jpe?g|webp|gz|ktx2)$/i;
// Level 1 gives almost all of level 6's saving on kit files (a 41.1 MB kit: 29.9 MB against
// 29.8 MB) in 85% of the time (0.81 s against 0.96 s in node).
const LEVEL = 1;
// A fixed date keeps the archive a function of its files (2016-01-01 00:00, DOS time is local).
const MTIME = new Date(2016, 0, 1);
// fflate 0.8.3 writes no ZIP64 records; past these limits the archive would be wrong, not refused.
const MAX_BYTES = 0xffffffff, MAX_ENTRIES = 0xffff;

// files: [{name, bytes: Uint8Array}] -> Uint8Array of a zip archive, entries in the given order
// (fflate orders names that are array indices, "381", first). A leading "/" is dropped.
export function writeZip(files) {
  const entries = Object.create(null);
  let size = 0;
  for (const f of files) {
    const name = f.name.replace(/^\/+/, '');
    if (!name) throw new Error('zip: a file has an empty name');
    if (name in entries) throw new Error(`zip: ${name} is listed twice`);
    const bytes = f.bytes instanceof Uint8Array ? f.bytes : new Uint8Array(f.bytes);
    size += bytes.length + 2 * name.length + 76;
    entries[name] = [bytes, { level: COMPRESSED.test(name) ? 0 : LEVEL, mtime: MTIME }];
  }
  if (size > MAX_BYTES || files.length > MAX_ENTRIES) throw new Error('zip: archive too large (more than 4 GiB or 65,535 files; no ZIP64 support)');
  return zipSync(entries);
}

// Uint8Array of a zip archive -> [{name, bytes}] in archive order (directories skipped). Errors
// name the archive, and the entry when one is damaged.
export function readZip(bytes, archiveName = 'archive.zip') {
  const fail = (msg) => { throw new Error(`${archiveName}: ${msg}`); };
  const order = [];
  let files;
  try {
    files = unzipSync(bytes, { filter: (f) => { order.push(f.name); return !f.name.endsWith('/'); } });
  } catch (e) {
    // fflate checks the archive's records before it hands an entry to the filter (code 13) and
    // inflates after, so any other error belongs to the last entry named.
    if (e?.code === 13 || !order.length) fail(`not a zip archive, or a damaged one (${e?.message ?? e})`);
    fail(`${order.at(-1)}: ${e?.code === 14 ? e.message : `damaged entry (${e?.message ?? e})`}`);
  }
  const crcs = centralDirectoryCrcs(bytes);
  if (crcs.length !== order.length) fail('damaged archive (the central directory does not match its entry count)');
  const out = [];
  order.forEach((name, i) => {
    if (name.endsWith('/') || order.lastIndexOf(name) !== i) return;   // fflate keeps the last of equal names
    if (crc32(files[name]) !== crcs[i]) fail(`${name}: CRC mismatch (damaged archive)`);
    out.push({ name, bytes: files[name] });
  });
  return out;
}

// The CRC-32 of every central directory entry, in order (ZIP64 end records included). fflate has
// already walked the same records, so they are known to lie inside the archive.
function centralDirectoryCrcs(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let e = bytes.length - 22;
  while (e > 0 && dv.getUint32(e, true) !== 0x06054b50) --e;
  let count = dv.getUint16(e + 8, true), p = dv.getUint32(e + 16, true);
  if (e >= 20 && dv.getUint32(e - 20, true) === 0x07064b50) {
    const z = Number(dv.getBigUint64(e - 12, true));
    if (z + 56 <= bytes.length && dv.getUint32(z, true) === 0x06064b50) {
      count = Number(dv.getBigUint64(z + 32, true));
      p = Number(dv.getBigUint64(z + 48, true));
    }
  }
  const crcs = [];
  for (let i = 0; i < count && p + 46 <= bytes.length && dv.getUint32(p, true) === 0x02014b50; ++i) {
    crcs.push(dv.getUint32(p + 16, true));
    p += 46 + dv.getUint16(p + 28, true) + dv.getUint16(p + 30, true) + dv.getUint16(p + 32, true);
  }
  return crcs;
}
