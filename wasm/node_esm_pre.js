// --pre-js for the ES-module build (-sMODULARIZE -sEXPORT_ES6) with Debian's emscripten 3.1.6, so
// one icomp.mjs loads in browsers, workers and node. 3.1.6's node path expects CommonJS
// (require, __dirname) and would fetch() the .wasm by URL, which node's fetch refuses for file://.
// _scriptDir is import.meta.url (set by the ES6 wrapper; import.meta itself breaks 3.1.6's minifier).
var icompInNode = typeof process == 'object' && typeof process.versions == 'object' &&
                  typeof process.versions.node == 'string';
var require = icompInNode ? process.getBuiltinModule('module').createRequire(_scriptDir) : undefined;
var __dirname = icompInNode ? require('path').dirname(require('url').fileURLToPath(_scriptDir)) : undefined;
var fetch = icompInNode ? undefined : globalThis.fetch;
if (icompInNode && !Module['locateFile'])
  Module['locateFile'] = function (path, scriptDirectory) { return scriptDirectory + path; };
