// One progress bar for a whole kit build: icomp reports a fraction per stage (core/progress.hpp),
// which restarts at 0 at every stage; the bar maps each stage onto its share of the run. No
// dependencies (pure JS).

// The stages in the order icomp's build runs them (pipeline.hpp build_kit, plus the collection
// reading before it), each weighted by its share of the run: measured in node on the built-in
// example with 3 and 5 meshes (the wasm module's buildKit, time from each report to the next).
export const BUILD_STAGES = Object.freeze([
  { name: 'collection', weight: 3 },
  { name: 'contours', weight: 20 },
  { name: 'common loops', weight: 5 },
  { name: 'refinement', weight: 6 },
  { name: 'joint refinement', weight: 24 },
  { name: 'seams', weight: 8 },
  { name: 'components', weight: 29 },
]);

// A report's stage among `stages`: its own name, or the stage it runs inside ("contour flow: head|torso"
// is part of "contours", whose own fraction counts the borders done). -1 for a stage not listed.
function stageIndex(stages, stage) {
  const i = stages.findIndex((s) => s.name === stage);
  if (i >= 0) return i;
  return /^contour flow\b/.test(stage) ? stages.findIndex((s) => s.name === 'contours') : -1;
}

// Turns (stage, fraction) reports into {overall, stage, index, count}: overall in [0, 1] never goes
// back (a stage reported again after a later one, or a run that starts again after leaving a mesh
// out, keeps the bar where it is); a sub-stage or an unlisted stage moves no bar but is named.
export class BuildProgress {
  constructor(stages = BUILD_STAGES) {
    this.stages = stages;
    const total = stages.reduce((n, s) => n + s.weight, 0);
    let at = 0;
    this.spans = stages.map((s) => { const span = { start: at / total, width: s.weight / total }; at += s.weight; return span; });
    this.overall = 0;
  }

  update(stage, fraction) {
    const name = String(stage), i = stageIndex(this.stages, name);
    const f = Math.max(0, Math.min(1, Number(fraction) || 0));
    const own = i >= 0 && this.stages[i].name === name;
    if (own) this.overall = Math.max(this.overall, this.spans[i].start + this.spans[i].width * f);
    else if (i >= 0) this.overall = Math.max(this.overall, this.spans[i].start);
    return { overall: this.overall, stage: name, index: i, count: this.stages.length };
  }
}

// Bytes as the page shows a download: "840 KB", "12.4 MB".
export function bytesText(n) {
  if (!Number.isFinite(n) || n < 0) return '?';
  if (n < 1e6) return `${Math.max(1, Math.round(n / 1e3))} KB`;
  return `${(n / 1e6).toFixed(n < 1e8 ? 1 : 0)} MB`;
}
