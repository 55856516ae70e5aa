// Opens a zip archive with the tools its users have: Python's zipfile (testzip() reads every entry
// and checks its CRC; a 3MF entry, itself a zip, is opened the same way) and Info-ZIP `unzip -t`.
// The page's own reader accepted the broken archives of issue #37, so it never judges what the
// page writes.   checkWithZipTools(path) -> {python: {names, bad, nested} | {error}, unzip: {status, output} | {missing}}
import { spawnSync } from 'node:child_process';

const PYTHON = `
import io, json, sys, zipfile
out = {}
try:
    z = zipfile.ZipFile(sys.argv[1])
    out['names'] = z.namelist()
    out['bad'] = z.testzip()
    out['nested'] = {}
    for n in out['names']:
        if n.lower().endswith('.3mf'):
            try:
                inner = zipfile.ZipFile(io.BytesIO(z.read(n)))
                out['nested'][n] = {'bad': inner.testzip(), 'names': inner.namelist()}
            except Exception as e:
                out['nested'][n] = {'error': f'{type(e).__name__}: {e}'}
except Exception as e:
    out = {'error': f'{type(e).__name__}: {e}'}
print(json.dumps(out))
`;

export function checkWithZipTools(path) {
  const py = spawnSync('python3', ['-c', PYTHON, path], { encoding: 'utf8', timeout: 60000 });
  let python;
  try { python = JSON.parse(py.stdout); } catch { python = { error: `python3 did not answer (status ${py.status}): ${(py.stderr || py.error?.message || '').slice(0, 300)}` }; }
  const uz = spawnSync('unzip', ['-t', path], { encoding: 'utf8', timeout: 60000 });
  const unzip = uz.error?.code === 'ENOENT' ? { missing: 'unzip is not installed (apt-get install unzip)' }
    : { status: uz.status, output: `${uz.stdout}${uz.stderr}`.trim().split('\n').slice(-4).join(' | ') };
  return { python, unzip };
}

// True when both tools open the archive, find no damaged entry (nor in any 3MF inside) and list
// exactly `names` (in any order).
export function zipToolsAccept(r, names) {
  const listed = r.python.names ?? [];
  return !r.python.error && r.python.bad === null && listed.length === names.length && [...names].sort().join('\n') === [...listed].sort().join('\n') &&
    Object.values(r.python.nested).every((x) => !x.error && x.bad === null) && r.unzip.status === 0;
}
