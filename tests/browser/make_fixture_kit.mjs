#!/usr/bin/env node
// Writes the hand-made fixture kit (tests/browser/fixture_kit.mjs) as a folder, like `icomp build`:
//   node tests/browser/make_fixture_kit.mjs OUT_DIR [--collection] [--cycle]
// --collection also writes the matching source meshes (OFF + labels) under OUT_DIR/collection/;
// --cycle writes the fixture with a cycle of borders instead (cycleKitFileSet).
import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { kitFileSet, cycleKitFileSet, fixtureCollection } from './fixture_kit.mjs';

export function writeFixtureKit(outDir, { collection = false, cycle = false } = {}) {
  const written = [];
  const put = (base, files) => {
    for (const f of files) {
      const p = join(base, f.name);
      mkdirSync(dirname(p), { recursive: true });
      writeFileSync(p, f.bytes);
      written.push(p);
    }
  };
  put(outDir, cycle ? cycleKitFileSet() : kitFileSet());
  if (collection) put(join(outDir, 'collection'), fixtureCollection());
  return written;
}

if (process.argv[1] && resolve(process.argv[1]) === resolve(new URL(import.meta.url).pathname)) {
  const args = process.argv.slice(2), out = args.find((a) => !a.startsWith('--'));
  if (!out) { console.error('usage: node tests/browser/make_fixture_kit.mjs OUT_DIR [--collection] [--cycle]'); process.exit(2); }
  const files = writeFixtureKit(resolve(out), { collection: args.includes('--collection'), cycle: args.includes('--cycle') });
  console.log(JSON.stringify({ kit: resolve(out), files: files.length }));
}
