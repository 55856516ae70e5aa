#!/usr/bin/env node
// Local, offline server for the icomp configurator page (no dependencies, 127.0.0.1 only).
//   node web/serve.mjs [--port 8080] [--wasm-dir build/wasm/wasm] [--mount /url/=dir ...]
// URL layout (mirrors the repository so relative imports between these trees keep working):
//   /web/    -> web/                      (the page: /web/index.html; / redirects here)
//   /three/  -> node_modules/three/       (three.js build/ and examples/jsm/, used via an import map)
//   /wasm/   -> the wasm build dir        (icomp.mjs + icomp.wasm; default build/wasm/wasm)
import { createServer } from 'node:http';
import { createReadStream, statSync } from 'node:fs';
import { dirname, extname, join, resolve, sep } from 'node:path';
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
          ['/wasm/', resolve(wasmDir)]];
}

export function createIcompServer(mounts = defaultMounts()) {
  const sorted = [...mounts].sort((a, b) => b[0].length - a[0].length);
  return createServer((req, res) => {
    let pathname;
    try { pathname = decodeURIComponent(new URL(req.url, 'http://localhost').pathname); }
    catch { res.writeHead(400).end('bad URL'); return; }
    if (pathname === '/' || pathname === '/web') {
      res.writeHead(302, { Location: '/web/index.html' }).end(); return;
    }
    if (req.method !== 'GET' && req.method !== 'HEAD') { res.writeHead(405).end(); return; }
    const mount = sorted.find(([prefix]) => pathname.startsWith(prefix));
    if (!mount) { notFound(res, pathname); return; }
    const root = mount[1];
    let file = resolve(root, '.' + pathname.slice(mount[0].length - 1));
    if (file !== root && !file.startsWith(root + sep)) { res.writeHead(403).end(); return; }
    let st;
    try {
      st = statSync(file);
      if (st.isDirectory()) { file = join(file, 'index.html'); st = statSync(file); }
    } catch { notFound(res, pathname); return; }
    res.writeHead(200, {
      'Content-Type': MIME[extname(file).toLowerCase()] ?? 'application/octet-stream',
      'Content-Length': st.size,
      'Cache-Control': 'no-cache',
      // Cross-origin isolation lets the worker share a cancel flag (SharedArrayBuffer) with the page
      // and keeps a -pthread wasm build usable; everything is same-origin, so nothing is blocked.
      'Cross-Origin-Opener-Policy': 'same-origin',
      'Cross-Origin-Embedder-Policy': 'require-corp',
      'X-Content-Type-Options': 'nosniff',
    });
    if (req.method === 'HEAD') { res.end(); return; }
    createReadStream(file).pipe(res);
  });
}

function notFound(res, pathname) {
  res.writeHead(404, { 'Content-Type': 'text/plain; charset=utf-8' }).end(`not found: ${pathname}\n`);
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
