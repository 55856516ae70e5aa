// The configurator page: opens kits (folder, files, zip, drag and drop), builds kits in a Web
// Worker running the icomp wasm module, lets the user pick one component per slot, exports, and
// paints preservation weights. Test hooks: window.__icomp (state, error, slots, ...).
import { kitFileMap, kitFilePaths, parseKit, readKitManifest, combinations, randomAssemblingPick, firstAssemblingPick, seamGaps, seamConnectors, insertsSummary,
         printHeights, connectorText, mmText, CONNECTOR_KINDS, pickHash, pickFromHash, slotWords, lookupFile } from './lib/kit.js';
import { readZip, writeZip } from './lib/zip.js';
import { parseMesh, extensionOf, binaryFileProblem, MESH_EXTENSIONS } from './lib/meshparse.js';
import { isStagingName } from './lib/names.js';
import { BuildProgress, BUILD_STAGES, bytesText } from './lib/progress.js';
import { Viewer, SLOT_PALETTE, PAINT_MAX, paintRampCss } from './viewer.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const MODULE_URL = new URL(params.get('wasm') ?? '/wasm/icomp.mjs', location.href).href;

const hooks = window.__icomp = {
  state: 'idle', error: null, activity: null, wasm: 'loading', wasmMessage: null, version: null,
  slots: [], combinations: 0, kit: null, placements: [], problems: [], seamGaps: [], seamConnectors: [], inserts: null, print: null, lastSwap: null, renders: 0,
  inputs: [], paint: { active: false, mesh: null }, progress: null, lastBuildOptions: null, lastDownload: null,
  buildMs: null, warm: 'off', warmMs: null, kitsOpened: 0, pickHash: null, history: { undo: 0, redo: 0 }, notice: null, copiedLink: null,
  download: null, thumbnails: null, highlight: null, activeSlot: null, openTiming: null, wasmReadyMs: null,
  session: 'none', sessionMs: null, sessionError: null, chimera: { status: 'off' }, randomFit: null, plate: null,
};

const ui = {
  state: 'idle',
  kit: null, kitLabel: '', pick: [],
  remote: null,            // {root: URL, deferred: Set(path)}: a kit opened by URL, its files not fetched yet
  past: [], future: [],    // picks before and after the current one (undo / redo), for this kit
  // A pick named by the URL (#pick=…, on load or a hash the user changed) that waits for a kit.
  linkHash: /(^#|&)pick=/.test(location.hash) ? location.hash : null,
  inputs: [],              // {name, bytes, kind: 'mesh'|'labels'|'other', mesh, parseError, weights, strokes: {past, future}}
  heatAvailable: false,
};
const HISTORY_LIMIT = 200;
// The chimera's checks (stands / tips over, parts passing through each other) come from the
// engine's KitSession of the open kit (worker.js): kit is the kit it was made for, session a
// promise of its token; round numbers the pick asked about, so that an answer for an earlier pick
// is dropped; cached: the report randomFit already made for the pick it draws.
const checks = { kit: null, token: 0, session: null, timer: null, round: 0, cached: null };
const REPORT_DEBOUNCE_MS = 120;
const RANDOM_FIT_TRIES = 500;

// ---------------------------------------------------------------- state, banner, busy
function setState(s) {
  ui.state = s;
  hooks.state = s;
  document.body.dataset.state = s;
  const hasKit = !!ui.kit;
  document.body.classList.toggle('has-kit', hasKit);
  for (const id of ['random', 'toggle-seams', 'reset-view', 'copy-link', 'export-glb', 'export-stl', 'export-components', 'export-kit']) $(id).disabled = !hasKit || s === 'building';
  refreshCheckControls();
  refreshHistoryButtons();
  $('toggle-heat').disabled = !hasKit || !ui.heatAvailable || s === 'building';
  $('toggle-heat').title = hasKit && !ui.heatAvailable ? 'This kit carries no heat map (no vertex colours in its GLBs)' : '';
  refreshBuildButtons();
}

function showError(title, err) {
  const message = typeof err === 'string' ? err : (err?.message ?? String(err));
  $('banner').classList.remove('info');
  $('banner-title').textContent = title;
  $('banner-text').textContent = message;
  $('banner').hidden = false;
  hooks.error = message;
  setState('error');
  console.error(`${title}: ${message}`);
}

// A warning that leaves the page as it is (its state unchanged): the banner's yellow variant.
function showNotice(title, message) {
  $('banner').classList.add('info');
  $('banner-title').textContent = title;
  $('banner-text').textContent = message;
  $('banner').hidden = false;
  hooks.notice = message;
}

function clearError() {
  $('banner').hidden = true;
  hooks.error = null;
  hooks.notice = null;
  if (ui.state === 'error') setState(ui.kit ? 'ready' : 'idle');
}

function setBusy(text) {
  hooks.activity = text;
  $('busy-overlay').hidden = !text;
  $('busy-text').textContent = text ?? '';
}

function info(text) { $('info').textContent = text; }

// ---------------------------------------------------------------- viewer
let viewer = null;
try {
  viewer = new Viewer($('view'), $('viewport'));
} catch (e) {
  showError('The 3D view could not start', `WebGL is not available in this browser (${e?.message ?? e}). Kits can still be opened and exported.`);
}

// ---------------------------------------------------------------- engine (worker + wasm)
const engine = {
  worker: null, ready: false, nextId: 1, pending: new Map(),
  start() {
    this.ready = false;
    hooks.wasm = 'loading';
    checks.kit = checks.session = null;     // a new worker has no session yet (startSession on 'ready')
    hooks.session = 'none';
    this.worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    this.worker.onmessage = ({ data }) => this.onMessage(data);
    this.worker.onerror = (e) => {
      e.preventDefault?.();
      this.unavailable(`the worker failed: ${e.message || 'script error'}`);
    };
    // The worker warms the engine up while the page is idle (worker.js warmUp); ?warm=0 turns it
    // off, and it needs a SharedArrayBuffer (a cross-origin isolated page) to be stopped early.
    this.warm = params.get('warm') !== '0' && typeof SharedArrayBuffer === 'function' && self.crossOriginIsolated
      ? new SharedArrayBuffer(4) : null;
    hooks.warm = this.warm ? 'pending' : 'off';
    hooks.warmMs = null;
    this.worker.postMessage({ type: 'init', moduleUrl: MODULE_URL, warm: this.warm });
  },
  restart(reason) {
    this.worker?.terminate();
    for (const p of this.pending.values()) p.reject(new Error(reason));
    this.pending.clear();
    this.start();
  },
  unavailable(message) {
    this.ready = false;
    hooks.wasm = 'unavailable';
    hooks.wasmMessage = message;
    for (const p of this.pending.values()) p.reject(new Error(message));
    this.pending.clear();
    const pill = $('engine-status');
    pill.textContent = 'Engine: not built';
    pill.className = 'pill warn';
    pill.title = message;
    const note = $('engine-note');
    note.textContent = `Building kits here needs the WebAssembly engine — ${message} Opening kits works without it.`;
    note.hidden = false;
    refreshBuildButtons();
    refreshCheckControls();
    if (ui.kit) showChimera({ status: 'off', message });
  },
  onMessage(m) {
    if (m.type === 'ready') {
      this.ready = true;
      hooks.wasm = 'ready';
      hooks.wasmReadyMs = performance.now();
      hooks.version = m.version;
      const pill = $('engine-status');
      pill.textContent = `Engine ${m.version}`;
      pill.className = 'pill ok';
      pill.title = 'icomp WebAssembly module loaded in a worker';
      $('engine-note').hidden = true;
      refreshBuildButtons();
      startSession();
      return;
    }
    if (m.type === 'unavailable') { this.unavailable(m.message); return; }
    if (m.type === 'warm') { hooks.warm = m.state; hooks.warmMs = m.ms; return; }
    const p = this.pending.get(m.id);
    if (!p) return;
    if (m.type === 'progress') { p.onProgress?.(m.stage, m.fraction); return; }
    this.pending.delete(m.id);
    if (m.type === 'result') p.resolve(m);
    else p.reject(new Error(m.message));
  },
  request(type, payload, onProgress, transfer = []) {
    if (!this.ready) return Promise.reject(new Error(hooks.wasmMessage ?? 'the WebAssembly engine is still loading'));
    const id = this.nextId++;
    if (this.warm) Atomics.store(new Int32Array(this.warm), 0, 1);  // the user's work goes first
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onProgress });
      this.worker.postMessage({ type, id, ...payload }, transfer);
    });
  },
};
// A kit given by URL (?kit=) is shown first: the engine (the module's download and compilation,
// then its warm-up build) starts once the kit is open (openKitFromUrl), so that it does not compete
// with the opening for the processor.
if (!params.get('kit')) engine.start();

// ---------------------------------------------------------------- opening kits
const baseName = (p) => p.slice(p.lastIndexOf('/') + 1);
const stem = (p) => { const b = baseName(p), dot = b.lastIndexOf('.'); return dot > 0 ? b.slice(0, dot) : b; };

async function filesFromInput(fileList) {
  return Promise.all([...fileList].map(async (f) => ({ name: f.webkitRelativePath || f.name, bytes: new Uint8Array(await f.arrayBuffer()) })));
}

// remote: {root, deferred} for a kit opened by URL (openKitFromUrl), whose deferred files are
// fetched when an export needs them; null for a kit whose files are all here.
// timing: the opening's phases so far (openKitFromUrl's downloads), hooks.openTiming.
// pending: Map(path -> Promise<{name, bytes} | null>) of the GLBs still downloading (their bytes
// ARRIVING in fileSet; release() asks for them): the chimera is shown without them, then each
// component is added as its files arrive, its choices enabled; the kit is 'ready' once all are here.
async function openKit(fileSet, label, remote = null, timing = { start: performance.now() }, pending = null, release = () => {}) {
  hooks.openTiming = timing;
  let superseded = false;          // another kit opened while this one's files were arriving
  clearError();
  if (!viewer) { showError("Couldn't open the kit", 'the 3D view is not available'); return; }
  setState('building');
  if (!pending) setBusy('Opening kit…');        // else the download's progress stays in the notice
  $('empty-state').hidden = true;      // "No kit open" would contradict the busy notice
  try {
    let files = fileSet;
    const zips = files.filter((f) => /\.zip$/i.test(f.name));
    if (!files.some((f) => baseName(f.name) === 'kit.json') && zips.length === 1) files = readZip(zips[0].bytes, zips[0].name);
    const kit = parseKit(kitFileMap(files), { deferred: remote?.deferred });
    const here = (c) => [c.glb, c.heat].every((p) => !p || kit.files.get(p) !== ARRIVING);
    let { hasHeat, loadMs } = await viewer.loadKit(kit, (done, total) => { if (!pending) setBusy(`Loading components ${done}/${total}…`); }, here);
    Object.assign(timing, { loaded: performance.now(), loadMs });
    exitPaintUi();
    // a kit built here from files without a manifest is named after the engine's staging folder
    if (kit.manifest.name && kit.manifest.name !== label && !isStagingName(kit.manifest.name)) label = `${kit.manifest.name} · ${label}`;
    ui.kit = kit;
    ui.kitComplete = null;           // its checks wait until every file is here (startSession)
    ui.kitLabel = label;
    ui.remote = remote;
    hooks.highlight = hooks.activeSlot = null;
    ui.heatAvailable = hasHeat;
    let t0 = performance.now();
    ui.pick = firstAssemblingPick(kit) ?? kit.slots.map((s) => s.components[0] ?? null);
    timing.firstPickMs = performance.now() - t0;
    ui.past = [];
    ui.future = [];
    const linked = ui.linkHash ? pickFromHash(kit, ui.linkHash, ui.pick) : null;
    ui.linkHash = null;
    if (linked) ui.pick = linked.pick;
    // the pick's components are here (openKitFromUrl asked for them first), or are awaited now
    const missing = ui.pick.filter((ci) => ci !== null && !viewer.entries.has(ci)).map((ci) => kit.components[ci]);
    if (missing.length) { release(); await receiveComponents(kit, pending, missing); }
    $('up-axis').value = kit.manifest.up === 'z' ? 'z' : 'y';
    viewer.setUp($('up-axis').value);
    if (viewer.heatOn) await setToggle('toggle-heat', false);
    t0 = performance.now();
    renderSlots();
    renderPrint();
    timing.slotsMs = performance.now() - t0;
    applyPick({ fit: true });
    timing.swap = hooks.lastSwap;     // its frameMs comes two animation frames later
    timing.normalsMs = viewer.normalsMs;     // of the components shown
    $('empty-state').hidden = true;
    $('build-card').open = false;        // the slots matter now; the build inputs stay one click away
    $('kit-name').textContent = label;
    if (pending?.size) {
      // the other components, once the chimera's frame is on screen
      await new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(() => setTimeout(ok, 0))));
      release();
      try {
        await receiveComponents(kit, pending, kit.components.filter((c) => !viewer.entries.has(c.index)), true);
      } catch (e) {
        if (ui.kit === kit) closeKit();
        throw e;
      }
      if (ui.kit !== kit) { superseded = true; return; }
      hasHeat = viewer.hasHeat();
      ui.heatAvailable = hasHeat;
      timing.allLoaded = performance.now();
    }
    // a link the user changed meanwhile (hashchange kept it: the kit was still arriving)
    const later = pending && ui.linkHash ? pickFromHash(kit, ui.linkHash, ui.pick) : null;
    ui.linkHash = pending ? null : ui.linkHash;
    if (later) changePick(later.pick);
    makeThumbnails(kit);
    ui.kitComplete = kit;
    startSession();
    hooks.kitsOpened++;
    hooks.kit = { label, slots: kit.slots.length, borders: kit.borders.length, components: kit.components.length, hasHeat, files: [...kit.files.keys()],
                  deferred: remote ? [...remote.deferred] : [] };
    info(`${kit.components.length} components in ${kit.slots.length} slots · ${kit.borders.length} borders · units ${kit.units}`);
    setState('ready');
    if (linked?.problems.length) showNotice("Part of the link's pick is not in this kit", `${linked.problems.join('\n')}\n(those slots keep their first component)`);
  } catch (e) {
    showError("Couldn't open the kit", e);
    $('empty-state').hidden = !!ui.kit || !!viewer.paint;
  } finally {
    if (!superseded) setBusy(null);
  }
}

// Waits for the files of `comps` among `pending` (a kit opened by URL), puts them into the kit and
// adds the components to the view as they arrive, enabling their choices; with heatMaps, also the
// source meshes' heat maps (kit.heatmaps, for the Heat map view). A file that is required and
// missing, or a GLB that does not parse, fails.
async function receiveComponents(kit, pending, comps, heatMaps = false) {
  const arrivals = new Map();     // path -> its arrival, once
  const arrive = (path) => {
    if (!arrivals.has(path)) arrivals.set(path, pending.get(path).then((f) => {
      pending.delete(path);
      if (f) kit.files.set(path, f.bytes);
      else {        // an optional file that is not there: a heat map
        kit.files.delete(path);
        for (const [mesh, p] of kit.heatmaps) if (p === path) kit.heatmaps.delete(mesh);
        for (const c of kit.components) if (c.heat === path) c.heat = null;
      }
    }));
    return arrivals.get(path);
  };
  const waiting = (p) => p && pending?.has(p);
  await Promise.all([
    ...(heatMaps ? [...kit.heatmaps.values()].filter(waiting).map(arrive) : []),
    ...comps.map(async (c) => {
      await Promise.all([c.glb, c.heat].filter(waiting).map(arrive));
      if (viewer.entries.has(c.index) || ui.kit !== kit) return;
      if (await viewer.loadComponents(kit, [c])) enableChoices(c.index);
    }),
  ]);
}

// A component's option and choice can be picked once its GLB is here.
function enableChoices(ci) {
  for (const el of document.querySelectorAll(`option[value="${ci}"], .choice[data-component="${ci}"]`)) { el.disabled = false; el.classList.remove('arriving'); }
}

// After a kit's files failed to arrive: no kit is open.
function closeKit() {
  viewer.clear();
  ui.kit = null;
  ui.kitComplete = null;
  ui.remote = null;
  hooks.kit = null;
  showChimera({ status: 'off' });
  hooks.slots = [];
  hooks.placements = [];
  $('slot-list').textContent = '';
  $('kit-name').textContent = '';
  for (const id of ['combinations', 'seams-card', 'print-card', 'seam-notice', 'plate-card', 'chimera-status']) $(id).hidden = true;
  info('');
}

// ---------------------------------------------------------------- slots
const slug = (s) => String(s).replace(/[^A-Za-z0-9_-]+/g, '_');

function renderSlots() {
  const list = $('slot-list');
  list.textContent = '';
  const kit = ui.kit;
  for (const s of kit.slots) {
    const row = document.createElement('div');
    row.className = 'slot';
    row.dataset.testid = `slot-${slug(s.name)}`;
    const selId = `slot-select-${s.index}`;
    const head = document.createElement('label');
    head.className = 'slot-name';
    head.htmlFor = selId;
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.style.background = SLOT_PALETTE[s.index % SLOT_PALETTE.length];
    // "leg.front_left" (label leg, instance front_left) reads as "Leg  front left"
    head.append(sw, document.createTextNode(s.instance ? s.label : s.name));
    const note = [s.instance ? String(s.instance).replace(/_/g, ' ') : s.label !== s.name ? s.label : null, s.optional ? 'optional' : null].filter(Boolean);
    if (note.length) {
      const small = document.createElement('small');
      small.textContent = note.join(' · ');
      head.append(small);
    }
    const count = document.createElement('span');
    count.className = 'slot-count';
    const n = s.components.length + (s.optional ? 1 : 0);
    count.textContent = `${n} option${n === 1 ? '' : 's'}`;
    const pickRow = document.createElement('div');
    pickRow.className = 'slot-pick';
    const sel = document.createElement('select');
    sel.id = selId;
    sel.dataset.testid = `slot-select-${slug(s.name)}`;
    sel.dataset.slot = String(s.index);
    sel.setAttribute('aria-label', `Component for the ${slotWords(s)}`);
    if (s.optional) sel.append(new Option('— none —', ''));
    for (const ci of s.components) {
      const c = kit.components[ci];
      const o = new Option(c.name, String(ci));
      o.title = componentTitle(c);
      o.disabled = !viewer.entries.has(ci);       // its GLB is still downloading (enableChoices)
      sel.append(o);
    }
    sel.value = ui.pick[s.index] === null ? '' : String(ui.pick[s.index]);
    sel.addEventListener('change', () => selectSlot(s.index, sel.value === '' ? null : Number(sel.value)));
    const step = (d, label) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'button ghost';
      b.textContent = d < 0 ? '‹' : '›';
      b.setAttribute('aria-label', `${label} ${slotWords(s)}`);
      b.dataset.testid = `slot-${d < 0 ? 'prev' : 'next'}-${slug(s.name)}`;
      b.disabled = n < 2;
      b.addEventListener('click', () => {
        const opts = [...sel.options].map((o) => o.value);
        sel.value = opts[(opts.indexOf(sel.value) + d + opts.length) % opts.length];
        selectSlot(s.index, sel.value === '' ? null : Number(sel.value));
      });
      return b;
    };
    pickRow.append(step(-1, 'Previous'), sel, step(1, 'Next'));
    row.append(head, count, pickRow, choiceStrip(s));
    // pointing at or into a slot's controls lights its part up in the view
    row.addEventListener('mouseenter', () => highlightSlot(s.index));
    row.addEventListener('mouseleave', () => highlightSlot(document.activeElement?.closest?.('.slot') ? Number(document.activeElement.closest('.slot').dataset.slot) : null));
    row.addEventListener('focusin', () => highlightSlot(s.index));
    row.addEventListener('focusout', (ev) => { if (!row.contains(ev.relatedTarget)) highlightSlot(null); });
    row.dataset.slot = String(s.index);
    list.append(row);
  }
  const total = combinations(kit);
  hooks.combinations = total;
  $('combinations').hidden = false;
  $('combinations').textContent = `${total.toLocaleString('en-US')} combination${total === 1 ? '' : 's'}`;
  $('combinations').title = 'The picks that assemble: every slot filled (an optional one may stay empty) where the parts have caps for each other';
}

// one formatter for every title: toLocaleString makes a formatter per call, a tenth of a large kit's slot list
const THOUSANDS = new Intl.NumberFormat('en-US', { maximumFractionDigits: 0 });
const componentTitle = (c) => `${c.id}${c.volume ? ` · ${THOUSANDS.format(Math.round(c.volume))} mm³` : ''}`;

// A slot's components as pictures (a radio group: one Tab stop, arrow keys move the pick), each
// with its name; the pictures arrive as makeThumbnails renders them.
function choiceStrip(s) {
  const kit = ui.kit, strip = document.createElement('div');
  strip.className = 'choices';
  strip.setAttribute('role', 'radiogroup');
  strip.setAttribute('aria-label', `Components for the ${slotWords(s)}`);
  strip.dataset.testid = `choices-${slug(s.name)}`;
  const options = [...(s.optional ? [null] : []), ...s.components];
  for (const ci of options) {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'choice';
    b.setAttribute('role', 'radio');
    b.dataset.component = ci === null ? '' : String(ci);
    const c = ci === null ? null : kit.components[ci];
    b.dataset.testid = `choice-${slug(s.name)}-${c ? slug(c.name) : 'none'}`;
    b.title = c ? componentTitle(c) : 'leave the slot empty';
    if (c && !viewer.entries.has(ci)) { b.disabled = true; b.classList.add('arriving'); }    // until its GLB is here (enableChoices)
    const pic = document.createElement(c ? 'img' : 'span');
    pic.className = 'thumb';
    if (c) { pic.alt = ''; pic.width = pic.height = 40; pic.dataset.component = String(ci); }
    const name = document.createElement('span');
    name.className = 'choice-name';
    name.textContent = c ? c.name : 'none';
    b.append(pic, name);
    b.addEventListener('click', () => selectSlot(s.index, ci));
    b.addEventListener('keydown', (ev) => {
      const d = { ArrowRight: 1, ArrowDown: 1, ArrowLeft: -1, ArrowUp: -1 }[ev.key];
      if (!d) return;
      ev.preventDefault();
      const next = options[(options.indexOf(ui.pick[s.index]) + d + options.length) % options.length];
      selectSlot(s.index, next);
      strip.querySelector(`[data-component="${next ?? ''}"]`)?.focus();
    });
    strip.append(b);
  }
  return strip;
}

function syncChoices(s) {
  for (const b of document.querySelectorAll(`[data-testid="choices-${slug(s.name)}"] .choice`)) {
    const on = b.dataset.component === (ui.pick[s.index] === null ? '' : String(ui.pick[s.index]));
    b.setAttribute('aria-checked', String(on));
    b.tabIndex = on ? 0 : -1;
  }
}

// Renders the thumbnails of a kit's components a few at a time while the page is idle (each is an
// offscreen render of the component's GLB, cached by the viewer), slot by slot in the slots' order.
async function makeThumbnails(kit) {
  const order = kit.slots.flatMap((s) => s.components), timing = hooks.openTiming;
  hooks.thumbnails = { done: 0, total: order.length };
  // the chimera's first frame goes first (applyPick shows it two animation frames after this)
  await new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(() => setTimeout(ok, 0))));
  for (const ci of order) {
    await new Promise((ok) => (self.requestIdleCallback ? requestIdleCallback(ok, { timeout: 200 }) : setTimeout(ok, 0)));
    if (ui.kit !== kit || viewer.kit !== kit) return;
    const url = viewer.thumbnail(ci);
    for (const img of document.querySelectorAll(`img.thumb[data-component="${ci}"]`)) img.src = url;
    hooks.thumbnails = { done: hooks.thumbnails.done + 1, total: order.length };
  }
  viewer.endThumbnails();
  if (timing) Object.assign(timing, { thumbnails: performance.now(), allNormalsMs: viewer.normalsMs });
}

function highlightSlot(slot) {
  if (!ui.kit || viewer.highlighted === slot) return;
  viewer.setHighlight(slot);
  hooks.highlight = slot === null ? null : ui.kit.slots[slot].name;
}

// A click on a part in the view makes its slot the one being picked: its picker gets the focus.
function focusSlot(slot) {
  if (!ui.kit || ui.state === 'building') return;
  const s = ui.kit.slots[slot], sel = $(`slot-select-${s.index}`);
  $('build-card').open = false;
  sel.closest('.slot').scrollIntoView({ block: 'nearest', behavior: 'smooth' });
  sel.focus({ preventScroll: true });
  hooks.activeSlot = s.name;
  info(`${slotWords(s)[0].toUpperCase()}${slotWords(s).slice(1)}: ${ui.pick[slot] === null ? 'empty' : ui.kit.components[ui.pick[slot]].name} · choose another below`);
}
if (viewer) viewer.onPartClick = (slot) => focusSlot(slot);

function selectSlot(slot, component) {
  changePick(ui.pick.map((c, s) => (s === slot ? component : c)));
}

// Every change of pick goes through here, so that it can be undone. A component whose GLB is still
// downloading (a kit opened by URL) cannot be picked yet: its choices are disabled until then.
function changePick(next) {
  if (next.every((c, s) => c === ui.pick[s]) || next.some((c) => c !== null && !viewer.entries.has(c))) { applyPick({}); return; }
  ui.past.push(ui.pick);
  if (ui.past.length > HISTORY_LIMIT) ui.past.shift();
  ui.future = [];
  ui.pick = next;
  applyPick({});
}

function undoPick() {
  if (!ui.kit || !ui.past.length || ui.state === 'building') return;
  ui.future.push(ui.pick);
  ui.pick = ui.past.pop();
  applyPick({});
}

function redoPick() {
  if (!ui.kit || !ui.future.length || ui.state === 'building') return;
  ui.past.push(ui.pick);
  ui.pick = ui.future.pop();
  applyPick({});
}

function refreshHistoryButtons() {
  const busy = ui.state === 'building';
  $('undo').disabled = busy || !ui.kit || !ui.past.length;
  $('redo').disabled = busy || !ui.kit || !ui.future.length;
  hooks.history = { undo: ui.past.length, redo: ui.future.length };
  const rec = viewer?.paint?.rec;
  $('paint-undo').disabled = !rec?.strokes.past.length;
  $('paint-redo').disabled = !rec?.strokes.future.length;
  if (rec) hooks.paint.strokes = { undo: rec.strokes.past.length, redo: rec.strokes.future.length };
}

// The URL always names the current pick (replaceState: no history entry per pick, and no
// hashchange), so the address bar, Copy link and a reload all give this chimera back.
function writePickHash() {
  const hash = pickHash(ui.kit, ui.pick);
  history.replaceState(history.state, '', `${location.pathname}${location.search}#${hash}`);
  hooks.pickHash = hash;
}

// A hash the user typed or pasted (not one writePickHash wrote): applied at once to an open kit
// (an undoable change), or kept for the next kit that opens.
window.addEventListener('hashchange', () => {
  if (!ui.kit || ui.state === 'building') { ui.linkHash = location.hash; return; }
  const linked = pickFromHash(ui.kit, location.hash, ui.pick);
  if (!linked) return;
  changePick(linked.pick);
  if (linked.problems.length) showNotice("Part of the link's pick is not in this kit", `${linked.problems.join('\n')}\n(those slots keep their component)`);
});

async function copyLink() {
  const url = location.href;
  const where = params.get('kit') ? 'it opens this kit with this pick' : 'it restores this pick once the same kit is open';
  try {
    await navigator.clipboard.writeText(url);
    hooks.copiedLink = url;
    info(`Link copied: ${where}.`);
  } catch (e) {
    showNotice("Couldn't copy the link", `The browser refused the clipboard (${e?.message ?? e}). Copy it from the address bar; ${where}:\n${url}`);
  }
}

function applyPick({ fit = false }) {
  const t0 = performance.now();
  const r = viewer.setPick(ui.pick);
  if (fit) viewer.fitCamera();
  const swapMs = performance.now() - t0;
  hooks.problems = r.problems;
  if (r.problems.length) showError('Some components could not be placed', r.problems.join('\n'));
  showSeamGaps(seamGaps(ui.kit, viewer.placements));
  renderSeams(seamConnectors(ui.kit, viewer.placements));
  hooks.placements = viewer.placedBoxes().map((b) => ({ ...b, slotName: ui.kit.slots[b.slot].name, mesh: ui.kit.components[b.component].mesh }));
  hooks.slots = ui.kit.slots.map((s) => ({
    index: s.index, name: s.name, label: s.label, optional: s.optional,
    options: s.components.map((ci) => ui.kit.components[ci].mesh), names: s.components.map((ci) => ui.kit.components[ci].name),
    selected: ui.pick[s.index] === null ? null : ui.kit.components[ui.pick[s.index]].mesh,
  }));
  for (const s of ui.kit.slots) {
    const sel = $(`slot-select-${s.index}`);
    if (sel) sel.value = ui.pick[s.index] === null ? '' : String(ui.pick[s.index]);
    syncChoices(s);
  }
  const swap = { ms: swapMs, frameMs: null, at: t0 };
  hooks.lastSwap = swap;
  hooks.renders = viewer.renderCount;
  writePickHash();
  refreshHistoryButtons();
  scheduleReport();
  // The frame carrying the new chimera is on screen two animation frames later.
  requestAnimationFrame(() => requestAnimationFrame(() => {
    swap.frameMs = performance.now() - t0;
    $('render-time').textContent = `updated in ${swap.ms.toFixed(1)} ms`;
    $('render-time').title = `swap + render ${swap.ms.toFixed(1)} ms; on screen after ${swap.frameMs.toFixed(0)} ms`;
  }));
}

// A notice naming every seam of the chimera that opens wider than the connectors' fit takes up
// (a border closing a cycle of the slot graph whose frames disagree, §7.2); none when all close.
function showSeamGaps(gaps) {
  const kit = ui.kit, over = gaps.filter((g) => g.overClearance);
  hooks.seamGaps = gaps.map((g) => ({ border: kit.borders[g.border].name, closesCycle: g.closesCycle, gapMm: g.gapMm, overClearance: g.overClearance }));
  const notice = $('seam-notice');
  notice.textContent = '';
  notice.hidden = !over.length;
  if (!over.length) return;
  const title = document.createElement('strong');
  title.textContent = `${over.length === 1 ? 'A seam does' : `${over.length} seams do`} not close (clearance ${Math.abs(kit.clearanceMm).toFixed(2)} mm)`;
  const list = document.createElement('ul');
  for (const g of over) {
    const li = document.createElement('li');
    li.textContent = `${kit.borders[g.border].name}: ${g.gapMm.toFixed(2)} mm gap${g.closesCycle ? ' (closes a cycle of parts)' : ''} · connector: ${connectorText(kit.borders[g.border].connector)}`;
    list.append(li);
  }
  notice.append(title, list);
}

// The Seams card: per seam of the chimera its connector kind (kit.json borders[].connector), and
// what goes into it by hand: a pin, or a magnet per cap with the pole it turns to the seam.
function renderSeams(seams) {
  const kit = ui.kit, inserts = insertsSummary(seams);
  hooks.seamConnectors = seams.map((x) => ({ border: x.name, kind: x.connector?.kind ?? 'none', text: x.text, roles: x.roles,
                                             insert: x.insert ? { kind: x.insert.kind, count: x.insert.count, text: x.insert.text, poles: x.insert.poles ?? null } : null }));
  hooks.inserts = inserts;
  const list = $('seam-list');
  list.textContent = '';
  $('seams-card').hidden = !seams.length;
  for (const x of seams) {
    const li = document.createElement('li');
    li.dataset.testid = `seam-${slug(x.name)}`;
    li.dataset.kind = x.connector?.kind ?? 'none';
    const name = document.createElement('span');
    name.className = 'seam-name';
    name.textContent = x.name;
    name.title = `border ${x.name}: the seam between the ${slotWords(kit.slots[x.slotA])} and the ${slotWords(kit.slots[x.slotB])}`;
    const kind = document.createElement('span');
    kind.className = `seam-kind kind-${li.dataset.kind}`;
    kind.dataset.testid = `seam-kind-${slug(x.name)}`;
    kind.textContent = x.text;
    kind.title = !x.connector ? 'no connector: glue the seam' : x.connector.kind === 'pin' ? 'a blind hole in both caps for a pin cut from filament (diameter × length)'
      : x.connector.kind === 'magnet' ? 'a pocket in both caps for a disc magnet (diameter × thickness)' : `keyed: a male ${x.connector.kind} on one side, its socket on the other`;
    li.append(name, kind);
    if (x.insert) {
      const ins = document.createElement('span');
      ins.className = 'seam-insert';
      ins.dataset.testid = `seam-insert-${slug(x.name)}`;
      ins.textContent = x.insert.kind === 'pin'
        ? `insert 1 pin: ${mmText(x.insert.sizeMm)} mm filament cut to ${mmText(x.insert.lengthMm)} mm`
        : `insert a magnet per cap, pole to the seam: ${x.insert.poles.map((p) => `${p.slot} ${p.pole}`).join(', ')}`;
      li.append(ins);
    }
    list.append(li);
  }
  const pill = $('inserts');
  const parts = [inserts.pins ? `${inserts.pins} pin${inserts.pins === 1 ? '' : 's'}` : '', inserts.magnets ? `${inserts.magnets} magnet${inserts.magnets === 1 ? '' : 's'}` : ''].filter(Boolean);
  pill.hidden = !parts.length;
  pill.textContent = parts.length ? `insert ${parts.join(' · ')}` : '';
  pill.title = inserts.items.map((it) => it.text).join('\n');
}

// The Print card, from report.json when the kit has one: the height the kit was built for, the
// smallest heights at which every seam gets a keyed connector / at least a pin, and per border
// without a connector the height each kind would fit from. Nothing without a report.
function renderPrint() {
  const p = printHeights(ui.kit.report, ui.kit);
  hooks.print = p;
  const card = $('print-card'), box = $('print-info');
  box.textContent = '';
  card.hidden = !p;
  if (!p) return;
  const built = $('print-built');
  built.hidden = p.builtForMm === undefined;
  built.textContent = p.builtForMm === undefined ? '' : `built for ${mmText(p.builtForMm)} mm`;
  built.title = 'the assembled height the kit was built for (icomp build --print-height-mm)';
  const never = p.builtForMm === undefined ? 'not even at 16 times the height' : `not up to ${mmText(16 * p.builtForMm)} mm`;
  const heightText = (mm) => (mm === null ? never : `from ${mmText(mm)} mm`);
  const line = (testid, label, mm) => {
    if (mm === undefined) return;
    const row = document.createElement('p');
    row.className = 'print-line';
    row.dataset.testid = testid;
    const b = document.createElement('strong');
    b.textContent = heightText(mm);
    row.append(document.createTextNode(`${label} `), b);
    box.append(row);
  };
  line('print-keyed', 'Every seam keyed', p.keyedMm);
  line('print-connected', 'Every seam joined (at least a pin)', p.connectedMm);
  if (p.unconnected.length) {
    const head = document.createElement('p');
    head.className = 'print-sub';
    head.textContent = 'Seams without a connector would fit one from:';
    const list = document.createElement('ul');
    list.className = 'print-fits';
    for (const u of p.unconnected) {
      const li = document.createElement('li');
      li.dataset.testid = `print-fits-${slug(u.name)}`;
      li.title = u.misses.length ? `what each kind missed by at this height:\n${u.misses.join('\n')}` : '';
      const name = document.createElement('span');
      name.className = 'seam-name';
      name.textContent = u.name;
      const fits = document.createElement('span');
      fits.className = 'fits';
      CONNECTOR_KINDS.filter((k) => u.fits[k] !== undefined).forEach((k, i) => {
        const f = document.createElement('span');
        f.className = 'fit';
        f.textContent = `${k} ${u.fits[k] === null ? '—' : `${mmText(u.fits[k])} mm`}`;
        if (i) fits.append(' · ');
        fits.append(f);
      });
      li.append(name, fits);
      list.append(li);
    }
    const foot = document.createElement('p');
    foot.className = 'print-note';
    foot.textContent = `— ${never}. Rebuild with --print-height-mm to fit one.`;
    box.append(head, list);
    if (p.unconnected.some((u) => Object.values(u.fits).includes(null))) box.append(foot);
  }
}

function randomPick() {
  if ($('random-fit').checked) return randomFittingPick();
  const kit = ui.kit;
  const before = ui.pick.join(',');
  let next = ui.pick;
  for (let attempt = 0; attempt < 12; ++attempt) {
    next = randomAssemblingPick(kit) ?? ui.pick;
    if (next.join(',') !== before || combinations(kit) < 2) break;
  }
  changePick(next);
}

// ---------------------------------------------------------------- chimera checks (KitSession)
// The pick as the engine takes it: slot name -> mesh, every filled slot (an empty optional one absent).
function pickObject(kit, pick) {
  const out = {};
  for (const s of kit.slots) if (pick[s.index] != null) out[s.name] = kit.components[pick[s.index]].mesh;
  return out;
}

// The page's pick (per slot a component index or null) of an engine's pick (slot -> mesh).
function pickFromObject(kit, obj) {
  return kit.slots.map((s) => (obj[s.name] === undefined ? null : s.components.find((ci) => kit.components[ci].mesh === obj[s.name]) ?? null));
}

// What the KitSession reads: kit.json and each component's GLB, under the paths kit.json gives
// (a kit opened from loose files may hold them under other names: lookupFile). No STL or 3MF.
function kitSessionFiles(kit) {
  const manifest = readKitManifest(kit.files.get('kit.json'));
  const files = [{ name: 'kit.json', bytes: kit.files.get('kit.json') }];
  for (const c of manifest.components ?? []) {
    const path = c?.files?.glb, key = lookupFile(kit.files, path), bytes = key && kit.files.get(key);
    if (bytes?.length) files.push({ name: path, bytes });
  }
  return files;
}

// Once a kit's files are all here and the engine is loaded: its KitSession in the worker (once per
// kit and worker), then the report of the pick on screen.
function startSession() {
  const kit = ui.kitComplete;
  if (!kit || kit !== ui.kit || !engine.ready || (checks.kit === kit && checks.session)) return;
  checks.kit = kit;
  checks.cached = null;
  const token = ++checks.token, t0 = performance.now();
  hooks.session = 'creating';
  hooks.sessionError = null;
  checks.session = engine.request('session', { token, files: kitSessionFiles(kit) }).then((r) => {
    if (checks.token === token) { hooks.session = 'ready'; hooks.sessionMs = r.ms; hooks.sessionWallMs = performance.now() - t0; }
    return token;
  }, (e) => {
    if (checks.token === token) { hooks.session = 'failed'; hooks.sessionError = e.message; }
    throw e;
  });
  checks.session.catch(() => {});
  refreshCheckControls();
  checks.key = null;
  scheduleReport(0);
}

// The session's token for the open kit, once it is made; fails with why there is none.
async function sessionToken() {
  startSession();
  if (!checks.session || checks.kit !== ui.kit) throw new Error(hooks.wasm === 'unavailable' ? hooks.wasmMessage ?? 'the WebAssembly engine is not available'
    : ui.kitComplete !== ui.kit ? 'the kit is still arriving' : 'the WebAssembly engine is still loading');
  return checks.session;
}

function refreshCheckControls() {
  const usable = !!ui.kit && ui.state !== 'building' && hooks.wasm !== 'unavailable';
  $('random-fit').disabled = !usable;
  $('random').disabled = !ui.kit || ui.state === 'building' || hooks.randomFit?.status === 'searching';
  $('plate-card').hidden = !ui.kit;
  for (const id of ['export-plate', 'export-plate-all']) $(id).disabled = !usable;
}

// Asks for the report of the pick on screen a moment after the last change (REPORT_DEBOUNCE_MS);
// the marks of the pick before go at once, and an answer for a pick no longer shown is dropped.
function scheduleReport(delay = REPORT_DEBOUNCE_MS) {
  const kit = ui.kit;
  if (!kit) return;
  const pick = ui.pick.slice(), key = pickHash(kit, pick);
  const status = hooks.chimera?.status;
  if (checks.key === key && checks.keyKit === kit && ['checking', 'done', 'failed'].includes(status)) return;     // the same pick again
  clearTimeout(checks.timer);
  const round = ++checks.round;
  checks.key = key;
  checks.keyKit = kit;
  viewer?.setInterference([]);
  if (hooks.wasm === 'unavailable') { showChimera({ status: 'off', message: hooks.wasmMessage }); return; }
  if (!checks.session || checks.kit !== kit) { showChimera({ status: 'waiting', pick: pickObject(kit, pick) }); checks.key = null; return; }
  if (checks.cached?.kit === kit && checks.cached.key === key) { showReport(kit, checks.cached.report, { ms: checks.cached.ms, wallMs: 0, cached: true }); return; }
  showChimera({ status: 'checking', pick: pickObject(kit, pick) });
  checks.timer = setTimeout(async () => {
    const t0 = performance.now();
    try {
      const token = await checks.session;
      const r = await engine.request('report', { token, pickJson: JSON.stringify(pickObject(kit, pick)) });
      if (round !== checks.round || ui.kit !== kit) return;
      showReport(kit, JSON.parse(r.json), { ms: r.ms, wallMs: performance.now() - t0 });
    } catch (e) {
      if (round !== checks.round || ui.kit !== kit) return;
      showChimera({ status: 'failed', pick: pickObject(kit, pick), message: e.message });
    }
  }, delay);
}

const capitalized = (text) => text.charAt(0).toUpperCase() + text.slice(1);
const TIPS_SIDE = { front: 'to the front', back: 'to the back', left: 'to the left', right: 'to the right' };

// The engine's report of a chimera, shown: stands / tips over with the margin, the interfering
// pairs in words, those parts marked red in the view.
function showReport(kit, report, timing) {
  const st = report.stability ?? {};
  const slotOf = (id) => { const c = kit.components.find((x) => x.id === id); return c ? kit.slots[c.slot] : null; };
  const pairs = (report.interference ?? []).filter((o) => o.interferes).map((o) => {
    const sa = slotOf(o.a), sb = slotOf(o.b);
    const words = (s, id) => (s ? slotWords(s) : id);
    return { a: o.a, b: o.b, slotA: sa?.name ?? null, slotB: sb?.name ?? null, volumeMm3: o.volume_mm3, thicknessMm: o.thickness_mm,
             text: `${capitalized(words(sa, o.a))} and ${words(sb, o.b)} pass through each other: ${o.volume_mm3.toFixed(1)} mm³` };
  });
  const marked = [...new Set(pairs.flatMap((p) => [p.slotA, p.slotB]).filter((n) => n !== null))];
  const text = st.stands ? `Stands (margin ${st.margin_mm.toFixed(1)} mm)`
    : `Tips over${TIPS_SIDE[st.tips_side] ? ` ${TIPS_SIDE[st.tips_side]}` : ''} (${(-st.margin_mm).toFixed(1)} mm beyond its footprint)`;
  viewer?.setInterference(marked.map((n) => kit.slots.find((s) => s.name === n).index));
  showChimera({
    status: 'done', pick: report.pick, stands: !!st.stands, marginMm: st.margin_mm, tipsSide: st.tips_side ?? '', tiltDeg: st.tilt_deg, contacts: st.contacts,
    volumeMm3: st.volume_mm3, centreOfMassMm: st.centre_of_mass_mm, text, interference: pairs, marked, ms: timing.ms, wallMs: timing.wallMs, cached: !!timing.cached,
  });
}

// The status card over the view and hooks.chimera: status 'off' (no engine or no kit: hidden),
// 'waiting' (the kit's files still arriving, or the engine loading), 'checking', 'done', 'failed'.
function showChimera(c) {
  hooks.chimera = { stands: null, marginMm: null, tipsSide: null, interference: [], marked: [], text: null, message: null, ...c };
  const card = $('chimera-status'), line = $('chimera-stability'), list = $('chimera-interference');
  card.hidden = c.status === 'off' || !ui.kit || !!viewer?.paint;
  list.textContent = '';
  if (c.status === 'done') {
    card.dataset.verdict = c.stands ? 'stands' : 'tips';
    line.textContent = c.text;
    line.title = `${c.contacts} points on the table · leaning ${c.tiltDeg.toFixed(1)}° · ${c.volumeMm3.toFixed(0)} mm³ · checked in ${c.ms.toFixed(0)} ms`;
    for (const p of c.interference) {
      const li = document.createElement('li');
      li.textContent = p.text;
      li.title = `${p.a} and ${p.b}: up to ${p.thicknessMm.toFixed(2)} mm deep`;
      li.dataset.testid = `interference-${slug(p.slotA ?? p.a)}-${slug(p.slotB ?? p.b)}`;
      list.append(li);
    }
    if (!c.interference.length) {
      const li = document.createElement('li');
      li.className = 'fits';
      li.textContent = 'No parts pass through each other';
      list.append(li);
    }
  } else {
    card.dataset.verdict = c.status === 'failed' ? 'unknown' : 'checking';
    line.textContent = c.status === 'failed' ? `Stability not known: ${c.message}` : c.status === 'checking' ? 'Checking whether it stands and fits…'
      : 'Stability and fit: once the kit and the engine are loaded…';
    line.title = '';
  }
}

// Random with "Only picks that stand and fit": the engine draws random picks from a seed of the
// page's own generator until one stands with no parts passing through each other (RANDOM_FIT_TRIES);
// when none does, a notice says so and the pick stays.
async function randomFittingPick() {
  const kit = ui.kit, seed = Math.floor(Math.random() * 2 ** 31), t0 = performance.now();
  hooks.randomFit = { status: 'searching', seed, tries: null, found: null, pick: null, ms: null };
  refreshCheckControls();
  setBusy('Looking for a pick that stands and fits…');
  try {
    const token = await sessionToken();
    const r = await engine.request('randomFit', { token, seed, maxTries: RANDOM_FIT_TRIES });
    const out = JSON.parse(r.json);
    hooks.randomFit = { status: 'done', seed, tries: out.tries, found: !!out.pick, pick: out.pick, ms: r.ms, wallMs: performance.now() - t0 };
    if (ui.kit !== kit) return;
    if (!out.pick) {
      showNotice('No pick stands and fits', `None of ${out.tries} random picks (seeds ${seed} to ${seed + out.tries - 1}) stands on its own with no parts passing through each other; the pick stays as it is.`);
      return;
    }
    const next = pickFromObject(kit, out.pick);
    checks.cached = { kit, key: pickHash(kit, next), report: out.report, ms: r.ms };
    changePick(next);
  } catch (e) {
    hooks.randomFit = { ...hooks.randomFit, status: 'failed', message: e.message };
    showNotice("Couldn't draw a pick that stands and fits", `${e.message}\n(the pick stays as it is)`);
  } finally {
    setBusy(null);
    if (hooks.randomFit?.status === 'searching') hooks.randomFit.status = 'failed';
    refreshCheckControls();
  }
}

// The kit's name for file names: kit.json's name, else the label the page shows it under.
function kitFileStem() {
  const name = ui.kit.manifest.name && !isStagingName(ui.kit.manifest.name) ? ui.kit.manifest.name : ui.kitLabel.split(' · ')[0];
  return slug(name || 'kit').replace(/^_+|_+$/g, '') || 'kit';
}

// Print plates (icomp plate) of the chimera on screen, or of every component (all), from the engine's session.
async function exportPlate(all) {
  const bedX = fieldNumber('plate-bed-x', 'Bed width', { whole: false, unit: 'mm' });
  const bedY = fieldNumber('plate-bed-y', 'Bed depth', { whole: false, unit: 'mm' });
  const gap = fieldNumber('plate-gap', 'Gap', { whole: false, unit: 'mm' });
  const kit = ui.kit, pickJson = all ? '' : JSON.stringify(pickObject(kit, ui.pick)), t0 = performance.now();
  setBusy(all ? 'Laying every component on print plates…' : 'Laying the chimera on print plates…');
  try {
    const token = await sessionToken();
    const r = await engine.request('plates', { token, pickJson, bedX, bedY, gap });
    if (ui.kit !== kit) return;
    const name = `${kitFileStem()}${all ? '-all' : ''}-plate.3mf`;
    hooks.plate = { name, all, bedX, bedY, gap, pick: all ? null : pickObject(kit, ui.pick), size: r.bytes.length, ms: r.ms, wallMs: performance.now() - t0 };
    download(name, r.bytes, 'model/3mf');
  } finally {
    setBusy(null);
  }
}

// ---------------------------------------------------------------- toolbar
async function setToggle(id, on) {
  $(id).setAttribute('aria-pressed', String(on));
  if (id === 'toggle-seams') viewer.setSeams(on);
  if (id === 'toggle-heat') {
    if (on && !viewer.heatTransferred) setBusy('Preparing the heat map…');
    try {
      await viewer.setHeat(on);
      hooks.heatInfo = viewer.heatTransferred;
    } catch (e) {
      $(id).setAttribute('aria-pressed', 'false');
      showError("Couldn't show the heat map", e);
      return;
    } finally {
      setBusy(null);
    }
    $('heat-legend').hidden = !on;
  }
  hooks[id === 'toggle-seams' ? 'seams' : 'heat'] = on;
  if (ui.kit) hooks.placements = viewer.placedBoxes().map((b) => ({ ...b, slotName: ui.kit.slots[b.slot].name, mesh: ui.kit.components[b.component].mesh }));
}

function download(name, bytes, mime) {
  const url = URL.createObjectURL(new Blob([bytes], { type: mime }));
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60000);
  hooks.lastDownload = { name, size: bytes.length };
  info(`Saved ${name} (${(bytes.length / 1024).toFixed(1)} KiB)`);
}

// Deflating a large kit blocks for about a second (a 41 MB kit: 0.8 s in node), so the busy
// overlay is put on screen first; the timeout stands in for a frame that a hidden tab never draws.
async function downloadZip(name, files) {
  setBusy(`Packing ${name}…`);
  try {
    await new Promise((ok) => { requestAnimationFrame(() => setTimeout(ok, 0)); setTimeout(ok, 100); });
    download(name, writeZip(files), 'application/zip');
  } finally {
    setBusy(null);
  }
}

function chimeraName() {
  return 'chimera-' + ui.kit.slots.map((s) => (ui.pick[s.index] === null ? 'none' : slug(ui.kit.components[ui.pick[s.index]].name))).join('-');
}

async function guarded(title, fn) {
  try { await fn(); } catch (e) { showError(title, e); }
}

$('random').addEventListener('click', () => randomPick());
$('undo').addEventListener('click', () => undoPick());
$('redo').addEventListener('click', () => redoPick());
$('copy-link').addEventListener('click', () => copyLink());
$('toggle-seams').addEventListener('click', () => setToggle('toggle-seams', $('toggle-seams').getAttribute('aria-pressed') !== 'true'));
$('toggle-heat').addEventListener('click', () => setToggle('toggle-heat', $('toggle-heat').getAttribute('aria-pressed') !== 'true'));
$('reset-view').addEventListener('click', () => viewer.fitCamera());
$('up-axis').addEventListener('change', () => viewer?.setUp($('up-axis').value));
$('export-glb').addEventListener('click', () => guarded("Couldn't export GLB", async () => download(`${chimeraName()}.glb`, await viewer.exportGlb(), 'model/gltf-binary')));
$('export-stl').addEventListener('click', () => guarded("Couldn't export STL", async () => download(`${chimeraName()}.stl`, viewer.exportStl(), 'model/stl')));
$('export-components').addEventListener('click', () => guarded("Couldn't export the components", async () => {
  const paths = ui.kit.components.flatMap((c) => [c.stl, c.threeMf]).filter(Boolean);
  if (!paths.length) throw new Error('this kit lists no STL or 3MF files for its components');
  await fetchDeferred(paths);
  await downloadZip('kit-components.zip', paths.map((p) => ({ name: p, bytes: ui.kit.files.get(p) })));
}));
$('export-kit').addEventListener('click', () => guarded("Couldn't export the kit", async () => {
  await fetchDeferred([...(ui.remote?.deferred ?? [])]);
  await downloadZip('kit.zip', [...ui.kit.files].map(([name, bytes]) => ({ name, bytes })));
}));
$('export-plate').addEventListener('click', () => guarded("Couldn't export the print plate", () => exportPlate(false)));
$('export-plate-all').addEventListener('click', () => guarded("Couldn't export the print plate", () => exportPlate(true)));
for (const id of ['plate-bed-x', 'plate-bed-y', 'plate-gap']) $(id).addEventListener('input', () => $(id).removeAttribute('aria-invalid'));
$('banner-close').addEventListener('click', () => clearError());

// ---------------------------------------------------------------- build inputs
// The input list is locked while a build runs: the build has the files it was given, and the kit
// it opens is described by them.
function refreshBuildButtons() {
  const busy = ui.state === 'building';
  const ok = engine.ready && !busy;
  $('load-example').disabled = !ok;
  $('empty-example').disabled = !ok;
  // an input known to be unreadable would only fail the build: Build waits until it is removed
  const unreadable = ui.inputs.filter((r) => r.binary || r.engineError);
  $('build-kit').disabled = !ok || !ui.inputs.some((f) => f.kind === 'mesh') || unreadable.length > 0;
  $('build-kit').title = unreadable.length ? `Remove what icomp cannot read first:\n${unreadable.map((r) => r.binary || r.engineError).join('\n')}` : '';
  $('clear-inputs').hidden = !ui.inputs.length || busy;
  $('mesh-files').disabled = busy;
  $('add-meshes').setAttribute('aria-disabled', String(busy));
  for (const b of $('input-list').querySelectorAll('button')) b.disabled = busy;
}

function addInputs(fileSet) {
  if (ui.state === 'building') {
    const names = fileSet.map((f) => baseName(f.name));
    showNotice('The inputs are locked during a build', `${names.join(', ')} not added: add ${names.length === 1 ? 'it' : 'them'} once the build is done or cancelled.`);
    return;
  }
  const added = [];
  for (const f of fileSet) {
    const name = baseName(f.name), ext = extensionOf(name);
    const kind = MESH_EXTENSIONS.includes(ext) || ext === 'gltf' ? 'mesh' : ['txt', 'seg'].includes(ext) ? 'labels' : 'other';
    const binary = f.bytes.length ? binaryFileProblem(name, f.bytes) : null;
    const rec = { name, bytes: f.bytes, kind, mesh: null, parseError: null, weights: null, binary: binary && `${name}: ${binary}` };
    if (kind === 'mesh') {
      try { rec.mesh = parseMesh(name, f.bytes); } catch (e) { rec.parseError = e.message; }
    }
    const i = ui.inputs.findIndex((x) => x.name === name);
    if (i >= 0) ui.inputs[i] = rec; else ui.inputs.push(rec);
    added.push(rec);
    // icomp's reader would only quote the binary bytes back; binaryFileProblem says what the file is
    if (kind === 'mesh' && !binary) checkWithEngine(rec);
  }
  renderInputs();
  const binaries = added.filter((r) => r.binary);
  if (binaries.length) showError(binaries.length === 1 ? `Can't use ${binaries[0].name}` : `Can't use ${binaries.length} of the files`, binaries.map((r) => r.binary).join('\n'));
}

// A number field's value, within the field's own min and max: a value outside them is refused
// with a message (and the field marked), never clamped behind the user's back.
function fieldNumber(id, what, { whole = true, unit = '' } = {}) {
  const el = $(id), text = el.value.trim(), n = Number(text);
  const min = el.min === '' ? -Infinity : Number(el.min), max = el.max === '' ? Infinity : Number(el.max);
  const ok = text !== '' && Number.isFinite(n) && (!whole || Number.isInteger(n)) && n >= min && n <= max;
  el.setAttribute('aria-invalid', String(!ok));
  if (ok) return n;
  el.focus();
  throw new Error(`${what} must be a ${whole ? 'whole number' : 'number'} from ${min} to ${max}${unit ? ` ${unit}` : ''}${text === '' ? ' (the field is empty or not a number)' : `, not ${text}`}.`);
}
for (const id of ['example-count', 'example-seed']) $(id).addEventListener('input', () => $(id).removeAttribute('aria-invalid'));

// Reads an uploaded mesh with icomp's own reader (when the engine is loaded): a file icomp cannot
// read is reported at once, and painting is offered only when both readers agree on the vertices.
async function checkWithEngine(rec) {
  if (!engine.ready) return;
  try {
    const r = await engine.request('meshInfo', { name: rec.name, bytes: rec.bytes });
    if (!r.json) return;
    rec.info = JSON.parse(r.json);
    if (rec.mesh && rec.info.vertices !== rec.mesh.positions.length / 3) {
      rec.parseError = `the page reads ${rec.mesh.positions.length / 3} vertices but icomp reads ${rec.info.vertices}; painting is off for this file`;
      rec.mesh = null;
      rec.weights = null;
    }
  } catch (e) {
    rec.engineError = e.message;
    if (ui.inputs.includes(rec)) showError(`icomp cannot read ${rec.name}`, e);
  }
  if (ui.inputs.includes(rec)) renderInputs();
}

// icomp inspect of the inputs as they stand, a moment after each change (the engine's own reading:
// a mesh without labels is reported when it is added, not when the build fails). A later change
// makes an earlier answer stale.
let inspectTimer = null, inspectRound = 0;
function scheduleInspect() {
  clearTimeout(inspectTimer);
  const round = ++inspectRound;
  inspectTimer = setTimeout(async () => {
    const meshes = ui.inputs.filter((r) => r.kind === 'mesh' && !r.binary && !r.engineError);
    if (!engine.ready || ui.state === 'building' || !meshes.length) { hooks.inspect = null; return; }
    let report;
    try {
      const r = await engine.request('inspect', { files: ui.inputs.filter((x) => !x.binary).map((x) => ({ name: x.name, bytes: x.bytes })) });
      report = JSON.parse(r.json);
    } catch (e) {
      report = { problems: [{ kind: 'inspect_failed', severity: 'error', message: e.message }] };
    }
    if (round !== inspectRound) return;
    const problems = (Array.isArray(report.problems) ? report.problems : []).filter((p) => p?.severity === 'error');
    const unlabelled = new Map(problems.filter((p) => p.kind === 'no_labels' && p.mesh).map((p) => [p.mesh, p.message]));
    const before = new Set(ui.inputs.filter((x) => x.noLabels).map((x) => x.name));
    for (const x of ui.inputs) x.noLabels = unlabelled.get(x.name) ?? null;
    hooks.inspect = { buildable: report.buildable ?? null, problems: problems.map((p) => ({ kind: p.kind, mesh: p.mesh ?? null, message: p.message })) };
    renderInputs(false);
    const fresh = ui.inputs.filter((x) => x.noLabels && !before.has(x.name));
    if (fresh.length) showNotice(fresh.length === 1 ? `${fresh[0].name} has no labels` : `${fresh.length} meshes have no labels`, fresh.map((x) => x.noLabels).join('\n'));
  }, 150);
}

function renderInputs(changed = true) {
  if (changed) scheduleInspect();
  const list = $('input-list');
  list.textContent = '';
  for (const rec of ui.inputs) {
    const li = document.createElement('li');
    li.dataset.testid = `input-${slug(rec.name)}`;
    const name = document.createElement('span');
    name.className = 'file-name';
    name.textContent = rec.name;
    name.title = rec.name;
    const meta = document.createElement('span');
    meta.className = 'file-meta';
    if (rec.binary) { meta.textContent = 'not readable'; meta.classList.add('file-warn'); meta.title = rec.binary; }
    else if (rec.engineError) { meta.textContent = 'unreadable'; meta.classList.add('file-warn'); meta.title = rec.engineError; }
    else if (rec.noLabels) { meta.textContent = 'no labels'; meta.classList.add('file-warn'); meta.title = rec.noLabels; }
    else if (rec.kind === 'mesh' && rec.info) {
      meta.textContent = `${rec.info.vertices.toLocaleString('en-US')} v · ${rec.info.faces.toLocaleString('en-US')} f`;
      meta.title = [rec.info.labels?.length ? `labels: ${rec.info.labels.join(', ')}` : '', rec.info.closed_manifold === false ? 'not a closed manifold' : '', rec.info.self_crossings > 0 ? `passes through itself (${rec.info.self_crossings} edges cross a face)` : '', rec.parseError ?? ''].filter(Boolean).join('\n');
    } else if (rec.kind === 'mesh' && rec.mesh) meta.textContent = `${(rec.mesh.positions.length / 3).toLocaleString('en-US')} v`;
    else if (rec.kind === 'mesh') { meta.textContent = 'no preview'; meta.classList.add('file-warn'); meta.title = rec.parseError ?? ''; }
    else meta.textContent = rec.kind === 'labels' ? 'labels' : extensionOf(rec.name) || 'file';
    li.append(name);
    if (rec.weights) {
      const p = document.createElement('span');
      p.className = 'painted';
      p.textContent = 'painted';
      p.title = 'carries painted preservation weights';
      li.append(p);
    }
    li.append(meta);
    if (rec.mesh) {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'button ghost';
      b.textContent = 'Paint';
      b.dataset.testid = `paint-${slug(rec.name)}`;
      b.setAttribute('aria-label', `Paint preservation weights on ${rec.name}`);
      b.addEventListener('click', () => enterPaintUi(rec));
      li.append(b);
    }
    const x = document.createElement('button');
    x.type = 'button';
    x.className = 'icon-button';
    x.textContent = '×';
    x.setAttribute('aria-label', `Remove ${rec.name}`);
    x.addEventListener('click', () => {
      if (ui.state === 'building') return;
      ui.inputs = ui.inputs.filter((r) => r !== rec);
      if (viewer?.paint?.rec === rec) exitPaintUi();
      renderInputs();
    });
    li.append(x);
    list.append(li);
  }
  hooks.inputs = ui.inputs.map((r) => ({ name: r.name, kind: r.kind, vertices: r.mesh ? r.mesh.positions.length / 3 : null, parseError: r.parseError, binary: r.binary,
    engineError: r.engineError ?? null, engineVertices: r.info?.vertices ?? null, painted: !!r.weights, noLabels: r.noLabels ?? null }));
  refreshBuildButtons();
}

async function loadExample() {
  clearError();
  setBusy('Generating the example collection…');
  try {
    const count = fieldNumber('example-count', 'Meshes'), seed = fieldNumber('example-seed', 'Seed');
    const r = await engine.request('example', { count, seed });
    ui.inputs = [];
    addInputs(r.files);
    info(`Example collection: ${r.files.length} files (${count} meshes, seed ${seed}). Paint weights or build the kit.`);
  } catch (e) {
    showError("Couldn't create the example", e);
  } finally {
    setBusy(null);
  }
}

let cancelFlag = null, cancelTimer = null, cancelRequested = false;

async function buildKit() {
  clearError();
  const binaries = ui.inputs.filter((r) => r.binary);
  if (binaries.length) {
    showError("Couldn't build the kit", `${binaries.map((r) => r.binary).join('\n')}\nRemove ${binaries.length === 1 ? 'it' : 'them'} to build.`);
    return;
  }
  const meshes = ui.inputs.filter((f) => f.kind === 'mesh').length;
  const files = ui.inputs.map((f) => ({ name: f.name, bytes: f.bytes.slice() }));
  const weights = {};
  // keyed by the mesh's stem ("381" for 381.off): the name icomp gives a mesh in the kit
  for (const r of ui.inputs) if (r.weights) weights[stem(r.name)] = Array.from(r.weights, (w) => Math.round(w * 1000) / 1000);
  const options = Object.keys(weights).length ? { weights } : {};
  const optionsJson = JSON.stringify(options);
  hooks.lastBuildOptions = { json: optionsJson.length > 4096 ? null : optionsJson, weights: Object.fromEntries(Object.entries(weights).map(([k, v]) => [k, v.length])) };
  exitPaintUi();
  setState('building');
  hooks.activity = 'building kit';
  const bar = $('progress-bar'), label = $('progress-label'), t0 = performance.now();
  $('progress').hidden = false;
  $('cancel-build').hidden = false;
  bar.style.width = '0%';
  bar.setAttribute('aria-valuenow', '0');
  label.textContent = 'Starting…';
  cancelFlag = typeof SharedArrayBuffer !== 'undefined' && crossOriginIsolated ? new SharedArrayBuffer(4) : null;
  // icomp's fraction restarts at 0 with every stage; the bar shows the whole run (lib/progress.js)
  const overall = new BuildProgress(BUILD_STAGES);
  const onProgress = (stage, fraction) => {
    const p = overall.update(stage, fraction), pct = Math.round(100 * p.overall);
    const step = p.index >= 0 ? ` · stage ${p.index + 1} of ${p.count}` : '';
    label.textContent = `${stage.charAt(0).toUpperCase()}${stage.slice(1)}${step} — ${pct}% · ${((performance.now() - t0) / 1000).toFixed(1)} s`;
    bar.style.width = `${100 * p.overall}%`;
    bar.setAttribute('aria-valuetext', `${pct}%, ${stage}`);
    bar.setAttribute('aria-valuenow', String(pct));
    hooks.progress = { stage, fraction, overall: p.overall, index: p.index };
  };
  try {
    const r = await engine.request('build', { files, optionsJson, cancel: cancelFlag }, onProgress, files.map((f) => f.bytes.buffer));
    hooks.buildMs = r.ms;
    hooks.activity = null;
    bar.style.width = '100%';
    label.textContent = `Built in ${(r.ms / 1000).toFixed(1)} s`;
    bar.setAttribute('aria-valuenow', '100');
    await openKit(r.files, `Kit built in the browser (${meshes} meshes)`);
  } catch (e) {
    hooks.activity = null;
    if (cancelRequested) {
      label.textContent = 'Cancelled';
      bar.style.width = '0%';
      info('Build cancelled.');
    } else {
      label.textContent = 'Build failed';
      showError("Couldn't build the kit", e);
    }
  } finally {
    cancelRequested = false;
    clearTimeout(cancelTimer);
    $('cancel-build').hidden = true;
    if (ui.state === 'building') setState(ui.kit ? 'ready' : 'idle');
    refreshBuildButtons();
  }
}

function cancelBuild() {
  cancelRequested = true;
  hooks.cancelRequested = true;
  $('progress-label').textContent = 'Cancelling…';
  if (cancelFlag) Atomics.store(new Int32Array(cancelFlag), 0, 1);
  // A stage that does not report progress cannot see the flag: stop the worker after a grace period.
  cancelTimer = setTimeout(() => engine.restart('build cancelled'), cancelFlag ? 1500 : 0);
}

$('load-example').addEventListener('click', () => loadExample());
// The empty state's shortcut: the example's meshes, built at once (the Build card shows the progress).
$('empty-example').addEventListener('click', async () => {
  $('build-card').open = true;
  await loadExample();
  if (ui.inputs.some((f) => f.kind === 'mesh') && ui.state !== 'error') await buildKit();
});
$('build-kit').addEventListener('click', () => buildKit());
$('cancel-build').addEventListener('click', () => cancelBuild());
$('clear-inputs').addEventListener('click', () => { exitPaintUi(); ui.inputs = []; renderInputs(); });
$('mesh-files').addEventListener('change', async (ev) => {
  addInputs(await filesFromInput(ev.target.files));
  ev.target.value = '';
});
for (const id of ['kit-folder', 'kit-files']) {
  $(id).addEventListener('change', async (ev) => {
    const files = await filesFromInput(ev.target.files);
    ev.target.value = '';
    if (files.length) await openKit(files, kitLabelFrom(files));
  });
}

function kitLabelFrom(files) {
  const first = files.find((f) => f.name.includes('/'));
  if (first) return first.name.split('/')[0];
  const zip = files.find((f) => /\.zip$/i.test(f.name));
  return zip ? zip.name : 'Kit';
}

// File-picker labels behave as buttons from the keyboard too.
for (const l of document.querySelectorAll('label[role="button"]')) {
  l.addEventListener('keydown', (ev) => {
    if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); $(l.htmlFor).click(); }
  });
}

// ---------------------------------------------------------------- paint mode
function enterPaintUi(rec) {
  if (!viewer) return;
  rec.strokes ??= { past: [], future: [] };
  viewer.enterPaint(rec, () => {
    hooks.paint.painted = rec.weights ? rec.weights.reduce((n, w) => n + (w !== 1), 0) : 0;
    if (!!document.querySelector(`[data-testid="input-${slug(rec.name)}"] .painted`) !== !!rec.weights) renderInputs(false);
  }, (step) => {
    rec.strokes.past.push(step);
    if (rec.strokes.past.length > HISTORY_LIMIT) rec.strokes.past.shift();
    rec.strokes.future = [];
    refreshHistoryButtons();
  });
  viewer.setBrush({ radiusPct: Number($('brush-radius').value), value: Number($('brush-weight').value), erase: $('brush-erase').checked });
  $('paint-mesh-name').textContent = rec.name;
  $('paint-bar').hidden = false;
  $('empty-state').hidden = true;
  $('heat-legend').hidden = true;
  $('chimera-status').hidden = true;
  hooks.paint = { active: true, mesh: rec.name, painted: rec.weights ? rec.weights.reduce((n, w) => n + (w !== 1), 0) : 0 };
  refreshHistoryButtons();
  info(`Painting ${rec.name}: higher weight = that region keeps its shape when components are made compatible (§7.3).`);
}

function exitPaintUi() {
  if (!viewer?.paint) return;
  viewer.exitPaint();
  $('paint-bar').hidden = true;
  $('empty-state').hidden = !!ui.kit;
  $('heat-legend').hidden = !viewer.heatOn;
  $('chimera-status').hidden = !ui.kit || hooks.chimera.status === 'off';
  hooks.paint = { active: false, mesh: null };
  renderInputs(false);
  refreshHistoryButtons();
}

// Undo / redo of the strokes (drags, Fill, Clear) on the mesh being painted; each mesh keeps its own.
function replayStroke(undo) {
  const rec = viewer?.paint?.rec;
  const from = undo ? rec?.strokes.past : rec?.strokes.future, to = undo ? rec?.strokes.future : rec?.strokes.past;
  if (!from?.length) return;
  const step = from.pop();
  to.push(step);
  viewer.replayStroke(step, undo);
  refreshHistoryButtons();
}

// Ctrl+Z undoes, Ctrl+Shift+Z and Ctrl+Y redo (Cmd on a Mac): strokes while painting, else picks.
// A text or number field keeps the browser's own undo of its text.
window.addEventListener('keydown', (ev) => {
  const key = ev.key.toLowerCase();
  if (!(ev.ctrlKey || ev.metaKey) || ev.altKey || (key !== 'z' && key !== 'y')) return;
  const el = document.activeElement;
  if (el?.isContentEditable || el?.tagName === 'TEXTAREA' || (el?.tagName === 'INPUT' && !['range', 'checkbox', 'radio', 'button', 'file'].includes(el.type))) return;
  ev.preventDefault();
  const redo = key === 'y' || ev.shiftKey;
  if (viewer?.paint) replayStroke(!redo);
  else if (redo) redoPick();
  else undoPick();
});

// The legend's ramp is drawn from the same colour function as the painted mesh.
$('paint-ramp').style.background = paintRampCss();
for (const tick of document.querySelectorAll('#paint-legend [data-weight]')) tick.style.left = `${100 * Number(tick.dataset.weight) / PAINT_MAX}%`;
function showBrushOnLegend() {
  const w = $('brush-erase').checked ? 1 : Number($('brush-weight').value);
  $('paint-marker').style.left = `${100 * w / PAINT_MAX}%`;
  $('paint-marker').title = `brush: weight ${w}`;
}
showBrushOnLegend();

$('brush-radius').addEventListener('input', () => { $('brush-radius-out').textContent = `${$('brush-radius').value}%`; viewer.setBrush({ radiusPct: Number($('brush-radius').value) }); });
$('brush-weight').addEventListener('input', () => { $('brush-weight-out').textContent = $('brush-weight').value; viewer.setBrush({ value: Number($('brush-weight').value) }); showBrushOnLegend(); });
$('brush-erase').addEventListener('change', () => { viewer.setBrush({ erase: $('brush-erase').checked }); showBrushOnLegend(); });
$('paint-fill').addEventListener('click', () => viewer.fillPaint(Number($('brush-weight').value)));
$('paint-clear').addEventListener('click', () => viewer.fillPaint(1));
$('paint-undo').addEventListener('click', () => replayStroke(true));
$('paint-redo').addEventListener('click', () => replayStroke(false));
$('paint-done').addEventListener('click', () => exitPaintUi());

// ---------------------------------------------------------------- drag and drop
async function droppedFiles(dt) {
  const entries = [...dt.items].map((i) => i.webkitGetAsEntry?.()).filter(Boolean);
  if (!entries.length) return filesFromInput(dt.files);
  const out = [];
  const walk = async (entry, prefix) => {
    if (entry.isFile) {
      const file = await new Promise((ok, fail) => entry.file(ok, fail));
      out.push({ name: prefix + entry.name, bytes: new Uint8Array(await file.arrayBuffer()) });
    } else if (entry.isDirectory) {
      const reader = entry.createReader();
      for (;;) {
        const batch = await new Promise((ok, fail) => reader.readEntries(ok, fail));
        if (!batch.length) break;
        for (const e of batch) await walk(e, `${prefix}${entry.name}/`);
      }
    }
  };
  for (const e of entries) await walk(e, '');
  return out;
}

let dragDepth = 0;
window.addEventListener('dragenter', (ev) => { if (ev.dataTransfer?.types?.includes('Files')) { dragDepth++; $('drop-overlay').hidden = false; } });
window.addEventListener('dragleave', () => { if (--dragDepth <= 0) { dragDepth = 0; $('drop-overlay').hidden = true; } });
window.addEventListener('dragover', (ev) => ev.preventDefault());
window.addEventListener('drop', async (ev) => {
  ev.preventDefault();
  dragDepth = 0;
  $('drop-overlay').hidden = true;
  try {
    const files = await droppedFiles(ev.dataTransfer);
    if (files.some((f) => baseName(f.name) === 'kit.json' || /\.zip$/i.test(f.name))) await openKit(files, kitLabelFrom(files));
    else if (files.some((f) => MESH_EXTENSIONS.includes(extensionOf(f.name)))) { $('build-card').open = true; addInputs(files); }
    else showError('Nothing to open', `none of the ${files.length} dropped file(s) is a kit (kit.json, .zip) or a mesh (${MESH_EXTENSIONS.join(', ')})`);
  } catch (e) {
    showError("Couldn't read the dropped files", e);
  }
});

// ---------------------------------------------------------------- never a blank screen
window.addEventListener('error', (ev) => { if (ev.error || ev.message) showError('Unexpected error', ev.error?.message ?? ev.message); });
window.addEventListener('unhandledrejection', (ev) => showError('Unexpected error', ev.reason?.message ?? String(ev.reason)));

// ?kit=/url/of/kit/folder/ opens a kit served over HTTP (e.g. node web/serve.mjs --mount /kits/=DIR).
// Viewing needs kit.json, report.json (the Print card) and the GLBs; the STL and 3MF files (most
// of a kit's bytes) are fetched when an export needs them (fetchDeferred).
const isViewFile = (p) => /\.glb$/i.test(p);
// The bytes of a file of a kit opened by URL that is still downloading (openKit's pending).
const ARRIVING = new Uint8Array(0);

// Fetches kit-relative paths under root with the progress in the busy notice and hooks.download:
// the share of files done, a file in flight counted by its bytes read (of its Content-Length).
// Returns [{name, bytes}] of those found; a missing file fails when required(path).
async function fetchKitFiles(root, paths, what, required = () => true) {
  return startKitFiles(root, paths, what, required).all;
}

// fetchKitFiles's downloads, started in the order of `paths` (with `urgent`: those in it at once and
// at a high priority, the others once `later` resolves): {each: Map(path -> Promise<{name, bytes} |
// null>), all: Promise<[{name, bytes}]>}. The progress counts them all from the start. The promises
// may be left unawaited: a failure is seen by whoever awaits them, never unhandled.
function startKitFiles(root, paths, what, required = () => true, urgent = null, later = null) {
  const state = { what, files: paths.length, done: 0, bytes: 0, fraction: 0 };
  const partial = new Map();
  const show = () => {
    state.fraction = paths.length ? (state.done + [...partial.values()].reduce((n, f) => n + f, 0)) / paths.length : 1;
    hooks.download = { ...state };
    setBusy(`${what}… ${Math.floor(100 * state.fraction)}% (${state.done} of ${paths.length} files, ${bytesText(state.bytes)})`);
  };
  show();
  const one = async (path) => {
    const url = new URL(path.split('/').map(encodeURIComponent).join('/'), root);   // "a:b", "?", "#" stay file names
    if (urgent && !urgent.has(path)) await later;
    const r = await prefetched(url.href) ?? await fetch(url, urgent ? { priority: urgent.has(path) ? 'high' : 'low' } : {});
    if (!r.ok) { if (required(path)) throw new Error(`${url.pathname}: HTTP ${r.status}`); ++state.done; show(); return null; }
    const length = Number(r.headers.get('content-length')) || 0, chunks = [];
    let got = 0;
    for (const reader = r.body.getReader(); ;) {
      const { done, value } = await reader.read();
      if (done) break;
      chunks.push(value);
      got += value.length;
      state.bytes += value.length;
      if (length) partial.set(path, Math.min(1, got / length));
      show();
    }
    partial.delete(path);
    ++state.done;
    show();
    const bytes = new Uint8Array(got);
    let at = 0;
    for (const c of chunks) { bytes.set(c, at); at += c.length; }
    return { name: path, bytes };
  };
  const each = new Map(paths.map((p) => [p, one(p)]));
  const all = Promise.all(each.values()).then((files) => files.filter(Boolean));
  for (const p of [...each.values(), all]) p.catch(() => {});
  return { each, all };
}

// The response index.html's prefetch asked for (once: a later fetch asks again), or null.
function prefetched(url) {
  const pre = window.__kitPrefetch;
  if (!pre) return null;
  pre.taken.add(url);
  const r = pre.responses.get(url) ?? null;
  pre.responses.delete(url);
  return r;
}

// Brings the deferred files among `paths` of a kit opened by URL into the kit (kept for the next export).
async function fetchDeferred(paths) {
  const missing = [...new Set(paths)].filter((p) => !ui.kit.files.has(p));
  if (!missing.length) return;
  if (!ui.remote) throw new Error(`the kit has no ${missing.slice(0, 3).join(', ')}${missing.length > 3 ? ', …' : ''}`);
  const { root } = ui.remote;
  try {
    for (const f of await fetchKitFiles(root, missing, `Downloading ${missing.length} file${missing.length === 1 ? '' : 's'}`)) {
      ui.kit.files.set(f.name, f.bytes);
      ui.remote.deferred.delete(f.name);
    }
  } finally {
    setBusy(null);
  }
  hooks.kit = { ...hooks.kit, files: [...ui.kit.files.keys()], deferred: [...ui.remote.deferred] };
}

// The GLBs a kit opened by URL shows first: those of the pick it opens with (as openKit chooses it:
// the link's pick, else the first that assembles), heat maps of components included.
function openingGlbs(kit) {
  const base = firstAssemblingPick(kit) ?? kit.slots.map((s) => s.components[0] ?? null);
  const pick = (ui.linkHash && pickFromHash(kit, ui.linkHash, base)?.pick) || base;
  return pick.filter((ci) => ci !== null).flatMap((ci) => [kit.components[ci].glb, kit.components[ci].heat]).filter(Boolean);
}

async function openKitFromUrl(base) {
  const timing = { start: performance.now() };
  hooks.openTiming = timing;
  const root = new URL(base.endsWith('/') ? base : `${base}/`, location.href);
  $('empty-state').hidden = true;
  setBusy('Downloading kit…');
  try {
    const [manifest] = await fetchKitFiles(root, ['kit.json'], 'Downloading kit.json');
    timing.kitJson = performance.now();
    // Only paths inside the kit folder are fetched (kit.js refuses "../", "/etc/…" as icomp does).
    const paths = kitFilePaths(readKitManifest(manifest.bytes));
    const view = paths.filter(isViewFile);
    // The chimera first: its GLBs are asked for at once and at a high priority, with report.json (the
    // Print card), and openKit shows it as soon as they are here; the other GLBs are asked for once
    // its frame is on screen (openKit's pending, `release`), so that their responses do not hold up
    // the page meanwhile. The kit is read from kit.json alone to know which those are (every GLB ARRIVING).
    const skeleton = [manifest, ...view.map((p) => ({ name: p, bytes: ARRIVING }))];
    let first = [];
    try { first = openingGlbs(parseKit(kitFileMap(skeleton))); } catch { /* openKit names the problem */ }
    const urgent = new Set([...first, 'report.json']);
    let release;
    const later = new Promise((ok) => { release = ok; });
    // report.json is optional (the Print card), and so is a heat map
    const download = startKitFiles(root, [...first, 'report.json', ...view.filter((p) => !urgent.has(p))], 'Downloading kit',
                                   (p) => p !== 'report.json' && !p.startsWith('heatmaps/'), urgent, later);
    const here = new Map();
    for (const p of ['report.json', ...first]) here.set(p, await download.each.get(p));
    timing.downloaded = performance.now();
    const files = [manifest, ...[...here.values()].filter(Boolean), ...view.filter((p) => !urgent.has(p)).map((p) => ({ name: p, bytes: ARRIVING }))];
    const pending = new Map(view.filter((p) => !urgent.has(p)).map((p) => [p, download.each.get(p)]));
    await openKit(files, root.pathname.replace(/\/$/, '').split('/').pop() || 'kit', { root, deferred: new Set(paths.filter((p) => !isViewFile(p))) }, timing, pending, release);
  } catch (e) {
    showError("Couldn't open the kit", e);
    $('empty-state').hidden = !!ui.kit;
  } finally {
    if (hooks.openTiming === timing) setBusy(null);      // else another kit is opening meanwhile
    // every component is here (openKit returns once they are), the chimera on screen
    requestAnimationFrame(() => requestAnimationFrame(() => { if (!engine.worker) engine.start(); }));
  }
}

setState('idle');
if (params.get('kit')) openKitFromUrl(params.get('kit'));
Object.defineProperty(hooks, 'viewer', { value: viewer, enumerable: false });   // for profiling from tests
hooks.pageReady = true;
