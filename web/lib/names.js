// The names a user knows, in what the engine says. The wasm bindings stage each upload as
// /input-<n>/<file> (wasm/icomp_bindings.cpp, stage_files), so the engine names a file by that path
// and a collection without a manifest by its folder, "input-<n>". No dependencies.

const STAGED_PATH = /\/input-\d+\//g;
const STAGING_NAME = /(?<![\w./-])input-\d+(?![\w./-])/g;
// Control characters, and the replacement character a byte that is not UTF-8 turns into: what a
// binary file quoted in a message ("found '\x89PNG'") leaves behind.
const UNPRINTABLE = /[\u0000-\u0008\u000b\u000c\u000e-\u001f\u007f\ufffd]/g;

// "/input-2/bad.off:10: face 3 ..." -> "bad.off:10: face 3 ..."; "input-1: no labels" -> "the
// uploaded files: no labels"; unprintable characters become "?".
export function userFacingText(text) {
  return String(text).replace(STAGED_PATH, '').replace(STAGING_NAME, 'the uploaded files').replace(UNPRINTABLE, '?');
}

// Whether a kit's name is the staging folder's, not one a manifest gave.
export function isStagingName(name) {
  return /^input-\d+$/.test(String(name));
}
