// Module worker that owns the icomp WebAssembly module (docs/architecture.md, "The wasm module's
// API"), so long kit builds never block the page. Protocol (postMessage):
//   page -> worker {type:'init', moduleUrl, warm: SharedArrayBuffer|null} | {type:'example', id, count, seed} | {type:'meshInfo', id, name, bytes}
//                  {type:'inspect', id, files} (icomp inspect of the inputs: {json}, its messages naming files as the page does)
//                  {type:'build', id, files, optionsJson, cancel: SharedArrayBuffer|null}
//                  {type:'session', id, token, files} (a KitSession of a kit's files: kit.json and the GLBs; {ms})
//                  {type:'report', id, token, pickJson} ({json: KitSession.report, ms})
//                  {type:'randomFit', id, token, seed, maxTries} ({json: KitSession.randomFittingPick, ms})
//                  {type:'plates', id, token, pickJson, bedX, bedY, gap} ({bytes: the print plates' 3MF, ms})
//   worker -> page {type:'ready', version} | {type:'unavailable', message} | {type:'warm', state, ms}
//                  {type:'progress', id, stage, fraction} | {type:'result', id, files, ms} | {type:'error', id, message}
// A file set is [{name, bytes: Uint8Array}]; results are copied out of wasm memory and transferred.
// Error messages name the files as the page does (lib/names.js), never by their staged path.
import { userFacingText } from './lib/names.js';

let icomp = null;
let warmFlag = null;
// The kit the page asks about chimera after chimera (KitSession: read once), and the page's token
// for it: a question about another kit's session is refused, never answered from this one.
let session = null, sessionToken = null;  // Int32Array on the page's SharedArrayBuffer: nonzero once the page has asked for anything

// V8 compiles a wasm function when it is first called and optimizes it once it is hot, so the
// first kit build in a fresh worker was about 1.4× slower than the next one (node: 3.5 s against
// 2.4 s on the 3-creature example). While the page is idle a throwaway build of a small example
// does that work; the page sets the flag before every request, and the build stops at its next
// progress report, so a request waits at most for the example's generation.
async function warmUp() {
  const stopped = () => Atomics.load(warmFlag, 0) !== 0;
  const t0 = performance.now();
  let state = 'done';
  try {
    if (stopped()) state = 'aborted';
    else {
      const files = await icomp.exampleCollection(2, 2);
      if (stopped()) state = 'aborted';
      else await icomp.buildKit(files, '{}', () => !stopped());
    }
  } catch (e) {
    state = stopped() ? 'aborted' : `failed: ${errorMessage(e)}`;
  }
  postMessage({ type: 'warm', state, ms: performance.now() - t0 });
}

function errorMessage(e) {
  return userFacingText(rawErrorMessage(e));
}

function rawErrorMessage(e) {
  if (e instanceof Error) return e.message || String(e);
  if (typeof e === 'number' && icomp?.getExceptionMessage) {
    try { return String(icomp.getExceptionMessage(e)); } catch { /* fall through */ }
  }
  if (typeof e === 'number') return `the WebAssembly module aborted (C++ exception ${e}; build with -fexceptions to see its message)`;
  return String(e?.message ?? e);
}

// The bindings may hand back a JS array or an embind vector; bytes may be a view into wasm memory
// (invalid after the next memory growth), so every buffer is copied.
function toFileSet(value, what) {
  const list = Array.isArray(value) ? value
    : value && typeof value.size === 'function' ? Array.from({ length: value.size() }, (_, i) => value.get(i)) : null;
  if (!list) throw new Error(`${what} did not return a file set`);
  return list.map((f, i) => {
    if (!f || typeof f.name !== 'string') throw new Error(`${what} returned file ${i} without a name`);
    const b = f.bytes;
    const bytes = b instanceof Uint8Array ? b.slice() : b instanceof ArrayBuffer ? new Uint8Array(b.slice(0))
      : typeof b === 'string' ? new TextEncoder().encode(b) : Array.isArray(b) ? Uint8Array.from(b) : null;
    if (!bytes) throw new Error(`${what} returned ${f.name} without bytes`);
    return { name: f.name, bytes };
  });
}

function currentSession(token) {
  if (!session || token !== sessionToken) throw new Error('the kit is not ready for checks yet (no session for it in the engine)');
  return session;
}

function transferList(files) { return files.map((f) => f.bytes.buffer); }

async function init(moduleUrl) {
  let head;
  try { head = await fetch(moduleUrl, { method: 'HEAD', cache: 'no-store' }); } catch (e) { head = null; }
  if (!head || !head.ok) {
    postMessage({ type: 'unavailable', message: `the module is not built yet (${new URL(moduleUrl).pathname}: ${head ? `HTTP ${head.status}` : 'unreachable'}); build it and reload.` });
    return;
  }
  try {
    const mod = await import(moduleUrl);
    const factory = mod.default ?? mod.createIcomp;
    if (typeof factory !== 'function') throw new Error(`${moduleUrl} has no default export (expected the Emscripten module factory)`);
    // The .wasm sits next to icomp.mjs, whatever URL this worker was loaded from.
    icomp = await factory({ locateFile: (path) => new URL(path, moduleUrl).href });
    postMessage({ type: 'ready', version: String(icomp.version?.() ?? 'unknown') });
    if (warmFlag) setTimeout(warmUp, 0);
  } catch (e) {
    postMessage({ type: 'unavailable', message: `the WebAssembly module failed to load: ${errorMessage(e)}` });
  }
}

async function build({ id, files, optionsJson, cancel }) {
  const flag = cancel ? new Int32Array(cancel) : null;
  let lastPost = 0, lastStage = '', lastFraction = -1;
  const onProgress = (stage, fraction) => {
    const now = performance.now(), f = Number(fraction) || 0;
    if (stage !== lastStage || f - lastFraction >= 0.005 || now - lastPost > 100 || f >= 1) {
      postMessage({ type: 'progress', id, stage: String(stage), fraction: f });
      lastPost = now; lastStage = stage; lastFraction = f;
    }
    return !(flag && Atomics.load(flag, 0) !== 0);
  };
  const t0 = performance.now();
  const kit = toFileSet(await icomp.buildKit(files, optionsJson, onProgress), 'buildKit');   // await: an ASYNCIFY build returns a promise
  if (flag && Atomics.load(flag, 0) !== 0) throw new Error('build cancelled');
  return { files: kit, ms: performance.now() - t0 };
}

self.onmessage = async ({ data }) => {
  if (data.type === 'init') {
    warmFlag = data.warm ? new Int32Array(data.warm) : null;
    await init(data.moduleUrl);
    return;
  }
  const { id } = data;
  try {
    if (!icomp) throw new Error('the WebAssembly module is not loaded');
    if (data.type === 'example') {
      const files = toFileSet(await icomp.exampleCollection(data.count, data.seed), 'exampleCollection');
      postMessage({ type: 'result', id, files }, transferList(files));
    } else if (data.type === 'meshInfo') {
      // icomp's own reader: its vertex count is what painted weights must match
      const json = typeof icomp.readMeshInfo === 'function' ? String(icomp.readMeshInfo(data.bytes, data.name)) : null;
      postMessage({ type: 'result', id, json });
    } else if (data.type === 'inspect') {
      postMessage({ type: 'result', id, json: userFacingText(String(icomp.inspectCollection(data.files))) });
    } else if (data.type === 'build') {
      const r = await build(data);
      postMessage({ type: 'result', id, files: r.files, ms: r.ms }, transferList(r.files));
    } else if (data.type === 'session') {
      try { session?.delete?.(); } catch { /* already gone */ }
      session = null;
      sessionToken = null;
      if (typeof icomp.KitSession !== 'function') throw new Error('this build of the WebAssembly module has no KitSession');
      const t0 = performance.now();
      session = new icomp.KitSession(data.files);
      sessionToken = data.token;
      postMessage({ type: 'result', id, ms: performance.now() - t0 });
    } else if (data.type === 'report') {
      const t0 = performance.now();
      const json = String(currentSession(data.token).report(data.pickJson));
      postMessage({ type: 'result', id, json, ms: performance.now() - t0 });
    } else if (data.type === 'randomFit') {
      const t0 = performance.now();
      const json = String(currentSession(data.token).randomFittingPick(data.seed, data.maxTries));
      postMessage({ type: 'result', id, json, ms: performance.now() - t0 });
    } else if (data.type === 'plates') {
      const t0 = performance.now();
      const out = currentSession(data.token).plates(data.pickJson, data.bedX, data.bedY, data.gap);
      const bytes = out instanceof Uint8Array ? out.slice() : new Uint8Array(out);
      postMessage({ type: 'result', id, bytes, ms: performance.now() - t0 }, [bytes.buffer]);
    } else throw new Error(`unknown request ${data.type}`);
  } catch (e) {
    postMessage({ type: 'error', id, message: errorMessage(e) });
  }
};
