#!/usr/bin/env node
// Local, offline server for the icomp configurator page (no dependencies, 127.0.0.1 only).
//   node web/serve.mjs [--port 8080] [--wasm-dir build/wasm/wasm] [--mount /url/=dir ...]
// URL layout (mirrors the repository so relative imports between these trees keep working):
//   /web/    -> web/                      (the page: /web/index.html; / redirects here)
//   /three/  -> node_modules/three/       (three.js build/ and examples/jsm/, used via an import map)
//   /node_modules/fflate/ -> node_modules/fflate/   (zip writing and reading: web/lib/zip.js imports it by path)
//   /wasm/   -> the wasm build dir        (icomp.mjs + icomp.wasm; default build/wasm/wasm)
// Hostile requests: only Host 127.0.0.1, localhost or [::1] (any port) is answered (else 403, against
// DNS rebinding); only regular files are served, and only when their real path (links resolved) is
// inside the real path of their folder (else 403/404); a read that fails gives 500, never a crash.
import { createServer } from 'node:http';
import { constants as FS, statSync } from 'node:fs';
import { open, realpath } from 'node:fs/promises';
import { dirname, extname, join, resolve, sep } from 'node:path';
import { pipeline } from 'node:stream';
import { fileURLToPath } from 'node:url';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');

const MIME = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8',
  '.json': 'application/json; charset=utf-8', '.wasm': 'application/wasm',
  '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.stl': 'model/stl',
  '.3mf': 'model/3mf', '.svg': 'image/svg+xml', '.png': 'image/png', '.ico': 'image/x-icon',
  '.txt': 'text/plain; charset=utf-8', '.off': 'text/plain; charset=utf-8', '.map': 'application/json',
  '.zip': 'application/zip',
};

// mounts: [[urlPrefix ending in '/', absolute directory], ...]; longest prefix wins.
export function defaultMounts(wasmDir = join(REPO, 'build', 'wasm', 'wasm')) {
  return [['/web/', join(REPO, 'web')], ['/three/', join(REPO, 'node_modules', 'three')],
          ['/node_modules/fflate/', join(REPO, 'node_modules', 'fflate')], ['/wasm/', resolve(wasmDir)]];
}

// O_NONBLOCK: opening a FIFO returns at once (then refused as not a regular file) instead of waiting
// for a writer; it changes nothing for regular files.
const READ = FS.O_RDONLY | FS.O_NONBLOCK;
// Only these Host headers are answered: a page on another name that resolves to 127.0.0.1 (DNS
// rebinding) must not read the served folders.
const LOCAL_HOST = /^(?:127\.0\.0\.1|localhost|\[::1\])(?::\d{1,5})?$/i;

export function createIcompServer(mounts = defaultMounts()) {
  const sorted = [...mounts].sort((a, b) => b[0].length - a[0].length);
  // requireHostHeader off: a request without Host gets this server's 403 below, not node's bare 400.
  return createServer({ requireHostHeader: false }, (req, res) => {
    let done;
    try { done = handle(sorted, req, res); } catch (e) { done = Promise.reject(e); }
    done.catch((e) => serverError(res, e));
  });
}

async function handle(sorted, req, res) {
  if (!LOCAL_HOST.test(req.headers.host ?? '')) {
    text(res, 403, 'forbidden: this server answers only Host 127.0.0.1, localhost or [::1]\n'); return;
  }
  let pathname;
  try { pathname = decodeURIComponent(new URL(req.url, 'http://localhost').pathname); }
  catch { text(res, 400, 'bad URL\n'); return; }
  if (pathname === '/' || pathname === '/web') {
    res.writeHead(302, { Location: '/web/index.html' }).end(); return;
  }
  if (req.method !== 'GET' && req.method !== 'HEAD') { res.writeHead(405).end(); return; }
  const mount = sorted.find(([prefix]) => pathname.startsWith(prefix));
  if (!mount) { notFound(res, pathname); return; }
  const root = mount[1];
  const file = resolve(root, '.' + pathname.slice(mount[0].length - 1));
  if (!inside(root, file)) { res.writeHead(403).end(); return; }
  // The real file must lie inside the real root: a link leading out of a served folder is refused.
  let real;
  try {
    const realRoot = await realpath(root);
    real = await realpath(file);
    if (!inside(realRoot, real)) { text(res, 403, `forbidden: ${pathname} leads out of its folder\n`); return; }
  } catch (e) { (isMissing(e) ? notFound(res, pathname) : serverError(res, e)); return; }
  let fh;
  try {
    fh = await open(real, READ);
    let st = await fh.stat();
    if (st.isDirectory()) {
      await fh.close(); fh = null;
      const index = join(real, 'index.html');
      const realIndex = await realpath(index);
      if (!inside(await realpath(root), realIndex)) { text(res, 403, `forbidden: ${pathname} leads out of its folder\n`); return; }
      fh = await open(realIndex, READ);
      st = await fh.stat();
      real = realIndex;
    }
    // Only regular files: a folder named index.html, a FIFO (would block) or a device is not served.
    if (!st.isFile()) { await fh.close(); notFound(res, pathname); return; }
    res.writeHead(200, {
      'Content-Type': MIME[extname(real).toLowerCase()] ?? 'application/octet-stream',
      'Content-Length': st.size,
      'Cache-Control': 'no-cache',
      // Cross-origin isolation lets the worker share a cancel flag (SharedArrayBuffer) with the page
      // and keeps a -pthread wasm build usable; everything is same-origin, so nothing is blocked.
      'Cross-Origin-Opener-Policy': 'same-origin',
      'Cross-Origin-Embedder-Policy': 'require-corp',
      'X-Content-Type-Options': 'nosniff',
    });
    if (req.method === 'HEAD') { await fh.close(); res.end(); return; }
    const stream = fh.createReadStream({ start: 0, end: Math.max(0, st.size - 1), autoClose: true });
    fh = null;   // the stream closes it
    if (st.size === 0) { stream.destroy(); res.end(); return; }
    // pipeline destroys the file stream, closing the file, however the response ends: also when the
    // client left before this point (a reload), which stream.pipe plus res.on('close') never saw.
    pipeline(stream, res, (e) => { if (e) serverError(res, e); });
  } catch (e) {
    if (fh) await fh.close().catch(() => {});
    (isMissing(e) ? notFound(res, pathname) : serverError(res, e));
  }
}

function inside(root, file) { return file === root || file.startsWith(root.endsWith(sep) ? root : root + sep); }

function isMissing(e) {
  return ['ENOENT', 'ENOTDIR', 'ELOOP', 'ENAMETOOLONG', 'ERR_INVALID_ARG_VALUE', 'ERR_INVALID_ARG_TYPE'].includes(e?.code);
}

function text(res, status, body) {
  res.writeHead(status, { 'Content-Type': 'text/plain; charset=utf-8' }).end(body);
}

function notFound(res, pathname) { text(res, 404, `not found: ${pathname}\n`); }

// A read that fails (unreadable file, I/O error) or any exception in the handler: 500 while the
// headers are unsent, else the connection is cut (the client sees a short body); never a crash.
function serverError(res, e) {
  if (!res.headersSent) {
    const why = e?.code === 'EACCES' || e?.code === 'EPERM' ? 'cannot read the file (permission denied)' : 'cannot read the file';
    try { text(res, 500, `server error: ${why}\n`); } catch { res.destroy(); }
  } else res.destroy();
}

export async function listen(server, port = 0) {
  await new Promise((ok, fail) => { server.once('error', fail); server.listen(port, '127.0.0.1', ok); });
  return `http://127.0.0.1:${server.address().port}`;
}

function parseArgs(argv) {
  const opts = { port: 8080, wasmDir: join(REPO, 'build', 'wasm', 'wasm'), mounts: [] };
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i], next = () => { if (i + 1 >= argv.length) throw new Error(`${a} needs a value`); return argv[++i]; };
    if (a === '--port') opts.port = Number(next());
    else if (a === '--wasm-dir') opts.wasmDir = resolve(next());
    else if (a === '--mount') {
      const m = /^(\/[^=]*\/)=(.+)$/.exec(next());
      if (!m) throw new Error('--mount expects /url/prefix/=directory');
      opts.mounts.push([m[1], resolve(m[2])]);
    } else if (a === '--help' || a === '-h') {
      console.log('usage: node web/serve.mjs [--port N (default 8080, 0 = any free)] [--wasm-dir DIR] [--mount /url/=DIR]');
      process.exit(0);
    } else throw new Error(`unknown option ${a}`);
  }
  if (!Number.isInteger(opts.port) || opts.port < 0 || opts.port > 65535) throw new Error('--port must be 0..65535');
  return opts;
}

if (process.argv[1] && resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  let opts;
  try { opts = parseArgs(process.argv.slice(2)); } catch (e) { console.error(`serve.mjs: ${e.message}`); process.exit(2); }
  const server = createIcompServer([...defaultMounts(opts.wasmDir), ...opts.mounts]);
  try {
    const base = await listen(server, opts.port);
    let wasmNote = 'wasm module found';
    try { statSync(join(opts.wasmDir, 'icomp.mjs')); } catch { wasmNote = 'wasm module NOT built yet (opening kits still works)'; }
    console.log(`icomp configurator: ${base}/web/index.html`);
    console.log(`  wasm dir: ${opts.wasmDir} (${wasmNote})`);
  } catch (e) {
    console.error(`serve.mjs: cannot listen on 127.0.0.1:${opts.port}: ${e.message}`);
    process.exit(1);
  }
}
