#!/usr/bin/env node
// Drives the configurator page (web/) in Debian's headless Chromium through playwright-core.
//   node tests/browser/browser_test.mjs --test NAME [--out DIR] [--wasm-dir DIR] [--mock] [--timeout-min N] [--warm]
//   --warm: build_example first waits for the engine's idle warm-up to finish (web/worker.js warmUp);
//   without it the example is asked for at once, which stops the warm-up (a cold first build).
// NAME: open_kit | seam_gap | bad_kit | layout | pick_url | build_example | bad_upload | paint | cancel | chimera_checks | all
//   open_kit, seam_gap, bad_kit, layout, pick_url  need no wasm (they use the hand-made fixture kit);
//   build_example, bad_upload, paint, cancel need build/wasm/wasm/icomp.mjs (or --mock: the JS test double in
//   tests/browser/mock_wasm, which only exercises the page's worker/progress/error paths).
//   chimera_checks needs the wasm module and the native CLI (--cli PATH, default $ICOMP_NATIVE_CLI or
//   build/native/native_cli/icomp), which builds the kit and judges the page's answers; with --mock it
//   checks the page against the double's made-up answers on the fixture kit instead.
// Prints one JSON summary; exit 0 = pass, 1 = fail, 77 = skipped (wasm module not built; ctest: SKIP_RETURN_CODE 77).
import { chromium } from 'playwright-core';
import { mkdtempSync, mkdirSync, rmSync, readFileSync, writeFileSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';
import { createIcompServer, defaultMounts, listen } from '../../web/serve.mjs';
import { writeFixtureKit } from './make_fixture_kit.mjs';
import { kitFileSet } from './fixture_kit.mjs';
import { readZip, writeZip } from '../../web/lib/zip.js';
import { kitFilePaths, readKitManifest } from '../../web/lib/kit.js';
import { checkWithZipTools, zipToolsAccept } from './zip_tools.mjs';
import { spawnSync } from 'node:child_process';

const HERE = dirname(fileURLToPath(import.meta.url));
const REPO = resolve(HERE, '..', '..');
const require = createRequire(join(REPO, 'package.json'));

// ------------------------------------------------------------------ arguments
const argv = process.argv.slice(2);
const opt = (k, d) => { const i = argv.indexOf(k); return i >= 0 ? argv[i + 1] : d; };
const flag = (k) => argv.includes(k);
const TESTS = ['open_kit', 'seam_gap', 'bad_kit', 'layout', 'pick_url', 'build_example', 'bad_upload', 'paint', 'cancel', 'chimera_checks'];
const NEEDS_WASM = new Set(['build_example', 'bad_upload', 'paint', 'cancel', 'chimera_checks']);
const which = opt('--test', 'all');
if (which !== 'all' && !TESTS.includes(which)) { console.error(`unknown --test ${which}; one of ${TESTS.join(', ')}, all`); process.exit(2); }
const OUT = resolve(opt('--out', join(tmpdir(), 'icomp-browser-test')));
const WASM_DIR = resolve(opt('--wasm-dir', join(REPO, 'build', 'wasm', 'wasm')));
const MOCK = flag('--mock');
const WAIT_WARM = flag('--warm');
const BUILD_TIMEOUT = Number(opt('--timeout-min', '20')) * 60000;
const CLI = resolve(opt('--cli', process.env.ICOMP_NATIVE_CLI || join(REPO, 'build', 'native', 'native_cli', 'icomp')));
mkdirSync(OUT, { recursive: true });

const wasmBuilt = existsSync(join(WASM_DIR, 'icomp.mjs'));
const selected = which === 'all' ? TESTS : [which];
const runnable = selected.filter((t) => (!NEEDS_WASM.has(t) || MOCK || wasmBuilt) && (t !== 'chimera_checks' || MOCK || existsSync(CLI)));
if (!runnable.length) {
  console.log(JSON.stringify({ test: which, skipped: true, reason: `wasm module not built (${join(WASM_DIR, 'icomp.mjs')}) or no native icomp (${CLI}); use --mock for the test double` }));
  process.exit(77);
}

// ------------------------------------------------------------------ helpers
class Check {
  constructor() { this.checks = []; this.metrics = {}; this.screenshots = []; }
  ok(name, cond, detail) { this.checks.push({ name, ok: !!cond, ...(detail !== undefined ? { detail } : {}) }); return !!cond; }
  get passed() { return this.checks.every((c) => c.ok); }
}

async function waitState(page, states, timeout) {
  await page.waitForFunction((s) => window.__icomp && s.includes(window.__icomp.state), states, { timeout, polling: 100 });
  return page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error }));
}

// Fraction of the central region (middle 50% x 50%) of the canvas whose colour differs clearly from
// the background (sampled at the top-left corner).
async function coverage(page) {
  return page.evaluate(() => {
    const c = document.getElementById('view');
    const w = c.width, h = c.height;
    const tmp = document.createElement('canvas');
    tmp.width = w; tmp.height = h;
    const g = tmp.getContext('2d');
    g.drawImage(c, 0, 0);
    const bg = g.getImageData(2, 2, 1, 1).data;
    const x0 = Math.floor(w / 4), y0 = Math.floor(h / 4), ww = Math.floor(w / 2), hh = Math.floor(h / 2);
    const d = g.getImageData(x0, y0, ww, hh).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 40) n++;
    return { fraction: n / (ww * hh), background: [bg[0], bg[1], bg[2]], size: [w, h] };
  });
}

// Of the canvas: the share of pixels inside the model's silhouette (differing clearly from the
// background, sampled at the top-left corner), and how many of those are black (every channel < 20).
async function blackPixels(page) {
  await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok))));
  return page.evaluate(() => {
    const c = document.getElementById('view'), tmp = document.createElement('canvas');
    tmp.width = c.width; tmp.height = c.height;
    const g = tmp.getContext('2d');
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data, bg = [d[0], d[1], d[2]];
    let inside = 0, black = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) <= 40) continue;
      inside++;
      if (d[i] < 20 && d[i + 1] < 20 && d[i + 2] < 20) black++;
    }
    return { silhouette: inside / (c.width * c.height), black };
  });
}

async function shot(page, t, name, fullPage = false) {
  const p = join(OUT, `${name}.png`);
  await page.screenshot({ path: p, fullPage });
  t.screenshots.push(p);
}

async function validateGlb(bytes, name) {
  const validator = require('gltf-validator');
  const r = await validator.validateBytes(new Uint8Array(bytes), { uri: name, format: 'glb', maxIssues: 50 });
  return { errors: r.issues.numErrors, warnings: r.issues.numWarnings, messages: r.issues.messages.filter((m) => m.severity === 0).slice(0, 5).map((m) => `${m.code} ${m.pointer ?? ''} ${m.message}`) };
}

function glbJson(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  return JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + dv.getUint32(12, true))));
}

async function downloadFrom(page, selector) {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), page.click(selector)]);
  const p = await dl.path();
  const bytes = new Uint8Array(readFileSync(p));
  writeFileSync(join(OUT, dl.suggestedFilename()), bytes);
  return { name: dl.suggestedFilename(), bytes };
}

// Chooses `value` (a component's mesh name) in a slot's select; returns in-page and wall times.
async function changeSlot(page, slotName, mesh) {
  const slug = slotName.replace(/[^A-Za-z0-9_-]+/g, '_');
  const value = await page.evaluate(({ slug, mesh }) => {
    const sel = document.querySelector(`[data-testid="slot-select-${slug}"]`);
    return [...sel.options].find((o) => o.textContent === mesh.replace(/\.[a-z0-9]+$/i, ''))?.value ?? null;
  }, { slug, mesh });
  if (value === null) throw new Error(`slot ${slotName} has no option ${mesh}`);
  const t0 = Date.now();
  await page.selectOption(`[data-testid="slot-select-${slug}"]`, value);
  await page.waitForFunction(({ slotName, mesh }) => window.__icomp.slots.find((s) => s.name === slotName)?.selected === mesh &&
    window.__icomp.lastSwap?.frameMs != null, { slotName, mesh }, { timeout: 10000, polling: 'raf' });
  const wall = Date.now() - t0;
  const swap = await page.evaluate(() => window.__icomp.lastSwap);
  return { swapMs: swap.ms, frameMs: swap.frameMs, wallMs: wall };
}

const boxOf = (placements, slotName) => placements.find((p) => p.slotName === slotName);

// An exported archive (saved under OUT by downloadFrom) must open in Python's zipfile and unzip -t.
function archiveOpensInTools(t, download, names) {
  const r = checkWithZipTools(join(OUT, download.name));
  t.ok(`${download.name}: Python zipfile opens it, testzip() is None, the ${names.length} names as expected, every 3MF inside opens too`,
    !r.python.error && r.python.bad === null && [...r.python.names].sort().join() === [...names].sort().join() &&
    Object.values(r.python.nested).every((x) => !x.error && x.bad === null), r.python.error ? r.python : { names: r.python.names, bad: r.python.bad, nested: r.python.nested });
  t.ok(`${download.name}: unzip -t exits 0`, r.unzip.status === 0, r.unzip);
  return zipToolsAccept(r, names);
}

// What the Seams and Print cards show: per seam (data-testid seam-<border slug>) its connector text
// and insert line, the inserts pill, and the Print card's lines (null when a card is hidden).
async function connectorCards(page) {
  return page.evaluate(() => {
    const q = (sel) => document.querySelector(sel);
    const shown = (sel) => { const e = q(sel); return e && !e.hidden && e.getClientRects().length > 0; };
    const text = (sel) => (shown(sel) ? q(sel).textContent : null);
    const seams = shown('[data-testid="seams-card"]') ? [...document.querySelectorAll('[data-testid="seam-list"] li')].map((li) => ({
      id: li.dataset.testid, kind: li.dataset.kind, name: li.querySelector('.seam-name')?.textContent,
      text: li.querySelector('.seam-kind')?.textContent, insert: li.querySelector('.seam-insert')?.textContent ?? null })) : null;
    const print = shown('[data-testid="print-card"]') ? {
      built: text('[data-testid="print-built"]'), keyed: text('[data-testid="print-keyed"]'), connected: text('[data-testid="print-connected"]'),
      fits: Object.fromEntries([...document.querySelectorAll('[data-testid^="print-fits-"]')].map((li) => [li.dataset.testid.slice(11), li.textContent])),
      text: q('[data-testid="print-info"]').textContent } : null;
    return { seams, inserts: text('[data-testid="inserts"]'), print, hook: { seams: window.__icomp.seamConnectors, print: window.__icomp.print } };
  });
}
const seamText = (cards, id) => cards.seams?.find((x) => x.id === `seam-${id}`) ?? {};

// What three.js holds on the GPU (renderer.info.memory) and, of the viewer's own ground (floor, grid,
// blob: made once, kept for every kit), the geometries and textures it has drawn: a hidden one was
// never uploaded (the floor in software rendering, else the blob). warmed: the viewer drew the ground
// and a standard material before any kit (Viewer.warmShaders, software rendering), so that those
// are on the GPU from the start.
async function gpuMemory(page) {
  return page.evaluate(async () => {
    const v = window.__icomp.viewer, ground = [v.floor, v.grid, v.blob].filter((o) => o.visible), warmed = await v.warmed;
    return { ...v.renderer.info.memory, groundGeometries: ground.length, groundTextures: ground.filter((o) => o.material.map).length, warmed };
  });
}

// Viewer.clear() must free everything a kit brought. The fixture with one component carrying its
// own heat-map GLB (files.heatmap, shown instead of its mesh under the heat map), heat map and seams
// on: every geometry, material and texture reachable from the kit's objects gets disposed, the GPU
// then holds what it held before the first kit plus the viewer's ground and three.js's DFG LUT (a
// texture the renderer keeps once a MeshStandardMaterial was drawn), and a second open and clear
// leaves the GPU exactly as the first did.
async function viewerClearFreesAll(page, t, before) {
  const dir = join(OUT, 'fixture-kit-heat-file');
  rmSync(dir, { recursive: true, force: true });
  for (const f of kitFileSet()) {
    let bytes = f.bytes;
    if (f.name === 'kit.json') {
      const m = JSON.parse(new TextDecoder().decode(bytes));
      m.components.find((c) => c.id === 'round/legs').files.heatmap = 'heatmaps/blocky.glb';
      bytes = new TextEncoder().encode(JSON.stringify(m));
    }
    mkdirSync(dirname(join(dir, f.name)), { recursive: true });
    writeFileSync(join(dir, f.name), bytes);
  }
  const press = async (id, on) => { if ((await page.getAttribute(id, 'aria-pressed')) !== String(on)) await page.click(id); };
  const cycle = async () => {
    await openThrough(page, '#kit-folder', dir);
    await changeSlot(page, 'legs', 'round');
    await press('#toggle-seams', true);
    await press('#toggle-heat', true);
    await page.waitForFunction(() => window.__icomp.heat === true && window.__icomp.seams === true, null, { timeout: 30000 });
    const open = await gpuMemory(page);
    const r = await page.evaluate(() => {
      const v = window.__icomp.viewer, made = new Set();
      const add = (m) => { if (!m) return; made.add(m); for (const x of Object.values(m)) if (x?.isTexture) made.add(x); };
      for (const e of v.entries.values()) {
        for (const root of [e.group, e.heatGroup]) root?.traverse((o) => { if (o.isMesh) { made.add(o.geometry); [o.material].flat().forEach(add); } });
        for (const m of e.meshes) { add(m.base); add(m.heat); }
      }
      v.seamMaterials.forEach(add);
      v.seams.children.forEach((m) => made.add(m.geometry));
      const entries = [...v.entries.values()];
      const kinds = { geometries: 0, materials: 0, textures: 0, heatGroupsShown: entries.filter((e) => e.heatGroup?.parent).length,
                      heatMaterials: entries.reduce((n, e) => n + e.meshes.filter((m) => m.heat).length, 0), tubes: v.seams.children.length };
      const left = new Set(made);
      for (const x of made) {
        kinds[x.isTexture ? 'textures' : x.isMaterial ? 'materials' : 'geometries']++;
        x.addEventListener('dispose', () => left.delete(x));
      }
      v.clear();
      return { kinds, notDisposed: [...left].map((x) => `${x.type} ${x.name || x.uuid.slice(0, 8)}`) };
    });
    return { open, r, after: await gpuMemory(page) };
  };
  const first = await cycle(), second = await cycle();
  t.metrics.gpuMemory = { before, open: first.open, afterClear: first.after, afterSecondClear: second.after, made: first.r.kinds };
  t.ok('Viewer.clear() disposes every geometry, material and texture of the kit (a shown heat-map GLB, heat materials, seam tubes included)',
    first.r.kinds.heatGroupsShown === 1 && first.r.kinds.heatMaterials > 0 && first.r.kinds.tubes > 0 && first.r.notDisposed.length === 0 && second.r.notDisposed.length === 0,
    { first: first.r, second: second.r });
  const { after } = first;
  // the ground and the DFG LUT come with the first kit, unless the viewer's warm-up drew them already
  const added = before.warmed ? { geometries: 0, textures: 0 } : { geometries: after.groundGeometries, textures: after.groundTextures + 1 };
  t.ok('after Viewer.clear() the GPU holds what it held before the first kit, plus the ground and the DFG LUT (unless the warm-up drew them before)',
    first.open.geometries > after.geometries && after.geometries === before.geometries + added.geometries &&
    after.textures === before.textures + added.textures, t.metrics.gpuMemory);
  t.ok('a second open and clear leaves the GPU as the first did', second.after.geometries === after.geometries && second.after.textures === after.textures, t.metrics.gpuMemory);
  await press('#toggle-heat', false);
  await press('#toggle-seams', false);
}

// Where a placed part's bounding-box centre lands on the screen (client pixels); fx moves the point
// along x within the box (the fixture's legs are two blocks with a gap at their centre).
async function projectedCentre(page, slotName, fx = 0.5) {
  return page.evaluate(({ slotName, fx }) => {
    const v = window.__icomp.viewer, b = window.__icomp.placements.find((p) => p.slotName === slotName);
    const c = v.camera.position.clone().set(b.min[0] + fx * (b.max[0] - b.min[0]), (b.min[1] + b.max[1]) / 2, (b.min[2] + b.max[2]) / 2).project(v.camera);
    const r = v.canvas.getBoundingClientRect();
    return { x: r.left + (c.x + 1) / 2 * r.width, y: r.top + (1 - c.y) / 2 * r.height };
  }, { slotName, fx });
}

// Readable choices on the fixture kit (blocky everywhere): per slot a strip of the components by
// name with a thumbnail the page rendered (cached); pointing at a slot's choices lights its part up
// in the view (an emissive copy of its material); a click on a part in the view selects its slot.
async function choicesAndPicking(page, t) {
  await page.waitForFunction(() => window.__icomp.thumbnails?.done === window.__icomp.thumbnails?.total, null, { timeout: 30000 });
  const strips = await page.evaluate(async () => {
    const out = {};
    for (const strip of document.querySelectorAll('[data-testid^="choices-"]')) {
      const choices = [];
      for (const b of strip.querySelectorAll('.choice')) {
        const img = b.querySelector('img');
        let opaque = null;
        if (img?.src) {
          await img.decode();
          const c = document.createElement('canvas');
          c.width = img.naturalWidth; c.height = img.naturalHeight;
          const g = c.getContext('2d');
          g.drawImage(img, 0, 0);
          const d = g.getImageData(0, 0, c.width, c.height).data;
          let n = 0;
          for (let i = 3; i < d.length; i += 4) n += d[i] > 0;
          opaque = n / (c.width * c.height);
        }
        choices.push({ name: b.textContent, checked: b.getAttribute('aria-checked'), src: img?.src.slice(0, 22), url: img?.src, opaque, size: img ? [img.naturalWidth, img.naturalHeight] : null });
      }
      out[strip.dataset.testid] = { label: strip.getAttribute('aria-label'), choices };
    }
    const v = window.__icomp.viewer;
    return { out, cached: v.thumbs.size, again: [...v.thumbs].every(([ci, url]) => v.thumbnail(ci) === url) };
  });
  const all = Object.values(strips.out).flatMap((x) => x.choices);
  t.metrics.thumbnails = all.map((c) => ({ name: c.name, opaque: c.opaque && +c.opaque.toFixed(3), size: c.size }));
  t.ok('each slot lists its components by name (blocky, round), the picked one checked; strips named "Components for the <slot>"',
    Object.keys(strips.out).join() === 'choices-torso,choices-head,choices-legs' && Object.values(strips.out).every((x) => x.choices.map((c) => `${c.name}:${c.checked}`).join() === 'blocky:true,round:false' &&
      /^Components for the (torso|head|legs)$/.test(x.label)), strips.out);
  t.ok('every choice shows a 64 px PNG thumbnail the page rendered, with the part on 10–95% of it, the two components of a slot unlike',
    all.every((c) => c.src === 'data:image/png;base64,' && c.size.join() === '64,64' && c.opaque > 0.1 && c.opaque < 0.95) &&
    Object.values(strips.out).every((x) => x.choices[0].url !== x.choices[1].url), t.metrics.thumbnails);
  t.ok('thumbnails are cached: one per component, the same on a second request', strips.cached === 6 && strips.again, strips.cached);
  await shot(page, t, 'open_kit-1280-choices');

  const lit = () => page.evaluate(() => {
    const v = window.__icomp.viewer, out = { highlight: window.__icomp.highlight };
    for (const p of v.placements) {
      const m = v.entries.get(p.component).meshes[0].mesh.material;
      out[v.kit.slots[p.slot].name] = m.emissive.getHex() ? m.emissiveIntensity : 0;
    }
    return out;
  });
  await page.hover('[data-testid="choice-head-round"]');
  let l = await lit();
  t.ok('hovering a head choice lights the head up in the view (emissive), and only the head', l.highlight === 'head' && l.head > 0 && l.torso === 0 && l.legs === 0, l);
  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width - 5, box.y + box.height - 5);
  l = await lit();
  t.ok('leaving the choices puts the highlight out', l.highlight === null && l.head === 0, l);

  await page.click('[data-testid="choice-legs-round"]');
  let picked = await page.evaluate(() => window.__icomp.slots.map((s) => s.selected).join());
  await page.keyboard.press('ArrowLeft');
  const back = await page.evaluate(() => ({ picked: window.__icomp.slots.map((s) => s.selected).join(), focus: document.activeElement?.dataset.testid }));
  t.ok('clicking a choice picks it; ArrowLeft on the strip picks the one before and keeps the focus on it',
    picked === 'blocky,blocky,round' && back.picked === 'blocky,blocky,blocky' && back.focus === 'choice-legs-blocky', { picked, back });
  await page.mouse.move(box.x + box.width - 5, box.y + box.height - 5);

  const clicked = {};
  for (const slot of ['head', 'legs', 'torso']) {
    const c = await projectedCentre(page, slot, slot === 'legs' ? 0.2 : 0.5);
    await page.mouse.click(c.x, c.y);
    clicked[slot] = await page.evaluate(() => ({ active: window.__icomp.activeSlot, focus: document.activeElement?.dataset.testid }));
  }
  t.ok('a click on a part\'s projected centre (one leg\'s for the legs) selects its slot: its picker gets the focus', Object.entries(clicked).every(([slot, c]) => c.active === slot && c.focus === `slot-select-${slot}`), clicked);
  const c = await projectedCentre(page, 'head');
  await page.mouse.move(c.x, c.y);
  await page.mouse.down();
  await page.mouse.move(c.x + 40, c.y + 10, { steps: 5 });
  await page.mouse.up();
  t.ok('a drag that starts on a part orbits and selects nothing', (await page.evaluate(() => window.__icomp.activeSlot)) === 'torso');
  await page.click('#reset-view');
}

// Opens a kit through a file input and waits until the page has opened it or failed: the state
// is 'ready' before and after a second kit, so the count of kits opened tells that it arrived.
async function openThrough(page, selector, files) {
  const n = await page.evaluate(() => window.__icomp.kitsOpened);
  await page.setInputFiles(selector, files);
  await page.waitForFunction((n) => window.__icomp.kitsOpened > n || window.__icomp.state === 'error', n, { timeout: 60000, polling: 50 });
  return page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error }));
}

async function openFixtureFolder(page, t) {
  const kitDir = join(OUT, 'fixture-kit');
  rmSync(kitDir, { recursive: true, force: true });
  writeFixtureKit(kitDir);
  const st = await openThrough(page, '#kit-folder', kitDir);
  t.ok('fixture kit folder opens', st.state === 'ready', st);
  return kitDir;
}


// ------------------------------------------------------------------ chimera checks (KitSession)
// A pick (slot -> mesh) as one comparable string, slots in order.
const pickKey = (pick) => Object.entries(pick ?? {}).sort((x, y) => (x[0] < y[0] ? -1 : 1)).map(([s, m]) => `${s}=${m}`).join(',');

// Sets the page's pick through the URL (a hash the user pasted) and waits for the report of that
// pick: the status card's text and list, the hook, and per placed part the emissive colour of its
// material in the view.
async function chimeraShown(page, pick, timeout = 120000) {
  if (pick) await page.evaluate((p) => { location.hash = `#pick=${Object.entries(p).map(([s, m]) => `${encodeURIComponent(s)}:${encodeURIComponent(m)}`).join(',')}`; }, pick);
  const key = pick ? pickKey(pick) : null;
  await page.waitForFunction((key) => {
    const c = window.__icomp.chimera;
    if (!c || !['done', 'failed'].includes(c.status) || !c.pick) return false;
    return key === null || Object.entries(c.pick).sort((x, y) => (x[0] < y[0] ? -1 : 1)).map(([s, m]) => `${s}=${m}`).join(',') === key;
  }, key, { timeout, polling: 100 });
  await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok))));
  return page.evaluate(() => {
    const v = window.__icomp.viewer, card = document.getElementById('chimera-status');
    const glow = {};
    for (const p of v.placements) glow[v.kit.slots[p.slot].name] = v.entries.get(p.component).meshes[0].mesh.material.emissive.getHex();
    return { hook: window.__icomp.chimera, shown: !card.hidden && card.getClientRects().length > 0, verdict: card.dataset.verdict,
             line: document.getElementById('chimera-stability').textContent,
             items: [...document.querySelectorAll('#chimera-interference li:not(.fits)')].map((li) => li.textContent), glow };
  });
}
const RED = 0xe03131;
const redSlots = (c) => Object.entries(c.glow).filter(([, g]) => g === RED).map(([s]) => s).sort();

function cli(args) {
  const r = spawnSync(CLI, args, { encoding: 'utf8', timeout: 120000, maxBuffer: 64 << 20 });
  if (r.status !== 0) throw new Error(`icomp ${args.join(' ')}: exit ${r.status}: ${(r.stderr || '').slice(-400)}`);
  return r.stdout;
}
const cliAssemble = (kitDir, how) => JSON.parse(cli(['assemble', kitDir, ...(typeof how === 'number' ? ['--random', String(how)] : ['--pick', Object.entries(how).map(([s, m]) => `${s}=${m}`).join(',')]),
  '--out', join(OUT, 'cli-chimera.glb'), '--force', '--json']));
const cliFits = (r) => r.stability.stands && r.interference.every((o) => !o.interferes);
const TIPS_WORDS = { front: 'to the front', back: 'to the back', left: 'to the left', right: 'to the right' };
const expectedLine = (st) => (st.stands ? `Stands (margin ${st.margin_mm.toFixed(1)} mm)` : `Tips over ${TIPS_WORDS[st.tips_side]} (${(-st.margin_mm).toFixed(1)} mm beyond its footprint)`);

// The kit chimera_checks opens: the built-in example's 3 creatures built by the native CLI, with one
// component's frame moved so that a part sinks into its neighbour: creature_01's tail 12 mm along
// one of its frame's axes (the first of the six directions after which icomp assemble reports an
// interfering pair for creature_00's parts with that tail). Returns {dir, interfering: pick}.
function chimeraKit(t) {
  const work = join(OUT, 'chimera-kit'), coll = join(work, 'collection'), built = join(work, 'built'), dir = join(work, 'kit');
  rmSync(work, { recursive: true, force: true });
  const t0 = Date.now();
  cli(['example', coll, '--count', '3', '--seed', '1']);
  cli(['build', coll, '--out', built]);
  t.metrics.kitBuildS = (Date.now() - t0) / 1000;
  const manifest = JSON.parse(readFileSync(join(built, 'kit.json'), 'utf8'));
  const tail = manifest.components.find((c) => c.slot === 'tail' && c.mesh === 'creature_01');
  const pick = Object.fromEntries(manifest.slots.map((s) => [s.name, s.name === 'tail' ? 'creature_01' : 'creature_00']));
  for (const axis of [2, 0, 1]) for (const sign of [-1, 1]) {
    const m = JSON.parse(JSON.stringify(manifest));
    const f = m.components.find((c) => c.id === tail.id).connections[0].frame;
    for (let r = 0; r < 3; ++r) f[12 + r] += sign * 12 * f[4 * axis + r];
    rmSync(dir, { recursive: true, force: true });
    for (const p of [...kitFilePaths(manifest), 'report.json'].filter((x) => existsSync(join(built, x)))) {
      mkdirSync(dirname(join(dir, p)), { recursive: true });
      writeFileSync(join(dir, p), readFileSync(join(built, p)));
    }
    writeFileSync(join(dir, 'kit.json'), JSON.stringify(m, null, 1));
    const r = cliAssemble(dir, pick);
    if (r.interference.some((o) => o.interferes)) { t.metrics.movedTail = { axis, sign, mm: 12 }; return { dir, manifest: m, interfering: pick }; }
  }
  throw new Error('moving the tail 12 mm along its frame axes never made icomp assemble report an interfering pair');
}


// chimera_checks --mock: the page against the double's made-up answers (mock_wasm/icomp.mjs
// KitSession) on the fixture kit: legs "round" tip over, a round torso and head pass through each other.
async function chimeraChecksMock(page, t) {
  await openFixtureFolder(page, t);
  await page.waitForFunction(() => window.__icomp.session === 'ready', null, { timeout: 60000 });
  let c = await chimeraShown(page, null);
  t.ok('the opening pick: "Stands (margin 4.2 mm)", nothing listed or marked', c.shown && c.line === 'Stands (margin 4.2 mm)' && c.hook.stands === true && c.hook.marginMm === 4.2 &&
    !c.items.length && !redSlots(c).length, c);
  c = await chimeraShown(page, { torso: 'blocky', head: 'blocky', legs: 'round' });
  t.ok('legs round: "Tips over to the left (12.3 mm beyond its footprint)"', c.line === 'Tips over to the left (12.3 mm beyond its footprint)' && c.verdict === 'tips' && c.hook.tipsSide === 'left', c);
  c = await chimeraShown(page, { torso: 'round', head: 'round', legs: 'blocky' });
  t.ok('torso and head round: "Torso and head pass through each other: 5.8 mm³", those two parts red in the view',
    c.items.join('|') === 'Torso and head pass through each other: 5.8 mm³' && redSlots(c).join() === 'head,torso' && [...c.hook.marked].sort().join() === 'head,torso', c);
  await shot(page, t, 'chimera_checks-mock-interference');
  c = await chimeraShown(page, { torso: 'round', head: 'blocky', legs: 'blocky' });
  t.ok('the next pick takes the marks away', !redSlots(c).length && !c.items.length, c);
  await page.check('#random-fit');
  const drawn = [];
  for (let k = 0; k < 4; ++k) {
    await page.click('#random');
    await page.waitForFunction(() => window.__icomp.randomFit && window.__icomp.randomFit.status !== 'searching', null, { timeout: 30000 });
    const rf = await page.evaluate(() => window.__icomp.randomFit);
    drawn.push(rf.pick && (await chimeraShown(page, rf.pick)).hook);
  }
  t.ok('Random, filtered: every pick drawn stands (legs blocky) and is not round in both torso and head',
    drawn.every((h) => h && h.stands && h.pick.legs === 'blocky' && !(h.pick.torso === 'round' && h.pick.head === 'round') && !h.interference.length), drawn.map((h) => h?.pick));
  await page.uncheck('#random-fit');
  const plate = await downloadFrom(page, '#export-plate');
  const r = checkWithZipTools(join(OUT, plate.name));
  t.ok('Print plate (.3mf) downloads fixture-plate.3mf (no kit name: the folder\'s), a zip Python opens', /-plate\.3mf$/.test(plate.name) && !r.python.error && r.python.names.includes('3D/3dmodel.model'), { name: plate.name, python: r.python });
}

// ------------------------------------------------------------------ sub-tests
const suite = {
  async open_kit(page, t) {
    const memoryBefore = await gpuMemory(page);
    await openFixtureFolder(page, t);
    const h = await page.evaluate(() => window.__icomp);
    t.ok('three slot panels', h.slots.length === 3 && (await page.locator('.slot').count()) === 3, h.slots.map((s) => s.name));
    t.ok('combinations = 2·2·2 = 8 (hook and text)', h.combinations === 8 && /8 combinations/.test(await page.textContent('[data-testid="combinations"]')), h.combinations);
    const cov0 = await coverage(page);
    t.ok('canvas centre shows the chimera', cov0.fraction > 0.03, cov0);
    // frames stack the parts: head sits on the torso top, legs hang from the torso bottom (0.5 mm)
    const stacked = (pl) => {
      const torso = boxOf(pl, 'torso'), head = boxOf(pl, 'head'), legs = boxOf(pl, 'legs');
      return { headOnTorso: Math.abs(head.min[1] - torso.max[1]), legsUnderTorso: Math.abs(legs.max[1] - torso.min[1]),
               headCentred: Math.hypot(head.min[0] + head.max[0], head.min[2] + head.max[2]) / 2 };
    };
    let s = stacked(h.placements);
    t.ok('blocky assembly: parts meet at the borders', s.headOnTorso < 0.5 && s.legsUnderTorso < 0.5 && s.headCentred < 0.5, s);
    // connectors: the neck a keyed peg, the hip a magnet pair (north on the torso's side)
    let cards = await connectorCards(page);
    t.ok('Seams card: torso|head shows "peg 4 mm", no insert', seamText(cards, 'torso_head').text === 'peg 4 mm' && seamText(cards, 'torso_head').insert === null, cards.seams);
    t.ok('Seams card: torso|legs shows "magnet 5 × 2 mm" and a magnet per cap, torso N and legs S to the seam',
      seamText(cards, 'torso_legs').text === 'magnet 5 × 2 mm' && /magnet per cap, pole to the seam: torso N, legs S$/.test(seamText(cards, 'torso_legs').insert ?? ''), cards.seams);
    t.ok('the inserts pill counts 2 magnets', cards.inserts === 'insert 2 magnets', cards.inserts);
    t.ok('Print card from report.json: built for 120 mm, keyed from 165 mm, joined from 110 mm, no unconnected seams',
      cards.print?.built === 'built for 120 mm' && cards.print.keyed === 'Every seam keyed from 165 mm' &&
      cards.print.connected === 'Every seam joined (at least a pin) from 110 mm' && !Object.keys(cards.print.fits).length, cards.print);
    await shot(page, t, 'open_kit-1280-initial');
    await choicesAndPicking(page, t);

    const a = await changeSlot(page, 'head', 'round'), b = await changeSlot(page, 'legs', 'round');
    t.metrics.slotChange = [a, b];
    t.ok('slot change re-renders within 100 ms (in-page swap+render)', a.swapMs < 100 && b.swapMs < 100, [a.swapMs, b.swapMs]);
    const h2 = await page.evaluate(() => window.__icomp);
    s = stacked(h2.placements);
    t.ok('changed slots: round head and legs placed through their own frames', s.headOnTorso < 0.5 && s.legsUnderTorso < 0.5 && s.headCentred < 0.5, s);
    t.ok('hooks report the new picks', h2.slots.map((x) => x.selected).join() === 'blocky,round,round', h2.slots.map((x) => x.selected));
    const cov1 = await coverage(page);
    t.ok('canvas still shows the chimera after the change', cov1.fraction > 0.03, cov1);
    await shot(page, t, 'open_kit-1280-changed');

    await page.click('#toggle-seams');
    await shot(page, t, 'open_kit-1280-seams');
    t.ok('seams toggle pressed', (await page.getAttribute('#toggle-seams', 'aria-pressed')) === 'true');
    await page.click('#toggle-seams');
    t.ok('heat toggle enabled (heatmaps/blocky.glb, COLOR_0 on round)', !(await page.isDisabled('#toggle-heat')));
    await page.click('#toggle-heat');
    await page.waitForFunction(() => window.__icomp.heat === true, null, { timeout: 30000 });
    const heatInfo = await page.evaluate(() => window.__icomp.heatInfo);
    t.ok('blocky components take the colours of heatmaps/blocky.glb (nearest vertex, exact here)',
      ['blocky/torso', 'blocky/head', 'blocky/legs'].every((id) => heatInfo[id]?.maxDistance < 1e-3), heatInfo);
    await shot(page, t, 'open_kit-1280-heat');
    const covHeat = await coverage(page);
    t.ok('heat map renders', covHeat.fraction > 0.03, covHeat);
    await page.click('#toggle-heat');

    const glb = await downloadFrom(page, '#export-glb');
    const v = await validateGlb(glb.bytes, glb.name);
    const gj = glbJson(glb.bytes);
    t.ok('exported GLB validates with 0 errors', v.errors === 0, v);
    t.ok('exported GLB has one mesh per slot', gj.meshes?.length === 3, gj.meshes?.map((m) => m.name));
    const stl = await downloadFrom(page, '#export-stl');
    const nTri = new DataView(stl.bytes.buffer).getUint32(80, true);
    t.ok('exported STL is binary with 12 + 288 + 12 triangles', stl.bytes.length === 84 + 50 * nTri && nTri === 312, { nTri, size: stl.bytes.length });
    const parts = await downloadFrom(page, '#export-components');
    const entries = readZip(parts.bytes, parts.name);
    t.ok('parts zip holds 6 STL + 6 3MF files, byte-identical to the kit', entries.length === 12 && entries.every((e) => /\.(stl|3mf)$/.test(e.name)) &&
      entries.every((e) => Buffer.compare(Buffer.from(e.bytes), readFileSync(join(OUT, 'fixture-kit', e.name))) === 0), entries.map((e) => e.name));
    const kitNames = kitFileSet().map((f) => f.name);
    archiveOpensInTools(t, parts, kitNames.filter((n) => /\.(stl|3mf)$/.test(n)));
    const kitZip = await downloadFrom(page, '#export-kit');
    archiveOpensInTools(t, kitZip, kitNames);

    await viewerClearFreesAll(page, t, memoryBefore);
    await openFixtureFolder(page, t);

    const before = (await page.evaluate(() => window.__icomp.slots.map((x) => x.selected))).join();
    await page.click('#random');
    const after = (await page.evaluate(() => window.__icomp.slots.map((x) => x.selected))).join();
    t.ok('random picks another combination', before !== after, { before, after });

    // the same kit as loose files (no folder, and without its report.json) and as a zip
    const flat = kitFileSet().filter((f) => f.name !== 'report.json').map((f) => { const p = join(OUT, 'fixture-flat', f.name.split('/').pop()); mkdirSync(dirname(p), { recursive: true }); writeFileSync(p, f.bytes); return p; });
    let st = await openThrough(page, '#kit-files', flat);
    t.ok('kit opens from loose files (multi-file input)', st.state === 'ready', st);
    cards = await connectorCards(page);
    t.ok('without report.json: no Print card and no error, the Seams card still shows the kinds',
      cards.print === null && cards.hook.print === null && st.state === 'ready' && seamText(cards, 'torso_head').text === 'peg 4 mm', { cards, st });
    const zipPath = join(OUT, 'fixture-kit.zip');
    writeFileSync(zipPath, writeZip(kitFileSet()));
    st = await openThrough(page, '#kit-files', zipPath);
    t.ok('kit opens from a zip', st.state === 'ready' && (await page.evaluate(() => window.__icomp.combinations)) === 8, st);
    t.ok('the zip\'s report.json brings the Print card back', (await connectorCards(page)).print?.keyed === 'Every seam keyed from 165 mm');
    // drag and drop (a synthetic drop carrying the zip as a File)
    await page.evaluate((bytes) => {
      const dt = new DataTransfer();
      dt.items.add(new File([new Uint8Array(bytes)], 'dropped-kit.zip', { type: 'application/zip' }));
      document.getElementById('viewport').dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
    }, [...readFileSync(zipPath)]);
    await page.waitForFunction(() => document.getElementById('kit-name').textContent.includes('dropped-kit.zip') && window.__icomp.state !== 'building', null, { timeout: 60000 });
    st = await waitState(page, ['ready', 'error'], 60000);
    t.ok('kit opens when a zip is dropped on the view', st.state === 'ready', st);
    // a kit folder served over HTTP: ?kit=URL. Viewing fetches kit.json, report.json and the GLBs
    // (slowed down here, so the download's notice can be seen); STL and 3MF files wait for an export.
    const namedGlbs = kitFilePaths(readKitManifest(readFileSync(join(OUT, 'fixture-kit', 'kit.json')))).filter((n) => n.endsWith('.glb'));
    const requested = [];
    const onRequest = (r) => { const u = new URL(r.url()); if (u.pathname.startsWith('/out/fixture-kit/')) requested.push(decodeURIComponent(u.pathname.slice(17))); };
    page.on('request', onRequest);
    await page.route('**/out/fixture-kit/**/*.glb', async (route) => { await new Promise((ok) => setTimeout(ok, 400)); await route.continue(); });
    await page.goto(`${BASE}/web/index.html?kit=/out/fixture-kit/`);
    await page.waitForFunction(() => window.__icomp?.download?.what === 'Downloading kit', null, { timeout: 30000, polling: 20 });
    const loading = await page.evaluate(() => ({ busy: !document.getElementById('busy-overlay').hidden && document.getElementById('busy-text').textContent,
      emptyStateShown: !document.getElementById('empty-state').hidden, download: window.__icomp.download }));
    t.ok('while the kit downloads: "Downloading kit… N% (i of n files, size)" and no "No kit open" under it',
      /^Downloading kit… \d+% \(\d+ of \d+ files, \d/.test(loading.busy || '') && !loading.emptyStateShown && loading.download.files === 1 + namedGlbs.length, loading);
    st = await waitState(page, ['ready', 'error'], 60000);
    await page.unroute('**/out/fixture-kit/**/*.glb');
    const viaUrl = await page.evaluate(() => ({ combinations: window.__icomp.combinations, kit: window.__icomp.kit, download: window.__icomp.download }));
    t.ok('kit opens from ?kit=URL (with its heat maps)', st.state === 'ready' && viaUrl.combinations === 8 && viaUrl.kit.hasHeat, { st, viaUrl });
    t.ok('?kit=URL fetches report.json too: the Print card shows', (await connectorCards(page)).print?.connected === 'Every seam joined (at least a pin) from 110 mm');
    const viewing = ['kit.json', 'report.json', ...namedGlbs].sort();
    t.ok('?kit=URL fetches exactly kit.json, report.json and the GLBs kit.json names (each once; a missing heat map is no error), no .stl or .3mf', [...requested].sort().join() === viewing.join() &&
      viaUrl.download.fraction === 1, { requested, viewing, download: viaUrl.download });
    const urlParts = await downloadFrom(page, '#export-components');
    const fetchedLater = requested.slice(viewing.length);
    const solids = kitNames.filter((n) => /\.(stl|3mf)$/.test(n));
    t.ok('Parts .zip of a kit opened by URL fetches the STL and 3MF files then, each once', [...fetchedLater].sort().join() === [...solids].sort().join(), { fetchedLater, solids });
    const urlEntries = readZip(urlParts.bytes, urlParts.name);
    t.ok('... and its zip holds them byte-identical to the kit', urlEntries.length === solids.length &&
      urlEntries.every((e) => Buffer.compare(Buffer.from(e.bytes), readFileSync(join(OUT, 'fixture-kit', e.name))) === 0), urlEntries.map((e) => e.name));
    archiveOpensInTools(t, urlParts, solids);
    const urlKit = await downloadFrom(page, '#export-kit');
    t.ok('Kit .zip after that fetches nothing more and holds every file of the kit', requested.length === viewing.length + solids.length &&
      readZip(urlKit.bytes, urlKit.name).every((e) => Buffer.compare(Buffer.from(e.bytes), readFileSync(join(OUT, 'fixture-kit', e.name))) === 0), requested);
    archiveOpensInTools(t, urlKit, kitNames);
    page.off('request', onRequest);
  },

  // The fixture with a cycle (fixture_kit.mjs cycleKitFileSet): its head|legs border opens by 4 mm
  // when the head is not from the torso's mesh, and the page says so.
  async seam_gap(page, t) {
    const kitDir = join(OUT, 'fixture-cycle-kit');
    rmSync(kitDir, { recursive: true, force: true });
    writeFixtureKit(kitDir, { cycle: true });
    await page.setInputFiles('#kit-folder', kitDir);
    const st = await waitState(page, ['ready', 'error'], 60000);
    t.ok('cycle fixture kit opens', st.state === 'ready', st);
    const notice = async () => ({ hidden: await page.isHidden('[data-testid="seam-notice"]'), text: await page.textContent('[data-testid="seam-notice"]'),
                                  gaps: await page.evaluate(() => window.__icomp.seamGaps) });
    let n = await notice();
    t.ok('all from one mesh: three seams, all closed, no notice', n.hidden && n.gaps.length === 3 && n.gaps.every((g) => g.gapMm < 1e-9), n);
    // connectors of the cycle fixture: a keyed peg, a pin and none; report.json's print heights
    const cards = await connectorCards(page);
    t.ok('Seams card lists the three seams: peg 4 mm, pin 1.75 × 8 mm, none',
      cards.seams?.length === 3 && seamText(cards, 'torso_head').text === 'peg 4 mm' && seamText(cards, 'torso_legs').text === 'pin 1.75 × 8 mm' &&
      seamText(cards, 'head_legs').text === 'none' && seamText(cards, 'head_legs').kind === 'none', cards.seams);
    t.ok('the pin seam says what to insert: 1 pin, 1.75 mm filament cut to 8 mm', seamText(cards, 'torso_legs').insert === 'insert 1 pin: 1.75 mm filament cut to 8 mm' &&
      cards.inserts === 'insert 1 pin', { seam: seamText(cards, 'torso_legs'), inserts: cards.inserts });
    t.ok('Print card: every seam keyed from 260 mm, joined from 150 mm',
      cards.print?.keyed === 'Every seam keyed from 260 mm' && cards.print.connected === 'Every seam joined (at least a pin) from 150 mm', cards.print);
    t.ok('Print card: head|legs (no connector) fits prism —, peg 260, pin 150, magnet 140 mm; "—" explained',
      cards.print?.fits.head_legs === 'head|legsprism — · peg 260 mm · pin 150 mm · magnet 140 mm' && /— not up to 1920 mm/.test(cards.print.text), cards.print);
    await changeSlot(page, 'head', 'round');
    n = await notice();
    const closing = n.gaps.find((g) => g.border === 'head|legs');
    t.ok('round head on the blocky torso: head|legs closes the cycle, 4 mm apart (1e-9)', closing?.closesCycle && Math.abs(closing.gapMm - 4) < 1e-9, n.gaps);
    t.ok('the notice names the border and the gap in mm', !n.hidden && /head\|legs: 4\.00 mm gap/.test(n.text) && /clearance 0\.15 mm/.test(n.text), n.text);
    t.ok('the notice says the seam has no connector', /head\|legs: .*connector: none/.test(n.text), n.text);
    await shot(page, t, 'seam_gap-1280-notice');
    await page.locator('[data-testid="print-card"]').scrollIntoViewIfNeeded();
    await shot(page, t, 'seam_gap-1280-print');
    await changeSlot(page, 'torso', 'round');
    n = await notice();
    t.ok('round torso and head: every seam closes again, the notice goes', n.hidden && n.gaps.every((g) => g.gapMm < 1e-9), n);
  },

  async bad_kit(page, t) {
    const bad = join(OUT, 'bad-kit');
    mkdirSync(bad, { recursive: true });
    writeFileSync(join(bad, 'kit.json'), '{"format": "icomp-kit", "version": 1, "slots": [ oops');
    await page.setInputFiles('#kit-files', join(bad, 'kit.json'));
    let st = await waitState(page, ['error'], 30000);
    let text = await page.textContent('[data-testid="error-text"]');
    t.ok('broken kit.json: banner names the file and the problem', (await page.isVisible('[data-testid="error-banner"]')) && /kit\.json/.test(text) && /JSON/.test(text), text);
    await shot(page, t, 'bad_kit-json');
    await page.click('#banner-close');
    // valid JSON but a component GLB is missing
    const files = kitFileSet().filter((f) => f.name !== 'components/round_head.glb');
    const dir = join(OUT, 'bad-kit-missing');
    for (const f of files) { const p = join(dir, f.name); mkdirSync(dirname(p), { recursive: true }); writeFileSync(p, f.bytes); }
    await page.setInputFiles('#kit-folder', dir);
    st = await waitState(page, ['error'], 30000);
    text = await page.textContent('[data-testid="error-text"]');
    t.ok('missing component GLB: banner names it', /round_head\.glb/.test(text), text);
    // a GLB that is not a GLB
    const dir2 = join(OUT, 'bad-kit-glb');
    for (const f of kitFileSet()) { const p = join(dir2, f.name); mkdirSync(dirname(p), { recursive: true }); writeFileSync(p, f.name.endsWith('round_head.glb') ? 'not a glb' : f.bytes); }
    await page.click('#banner-close');
    await page.setInputFiles('#kit-folder', dir2);
    st = await waitState(page, ['error'], 30000);
    text = await page.textContent('[data-testid="error-text"]');
    t.ok('corrupt GLB: banner names it', /round_head\.glb/.test(text), text);
    t.ok('page is not blank after errors (header and sidebar visible)', (await page.isVisible('.app-header')) && (await page.isVisible('#slots-card')));
  },

  async layout(page, t) {
    // no kit open: the empty state offers the ways in, within the viewport
    for (const [w, h] of [[800, 1000], [390, 844]]) {
      await page.setViewportSize({ width: w, height: h });
      await page.waitForTimeout(200);
      const entry = await page.evaluate(() => [...document.querySelectorAll('#empty-state .button')].map((b) => {
        const r = b.getBoundingClientRect(), at = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
        return { id: b.dataset.testid, top: r.top, bottom: r.bottom, left: r.left, right: r.right, height: r.height, reachable: b === at || b.contains(at) };
      }));
      t.ok(`${w}x${h}, no kit open: the empty state's Open a kit folder…, Files or .zip… and Build the example are on screen, uncovered, ≥ 44 px high`,
        entry.map((b) => b.id).join() === 'empty-open-folder,empty-open-files,empty-example' &&
        entry.every((b) => b.top >= 0 && b.bottom <= h && b.left >= 0 && b.right <= w && b.height >= 44 && b.reachable), entry);
    }
    await page.setViewportSize({ width: 1280, height: 800 });
    await openFixtureFolder(page, t);
    const measure = () => page.evaluate(() => {
      const r = (sel) => document.querySelector(sel).getBoundingClientRect();
      return { scrollW: document.documentElement.scrollWidth, innerW: innerWidth, canvas: r('#view'), slots: r('#slots-card'), toolbar: r('.toolbar') };
    });
    let m = await measure();
    t.ok('1280x800: no horizontal overflow', m.scrollW <= m.innerW, m);
    t.ok('1280x800: side panel left of the view', m.slots.right <= m.canvas.left && m.canvas.height >= 450, { slots: m.slots, canvas: m.canvas });
    await shot(page, t, 'layout-1280x800');
    await page.setViewportSize({ width: 800, height: 1000 });
    await page.waitForTimeout(300);
    m = await measure();
    t.ok('800 wide: no horizontal overflow', m.scrollW <= m.innerW, m);
    t.ok('800 wide: panels stack (slots below the view)', m.slots.top >= m.canvas.bottom && m.canvas.height >= 300, { slots: m.slots, canvas: m.canvas });
    await shot(page, t, 'layout-800-wide', true);
    await page.setViewportSize({ width: 1280, height: 800 });
    // keyboard: Tab reaches a slot select, and focus is visible
    let reached = null;
    for (let i = 0; i < 40 && !reached; ++i) {
      await page.keyboard.press('Tab');
      reached = await page.evaluate(() => {
        const e = document.activeElement;
        return e?.tagName === 'SELECT' && e.dataset.testid?.startsWith('slot-select') ? { id: e.dataset.testid, shadow: getComputedStyle(e).boxShadow, label: e.getAttribute('aria-label') } : null;
      });
    }
    t.ok('Tab reaches a slot select with visible focus and an aria-label', reached && reached.shadow !== 'none' && reached.label, reached);
    await page.keyboard.press('ArrowDown');
    const changed = await page.evaluate(() => window.__icomp.slots.some((s) => s.selected === 'round'));
    t.ok('arrow key on the focused select changes the component', changed);
    const unlabeled = await page.evaluate(() => [...document.querySelectorAll('button, select, input')].filter((e) => {
      if (e.type === 'file') return !e.getAttribute('aria-label');
      return !(e.getAttribute('aria-label') || e.textContent.trim() || e.labels?.length);
    }).map((e) => e.id || e.outerHTML.slice(0, 60)));
    t.ok('every control has an accessible name', unlabeled.length === 0, unlabeled);

    // every control is reached by Tab (a radio group of choices is one stop, its checked choice)
    const focusables = await page.evaluate(() => {
      const name = (e) => e.dataset.testid || e.id || e.getAttribute('aria-label') || e.textContent.trim().slice(0, 24);
      // checkVisibility: a closed <details>'s content is laid out but not rendered (content-visibility)
      const shown = (e) => { const r = e.getBoundingClientRect(); return r.width > 1 && r.height > 1 && e.checkVisibility({ visibilityProperty: true }); };
      return [...document.querySelectorAll('a[href], button, select, input, summary, [tabindex]')]
        .filter((e) => !e.disabled && e.tabIndex >= 0 && e.type !== 'file' && shown(e)).map(name);
    });
    await page.evaluate(() => { document.activeElement?.blur(); window.scrollTo(0, 0); });
    const tabbed = [];
    for (let i = 0; i < focusables.length + 10; ++i) {
      await page.keyboard.press('Tab');
      tabbed.push(await page.evaluate(() => { const e = document.activeElement; return e && e !== document.body ? e.dataset.testid || e.id || e.getAttribute('aria-label') || e.textContent.trim().slice(0, 24) : null; }));
    }
    const missed = focusables.filter((n) => !tabbed.includes(n));
    t.ok(`Tab reaches every one of the ${focusables.length} controls on screen, the 3D view included`, focusables.length > 20 && focusables.includes('canvas') && !missed.length, { missed, tabbed });

    // the camera from the keyboard: arrows orbit 15°, + and − zoom by 1.25, Home fits the view again
    for (let i = 0; i < 60 && (await page.evaluate(() => document.activeElement?.id)) !== 'view'; ++i) await page.keyboard.press('Tab');
    const camera = () => page.evaluate(() => {
      const v = window.__icomp.viewer, o = v.camera.position.clone().sub(v.controls.target), d = o.length();
      const e = document.activeElement, cs = getComputedStyle(e);
      return { p: v.camera.position.toArray(), d, az: Math.atan2(o.x, o.z), el: Math.asin(o.y / d), focus: e.id, ring: `${cs.outlineStyle} ${cs.outlineWidth}`, scrollY };
    });
    await page.keyboard.press('Home');
    const c0 = await camera();
    await page.keyboard.press('ArrowLeft');
    const c1 = await camera();
    await page.keyboard.press('ArrowUp');
    const c2 = await camera();
    await page.keyboard.press('+');
    const c3 = await camera();
    await page.keyboard.press('-');
    const c4 = await camera();
    await page.keyboard.press('Home');
    const c5 = await camera();
    const deg = (r) => r * 180 / Math.PI, turn = (a, b) => deg(Math.atan2(Math.sin(b - a), Math.cos(b - a)));
    t.metrics.keyboardCamera = [c0, c1, c2, c3, c4, c5].map((c) => ({ az: +deg(c.az).toFixed(3), el: +deg(c.el).toFixed(3), d: +c.d.toFixed(3) }));
    t.ok('Tab reaches the 3D view, with a visible focus ring (an outline)', c0.focus === 'view' && /^solid [1-9]/.test(c0.ring), c0);
    t.ok('ArrowLeft turns the camera 15° about the model at the same distance; ArrowUp raises it 15°', Math.abs(Math.abs(turn(c0.az, c1.az)) - 15) < 1e-6 &&
      Math.abs(c1.d - c0.d) < 1e-9 * c0.d && Math.abs(deg(c2.el - c1.el) - 15) < 1e-6, t.metrics.keyboardCamera);
    t.ok('+ zooms in by 1.25 and − back out; the page does not scroll', Math.abs(c3.d - c2.d / 1.25) < 1e-9 * c2.d && Math.abs(c4.d - c2.d) < 1e-9 * c2.d &&
      [c1, c2, c3, c4].every((c) => c.scrollY === c0.scrollY), t.metrics.keyboardCamera);
    t.ok('Home puts the camera back where it was fitted', c5.p.every((x, i) => Math.abs(x - c0.p[i]) < 1e-6 * c0.d) && Math.hypot(...c1.p.map((x, i) => x - c0.p[i])) > 0.1 * c0.d, { c0: c0.p, c1: c1.p, c5: c5.p });

    // phone, tablet, desktop: the view stays in sight while any picker has the focus, touch targets,
    // nothing cut off (the kit's name included)
    for (const [w, h] of [[390, 844], [800, 1000], [1280, 800]]) {
      await page.setViewportSize({ width: w, height: h });
      await page.evaluate(() => window.scrollTo(0, 0));
      await page.waitForTimeout(300);
      const sized = await page.evaluate(() => {
        const shown = (e) => { const r = e.getBoundingClientRect(); return r.width > 0 && r.height > 0 && e.checkVisibility({ visibilityProperty: true }); };
        const name = (e) => e.dataset.testid || e.id || e.getAttribute('aria-label') || e.textContent.trim().slice(0, 24);
        const small = [...document.querySelectorAll('button, select, [role="button"], input[type="number"], summary')].filter(shown)
          .filter((e) => e.getBoundingClientRect().height < 43.5).map((e) => `${name(e)}: ${e.getBoundingClientRect().height.toFixed(1)} px`);
        const clipped = [...document.querySelectorAll('body *')].filter(shown).filter((e) => {
          const cs = getComputedStyle(e);
          return (cs.overflowX === 'hidden' || cs.overflowX === 'clip' || cs.textOverflow === 'ellipsis') &&
            [...e.childNodes].some((n) => n.nodeType === Node.TEXT_NODE && n.textContent.trim()) && e.scrollWidth > e.clientWidth;
        }).map((e) => `${name(e)}: ${e.scrollWidth} > ${e.clientWidth}`);
        const k = document.getElementById('kit-name'), kr = k.getBoundingClientRect();
        return { small, clipped, kitName: { text: k.textContent, scrollW: k.scrollWidth, clientW: k.clientWidth, left: kr.left, right: kr.right },
                 scrollW: document.documentElement.scrollWidth, innerW: innerWidth };
      });
      t.ok(`${w}x${h}: no horizontal overflow; the kit's name whole on screen; no text cut off`, sized.scrollW <= sized.innerW && !sized.clipped.length &&
        sized.kitName.text.length > 10 && sized.kitName.scrollW <= sized.kitName.clientW && sized.kitName.left >= 0 && sized.kitName.right <= w, sized);
      if (w <= 800) t.ok(`${w}x${h}: every button, select and number field is at least 44 px high`, !sized.small.length, sized.small);
      const pickers = await page.evaluate(() => [...document.querySelectorAll('[data-testid^="slot-select-"], .choice[aria-checked="true"]')].map((e) => `[data-testid="${e.dataset.testid}"]`));
      const seen = [];
      for (const sel of pickers) {
        await page.focus(sel);
        await page.waitForTimeout(120);
        seen.push(await page.evaluate((sel) => {
          const e = document.querySelector(sel), r = e.getBoundingClientRect(), c = document.getElementById('view').getBoundingClientRect();
          const at = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
          return { picker: e.dataset.testid, focused: document.activeElement === e, pickerOnScreen: r.top >= 0 && r.bottom <= innerHeight && (e === at || e.contains(at)),
                   canvasShown: Math.max(0, Math.min(c.bottom, innerHeight) - Math.max(c.top, 0)), canvasHeight: c.height };
        }, sel));
      }
      t.ok(`${w}x${h}: while each of the ${pickers.length} pickers has the focus, it is on screen and uncovered, and the whole 3D view (≥ 200 px high) too`,
        pickers.length === 6 && seen.every((x) => x.focused && x.pickerOnScreen && x.canvasHeight >= 200 && x.canvasShown >= x.canvasHeight - 1), seen);
      await page.focus(pickers.at(-1));
      await shot(page, t, `layout-${w}x${h}-picking`);
    }
    await page.setViewportSize({ width: 1280, height: 800 });
  },

  // The pick in the URL (#pick=slot:mesh,…): written on every pick, restored by a reload, by a link
  // opened before the kit, and by a hash changed while the kit is open; undo / redo of picks.
  async pick_url(page, t) {
    const kitDir = join(OUT, 'fixture-kit');
    rmSync(kitDir, { recursive: true, force: true });
    writeFixtureKit(kitDir);
    await page.goto(`${BASE}/web/index.html?kit=/out/fixture-kit/`);
    let st = await waitState(page, ['ready', 'error'], 60000);
    t.ok('fixture kit opens from ?kit=', st.state === 'ready', st);
    const now = () => page.evaluate(() => ({ hash: location.hash, picked: window.__icomp.slots.map((s) => s.selected).join(), history: window.__icomp.history,
      placements: window.__icomp.placements, undo: document.getElementById('undo').disabled, redo: document.getElementById('redo').disabled, state: window.__icomp.state }));
    let h = await now();
    t.ok('the URL names the first pick: #pick=torso:blocky,head:blocky,legs:blocky; nothing to undo', h.hash === '#pick=torso:blocky,head:blocky,legs:blocky' && h.undo && h.redo, h);
    await changeSlot(page, 'head', 'round');
    await changeSlot(page, 'legs', 'round');
    h = await now();
    t.ok('every pick rewrites the URL: #pick=torso:blocky,head:round,legs:round', h.hash === '#pick=torso:blocky,head:round,legs:round' && h.history.undo === 2 && !h.undo, h);
    const before = h;
    await page.reload();
    st = await waitState(page, ['ready', 'error'], 60000);
    h = await now();
    const same = (a, b) => a.length === b.length && a.every((p, i) => p.slotName === b[i].slotName && p.mesh === b[i].mesh &&
      [...p.min, ...p.max].every((x, k) => Math.abs(x - [...b[i].min, ...b[i].max][k]) < 1e-6));
    t.ok('a reload of that URL gives the same chimera back (picks and placed boxes to 1e-6 mm)', st.state === 'ready' && h.picked === 'blocky,round,round' &&
      same(h.placements, before.placements) && h.hash === before.hash, { picked: h.picked, hash: h.hash, placements: h.placements });
    t.ok('a reloaded link starts a fresh history', h.undo && h.redo, h.history);
    await changeSlot(page, 'torso', 'round');
    await changeSlot(page, 'head', 'blocky');
    await page.click('#undo');
    h = await now();
    t.ok('Undo returns to the previous pick (head round again), and the URL follows', h.picked === 'round,round,round' && h.hash === '#pick=torso:round,head:round,legs:round' && !h.redo, h);
    await page.locator('#view').click({ position: { x: 5, y: 5 } });   // focus off the selects: the keys go to the page
    await page.keyboard.press('Control+z');
    h = await now();
    t.ok('Ctrl+Z undoes the pick before (torso blocky), and nothing is left to undo', h.picked === 'blocky,round,round' && h.undo && h.history.redo === 2, h);
    await page.keyboard.press('Control+Shift+z');
    h = await now();
    t.ok('Ctrl+Shift+Z redoes it (torso round)', h.picked === 'round,round,round', h);
    await page.keyboard.press('Control+y');
    h = await now();
    t.ok('Ctrl+Y redoes the next (head blocky); nothing left to redo', h.picked === 'round,blocky,round' && h.redo && h.hash === '#pick=torso:round,head:blocky,legs:round', h);
    await page.keyboard.press('Control+z');
    await changeSlot(page, 'legs', 'blocky');
    h = await now();
    t.ok('a new pick after an undo drops the redo', h.picked === 'round,round,blocky' && h.redo && h.history.redo === 0, h);
    await page.click('#random');
    await page.click('#undo');
    t.ok('Random is undone like any pick', (await now()).picked === 'round,round,blocky');

    // Copy link puts the page's URL (with the pick) on the clipboard
    await page.context().grantPermissions(['clipboard-read', 'clipboard-write'], { origin: BASE });
    await page.click('#copy-link');
    await page.waitForFunction(() => window.__icomp.copiedLink || window.__icomp.notice, null, { timeout: 5000 });
    const clip = await page.evaluate(async () => ({ copied: window.__icomp.copiedLink, clipboard: await navigator.clipboard.readText(), href: location.href, notice: window.__icomp.notice }));
    t.ok('Copy link puts this URL, ?kit= and #pick= included, on the clipboard', clip.clipboard === clip.href && clip.copied === clip.href &&
      clip.href.endsWith('?kit=/out/fixture-kit/#pick=torso:round,head:round,legs:blocky'), clip);

    // a hash changed while the kit is open is applied at once (undoable); one naming what the kit lacks says so
    await page.evaluate(() => { location.hash = '#pick=head:blocky'; });
    await page.waitForFunction(() => window.__icomp.slots[1].selected === 'blocky', null, { timeout: 5000 }).catch(() => {});
    h = await now();
    t.ok('a hash naming one slot changes that slot only, and rewrites the URL in full', h.picked === 'round,blocky,blocky' && h.hash === '#pick=torso:round,head:blocky,legs:blocky', h);
    await page.click('#undo');
    t.ok('... and is undone like a pick', (await now()).picked === 'round,round,blocky');
    await page.evaluate(() => { location.hash = '#pick=tail:blocky,head:nosuch,legs:round'; });
    await page.waitForFunction(() => window.__icomp.notice, null, { timeout: 5000 }).catch(() => {});
    const bad = await page.evaluate(() => ({ notice: window.__icomp.notice, state: window.__icomp.state, error: window.__icomp.error, picked: window.__icomp.slots.map((s) => s.selected).join(),
      banner: !document.getElementById('banner').hidden && document.getElementById('banner').classList.contains('info') }));
    t.ok('a hash naming a slot and a mesh the kit lacks: a notice names both, the rest applies, no error', bad.banner && bad.state === 'ready' && !bad.error &&
      /slot "tail" is not in this kit/.test(bad.notice) && /head has no component from mesh "nosuch"/.test(bad.notice) && bad.picked === 'round,round,round', bad);
    await shot(page, t, 'pick_url-notice');

    // a link opened before its kit: the pick waits for the kit (here opened from a folder)
    await page.goto(`${BASE}/web/index.html#pick=torso:round,head:blocky,legs:round`);
    await page.waitForFunction(() => window.__icomp?.pageReady, null, { timeout: 30000 });
    await page.setInputFiles('#kit-folder', kitDir);
    st = await waitState(page, ['ready', 'error'], 60000);
    h = await now();
    t.ok('a #pick= link opened before the kit: the kit opens with that pick', st.state === 'ready' && h.picked === 'round,blocky,round' && h.hash === '#pick=torso:round,head:blocky,legs:round', h);
  },

  async build_example(page, t) {
    await page.waitForFunction(() => window.__icomp.wasm !== 'loading', null, { timeout: 60000 });
    const wasm = await page.evaluate(() => ({ wasm: window.__icomp.wasm, message: window.__icomp.wasmMessage, version: window.__icomp.version }));
    if (!t.ok('wasm module loads in the worker', wasm.wasm === 'ready', wasm)) return;
    if (WAIT_WARM) {
      await page.waitForFunction(() => window.__icomp.warm !== 'pending', null, { timeout: 120000 });
      const warm = await page.evaluate(() => ({ state: window.__icomp.warm, ms: window.__icomp.warmMs }));
      t.metrics.warm = warm;
      t.ok('the engine warms up while the page is idle', warm.state === 'done', warm);
    }
    t.metrics.example = await page.evaluate(() => ({ count: Number(document.getElementById('example-count').value), seed: Number(document.getElementById('example-seed').value) }));
    await page.click('#load-example');
    await page.waitForFunction(() => window.__icomp.inputs.some((i) => i.kind === 'mesh') || window.__icomp.state === 'error', null, { timeout: 120000 });
    const inputs = await page.evaluate(() => window.__icomp.inputs);
    t.ok('example collection arrives with meshes', inputs.some((i) => i.kind === 'mesh'), inputs.map((i) => i.name));
    // every value the progress bar takes, with the words under it
    await page.evaluate(() => {
      const bar = document.getElementById('progress-bar'), label = document.getElementById('progress-label');
      window.__bar = [];
      new MutationObserver(() => window.__bar.push({ value: Number(bar.getAttribute('aria-valuenow')), label: label.textContent }))
        .observe(bar, { attributes: true, attributeFilter: ['aria-valuenow'] });
    });
    const t0 = Date.now();
    await page.click('#build-kit');
    // while the worker builds, the page must stay responsive and the progress bar must move
    const lag = [], seen = new Set();
    while (true) {
      const s = Date.now();
      const h = await page.evaluate(() => ({ state: window.__icomp.state, p: window.__icomp.progress, activity: window.__icomp.activity }));
      if (h.activity === 'building kit') lag.push(Date.now() - s);     // not the kit opening that follows
      if (h.p) seen.add(`${h.p.stage}:${h.p.fraction.toFixed(2)}`);
      if (h.state !== 'building') break;
      if (Date.now() - t0 > BUILD_TIMEOUT) break;
      await page.waitForTimeout(100);
    }
    const st = await page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error, buildMs: window.__icomp.buildMs }));
    t.metrics.buildWallMs = Date.now() - t0;
    t.metrics.buildMs = st.buildMs;
    t.metrics.warmState = await page.evaluate(() => window.__icomp.warm);
    t.ok('kit builds in the worker', st.state === 'ready', st);
    t.ok('progress was reported', seen.size >= 2, [...seen].slice(0, 12));
    const bar = await page.evaluate(() => window.__bar);
    const stagesNamed = [...new Set(bar.map((b) => b.label.match(/^(.+?) · stage \d+ of 7 — /)?.[1]).filter(Boolean))];
    t.metrics.progressBar = { values: bar.length, stages: stagesNamed };
    t.ok('one progress bar for the whole build: it never goes back (no restart at each stage), names the stage ("Contours · stage 2 of 7 — 25% · 1.2 s") and reaches 100',
      bar.length > 3 && bar.every((b, i) => !i || b.value >= bar[i - 1].value) && bar.at(-1).value === 100 && stagesNamed.length >= 5 &&
      bar.filter((b) => / · stage /.test(b.label)).every((b) => new RegExp(`— ${b.value}% · `).test(b.label)), { stagesNamed, first: bar.slice(0, 8), last: bar.slice(-4) });
    lag.sort((a, b) => a - b);
    t.metrics.evalLagMs = { samples: lag.length, median: lag[lag.length >> 1], max: lag.at(-1) };
    t.ok('page stays responsive during the build (eval round trip < 1 s)', lag.length > 0 && lag.at(-1) < 1000, t.metrics.evalLagMs);
    if (st.state !== 'ready') return;
    await shot(page, t, 'build_example-built');
    // icomp's GLBs carry no normals and no material: the viewer gives them creased normals and a
    // grey non-metallic material, so no face of the default view renders black. The control: the
    // same view with glTF's default material (white, metalness 1) has black pixels, and the check sees them.
    await page.evaluate(() => document.activeElement?.blur());
    const shade = await blackPixels(page);
    const metallic = await page.evaluate(() => {
      const v = window.__icomp.viewer, kinds = new Set();
      for (const p of v.placements) for (const x of v.entries.get(p.component).meshes) kinds.add(`${x.mesh.material.type} metalness ${x.mesh.material.metalness} roughness ${x.mesh.material.roughness} normals ${!!x.mesh.geometry.attributes.normal}`);
      return [...kinds];
    });
    await page.evaluate(() => {
      const v = window.__icomp.viewer, base = v.entries.values().next().value.meshes[0].base, gltfDefault = base.clone();
      gltfDefault.color.set(0xffffff); gltfDefault.metalness = 1; gltfDefault.roughness = 1;
      for (const p of v.placements) for (const x of v.entries.get(p.component).meshes) x.mesh.material = gltfDefault;
      v.render();
      window.__gltfDefault = gltfDefault;
    });
    const control = await blackPixels(page);
    await page.evaluate(() => { const v = window.__icomp.viewer; v.setSeams(v.seamsOn); window.__gltfDefault.dispose(); });
    t.metrics.blackPixels = { shown: shade, gltfDefaultMaterial: control, materials: metallic };
    t.ok('the default view of a kit icomp built has no black pixel inside the model\'s silhouette (every part non-metallic, roughness 0.6, with normals)',
      shade.silhouette > 0.03 && shade.black === 0 && metallic.every((k) => /^MeshStandardMaterial metalness 0 roughness 0.6 normals true$/.test(k)), t.metrics.blackPixels);
    // (the test double's kit, the hand-made fixture, has flat boxes whose faces in view all face a light)
    if (!MOCK) t.ok('control: with glTF\'s default material (metalness 1) the same view has black pixels', control.black > 100, control);
    const h = await page.evaluate(() => window.__icomp);
    // the slot controls are named in words: "Previous back-left leg", not "Previous leg.back_left"
    const labels = await page.evaluate(() => [...document.querySelectorAll('.slot')].map((row) => ({
      slot: row.dataset.testid, select: row.querySelector('select').getAttribute('aria-label'),
      prev: row.querySelector('[data-testid^="slot-prev-"]').getAttribute('aria-label'), next: row.querySelector('[data-testid^="slot-next-"]').getAttribute('aria-label') })));
    const instanced = h.slots.filter((s) => s.name.includes('.'));   // none in the test double's fixture kit (--mock)
    t.ok('slot controls have labels in words: no "." or "_" from slot names; "Previous <words>", "Next <words>", "Component for the <words>"',
      labels.length === h.slots.length && (instanced.length > 0 || MOCK) && labels.every((l) => /^Previous [a-z0-9 -]+$/i.test(l.prev) && l.next === l.prev.replace(/^Previous/, 'Next') &&
        l.select === `Component for the ${l.prev.slice(9)}`), { instanced: instanced.map((s) => s.name), labels });
    const multi = h.slots.filter((s) => s.options.length > 1);
    t.ok('at least two slots offer a choice', multi.length >= 2, h.slots.map((s) => `${s.name}:${s.options.length}`));
    const swaps = [];
    for (const s of multi.slice(0, 2)) swaps.push(await changeSlot(page, s.name, s.options.find((o) => o !== s.selected)));
    t.metrics.slotChange = swaps;
    t.ok('slot change re-renders within 100 ms (in-page swap+render)', swaps.every((x) => x.swapMs < 100), swaps.map((x) => x.swapMs));
    const cov = await coverage(page);
    t.ok('canvas centre shows the chimera', cov.fraction > 0.03, cov);
    await shot(page, t, 'build_example-changed');
    const glb = await downloadFrom(page, '#export-glb');
    const v = await validateGlb(glb.bytes, glb.name);
    const gj = glbJson(glb.bytes);
    const slotColours = gj.materials?.map((m) => m.pbrMetallicRoughness?.baseColorFactor?.map((x) => x.toFixed(3)).join(' '));
    t.ok('exported GLB validates with 0 errors and 0 warnings', v.errors === 0 && v.warnings === 0, v);
    t.ok('exported GLB: every primitive has NORMAL, every material metallicFactor 0 (roughness 0.6), one colour per slot',
      gj.meshes.every((m) => m.primitives.every((p) => p.attributes.NORMAL !== undefined)) &&
      gj.materials.every((m) => m.pbrMetallicRoughness?.metallicFactor === 0 && Math.abs(m.pbrMetallicRoughness.roughnessFactor - 0.6) < 1e-6) &&
      gj.materials.map((m) => m.name).sort().join() === h.slots.map((s) => s.name).sort().join() && new Set(slotColours).size === Math.min(h.slots.length, 12),
      { materials: gj.materials, meshes: gj.meshes.map((m) => m.primitives.map((p) => Object.keys(p.attributes))) });
    // the archives of a kit icomp built (its own STL and 3MF writers)
    const kitFiles = await page.evaluate(() => window.__icomp.kit.files);
    const t1 = Date.now();
    const parts = await downloadFrom(page, '#export-components');
    t.metrics.partsZip = { ms: Date.now() - t1, bytes: parts.bytes.length };
    archiveOpensInTools(t, parts, kitFiles.filter((n) => /^components\/.*\.(stl|3mf)$/.test(n)));
    const kitZip = await downloadFrom(page, '#export-kit');
    archiveOpensInTools(t, kitZip, kitFiles);
  },

  async bad_upload(page, t) {
    await page.waitForFunction(() => window.__icomp.wasm !== 'loading', null, { timeout: 60000 });
    if (!t.ok('wasm module loads in the worker', (await page.evaluate(() => window.__icomp.wasm)) === 'ready')) return;
    const banner = () => page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error, notice: window.__icomp.notice,
      shown: !document.getElementById('banner').hidden, text: document.getElementById('banner-text').textContent, inputs: window.__icomp.inputs }));
    // the example's fields: a value outside the field's own limits is refused with a message, not clamped
    for (const [id, value, re] of [['#example-count', '0', /^Meshes must be a whole number from 2 to 12, not 0\.$/], ['#example-count', '50', /^Meshes must be a whole number from 2 to 12, not 50\.$/],
                                   ['#example-seed', '-1', /^Seed must be a whole number from 0 to 4294967295, not -1\.$/], ['#example-seed', '1.5', /^Seed must be a whole number from 0 to 4294967295, not 1\.5\.$/]]) {
      await page.fill(id, value);
      await page.click('#load-example');
      await page.waitForFunction(() => window.__icomp.state === 'error' || window.__icomp.inputs.length, null, { timeout: 30000 });
      const b = await banner();
      const field = await page.evaluate((id) => ({ value: document.querySelector(id).value, invalid: document.querySelector(id).getAttribute('aria-invalid'),
        focused: document.activeElement === document.querySelector(id) }), id);
      t.ok(`${id} = ${value}: refused with a message naming the field and its limits; the value stays, the field is marked and focused, no example made`,
        b.state === 'error' && b.shown && re.test(b.text) && field.value === value && field.invalid === 'true' && field.focused && b.inputs.length === 0, { b, field });
      await page.click('#banner-close');
      await page.fill(id, id === '#example-count' ? '2' : '1');
    }
    const dir = join(OUT, 'bad-upload');
    mkdirSync(dir, { recursive: true });
    // a PNG renamed .off: named as a binary file, its bytes never shown; the build refuses it before the engine sees it
    writeFileSync(join(dir, 'picture.off'), await page.screenshot());
    await page.setInputFiles('#mesh-files', join(dir, 'picture.off'));
    await page.waitForFunction(() => window.__icomp.inputs.length === 1, null, { timeout: 10000 });
    let b = await banner();
    const said = 'picture.off: a binary file (a PNG image), not an OFF text file';
    t.metrics.binaryMessage = b.text;
    t.ok('a PNG renamed .off is reported at once as "a binary file (a PNG image), not an OFF text file", without its bytes',
      b.state === 'error' && b.text === said && b.inputs[0].binary === said && /^picture\.off: is a binary file \(a PNG image\)/.test(b.inputs[0].parseError) &&
      !/[\ufffd\u0000-\u0008]|PNG\r/.test(b.text + b.inputs[0].parseError) && b.inputs[0].engineError === null, b);
    await page.click('#banner-close');
    const buildButton = () => page.evaluate(() => ({ disabled: document.getElementById('build-kit').disabled, title: document.getElementById('build-kit').title }));
    let build = await buildButton();
    t.ok('Build is disabled while it is listed, its tooltip saying why in the same words (the engine never reads it)',
      build.disabled && build.title === `Remove what icomp cannot read first:\n${said}` && (await page.evaluate(() => window.__icomp.lastBuildOptions)) === null, build);
    await page.click('[aria-label="Remove picture.off"]');
    // a tetrahedron whose last face names vertex 7 of 4
    writeFileSync(join(dir, 'bad.off'), 'OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 7\n');
    writeFileSync(join(dir, 'bad_labels.txt'), 'torso\n1 2\nhead\n3 4\n');
    await page.setInputFiles('#mesh-files', [join(dir, 'bad.off'), join(dir, 'bad_labels.txt')]);
    await page.waitForFunction(() => window.__icomp.inputs.length === 2, null, { timeout: 10000 });
    const inputs = await page.evaluate(() => window.__icomp.inputs);
    t.ok('upload is listed (preview reports the bad index)', inputs.length === 2 && /vertex 7/.test(inputs[0].parseError ?? ''), inputs);
    await page.waitForFunction(() => window.__icomp.state === 'error', null, { timeout: 30000 }).catch(() => {});
    const early = await page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error }));
    t.metrics.uploadMessage = early.error;
    t.ok('icomp\'s reader rejects the file right after the upload, naming it by its name, not its staged path (/input-N/)',
      early.state === 'error' && /^bad\.off:(10:)? face 3/.test(early.error ?? '') && !/input-\d/.test(early.error), early);
    await page.click('#banner-close');
    build = await buildButton();
    t.ok('Build is disabled while bad.off is listed, the tooltip giving icomp\'s message', build.disabled && build.title === `Remove what icomp cannot read first:\n${early.error}`, build);
    await page.click('[aria-label="Remove bad.off"]');
    await page.click('[aria-label="Remove bad_labels.txt"]');

    // a mesh without labels is reported when it is added (icomp inspect of the inputs), and again by the build
    writeFileSync(join(dir, 'lonely.off'), 'OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n');
    writeFileSync(join(dir, 'lonely_labels.txt'), 'torso\n1 2\nhead\n3 4\n');
    await page.setInputFiles('#mesh-files', join(dir, 'lonely.off'));
    await page.waitForFunction(() => window.__icomp.inputs[0]?.noLabels || window.__icomp.inspect, null, { timeout: 30000 }).catch(() => {});
    const noLabels = 'lonely.off: no face labels: expected lonely_labels.txt or lonely.seg next to it';
    b = await banner();
    const meta = await page.textContent('[data-testid="input-lonely_off"] .file-meta');
    t.metrics.noLabelsMessage = b.notice;
    t.ok(`a mesh without labels is reported as soon as it is added: "${noLabels}" (a notice, the list says "no labels"); Build stays enabled`,
      b.notice === noLabels && b.inputs[0].noLabels === noLabels && meta === 'no labels' && !(await buildButton()).disabled, { b, meta });
    await page.click('#banner-close');
    await page.click('#build-kit');
    const st = await waitState(page, ['error', 'ready'], 120000);
    const text = await page.textContent('[data-testid="error-text"]');
    t.metrics.errorMessage = text;
    t.ok('building it fails with an error banner from the engine, naming the file by its name, not its staged path', st.state === 'error' &&
      (await page.isVisible('[data-testid="error-banner"]')) && text.includes(noLabels) && !/input-\d/.test(text), { st, text });
    t.ok('page is not blank (header, sidebar, view visible)', (await page.isVisible('.app-header')) && (await page.isVisible('#build-card')) && (await page.isVisible('#view')));
    await shot(page, t, 'bad_upload-error');
    await page.setInputFiles('#mesh-files', join(dir, 'lonely_labels.txt'));
    await page.waitForFunction(() => window.__icomp.inputs.length === 2 && !window.__icomp.inputs[0].noLabels, null, { timeout: 30000 }).catch(() => {});
    const labelled = await page.evaluate(() => ({ inputs: window.__icomp.inputs.map((i) => [i.name, i.noLabels]), meta: document.querySelector('[data-testid="input-lonely_off"] .file-meta').textContent }));
    t.ok('adding lonely_labels.txt clears it', labelled.inputs.every(([, x]) => !x) && labelled.meta !== 'no labels', labelled);

    // while a build runs the input list is locked; a kit built from files without a manifest is not named "input-N"
    await page.click('#banner-close');
    await page.click('#clear-inputs');
    await page.click('#load-example');
    await page.waitForFunction(() => window.__icomp.inputs.some((i) => i.name === 'collection.json'), null, { timeout: 120000 });
    await page.click('[aria-label="Remove collection.json"]');
    const listed = (await banner()).inputs.map((i) => i.name);
    await page.click('#build-kit');
    await page.waitForFunction(() => window.__icomp.state === 'building' && window.__icomp.progress, null, { timeout: 60000, polling: 20 });
    const locked = await page.evaluate(() => {
      const buttons = [...document.querySelectorAll('#input-list button')];
      buttons.find((x) => x.getAttribute('aria-label')?.startsWith('Remove'))?.click();   // a disabled button ignores the click
      return { buttons: buttons.length, enabled: buttons.filter((x) => !x.disabled).map((x) => x.getAttribute('aria-label')), fileInput: document.getElementById('mesh-files').disabled,
               clear: document.getElementById('clear-inputs').hidden, add: document.getElementById('add-meshes').getAttribute('aria-disabled'), inputs: window.__icomp.inputs.length };
    });
    await page.evaluate(() => {
      const dt = new DataTransfer();
      dt.items.add(new File(['OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n'], 'extra.off'));
      document.getElementById('viewport').dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
    });
    await page.waitForFunction(() => window.__icomp.notice || window.__icomp.state !== 'building', null, { timeout: 10000 });
    const during = await banner();
    t.ok('during a build the input list is locked: no remove or paint button works, no file input, no Clear, a dropped mesh is refused with a notice naming it',
      locked.buttons > 0 && !locked.enabled.length && locked.fileInput && locked.clear && locked.add === 'true' && locked.inputs === listed.length &&
      during.state === 'building' && /^extra\.off not added: add it once the build is done or cancelled\.$/.test(during.notice ?? '') && during.inputs.length === listed.length, { locked, during, listed });
    const built = await waitState(page, ['ready', 'error'], BUILD_TIMEOUT);
    const kitName = await page.textContent('[data-testid="kit-name"]');
    t.ok('the kit built from files without a manifest is named for what it is, not after the staging folder', built.state === 'ready' && !/input-\d/.test(kitName) &&
      kitName === `${MOCK ? 'fixture · ' : ''}Kit built in the browser (2 meshes)`, { built, kitName });
    t.ok('after the build the input list is unlocked', await page.evaluate(() => [...document.querySelectorAll('#input-list button')].every((x) => !x.disabled) && !document.getElementById('mesh-files').disabled));
  },

  async paint(page, t) {
    await page.waitForFunction(() => window.__icomp.wasm !== 'loading', null, { timeout: 60000 });
    if (!t.ok('wasm module loads in the worker', (await page.evaluate(() => window.__icomp.wasm)) === 'ready')) return;
    await page.click('#load-example');
    await page.waitForFunction(() => window.__icomp.inputs.some((i) => i.vertices), null, { timeout: 120000 });
    const target = (await page.evaluate(() => window.__icomp.inputs)).find((i) => i.vertices);
    const slug = target.name.replace(/[^A-Za-z0-9_-]+/g, '_');
    await page.click(`[data-testid="paint-${slug}"]`);
    t.ok('paint mode opens on the mesh', await page.isVisible('[data-testid="paint-bar"]'));
    const box = await page.locator('#view').boundingBox();
    const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
    await page.mouse.move(cx - 40, cy);
    await page.mouse.down();
    for (let i = 0; i <= 10; ++i) await page.mouse.move(cx - 40 + 8 * i, cy + 2 * i);
    await page.mouse.up();
    const painted = await page.evaluate(() => window.__icomp.paint.painted);
    t.ok('dragging over the mesh paints vertices', painted > 0, painted);
    await shot(page, t, 'paint-mode');
    // the legend: the weight scale 0..20 with words, the brush's weight (10) marked half way
    const legend = await page.evaluate(() => {
      const l = document.querySelector('[data-testid="paint-legend"]'), ramp = document.getElementById('paint-ramp').getBoundingClientRect();
      const marker = document.getElementById('paint-marker').getBoundingClientRect();
      return { visible: !!l && l.getClientRects().length > 0, label: l?.getAttribute('aria-label'), ticks: [...l.querySelectorAll('.tick')].map((x) => x.textContent).join(),
               words: l.querySelector('.paint-legend-words')?.textContent, title: l.querySelector('.paint-legend-title')?.textContent, gradient: getComputedStyle(document.getElementById('paint-ramp')).backgroundImage.slice(0, 40),
               markerAt: (marker.left + marker.width / 2 - ramp.left) / ramp.width };
    });
    t.ok('paint legend shows the weight scale 0–20 (ticks, words, a gradient) and the brush weight 10 at its middle',
      legend.visible && legend.ticks === '0,1,5,10,15,20' && /free to change.*keeps its shape/.test(legend.words) && /1 = default/.test(legend.title) && /^linear-gradient/.test(legend.gradient) &&
      /Weight scale/.test(legend.label) && Math.abs(legend.markerAt - 0.5) < 0.02, legend);
    // undo / redo of strokes: Ctrl+Z, Ctrl+Shift+Z, Ctrl+Y and the paint bar's buttons
    const paintState = () => page.evaluate(() => ({ painted: window.__icomp.paint.painted, strokes: window.__icomp.paint.strokes,
      undo: document.getElementById('paint-undo').disabled, redo: document.getElementById('paint-redo').disabled,
      listed: window.__icomp.inputs.find((i) => i.name === window.__icomp.paint.mesh)?.painted }));
    await page.mouse.move(cx + 60, cy - 30);
    await page.mouse.down();
    for (let i = 0; i <= 6; ++i) await page.mouse.move(cx + 60 + 5 * i, cy - 30 + 3 * i);
    await page.mouse.up();
    const two = await paintState();
    t.ok('a second stroke paints more vertices; two strokes to undo', two.painted > painted && two.strokes?.undo === 2 && !two.undo && two.redo, two);
    await page.keyboard.press('Control+z');
    let ps = await paintState();
    t.ok('Ctrl+Z undoes the second stroke only (back to the first stroke\'s vertices)', ps.painted === painted && ps.strokes.undo === 1 && ps.strokes.redo === 1, ps);
    await page.keyboard.press('Control+z');
    ps = await paintState();
    t.ok('Ctrl+Z again: no weight painted, the mesh no longer listed as painted', ps.painted === 0 && !ps.listed && ps.undo && ps.strokes.redo === 2, ps);
    await page.keyboard.press('Control+Shift+z');
    await page.keyboard.press('Control+y');
    ps = await paintState();
    t.ok('Ctrl+Shift+Z and Ctrl+Y redo both strokes', ps.painted === two.painted && ps.listed && ps.redo && ps.strokes.undo === 2, ps);
    await page.click('#paint-fill');
    const filled = await paintState();
    await page.click('[data-testid="paint-undo"]');
    ps = await paintState();
    t.ok('Fill paints every vertex, and the Undo button takes it back to the two strokes', filled.painted === target.vertices && ps.painted === two.painted, { filled, ps });
    await page.click('[data-testid="paint-redo"]');
    const redone = await paintState();
    await page.click('[data-testid="paint-undo"]');
    t.ok('the Redo button re-applies the fill (undone again after)', redone.painted === target.vertices && (await paintState()).painted === two.painted, redone);
    await page.click('[data-testid="paint-done"]');
    t.ok('mesh is marked painted', (await page.evaluate(() => window.__icomp.inputs)).find((i) => i.name === target.name).painted);
    await page.click('#build-kit');
    const opts = await page.evaluate(() => window.__icomp.lastBuildOptions);
    const key = target.name.replace(/\.[^.]+$/, '');
    t.ok('buildKit gets {"weights": {<mesh stem>: one float per vertex}}', opts.weights[key] === target.vertices, { opts, vertices: target.vertices });
    const st = await waitState(page, ['ready', 'error'], BUILD_TIMEOUT);
    t.ok('kit builds with the painted weights', st.state === 'ready', st);
  },

  // Stands / tips over, interfering parts marked and listed, the Random filter and the print plate,
  // all from the engine's KitSession in the worker, against the native CLI on the same kit.
  async chimera_checks(page, t) {
    if (MOCK) return chimeraChecksMock(page, t);
    const kit = chimeraKit(t);
    await page.goto(`${BASE}/web/index.html?kit=/out/chimera-kit/kit/`);
    const st = await waitState(page, ['ready', 'error'], 120000);
    if (!t.ok('the CLI-built kit opens from ?kit=', st.state === 'ready', st)) return;
    await page.waitForFunction(() => ['ready', 'failed'].includes(window.__icomp.session), null, { timeout: 120000 });
    const session = await page.evaluate(() => ({ session: window.__icomp.session, error: window.__icomp.sessionError, ms: window.__icomp.sessionMs }));
    t.metrics.sessionMs = session.ms;
    if (!t.ok('a KitSession is made in the worker once every GLB is here', session.session === 'ready', session)) return;
    const first = await chimeraShown(page, null);
    t.ok('the opening pick gets its report without any change of pick', first.hook.status === 'done' && first.shown, first.hook);

    // a few picks: the CLI's random seeds, until two stand and two tip over
    const picks = [];
    for (let seed = 0; seed < 30 && (picks.filter((p) => p.r.stability.stands).length < 2 || picks.filter((p) => !p.r.stability.stands).length < 2); ++seed) {
      const r = cliAssemble(kit.dir, seed);
      if (r.interference.some((o) => o.interferes)) continue;
      if (picks.filter((p) => p.r.stability.stands === r.stability.stands).length < 2) picks.push({ seed, r });
    }
    const latency = [];
    for (const { seed, r } of picks) {
      const c = await chimeraShown(page, r.pick);
      latency.push(c.hook.ms);
      t.ok(`seed ${seed}: the page's stability equals icomp assemble --json's (stands ${r.stability.stands}, margin ${r.stability.margin_mm.toFixed(3)} mm, to 1e-6)`,
        c.hook.status === 'done' && c.hook.stands === r.stability.stands && Math.abs(c.hook.marginMm - r.stability.margin_mm) <= 1e-6 &&
        c.hook.tipsSide === r.stability.tips_side && Math.abs(c.hook.tiltDeg - r.stability.tilt_deg) <= 1e-6, { page: c.hook, cli: r.stability });
      t.ok(`seed ${seed}: the card shows "${expectedLine(r.stability)}", no pair listed, nothing marked`,
        c.shown && c.line === expectedLine(r.stability) && c.verdict === (r.stability.stands ? 'stands' : 'tips') && !c.items.length && !redSlots(c).length, c);
    }
    t.metrics.reportMs = latency;
    t.ok('both verdicts were tried (2 picks that stand, 2 that tip over)', picks.filter((p) => p.r.stability.stands).length === 2 && picks.filter((p) => !p.r.stability.stands).length === 2,
      picks.map((p) => ({ seed: p.seed, stands: p.r.stability.stands })));
    await shot(page, t, 'chimera_checks-stands');

    // the pick with a part sunk into its neighbour
    const r = cliAssemble(kit.dir, kit.interfering), pairs = r.interference.filter((o) => o.interferes);
    const slotOfId = (id) => kit.manifest.components.find((c) => c.id === id).slot;
    const words = (name) => { const d = name.lastIndexOf('.'); return d > 0 ? `${name.slice(d + 1).replace(/_/g, '-')} ${name.slice(0, d)}` : name.replace(/_/g, ' '); };
    const cap = (x) => x.charAt(0).toUpperCase() + x.slice(1);
    const expectedItems = pairs.map((o) => `${cap(words(slotOfId(o.a)))} and ${words(slotOfId(o.b))} pass through each other: ${o.volume_mm3.toFixed(1)} mm³`);
    const expectedRed = [...new Set(pairs.flatMap((o) => [slotOfId(o.a), slotOfId(o.b)]))].sort();
    let c = await chimeraShown(page, kit.interfering);
    t.ok(`the interfering pick: the page lists icomp's ${pairs.length} interfering pair(s) (${expectedItems.join('; ')}) in words, volumes as the CLI's`,
      c.items.join('|') === expectedItems.join('|') && c.hook.interference.length === pairs.length &&
      c.hook.interference.every((p, i) => p.a === pairs[i].a && p.b === pairs[i].b && Math.abs(p.volumeMm3 - pairs[i].volume_mm3) <= 1e-6), { page: c.items, hook: c.hook.interference, cli: pairs });
    t.ok(`exactly those parts are marked red in the view (${expectedRed.join(', ')}) and in the hook`,
      redSlots(c).join() === expectedRed.join() && [...c.hook.marked].sort().join() === expectedRed.join(), { red: redSlots(c), marked: c.hook.marked, glow: c.glow });
    t.ok('... and its stability is the CLI\'s too', c.hook.stands === r.stability.stands && Math.abs(c.hook.marginMm - r.stability.margin_mm) <= 1e-6, { page: c.hook, cli: r.stability });
    await shot(page, t, 'chimera_checks-interference');
    // the marks go with the pick; a stale answer never overwrites a newer pick's
    const standing = picks.find((p) => p.r.stability.stands).r.pick;
    await page.evaluate(({ a, b }) => {
      const hash = (p) => `#pick=${Object.entries(p).map(([s, m]) => `${encodeURIComponent(s)}:${encodeURIComponent(m)}`).join(',')}`;
      location.hash = hash(a);
      setTimeout(() => { location.hash = hash(b); }, 400);     // while a's report is being made
    }, { a: picks.find((p) => !p.r.stability.stands).r.pick, b: standing });
    await page.waitForTimeout(450);
    c = await chimeraShown(page, standing);
    await page.waitForTimeout(800);
    const later = await chimeraShown(page, standing);
    t.ok('two quick picks: the card ends on the second\'s report (the first\'s answer dropped), and the marks of the interfering pick are gone',
      later.hook.stands === true && pickKey(later.hook.pick) === pickKey(standing) && later.line === c.line && !redSlots(later).length && !later.items.length, { c: c.hook, later: later.hook });

    // Random with "Only picks that stand and fit": each pick it draws, the CLI confirms
    await page.check('#random-fit');
    const drawn = [];
    for (let k = 0; k < 3; ++k) {
      const before = await page.evaluate(() => window.__icomp.pickHash);
      await page.click('#random');
      await page.waitForFunction(() => window.__icomp.randomFit && window.__icomp.randomFit.status !== 'searching', null, { timeout: 600000, polling: 200 });
      const rf = await page.evaluate(() => window.__icomp.randomFit);
      if (!rf.found) { drawn.push({ rf, cli: null }); continue; }
      const shown = await chimeraShown(page, rf.pick);
      const cr = cliAssemble(kit.dir, rf.pick);
      drawn.push({ rf: { seed: rf.seed, tries: rf.tries, ms: rf.ms }, before, pick: rf.pick, page: { stands: shown.hook.stands, marginMm: shown.hook.marginMm, pairs: shown.hook.interference.length },
                   cli: { stands: cr.stability.stands, marginMm: cr.stability.margin_mm, interfering: cr.interference.filter((o) => o.interferes).length } });
    }
    t.metrics.randomFit = drawn;
    t.ok('Random, filtered: 3 picks drawn, each of which icomp assemble confirms stands and has no interfering pair (and the page shows it so)',
      drawn.every((d) => d.cli && d.cli.stands && d.cli.interfering === 0 && d.page.stands && d.page.pairs === 0 && Math.abs(d.page.marginMm - d.cli.marginMm) <= 1e-6), drawn);
    await page.click('#undo');
    t.ok('a filtered Random is undone like any pick', (await page.evaluate(() => window.__icomp.pickHash)) === drawn.at(-1).before, drawn.at(-1).before);
    await page.uncheck('#random-fit');

    // the print plate of the chimera on screen, and of every component
    await chimeraShown(page, kit.interfering);
    await page.fill('#plate-bed-x', '0');
    await page.click('#export-plate');
    const refused = await page.evaluate(() => ({ error: window.__icomp.error, invalid: document.getElementById('plate-bed-x').getAttribute('aria-invalid'), download: window.__icomp.lastDownload }));
    t.ok('a bed width of 0 is refused with a message naming the field and its range; nothing downloads',
      /^Bed width must be a number from 1 to 100000 mm, not 0\.$/.test(refused.error ?? '') && refused.invalid === 'true' && refused.download === null, refused);
    await page.click('#banner-close');
    await page.fill('#plate-bed-x', '220');
    await page.fill('#plate-gap', '1001');
    await page.click('#export-plate');
    const gapRefused = await page.evaluate(() => window.__icomp.error);
    t.ok('a gap of 1001 is refused: "Gap must be a number from 0 to 1000 mm, not 1001."', gapRefused === 'Gap must be a number from 0 to 1000 mm, not 1001.', gapRefused);
    await page.click('#banner-close');
    await page.fill('#plate-bed-x', '200');
    await page.fill('#plate-bed-y', '180');
    await page.fill('#plate-gap', '4');
    const parts = Object.keys(kit.interfering).length;
    const plate = await downloadFrom(page, '#export-plate');
    const plateHook = await page.evaluate(() => window.__icomp.plate);
    t.metrics.plate = plateHook;
    const check = spawnSync('python3', [join(REPO, 'tests', 'cli', 'check_plate_3mf.py'), join(OUT, plate.name), kit.dir, '200', '180', '4', String(parts)], { encoding: 'utf8', timeout: 120000 });
    t.ok(`Print plate (.3mf) downloads ${kit.manifest.name}-plate.3mf; check_plate_3mf.py (Python zipfile + ElementTree) accepts it: ${parts} parts on 200 × 180 mm beds, 4 mm apart`,
      plate.name === `${kit.manifest.name}-plate.3mf` && check.status === 0 && pickKey(plateHook.pick) === pickKey(kit.interfering), { name: plate.name, status: check.status, out: (check.stdout + check.stderr).slice(-600) });
    await page.fill('#plate-bed-x', '220');
    await page.fill('#plate-bed-y', '220');
    await page.fill('#plate-gap', '3');
    const all = await downloadFrom(page, '#export-plate-all');
    const checkAll = spawnSync('python3', [join(REPO, 'tests', 'cli', 'check_plate_3mf.py'), join(OUT, all.name), kit.dir, '220', '220', '3', String(kit.manifest.components.length)], { encoding: 'utf8', timeout: 120000 });
    t.ok(`Every component downloads ${kit.manifest.name}-all-plate.3mf, which check_plate_3mf.py accepts with the kit's ${kit.manifest.components.length} parts on 220 × 220 mm beds, 3 mm apart`,
      all.name === `${kit.manifest.name}-all-plate.3mf` && checkAll.status === 0, { name: all.name, status: checkAll.status, out: (checkAll.stdout + checkAll.stderr).slice(-600) });
    const pageState = await page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error }));
    t.ok('the page ends ready, without an error', pageState.state === 'ready' && !pageState.error, pageState);
  },

  async cancel(page, t) {
    await page.waitForFunction(() => window.__icomp.wasm !== 'loading', null, { timeout: 60000 });
    if (!t.ok('wasm module loads in the worker', (await page.evaluate(() => window.__icomp.wasm)) === 'ready')) return;
    await page.click('#load-example');
    await page.waitForFunction(() => window.__icomp.inputs.some((i) => i.kind === 'mesh'), null, { timeout: 120000 });
    await page.click('#build-kit');
    await page.waitForFunction(() => window.__icomp.progress || window.__icomp.state !== 'building', null, { timeout: 120000, polling: 20 });
    const t0 = Date.now();
    await page.click('#cancel-build');
    await page.waitForFunction(() => window.__icomp.state !== 'building', null, { timeout: 10000 });
    t.metrics.cancelMs = Date.now() - t0;
    const h = await page.evaluate(() => ({ state: window.__icomp.state, error: window.__icomp.error, label: document.getElementById('progress-label').textContent }));
    t.ok('cancel stops the build without an error banner', h.state === 'idle' && !h.error && /Cancelled/.test(h.label), h);
    await page.waitForFunction(() => window.__icomp.wasm === 'ready', null, { timeout: 60000 });
    await page.click('#build-kit');
    const st = await waitState(page, ['ready', 'error'], BUILD_TIMEOUT);
    t.ok('the engine builds again after a cancel', st.state === 'ready', st);
  },
};

// ------------------------------------------------------------------ run
const mounts = [...defaultMounts(WASM_DIR), ['/tests/browser/', HERE], ['/out/', OUT]];
const server = createIcompServer(mounts);
const BASE = await listen(server, 0);
const pageUrl = `${BASE}/web/index.html${MOCK ? '?wasm=/tests/browser/mock_wasm/icomp.mjs' : ''}`;
const profile = mkdtempSync(join(tmpdir(), 'icomp-chromium-'));
const args = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
              '--disable-background-networking', '--disable-component-update', '--disable-sync'];
const results = [];
let ctx;
try {
  ctx = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium', headless: true, args, viewport: { width: 1280, height: 800 }, acceptDownloads: true,
  });
  for (const name of selected) {
    if (!runnable.includes(name)) { results.push({ test: name, skipped: true, reason: name === 'chimera_checks' && wasmBuilt ? `no native icomp at ${CLI}` : 'wasm module not built' }); continue; }
    const t = new Check(), logs = [];
    const page = await ctx.newPage();
    await page.setViewportSize({ width: 1280, height: 800 });
    page.on('console', (m) => { if (!/GPU stall due to ReadPixels/.test(m.text())) logs.push(`[${m.type()}] ${m.text()}`); });
    page.on('pageerror', (e) => logs.push(`[pageerror] ${e.message}`));
    const t0 = Date.now();
    try {
      await page.goto(pageUrl);
      await page.waitForFunction(() => window.__icomp?.pageReady, null, { timeout: 30000 });
      await suite[name](page, t);
    } catch (e) {
      t.ok('test ran to completion', false, String(e?.stack ?? e).split('\n').slice(0, 4).join(' | '));
      try { await shot(page, t, `${name}-failure`); } catch { /* page may be gone */ }
    }
    t.ok('no uncaught page errors', !logs.some((l) => l.startsWith('[pageerror]')), logs.filter((l) => l.startsWith('[pageerror]')));
    results.push({ test: name, ok: t.passed, seconds: (Date.now() - t0) / 1000, checks: t.checks, metrics: t.metrics, screenshots: t.screenshots, logs: logs.slice(-30) });
    await page.close();
  }
} finally {
  await ctx?.close();
  rmSync(profile, { recursive: true, force: true });
  server.close();
}
const ran = results.filter((r) => !r.skipped);
const summary = { url: pageUrl, mock: MOCK, wasmDir: WASM_DIR, out: OUT, ok: ran.every((r) => r.ok), results };
console.log(JSON.stringify(summary, null, 1));
process.exitCode = summary.ok ? 0 : 1;
