// Worker for lib_test.mjs's hostile-input checks: parses one file (a mesh with web/lib/meshparse.js,
// or a kit with web/lib/kit.js) under a memory limit the parent sets, and reports what was thrown
// and how long it took. A hang is the parent's timeout; running out of memory ends only this worker.
//   workerData: {libDir (file URL of web/lib/), kind: 'mesh' | 'kit' | 'kitPaths', name, bytes, files}
import { parentPort, workerData } from 'node:worker_threads';

const { libDir, kind, name, bytes, files } = workerData;
const meshparse = await import(new URL('meshparse.js', libDir));
const kit = await import(new URL('kit.js', libDir));
const t0 = performance.now();
let thrown = null;
try {
  if (kind === 'mesh') meshparse.parseMesh(name, bytes);
  else if (kind === 'kit') kit.parseKit(new Map(files));
  else if (kind === 'kitPaths') {
    if (!kit.kitFilePaths || !kit.readKitManifest) throw new TypeError('kit.js has no readKitManifest/kitFilePaths');
    kit.kitFilePaths(kit.readKitManifest(bytes));
  } else throw new Error(`unknown kind ${kind}`);
} catch (e) {
  thrown = { type: e?.constructor?.name ?? typeof e, message: String(e?.message ?? e).slice(0, 300) };
}
parentPort.postMessage({ ms: performance.now() - t0, thrown });
