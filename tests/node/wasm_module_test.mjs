// The wasm module loads in node as an ES module, reads meshes from bytes, and turns C++ errors
// into JavaScript Errors with the same message. usage: node wasm_module_test.mjs path/to/icomp.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { pathToFileURL } from 'node:url';

const modulePath = process.argv[2];
const { default: createIcomp } = await import(pathToFileURL(modulePath).href);
const icomp = await createIcomp();
const encode = (s) => new TextEncoder().encode(s);
const tetrahedron = 'OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n';

test('version names icomp', () => {
  assert.match(icomp.version(), /^icomp \d+\.\d+\.\d+$/);
});

test('a tetrahedron read from bytes is a closed genus-0 manifold', () => {
  const info = JSON.parse(icomp.readMeshInfo(encode(tetrahedron), 'tet.off'));
  assert.equal(info.vertices, 4);
  assert.equal(info.faces, 4);
  assert.equal(info.closed_manifold, true);
  assert.equal(info.genus, 0);
});

test('a bad mesh throws a JavaScript Error naming the file and the face', () => {
  const broken = tetrahedron.replace('3 1 2 3', '3 1 2 9');
  assert.throws(() => icomp.readMeshInfo(encode(broken), 'broken.off'),
                (e) => e instanceof Error && /broken\.off/.test(e.message) && /face 3/.test(e.message));
});

test('convertMesh round-trips through the C++ writers', () => {
  const out = icomp.convertMesh(encode(tetrahedron), 'tet.off', 'tet.off');
  assert.ok(out instanceof Uint8Array);
  const info = JSON.parse(icomp.readMeshInfo(out, 'again.off'));
  assert.equal(info.faces, 4);
});
