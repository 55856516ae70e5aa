#!/usr/bin/env node
// Page speed against the native CLI (the configurator issue's target: building the built-in example
// in the page takes at most 2× the native CLI; a slot change re-renders within 100 ms), and opening a
// kit by URL against the page of an older commit (the target: at least 2× faster than 60431bb).
//   node bench/bench_page.mjs [--repeats N] [--icomp PATH] [--wasm-dir DIR]
//                             [--kit DIR [--old-rev REV] [--url-repeats N]] [--url-only]
// Each repeat builds the example once with the native CLI (`icomp build`, one thread, wall time)
// and once in the page (tests/browser/browser_test.mjs --test build_example: the worker's own build
// time, the wall time from the click to the kit on screen, and the in-page swap + render time of
// two slot changes). Both build the page's default example (3 creatures, seed 1; `icomp example`
// alone writes 6). The page is measured twice: cold (the example asked for at once, which stops the
// engine's idle warm-up, web/worker.js) and warm (after the warm-up has finished). The two kinds of build alternate,
// so drift of the machine's speed hits both alike. Prints one JSON document with the medians and
// the ratio page / native.
// --kit DIR (a built kit folder, e.g. FourLeg's): each of --url-repeats rounds (default --repeats)
// opens web/index.html?kit=… once with this checkout's web/ and once with --old-rev's (default
// 60431bb, taken by `git archive`; the same wasm module, three.js and server), alternating which
// goes first, each in a fresh Chromium profile (nothing cached), and measures from the navigation's
// start to the first frame on screen holding the opening chimera: the page's own clock
// (window.__icomp.lastSwap: the pick's start `at` plus `frameMs`, two animation frames later); and
// until every component is loaded (state ready). The newer page also reports its opening's phases
// (window.__icomp.openTiming) and when its thumbnails were all drawn. --url-only skips the build part.
import { spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const argv = process.argv.slice(2);
const opt = (k, d) => { const i = argv.indexOf(k); return i >= 0 ? argv[i + 1] : d; };
const repeats = Number(opt('--repeats', '3'));
const urlKit = opt('--kit', null) && resolve(opt('--kit'));
const oldRev = opt('--old-rev', '60431bb');
const urlRepeats = Number(opt('--url-repeats', String(repeats)));
const urlOnly = argv.includes('--url-only');
const icomp = resolve(opt('--icomp', join(REPO, 'build', 'native', 'native_cli', 'icomp')));
const wasmDir = resolve(opt('--wasm-dir', join(REPO, 'build', 'wasm', 'wasm')));
const needed = [...(urlOnly ? [] : [['native CLI', icomp]]), ['wasm module', join(wasmDir, 'icomp.mjs')], ...(urlKit ? [['kit', join(urlKit, 'kit.json')]] : [])];
if (urlOnly && !urlKit) { console.error('bench_page: --url-only needs --kit DIR'); process.exit(2); }
for (const [what, path] of needed)
  if (!existsSync(path)) { console.error(`bench_page: no ${what} at ${path} (build it first, see README)`); process.exit(2); }
if (!(repeats >= 1)) { console.error('bench_page: --repeats must be at least 1'); process.exit(2); }

const median = (xs) => { const s = [...xs].sort((a, b) => a - b); const n = s.length; return n % 2 ? s[n >> 1] : (s[n / 2 - 1] + s[n / 2]) / 2; };
const work = mkdtempSync(join(tmpdir(), 'icomp-bench-page-'));
const run = (cmd, args) => {
  const r = spawnSync(cmd, args, { encoding: 'utf8', maxBuffer: 64 << 20 });
  if (r.status !== 0) throw new Error(`${cmd} ${args.join(' ')} failed (${r.status}): ${(r.stderr || r.stdout).slice(-800)}`);
  return r.stdout;
};
// The page's defaults (web/index.html: #example-count, #example-seed); checked in the page below.
const PAGE_EXAMPLE = { count: 3, seed: 1 };
const native = [], page = [], pageWall = [], pageWarm = [], warmUp = [], swaps = [];
const urlOpen = { new: [], old: [], order: [] };
try {
  if (!urlOnly) {
    const collection = join(work, 'example');
    run(icomp, ['example', collection, '--count', String(PAGE_EXAMPLE.count), '--seed', String(PAGE_EXAMPLE.seed)]);
    for (let k = 0; k < repeats; ++k) {
      const t0 = process.hrtime.bigint();
      run(icomp, ['build', collection, '--out', join(work, `kit-${k}`), '--threads', '1']);
      native.push(Number(process.hrtime.bigint() - t0) / 1e9);
      const pageRun = (extra) => {
        const out = run(process.execPath, [join(REPO, 'tests', 'browser', 'browser_test.mjs'), '--test', 'build_example',
                                           '--wasm-dir', wasmDir, '--out', join(work, `page-${k}${extra.join('')}`), ...extra]);
        const result = JSON.parse(out).results[0];
        if (!result.ok || !(result.metrics.buildMs > 0)) throw new Error(`page build failed: ${JSON.stringify(result.checks.filter((c) => !c.ok))}`);
        return result;
      };
      const warm = pageRun(['--warm']);
      pageWarm.push(warm.metrics.buildMs / 1000);
      warmUp.push(warm.metrics.warm.ms / 1000);
      const result = pageRun([]);
      const used = result.metrics.example;
      if (!used || used.count !== PAGE_EXAMPLE.count || used.seed !== PAGE_EXAMPLE.seed)
        throw new Error(`the page built example ${JSON.stringify(used)}, the CLI ${JSON.stringify(PAGE_EXAMPLE)}: update PAGE_EXAMPLE`);
      page.push(result.metrics.buildMs / 1000);
      pageWall.push(result.metrics.buildWallMs / 1000);
      for (const s of result.metrics.slotChange) swaps.push(s.swapMs);
    }
  }
  if (urlKit) {
    const oldTree = join(work, `web-${oldRev}`);
    mkdirSync(oldTree);
    const tar = spawnSync('sh', ['-c', `git -C "$1" archive "$2" web | tar -x -C "$3"`, 'sh', REPO, oldRev, oldTree], { encoding: 'utf8' });
    if (tar.status !== 0) throw new Error(`git archive ${oldRev} web failed: ${tar.stderr}`);
    for (let k = 0; k < urlRepeats; ++k) {
      // alternate which page goes first, so drift of the machine's speed hits both alike
      const order = k % 2 ? ['old', 'new'] : ['new', 'old'];
      for (const which of order) urlOpen[which].push(await openByUrl(which === 'new' ? join(REPO, 'web') : join(oldTree, 'web'), urlKit, join(work, `profile-${k}-${which}`)));
      urlOpen.order.push(order.join(','));
    }
  }
} finally {
  rmSync(work, { recursive: true, force: true });
}

// One opening of kitDir by URL with the page in webDir, in a fresh Chromium profile: the ms from the
// navigation's start to the first frame showing the opening chimera, and what the page says of its phases.
async function openByUrl(webDir, kitDir, profile) {
  const require = createRequire(join(REPO, 'package.json'));
  const { chromium } = require('playwright-core');
  const { createIcompServer, defaultMounts, listen } = await import('../web/serve.mjs');
  const mounts = defaultMounts(wasmDir).map(([url, dir]) => [url, url === '/web/' ? webDir : dir]);
  const server = createIcompServer([...mounts, ['/bench-kit/', kitDir]]);
  const base = await listen(server, 0);
  mkdirSync(profile, { recursive: true });
  const args = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                '--disable-background-networking', '--disable-component-update', '--disable-sync'];
  let ctx;
  try {
    ctx = await chromium.launchPersistentContext(profile, { executablePath: '/usr/bin/chromium', headless: true, args, viewport: { width: 1280, height: 800 } });
    const tab = ctx.pages()[0] ?? await ctx.newPage();
    const errors = [];
    tab.on('pageerror', (e) => errors.push(e.message));
    await tab.goto(`${base}/web/index.html?kit=/bench-kit/`);
    // the first frame holding the opening chimera (the newer page shows it before the kit's other
    // components have arrived, and is 'ready' once they have)
    await tab.waitForFunction(() => window.__icomp?.lastSwap?.frameMs != null || window.__icomp?.state === 'error' && !window.__icomp.kit, null, { timeout: 300000, polling: 20 });
    const shown = await tab.evaluate(() => ({ placed: window.__icomp.placements.length, onScreenMs: window.__icomp.lastSwap ? window.__icomp.lastSwap.at + window.__icomp.lastSwap.frameMs : null }));
    await tab.waitForFunction(() => ['ready', 'error'].includes(window.__icomp.state), null, { timeout: 300000, polling: 20 });
    const ready = await tab.evaluate(() => ({ ms: performance.now(), state: window.__icomp.state, error: window.__icomp.error, kit: window.__icomp.kit }));
    if (!ready.kit || !shown.placed || ready.state !== 'ready' || errors.length) throw new Error(`${webDir}: the kit did not open: ${JSON.stringify({ ...shown, ...ready, errors })}`);
    // the newer page: its thumbnails (drawn after the chimera) and its own account of the phases
    await tab.waitForFunction(() => !window.__icomp.thumbnails || window.__icomp.thumbnails.done === window.__icomp.thumbnails.total, null, { timeout: 300000, polling: 100 });
    // ... and when its engine was loaded (it starts once the kit is open)
    await tab.waitForFunction(() => window.__icomp.wasmReadyMs === undefined || window.__icomp.wasm !== 'loading', null, { timeout: 300000, polling: 100 });
    const after = await tab.evaluate(() => ({ timing: window.__icomp.openTiming ?? null, wasmReadyMs: window.__icomp.wasmReadyMs ?? null }));
    return { ms: shown.onScreenMs, readyMs: ready.ms, thumbnailsMs: after.timing?.thumbnails ?? null, wasmReadyMs: after.wasmReadyMs,
             components: ready.kit.components, placed: shown.placed, timing: after.timing };
  } finally {
    await ctx?.close();
    server.close();
  }
}
const nativeMedian = median(native), pageMedian = median(page);
const ms = (runs) => runs.map((r) => r.ms);
const urlReport = urlKit && {
  kit: urlKit, repeats: urlRepeats, components: urlOpen.new[0]?.components, old_rev: oldRev, order: urlOpen.order,
  // from the navigation's start to the opening chimera on screen
  new_ms: { median: median(ms(urlOpen.new)), runs: ms(urlOpen.new) },
  old_ms: { median: median(ms(urlOpen.old)), runs: ms(urlOpen.old) },
  old_over_new: median(ms(urlOpen.old)) / median(ms(urlOpen.new)), target_old_over_new: 2,
  // ... to every component loaded (state 'ready', seen within 20 ms), and the newer page's thumbnails all drawn
  new_ready_ms: { median: median(urlOpen.new.map((r) => r.readyMs)), runs: urlOpen.new.map((r) => r.readyMs) },
  old_ready_ms: { median: median(urlOpen.old.map((r) => r.readyMs)), runs: urlOpen.old.map((r) => r.readyMs) },
  new_thumbnails_ms: { median: median(urlOpen.new.map((r) => r.thumbnailsMs ?? NaN)), runs: urlOpen.new.map((r) => r.thumbnailsMs) },
  new_engine_ready_ms: { median: median(urlOpen.new.map((r) => r.wasmReadyMs ?? NaN)), runs: urlOpen.new.map((r) => r.wasmReadyMs) },
  new_phases_ms: urlOpen.new.map((r) => r.timing),
};
const buildReport = urlOnly ? {} : {
  native_cli_seconds: { median: nativeMedian, runs: native },
  page_build_seconds: { median: pageMedian, runs: page },
  page_build_wall_seconds: { median: median(pageWall), runs: pageWall },
  page_build_after_warm_up_seconds: { median: median(pageWarm), runs: pageWarm },
  warm_up_seconds: { median: median(warmUp), runs: warmUp },
  example: PAGE_EXAMPLE,
  page_over_native: pageMedian / nativeMedian, page_wall_over_native: median(pageWall) / nativeMedian,
  page_after_warm_up_over_native: median(pageWarm) / nativeMedian,
  target_page_over_native: 2,
  slot_change_ms: { median: median(swaps), max: Math.max(...swaps), runs: swaps }, target_slot_change_ms: 100,
};
console.log(JSON.stringify({ name: 'page_build_example', repeats, ...buildReport, ...(urlKit ? { open_kit_by_url: urlReport } : {}) }, null, 1));
