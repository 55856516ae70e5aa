#!/usr/bin/env node
// Page speed against the native CLI (the configurator issue's target: building the built-in example
// in the page takes at most 2× the native CLI; a slot change re-renders within 100 ms).
//   node bench/bench_page.mjs [--repeats N] [--icomp PATH] [--wasm-dir DIR]
// Each repeat builds the example once with the native CLI (`icomp build`, one thread, wall time)
// and once in the page (tests/browser/browser_test.mjs --test build_example: the worker's own build
// time, the wall time from the click to the kit on screen, and the in-page swap + render time of
// two slot changes). Both build the page's default example (3 creatures, seed 1; `icomp example`
// alone writes 6). The page is measured twice: cold (the example asked for at once, which stops the
// engine's idle warm-up, web/worker.js) and warm (after the warm-up has finished). The two kinds of build alternate,
// so drift of the machine's speed hits both alike. Prints one JSON document with the medians and
// the ratio page / native.
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const argv = process.argv.slice(2);
const opt = (k, d) => { const i = argv.indexOf(k); return i >= 0 ? argv[i + 1] : d; };
const repeats = Number(opt('--repeats', '3'));
const icomp = resolve(opt('--icomp', join(REPO, 'build', 'native', 'native_cli', 'icomp')));
const wasmDir = resolve(opt('--wasm-dir', join(REPO, 'build', 'wasm', 'wasm')));
for (const [what, path] of [['native CLI', icomp], ['wasm module', join(wasmDir, 'icomp.mjs')]])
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
try {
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
} finally {
  rmSync(work, { recursive: true, force: true });
}
const nativeMedian = median(native), pageMedian = median(page);
console.log(JSON.stringify({
  name: 'page_build_example', repeats,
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
}, null, 1));
