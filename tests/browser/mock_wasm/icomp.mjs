// TEST DOUBLE of build/wasm/wasm/icomp.mjs (docs/architecture.md, "The wasm module's API"), used only by the browser
// tests' --mock mode while the real module is not built. It checks its inputs the way the real
// module is expected to (mesh indices in range, weights one per vertex) and returns the hand-made
// fixture kit; it does not compute anything from the meshes.
import { kitFileSet, fixtureCollection } from '../fixture_kit.mjs';
import { parseMesh, extensionOf, MESH_EXTENSIONS } from '../../../web/lib/meshparse.js';
import { writeZip } from '../../../web/lib/zip.js';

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

// KitSession's double (wasm/icomp_bindings.cpp): it reads kit.json from the file set and checks a
// pick against it (every slot in the kit, every mesh a component of that slot, no required slot
// left out) as the real one does, but its answers are made up, the same for every kit: a chimera
// stands (margin 4.2 mm) unless its legs are "round" (tips over to the left, 12.3 mm beyond its
// footprint); its torso and head pass through each other (5.8 mm³) when both are "round"; every
// other pair of parts shares a sliver under the 1 mm³ that counts. Random picks come from a small
// generator of their own (seed, seed + 1, …); plates() is a 3MF-shaped zip naming the parts.
class KitSession {
  constructor(fileSet) {
    const manifest = fileSet.find((f) => f.name === 'kit.json');
    if (!manifest) throw new Error('kit: kit.json is missing');
    this.kit = JSON.parse(new TextDecoder().decode(manifest.bytes));
    for (const c of this.kit.components) {
      if (!fileSet.some((f) => f.name === c.files.glb)) throw new Error(`kit: ${c.id}: its GLB ${c.files.glb} is not among the files`);
    }
  }
  components(pick) {
    const out = [];
    for (const [slot, mesh] of Object.entries(pick)) {
      if (!this.kit.slots.some((s) => s.name === slot)) throw new Error(`unknown slot "${slot}" (the kit has: ${this.kit.slots.map((s) => s.name).join(', ')})`);
      const c = this.kit.components.find((x) => x.slot === slot && x.mesh === mesh);
      if (!c) throw new Error(`slot "${slot}" has no component from mesh "${mesh}"`);
      out.push(c);
    }
    for (const s of this.kit.slots) if (!s.optional && !(s.name in pick)) throw new Error(`slot "${s.name}" is not picked`);
    return out;
  }
  reportOf(pick) {
    const parts = this.components(pick);
    const tips = pick.legs === 'round';
    const interference = [];
    for (let i = 0; i < parts.length; ++i) for (let j = i + 1; j < parts.length; ++j) {
      const clash = pick.torso === 'round' && pick.head === 'round' && [parts[i].slot, parts[j].slot].sort().join() === 'head,torso';
      interference.push({ a: parts[i].id, b: parts[j].id, volume_mm3: clash ? 5.8 : 0.02, thickness_mm: clash ? 1.5 : 0.05, interferes: clash });
    }
    return {
      pick: Object.fromEntries(Object.entries(pick).sort(([a], [b]) => (a < b ? -1 : 1))), clearance_mm: this.kit.clearance_mm ?? 0.15, seams: [], max_seam_gap_mm: 0, inserts: [],
      placements: parts.map((c) => ({ component: c.id, transform: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] })),
      stability: { stands: !tips, margin_mm: tips ? -12.3 : 4.2, contacts: 4, volume_mm3: 1000 * parts.length, centre_of_mass_mm: [0, 20, 0], tilt_deg: 0, tips_side: tips ? 'left' : '' },
      interference,
    };
  }
  report(pickJson) { return JSON.stringify(this.reportOf(JSON.parse(pickJson))); }
  randomFittingPick(seed, maxTries) {
    for (let t = 0; t < Math.max(1, maxTries); ++t) {
      let x = (Number(seed) + t) >>> 0;
      const next = () => { x = (Math.imul(x ^ (x >>> 15), 2246822519) + 0x9e3779b9) >>> 0; return x; };
      const pick = {};
      for (const s of this.kit.slots) {
        const options = this.kit.components.filter((c) => c.slot === s.name);
        pick[s.name] = options[next() % options.length].mesh;
      }
      const report = this.reportOf(pick);
      if (report.stability.stands && report.interference.every((o) => !o.interferes)) return JSON.stringify({ pick: report.pick, tries: t + 1, report });
    }
    return JSON.stringify({ pick: null, tries: Math.max(1, maxTries), report: null });
  }
  plates(pickJson, bedX, bedY, gap) {
    if (!(bedX >= 1 && bedY >= 1 && gap >= 0)) throw new Error('print plates: bad bed or gap');
    const parts = pickJson === '' ? this.kit.components : this.components(JSON.parse(pickJson));
    const objects = parts.map((c, i) => `<object id="${i + 1}" type="model" name="${c.mesh}/${c.slot}"><mesh><vertices/><triangles/></mesh></object>`).join('');
    const model = `<?xml version="1.0" encoding="UTF-8"?><model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><resources>${objects}</resources><build/></model>`;
    return writeZip([{ name: '[Content_Types].xml', bytes: enc.encode('<?xml version="1.0" encoding="UTF-8"?><Types/>') }, { name: '3D/3dmodel.model', bytes: enc.encode(model) }]);
  }
  delete() {}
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
    KitSession,
  };
}
