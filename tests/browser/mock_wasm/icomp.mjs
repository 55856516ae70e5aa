// TEST DOUBLE of build/wasm/wasm/icomp.mjs (docs/architecture.md, "The wasm module's API"), used only by the browser
// tests' --mock mode while the real module is not built. It checks its inputs the way the real
// module is expected to (mesh indices in range, weights one per vertex) and returns the hand-made
// fixture kit; it does not compute anything from the meshes.
import { kitFileSet, fixtureCollection } from '../fixture_kit.mjs';
import { parseMesh, extensionOf, MESH_EXTENSIONS } from '../../../web/lib/meshparse.js';

const enc = new TextEncoder();

function busy(ms) { const t = performance.now(); while (performance.now() - t < ms) { /* emulate a synchronous stage */ } }

// As icomp's collection reader says it (collection/load_collection.hpp): a mesh of a format that
// cannot carry labels, with no <stem>_labels.txt or <stem>.seg beside it, has none.
function unlabelled(files) {
  const names = new Set(files.map((f) => f.name));
  return files.filter((f) => ['off', 'ply', 'stl'].includes(extensionOf(f.name))).map((f) => f.name.replace(/\.[^.]+$/, ''))
    .filter((stem) => !names.has(`${stem}_labels.txt`) && !names.has(`${stem}.seg`))
    .map((stem) => { const mesh = files.find((f) => f.name.startsWith(`${stem}.`)).name, base = stem.replace(/^.*\//, '');
      return { mesh, message: `/input-1/${mesh}: no face labels: expected ${base}_labels.txt or ${base}.seg next to it` }; });
}

export default async function createIcomp() {
  return {
    version: () => 'mock-0 (browser-test double)',
    exampleCollection: (count, seed) => fixtureCollection(),
    readMeshInfo(bytes, filename) {
      const m = parseMesh(filename, bytes);
      return JSON.stringify({ name: filename, vertices: m.positions.length / 3, faces: m.indices.length / 3, labels: [], closed_manifold: true, genus: 0, problems: [] });
    },
    inspectCollection: (files) => JSON.stringify({ meshes: files.filter((f) => MESH_EXTENSIONS.includes(extensionOf(f.name))).map((f) => f.name),
                                                   problems: unlabelled(files).map((p) => ({ kind: 'no_labels', severity: 'error', mesh: p.mesh, message: p.message })) }),
    buildKit(files, optionsJson, onProgress) {
      let options = {};
      try { options = optionsJson ? JSON.parse(optionsJson) : {}; } catch (e) { throw new Error(`options: not valid JSON: ${e.message}`); }
      const meshes = files.filter((f) => MESH_EXTENSIONS.includes(extensionOf(f.name)));
      if (!meshes.length) throw new Error('collection: no mesh files among the inputs');
      const missing = unlabelled(files);
      if (missing.length) throw new Error(missing.map((p) => p.message).join('\n'));
      const vertexCount = new Map();
      for (const f of meshes) vertexCount.set(f.name.replace(/^.*\//, '').replace(/\.[^.]+$/, ''), parseMesh(f.name, f.bytes).positions.length / 3);
      for (const [name, w] of Object.entries(options.weights ?? {})) {
        if (!vertexCount.has(name)) throw new Error(`options.weights: no input mesh named ${name}`);
        if (w.length !== vertexCount.get(name)) throw new Error(`options.weights: ${name} has ${vertexCount.get(name)} vertices but ${w.length} weights`);
      }
      // icomp's stages (pipeline.hpp), each reporting its own fraction from 0 to 1
      const stages = ['collection', 'contours', 'common loops', 'refinement', 'joint refinement', 'seams', 'components'];
      for (const s of stages) {
        for (let k = 0; k <= 4; ++k) {
          if (onProgress(s, k / 4) === false) throw new Error('build cancelled');
          busy(35);
        }
      }
      const kit = kitFileSet().filter((f) => f.name !== 'report.json');
      kit.push({ name: 'report.json', bytes: enc.encode(JSON.stringify({ generator: 'mock', options, inputs: meshes.map((f) => f.name) }) + '\n') });
      return kit;
    },
    assemble() { throw new Error('assemble is not provided by the browser-test double'); },
  };
}
