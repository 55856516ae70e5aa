// Every border whose cap holds a pin's hole with its walls carries a connector.
// Usage: node check_connected_borders.mjs KIT [--pin-diameter MM] [--min-wall MM]
// The cap's room is computed here from kit.json alone: the largest circle inside the border's
// common loop (projected on the border frame's xy-plane), found by a grid search refined around
// its best point, which never overestimates it. A border whose room is at least the pin's radius,
// the kit's clearance and min_wall must have a connector; the others are listed, not required.
import fs from 'fs';

const args = process.argv.slice(2);
const kitDir = args[0];
const flag = (name, fallback) => {
  const i = args.indexOf(name);
  return i < 0 ? fallback : Number(args[i + 1]);
};
const pinDiameter = flag('--pin-diameter', 1.75), minWall = flag('--min-wall', 1.2);
const kit = JSON.parse(fs.readFileSync(kitDir + '/kit.json', 'utf8'));
if (kit.units !== 'mm') throw new Error(kitDir + ': kit.json is in ' + kit.units + ', not mm');
const needed = pinDiameter / 2 + kit.clearance_mm + minWall;

function distanceToPolygon(p, P) {
  let best = Infinity;
  for (let i = 0; i < P.length; ++i) {
    const a = P[i], b = P[(i + 1) % P.length];
    const ex = b[0] - a[0], ey = b[1] - a[1], len2 = ex * ex + ey * ey;
    const t = len2 > 0 ? Math.max(0, Math.min(1, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2)) : 0;
    best = Math.min(best, Math.hypot(p[0] - a[0] - t * ex, p[1] - a[1] - t * ey));
  }
  return best;
}
function inside(p, P) {
  let c = false;
  for (let i = 0, j = P.length - 1; i < P.length; j = i++)
    if ((P[i][1] > p[1]) !== (P[j][1] > p[1]) && p[0] < ((P[j][0] - P[i][0]) * (p[1] - P[i][1])) / (P[j][1] - P[i][1]) + P[i][0]) c = !c;
  return c;
}
function room(P) {
  let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  for (const p of P) for (const d of [0, 1]) lo[d] = Math.min(lo[d], p[d]), hi[d] = Math.max(hi[d], p[d]);
  let best = 0, at = null, step = Math.max(hi[0] - lo[0], hi[1] - lo[1]) / 64;
  const look = (x0, y0, x1, y1) => {
    for (let x = x0; x <= x1; x += step)
      for (let y = y0; y <= y1; y += step) {
        const q = [x, y];
        if (!inside(q, P)) continue;
        const d = distanceToPolygon(q, P);
        if (d > best) best = d, at = q;
      }
  };
  look(lo[0], lo[1], hi[0], hi[1]);
  for (let round = 0; round < 4 && at; ++round) {
    const [x, y] = at;
    look(x - 2 * step, y - 2 * step, x + 2 * step, y + 2 * step);
    step /= 4;
  }
  return best;
}

const missing = [], small = [];
for (const b of kit.borders) {
  const r = room(b.common_loop);
  const line = b.name + ': room ' + r.toFixed(2) + ' mm, ' + (b.connector ? b.connector.kind + ' ' + b.connector.size_mm.toFixed(2) + ' mm' : 'no connector');
  if (b.connector) console.log(line);
  else if (r >= needed) missing.push(line);
  else small.push(line);
}
for (const line of small) console.log(line + ' (under the ' + needed.toFixed(3) + ' mm a pin needs)');
if (missing.length) throw new Error('borders with room for a pin (' + needed.toFixed(3) + ' mm) but no connector:\n  ' + missing.join('\n  '));
console.log('every border with room for a pin (' + needed.toFixed(3) + ' mm) has a connector: ' + (kit.borders.length - small.length) + ' of ' + kit.borders.length);
