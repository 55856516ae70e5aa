// The 3D view: renders the chimera assembled from a kit's component GLBs (cached, so a slot change
// only swaps objects and moves holders), border loops on demand, the heat map (COLOR_0), exports
// (GLB, STL) and a paint mode for per-vertex preservation weights (§7.3).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { STLExporter } from 'three/addons/exporters/STLExporter.js';
import { planAssembly } from './lib/kit.js';

export const SLOT_PALETTE = ['#4c6ef5', '#f08c00', '#12b886', '#e64980', '#7950f2', '#fab005', '#15aabf', '#82c91e', '#fa5252', '#a0522d', '#20c997', '#be4bdb'];
const BACKGROUND = 0xeceff4;
const SEAM_COLOUR = 0xff2d55;
const HIGHLIGHT = 0x4263eb;
// parts that pass through each other (setInterference): lit red from within
const CLASH = 0xe03131;
// icomp writes component GLBs without normals or a material: glTF's default material is metallic
// (metalness 1), which renders a face turned from the lights pure black. A GLB without a material
// is shown in this neutral grey, every part non-metallic.
const NEUTRAL = 0xc3c8d0;
const ROUGHNESS = 0.6;
// Normals are smooth within a part and creased where its faces meet at more than this angle (a
// cap's rim, a connector's edges).
const CREASE_ANGLE = THREE.MathUtils.degToRad(40);

// Closed polyline parametrized by arc length (border loops have corners; a spline would round them).
class LoopCurve extends THREE.Curve {
  constructor(points) {
    super();
    this.points = points;
    this.cum = [0];
    for (let i = 0; i < points.length; ++i) this.cum.push(this.cum[i] + points[i].distanceTo(points[(i + 1) % points.length]));
  }
  getPoint(t, target = new THREE.Vector3()) {
    const L = this.cum.at(-1), s = ((t % 1) + 1) % 1 * L;
    let i = 0;
    while (i < this.points.length - 1 && this.cum[i + 1] < s) ++i;
    const seg = this.cum[i + 1] - this.cum[i], u = seg > 0 ? (s - this.cum[i]) / seg : 0;
    return target.copy(this.points[i]).lerp(this.points[(i + 1) % this.points.length], u);
  }
}

// Painted weights 0..PAINT_MAX: blue below the default 1 (free to change), grey at 1, orange above.
export const PAINT_MAX = 20;
function paintColour(w, out, i) {
  const base = [0.80, 0.82, 0.86], hi = [0.93, 0.30, 0.10], lo = [0.22, 0.45, 0.95];
  const t = w >= 1 ? Math.min(1, (w - 1) / (PAINT_MAX - 1)) : Math.min(1, 1 - w), to = w >= 1 ? hi : lo;
  for (let k = 0; k < 3; ++k) out[i * 3 + k] = base[k] + (to[k] - base[k]) * Math.sqrt(t);
}

// The paint colours as a CSS gradient over weights 0..PAINT_MAX, for the legend. The colours are
// linear (the mesh's vertex colours), so they go through the sRGB curve three.js applies on output.
export function paintRampCss() {
  const c = new Float32Array(3), srgb = (x) => Math.round(255 * (x <= 0.0031308 ? 12.92 * x : 1.055 * x ** (1 / 2.4) - 0.055));
  const stops = [0, 0.25, 0.5, 0.75, 1, 2, 4, 7, 10, 14, PAINT_MAX].map((w) => {
    paintColour(w, c, 0);
    return `rgb(${srgb(c[0])} ${srgb(c[1])} ${srgb(c[2])}) ${(100 * w / PAINT_MAX).toFixed(2)}%`;
  });
  return `linear-gradient(90deg, ${stops.join(', ')})`;
}

export class Viewer {
  constructor(canvas, container) {
    this.canvas = canvas;
    this.container = container;
    // A software rasterizer (SwiftShader, llvmpipe) spends most of a frame on multisampling and
    // high-DPI fill; there the view renders without MSAA at one pixel per CSS pixel.
    this.software = isSoftwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.software, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(window.devicePixelRatio || 1, 2));
    // Shadow-map sampling costs a software rasterizer about 2/3 of a frame; there a soft blob under
    // the model stands in for the cast shadow.
    this.renderer.shadowMap.enabled = !this.software;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(BACKGROUND);
    this.camera = new THREE.PerspectiveCamera(38, 1, 0.1, 10000);
    this.camera.position.set(300, 200, 400);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.12;
    this.controls.addEventListener('change', () => this.requestRender());

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x9aa3b2, 1.7));
    this.sun = new THREE.DirectionalLight(0xffffff, 2.0);
    this.sun.castShadow = true;
    this.sun.shadow.mapSize.set(1024, 1024);
    this.sun.shadow.bias = -0.0004;
    this.sun.shadow.normalBias = 0.02;
    this.sun.shadow.radius = 4;
    this.scene.add(this.sun, this.sun.target);
    const fill = new THREE.DirectionalLight(0xdfe7ff, 0.6);
    fill.position.set(-1, 0.4, -0.8);
    this.scene.add(fill);

    this.floor = new THREE.Mesh(new THREE.CircleGeometry(1, 64), new THREE.ShadowMaterial({ opacity: 0.16 }));
    this.floor.rotation.x = -Math.PI / 2;
    this.floor.receiveShadow = true;
    this.grid = new THREE.PolarGridHelper(1, 8, 6, 64, 0xc5ccd8, 0xd6dbe4);
    this.grid.material.transparent = true;
    this.grid.material.opacity = 0.35;
    this.blob = new THREE.Mesh(new THREE.PlaneGeometry(1, 1), new THREE.MeshBasicMaterial({
      map: blobTexture(), transparent: true, depthWrite: false, opacity: 0.5, color: 0x1b2230 }));
    this.blob.rotation.x = -Math.PI / 2;
    this.blob.renderOrder = -1;
    this.floor.visible = this.grid.visible = this.blob.visible = false;     // until there is something to stand on it
    this.scene.add(this.floor, this.grid, this.blob);

    this.modelRoot = new THREE.Group();        // carries the up-axis rotation; children are in kit coordinates
    this.chimera = new THREE.Group();
    this.seams = new THREE.Group();
    this.modelRoot.add(this.chimera, this.seams);
    this.scene.add(this.modelRoot);

    this.kit = null;
    this.normalsMs = 0;
    this.entries = new Map();                   // component index -> {group, heatGroup, meshes, hasHeat}
    this.holders = [];                          // per slot
    this.placements = [];
    this.seamsOn = false;
    this.heatOn = false;
    this.renderCount = 0;
    this.paint = null;
    this.thumbs = new Map();                    // component index -> PNG data URL (thumbnail)
    this.highlighted = null;                    // slot index drawn highlighted, or null
    this.interfering = new Set();               // slot indices drawn as passing through another part (red)
    this.onPartClick = null;                    // (slot index) => void, for a click on a placed part

    // A click (not a drag that orbits) on a part names its slot.
    canvas.addEventListener('pointerdown', (ev) => { this.down = ev.button === 0 ? { x: ev.clientX, y: ev.clientY } : null; });
    canvas.addEventListener('pointerup', (ev) => {
      const d = this.down;
      this.down = null;
      if (!d || this.paint || Math.hypot(ev.clientX - d.x, ev.clientY - d.y) > 4) return;
      const slot = this.slotAt(ev.clientX, ev.clientY);
      if (slot !== null) this.onPartClick?.(slot);
    });

    canvas.addEventListener('keydown', (ev) => this.onKey(ev));

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    this.warmShaders();
  }

  // Compiles the programs a kit's first frame draws with (a part's material under these lights, the
  // ground) while the kit is still downloading: otherwise that frame waits for them. A software
  // rasterizer (SwiftShader) also builds its code for a program only when it first draws with it
  // (about a second): there a stand-in part is drawn once into one pixel, and the empty view drawn
  // over it, with the ground's grid and blob (so their geometries and texture, and three.js's DFG LUT,
  // are on the GPU before any kit). The stand-in's material is kept, and with it the program the
  // parts share. this.warmed: a promise of whether that drawing happened.
  warmShaders() {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute([-1, -1, 0, 1, -1, 0, 0, 1, 0], 3));
    g.setAttribute('normal', new THREE.Float32BufferAttribute([0, 0, 1, 0, 0, 1, 0, 0, 1], 3));
    this.warmMaterial = new THREE.MeshStandardMaterial({ color: NEUTRAL, roughness: ROUGHNESS, metalness: 0, side: THREE.FrontSide });
    const part = new THREE.Mesh(g, this.warmMaterial);
    part.castShadow = part.receiveShadow = true;
    this.scene.add(part);
    const compiled = this.renderer.compileAsync(this.scene, this.camera).catch(() => {});
    this.scene.remove(part);
    if (!this.software) { this.warmed = compiled.finally(() => g.dispose()).then(() => false); return; }
    this.warmed = compiled.then(() => {
      const probe = new THREE.Scene(), cam = new THREE.PerspectiveCamera(90, 1, 0.1, 10);
      const grid = new THREE.LineSegments(this.grid.geometry, this.grid.material), blob = new THREE.Mesh(this.blob.geometry, this.blob.material);
      probe.add(part, grid, blob, ...this.scene.children.filter((o) => o.isLight).map((l) => l.clone()));
      cam.position.set(0, 0, 2);
      const size = this.renderer.getSize(new THREE.Vector2());
      this.renderer.setScissorTest(true);
      this.renderer.setScissor(size.x / 2, size.y / 2, 1, 1);
      this.renderer.render(probe, cam);
      this.renderer.setScissorTest(false);
      this.render();
      g.dispose();
      return true;
    });
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  requestRender() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => { this.pending = false; this.controls.update(); this.render(); });
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.renderCount++;
  }

  // Parses the component GLBs once: every one, or those only(component) accepts, whose files are
  // here (a kit opened by URL shows its opening chimera first; loadComponents adds the others as
  // they arrive). onProgress(done, total). Replaces the current kit only on success.
  async loadKit(kit, onProgress = () => {}, only = () => true) {
    const t0 = performance.now();
    const entries = await this.parseComponents(kit, kit.components.filter(only), onProgress);
    const loadMs = performance.now() - t0;
    this.clear();
    this.kit = kit;
    this.entries = entries;
    this.heatTransferred = null;
    this.seamMaterials = kit.slots.map((s) => new THREE.MeshStandardMaterial({ color: SLOT_PALETTE[s.index % SLOT_PALETTE.length], roughness: 0.6, metalness: 0 }));
    this.holders = kit.slots.map((s) => {
      const h = new THREE.Group();
      h.name = `slot:${s.name}`;
      h.matrixAutoUpdate = false;
      this.chimera.add(h);
      return h;
    });
    this.normalsMs = 0;        // the time ensureNormals took for this kit so far
    // loadMs: parsing and preparing the GLBs
    return { hasHeat: this.hasHeat(), loadMs };
  }

  hasHeat() {
    return !!this.kit && (this.kit.heatmaps.size > 0 || [...this.entries.values()].some((e) => e.hasHeat));
  }

  // Parses and prepares the GLBs of `comps` (and their heat-map GLBs): Map(component index -> entry).
  async parseComponents(kit, comps, onProgress = () => {}) {
    const loader = new GLTFLoader();
    const parse = async (path, what) => {
      const b = kit.files.get(path);
      try {
        return await loader.parseAsync(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), '');
      } catch (e) {
        throw new Error(`${path} (${what}) is not a readable GLB: ${e?.message ?? e}`);
      }
    };
    let done = 0;
    const entries = new Map();
    await Promise.all(comps.map(async (c) => {
      const gltf = await parse(c.glb, `component ${c.id}`);
      const heatGltf = c.heat ? await parse(c.heat, `heat map of ${c.id}`) : null;
      entries.set(c.index, this.prepareEntry(gltf.scene, heatGltf?.scene ?? null, c, !!gltf.parser.json.materials?.length));
      onProgress(++done, comps.length);
    }));
    return entries;
  }

  // Adds components of the shown kit that loadKit left out, once their files are here; false (and
  // nothing kept) when another kit has replaced it meanwhile.
  async loadComponents(kit, comps) {
    const entries = await this.parseComponents(kit, comps);
    if (this.kit !== kit) { freeEntries(entries.values(), new Set()); return false; }
    for (const [ci, e] of entries) this.entries.set(ci, e);
    return true;
  }

  // Colours every component lacking COLOR_0 from its source mesh's heat-map GLB: each vertex takes
  // the colour of the nearest heat-map vertex (both are in that mesh's millimetre coordinates; cut
  // and cap vertices lie on or near the surface). Vertices farther than 3% of the component's size
  // (a connector's inside) stay neutral grey. Done once, on the first use of the heat map.
  async ensureHeat() {
    if (this.heatTransferred) return this.heatTransferred;
    const loader = new GLTFLoader(), report = {};
    for (const [mesh, path] of this.kit.heatmaps) {
      const b = this.kit.files.get(path);
      let gltf;
      try { gltf = await loader.parseAsync(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), ''); }
      catch (e) { throw new Error(`${path} (heat map of ${mesh}) is not a readable GLB: ${e?.message ?? e}`); }
      const P = [], C = [];
      gltf.scene.updateMatrixWorld(true);
      gltf.scene.traverse((o) => {
        const pos = o.isMesh && o.geometry.attributes.position, col = o.isMesh && o.geometry.attributes.color;
        if (!pos || !col) return;
        const v = new THREE.Vector3();
        for (let i = 0; i < pos.count; ++i) {
          v.fromBufferAttribute(pos, i).applyMatrix4(o.matrixWorld);
          P.push(v.x, v.y, v.z);
          C.push(col.getX(i), col.getY(i), col.getZ(i));
        }
      });
      if (!P.length) continue;
      const grid = new NearestGrid(Float32Array.from(P));
      for (const [ci, e] of this.entries) {
        const comp = this.kit.components[ci];
        if (comp.mesh !== mesh || e.heatGroup) continue;
        e.group.updateMatrixWorld(true);
        const toGroup = e.group.matrixWorld.clone().invert();
        let worst = 0;
        for (const m of e.meshes) {
          if (m.heat) continue;
          const pos = m.mesh.geometry.attributes.position, rel = toGroup.clone().multiply(m.mesh.matrixWorld);
          m.mesh.geometry.computeBoundingBox();
          const tol = m.mesh.geometry.boundingBox.getSize(new THREE.Vector3()).length() * 0.03;
          const colours = new Float32Array(pos.count * 3), v = new THREE.Vector3();
          for (let i = 0; i < pos.count; ++i) {
            v.fromBufferAttribute(pos, i).applyMatrix4(rel);
            const { index, distance } = grid.nearest(v.x, v.y, v.z);
            worst = Math.max(worst, distance);
            if (index >= 0 && distance <= tol) colours.set(C.slice(3 * index, 3 * index + 3), 3 * i);
            else colours.set([0.6, 0.6, 0.6], 3 * i);
          }
          m.mesh.geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
          m.heat = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.85, metalness: 0 });
        }
        e.hasHeat = true;
        report[comp.id] = { source: path, maxDistance: worst };
      }
    }
    this.heatTransferred = report;
    return report;
  }

  // hasMaterial: the component's GLB defines a material (its colour and texture are kept).
  // Meshes without normals get them on their first use (ensureNormals): the opening chimera is shown
  // before the normals of the kit's other components are made.
  prepareEntry(group, heatGroup, comp, hasMaterial) {
    const meshes = [], lacking = [];
    const prep = (root, isHeat) => root.traverse((o) => {
      if (!o.isMesh) return;
      o.castShadow = true;
      o.receiveShadow = true;
      if (!o.geometry.attributes.normal) lacking.push(o);
      if (isHeat) { o.material = new THREE.MeshStandardMaterial({ vertexColors: !!o.geometry.attributes.color, roughness: 0.85, metalness: 0 }); return; }
      const orig = Array.isArray(o.material) ? o.material[0] : o.material;
      // glTF multiplies COLOR_0 into the base colour; the heat map is a separate mode
      const base = new THREE.MeshStandardMaterial({ color: hasMaterial ? orig.color : NEUTRAL, map: hasMaterial ? orig.map : null,
                                                    roughness: ROUGHNESS, metalness: 0, side: THREE.FrontSide, name: orig.name });
      const heat = o.geometry.attributes.color ? new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.85, metalness: 0 }) : null;
      meshes.push({ mesh: o, base, heat, loaded: orig });
      o.material = base;
    });
    prep(group, false);
    if (heatGroup) prep(heatGroup, true);
    group.name = comp.id;
    return { group, heatGroup, meshes, lacking, slot: comp.slot, hasHeat: !!heatGroup || meshes.some((m) => m.heat) };
  }

  // Gives a component's meshes (and its heat-map meshes) their creased normals, once, before they
  // are first drawn or exported.
  ensureNormals(e) {
    if (!e?.lacking.length) return e;
    const t0 = performance.now();
    for (const o of e.lacking) o.geometry = creasedNormals(o.geometry);
    e.lacking = [];
    this.normalsMs += performance.now() - t0;
    return e;
  }

  // Frees what the kit's objects hold on the GPU and in three.js's caches: the geometries of the
  // component and heat-map GLBs (with the colours ensureHeat added), every material (as loaded, the
  // clones prepareEntry made, the heat and per-slot seam ones) and their textures, the seam tubes.
  clear() {
    this.exitPaint();
    for (const h of this.holders) this.chimera.remove(h);
    this.holders = [];
    this.placements = [];
    const freed = new Set();
    freeEntries(this.entries.values(), freed);
    this.entries.clear();
    for (const m of this.seamMaterials ?? []) freeMaterial(m, freed);
    this.seamMaterials = [];
    this.heatTransferred = null;
    this.clearSeams();
    this.thumbs.clear();
    this.endThumbnails();
    this.highlighted = null;
    this.interfering = new Set();
    this.kit = null;
    this.render();
  }

  // pick: per slot a component index or null. Synchronous: swaps cached objects, re-renders.
  setPick(pick) {
    const t0 = performance.now();
    const { placements, problems } = planAssembly(this.kit, pick);
    for (const h of this.holders) { h.clear(); h.visible = false; }
    for (const p of placements) {
      const h = this.holders[p.slot], e = this.ensureNormals(this.entries.get(p.component));
      h.matrix.fromArray(p.transform);
      h.matrixWorldNeedsUpdate = true;
      h.add(this.heatOn && e.heatGroup ? e.heatGroup : e.group);
      h.visible = true;
      this.applyMaterials(e);
    }
    this.placements = placements;
    this.updateSeams();
    this.updateGround(this.chimera);
    this.render();
    return { ms: performance.now() - t0, problems };
  }

  // The highlight of a slot's part is a copy of its material, lit from within (emissive), so that
  // the material the other parts share (a slot's seam colour) stays as it is. A part passing
  // through another (setInterference) is lit red the same way; the highlight goes over it.
  applyMaterials(e) {
    const glow = this.highlighted === e.slot ? HIGHLIGHT : this.interfering.has(e.slot) ? CLASH : null;
    for (const m of e.meshes) {
      const shown = this.heatOn && m.heat ? m.heat : this.seamsOn ? this.seamMaterials[e.slot] : m.base;
      if (glow === null) { m.mesh.material = shown; continue; }
      if (m.lit?.source !== shown || m.lit.glow !== glow) {
        m.lit?.material.dispose();
        const material = shown.clone();
        material.emissive = new THREE.Color(glow);
        material.emissiveIntensity = glow === CLASH ? 0.55 : 0.45;
        m.lit = { source: shown, glow, material };
      }
      m.mesh.material = m.lit.material;
    }
  }

  // Marks the parts of these slots (indices) as passing through another part; [] clears the marks.
  setInterference(slots) {
    const next = new Set(slots);
    if (next.size === this.interfering.size && [...next].every((s) => this.interfering.has(s))) return;
    this.interfering = next;
    for (const p of this.placements) this.applyMaterials(this.entries.get(p.component));
    this.requestRender();
  }

  placedBoxes() {
    this.modelRoot.updateMatrixWorld(true);
    return this.placements.map((p) => {
      const b = new THREE.Box3().setFromObject(this.holders[p.slot]);
      return { slot: p.slot, component: p.component, min: b.min.toArray(), max: b.max.toArray() };
    });
  }

  setSeams(on) {
    this.seamsOn = on;
    for (const p of this.placements) this.applyMaterials(this.entries.get(p.component));
    this.updateSeams();
    this.render();
  }

  async setHeat(on) {
    if (on && this.kit) await this.ensureHeat();
    this.heatOn = on;
    if (this.kit) this.setPick(this.currentPick());
  }

  currentPick() {
    const pick = this.kit.slots.map(() => null);
    for (const p of this.placements) pick[p.slot] = p.component;
    return pick;
  }

  clearSeams() {
    for (const m of [...this.seams.children]) { m.geometry.dispose(); this.seams.remove(m); }
  }

  updateSeams() {
    this.clearSeams();
    if (!this.seamsOn || !this.kit) return;
    const at = new Map(this.placements.map((p) => [p.slot, p]));
    const size = this.sizeOf(this.chimera);
    this.seamMaterial ??= new THREE.MeshBasicMaterial({ color: SEAM_COLOUR });
    for (const b of this.kit.borders) {
      const pa = at.get(b.slotA);
      if (!pa || !at.has(b.slotB) || b.commonLoop.length < 2) continue;
      const frame = this.kit.components[pa.component].connections.get(b.index)?.frame;
      if (!frame) continue;
      const M = new THREE.Matrix4().fromArray(pa.transform).multiply(new THREE.Matrix4().fromArray(frame));
      const pts = b.commonLoop.map((p) => new THREE.Vector3(p[0], p[1], p[2]).applyMatrix4(M));
      const tube = new THREE.TubeGeometry(new LoopCurve(pts), Math.min(2048, Math.max(64, pts.length * 4)), size * 0.0045, 8, true);
      const mesh = new THREE.Mesh(tube, this.seamMaterial);
      mesh.name = `border:${b.name}`;
      this.seams.add(mesh);
    }
  }

  sizeOf(obj) {
    this.modelRoot.updateMatrixWorld(true);
    const b = new THREE.Box3().setFromObject(obj);
    return b.isEmpty() ? 1 : b.getSize(new THREE.Vector3()).length();
  }

  setUp(axis) {
    this.modelRoot.rotation.x = axis === 'z' ? -Math.PI / 2 : 0;
    this.modelRoot.updateMatrixWorld(true);
    this.updateGround(this.paint ? this.paint.mesh : this.chimera);
    this.fitCamera();
  }

  updateGround(obj) {
    this.modelRoot.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(obj);
    if (box.isEmpty()) { this.floor.visible = this.grid.visible = this.blob.visible = false; return; }
    const size = box.getSize(new THREE.Vector3());
    const c = box.getCenter(new THREE.Vector3()), r = Math.max(1e-6, size.length() / 2);
    const y = box.min.y - r * 0.002;
    this.floor.visible = !this.software;
    this.grid.visible = true;
    this.blob.visible = this.software;
    this.blob.position.set(c.x, y + r * 0.002, c.z);
    this.blob.scale.set(size.x * 1.5 + r * 0.1, size.z * 1.5 + r * 0.1, 1);
    this.floor.position.set(c.x, y, c.z);
    this.floor.scale.setScalar(r * 3);
    this.grid.position.set(c.x, y + r * 0.001, c.z);
    this.grid.scale.setScalar(r * 2.2);
    this.sun.position.set(c.x + r * 1.2, c.y + r * 2.4, c.z + r * 1.6);
    this.sun.target.position.copy(c);
    const cam = this.sun.shadow.camera;
    cam.left = cam.bottom = -r * 1.6; cam.right = cam.top = r * 1.6;
    cam.near = r * 0.1; cam.far = r * 6;
    cam.updateProjectionMatrix();
    this.bounds = { centre: c, radius: r };
  }

  fitCamera() {
    if (!this.bounds) return;
    const { centre, radius } = this.bounds;
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const fitH = radius / Math.sin(fov / 2), fitW = fitH / Math.min(1, this.camera.aspect);
    const d = Math.max(fitH, fitW) * 1.2;
    const dir = new THREE.Vector3(0.55, 0.38, 1).normalize();
    this.camera.position.copy(centre).addScaledVector(dir, d);
    this.camera.near = d / 100;
    this.camera.far = d * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.render();
  }

  // The camera from the keyboard, as the mouse moves it: arrow keys orbit about the target (15° a
  // press), + and − zoom (by 1.25), Home goes back to the view that fits the model.
  onKey(ev) {
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    const step = THREE.MathUtils.degToRad(15), zoom = { '+': 1 / 1.25, '=': 1 / 1.25, '-': 1.25, '−': 1.25, _: 1.25 }[ev.key];
    const orbit = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] }[ev.key];
    if (ev.key === 'Home') this.fitCamera();
    else if (orbit || zoom) this.moveCamera(orbit?.[0] ?? 0, orbit?.[1] ?? 0, zoom ?? 1);
    else return;
    ev.preventDefault();      // the page does not scroll
  }

  // Turns the camera about the orbit target by dTheta (about the vertical) and dPhi (towards the
  // poles, kept 1° short of them), and scales its distance.
  moveCamera(dTheta, dPhi, scale) {
    const target = this.controls.target, offset = this.camera.position.clone().sub(target);
    const s = new THREE.Spherical().setFromVector3(offset);
    const pole = THREE.MathUtils.degToRad(1);
    s.theta += dTheta;
    s.phi = THREE.MathUtils.clamp(s.phi + dPhi, pole, Math.PI - pole);
    s.radius = THREE.MathUtils.clamp(s.radius * scale, this.controls.minDistance, this.controls.maxDistance);
    this.camera.position.copy(target).add(new THREE.Vector3().setFromSpherical(s));
    this.camera.lookAt(target);
    this.controls.update();
    this.render();
  }

  // The slot whose placed part is under the client point (x, y), or null.
  slotAt(x, y) {
    const r = this.canvas.getBoundingClientRect();
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2((x - r.left) / r.width * 2 - 1, -((y - r.top) / r.height) * 2 + 1), this.camera);
    this.modelRoot.updateMatrixWorld(true);
    const hit = ray.intersectObjects(this.holders.filter((h) => h.visible), true)[0];
    return hit ? this.holders.findIndex((h) => h.getObjectById(hit.object.id)) : null;
  }

  // Draws the part of one slot (or none: null) lit from within, whichever material it shows.
  setHighlight(slot) {
    this.highlighted = slot;
    for (const p of this.placements) this.applyMaterials(this.entries.get(p.component));
    this.requestRender();     // on the next frame: a pick that follows the focus renders only once
  }

  // A picture of one component alone (its own material, seen from the default view's direction, on
  // a transparent background) as a PNG data URL, made once per component and kit. The render
  // target lives until endThumbnails() (or clear()), so that the GPU keeps nothing a kit did not bring.
  thumbnail(ci, size = 64) {
    const cached = this.thumbs.get(ci);
    if (cached) return cached;
    const e = this.ensureNormals(this.entries.get(ci));
    if (!e) return null;
    const px = size * 2;                        // drawn at twice the size, then scaled down: smoother edges
    if (!this.thumbTarget) {
      this.thumbTarget = new THREE.WebGLRenderTarget(px, px);
      this.thumbScene = new THREE.Scene();
      const sun = new THREE.DirectionalLight(0xffffff, 2.2);
      sun.position.set(0.6, 1, 0.8);
      this.thumbScene.add(new THREE.HemisphereLight(0xffffff, 0x9aa3b2, 1.6), sun);
      this.thumbCamera = new THREE.PerspectiveCamera(30, 1, 0.1, 1000);
    }
    e.group.updateMatrixWorld(true);
    const toGroup = e.group.matrixWorld.clone().invert(), root = new THREE.Group();
    root.rotation.x = this.modelRoot.rotation.x;
    for (const m of e.meshes) {
      const copy = new THREE.Mesh(m.mesh.geometry, m.base);
      copy.matrixAutoUpdate = false;
      copy.matrix.copy(toGroup.clone().multiply(m.mesh.matrixWorld));
      root.add(copy);
    }
    this.thumbScene.add(root);
    root.updateMatrixWorld(true);
    const sphere = new THREE.Box3().setFromObject(root).getBoundingSphere(new THREE.Sphere());
    const cam = this.thumbCamera, d = sphere.radius / Math.sin(THREE.MathUtils.degToRad(cam.fov / 2)) * 1.05;
    cam.position.copy(sphere.center).addScaledVector(new THREE.Vector3(0.55, 0.38, 1).normalize(), d);
    cam.near = d / 100; cam.far = d * 100;
    cam.lookAt(sphere.center);
    cam.updateProjectionMatrix();
    const clear = this.renderer.getClearColor(new THREE.Color()), alpha = this.renderer.getClearAlpha();
    this.renderer.setRenderTarget(this.thumbTarget);
    this.renderer.setClearColor(0x000000, 0);
    this.renderer.clear();
    this.renderer.render(this.thumbScene, cam);
    const pixels = new Uint8Array(px * px * 4);
    this.renderer.readRenderTargetPixels(this.thumbTarget, 0, 0, px, px, pixels);
    this.renderer.setRenderTarget(null);
    this.renderer.setClearColor(clear, alpha);
    this.thumbScene.remove(root);
    // a render target holds linear colours (three.js converts to sRGB only on the way to the screen),
    // and its rows run bottom-up
    const big = document.createElement('canvas');
    big.width = big.height = px;
    const img = big.getContext('2d').createImageData(px, px);
    const srgb = new Uint8Array(256).map((_, v) => { const x = v / 255; return Math.round(255 * (x <= 0.0031308 ? 12.92 * x : 1.055 * x ** (1 / 2.4) - 0.055)); });
    for (let y = 0; y < px; ++y) for (let x = 0; x < px; ++x) {
      const from = ((px - 1 - y) * px + x) * 4, to = (y * px + x) * 4;
      for (let k = 0; k < 3; ++k) img.data[to + k] = srgb[pixels[from + k]];
      img.data[to + 3] = pixels[from + 3];
    }
    big.getContext('2d').putImageData(img, 0, 0);
    const out = document.createElement('canvas');
    out.width = out.height = size;
    out.getContext('2d').drawImage(big, 0, 0, size, size);
    const url = out.toDataURL('image/png');
    this.thumbs.set(ci, url);
    return url;
  }

  endThumbnails() {
    this.thumbTarget?.dispose();
    this.thumbTarget = null;
  }

  // ---- export (kit coordinates, millimetres) ----
  exportGroup() {
    this.modelRoot.updateMatrixWorld(true);
    const toKit = this.modelRoot.matrixWorld.clone().invert();
    const root = new THREE.Group();
    root.name = 'chimera';
    // the page's colour per slot, non-metallic (the viewer's grey says nothing in another tool): one
    // material per slot, and one for the heat map's vertex colours
    const heat = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.85, metalness: 0, name: 'heat map' }), bySlot = new Map();
    const slotMaterial = (slot) => {
      if (!bySlot.has(slot)) bySlot.set(slot, new THREE.MeshStandardMaterial({ color: SLOT_PALETTE[slot % SLOT_PALETTE.length], roughness: ROUGHNESS, metalness: 0, name: this.kit.slots[slot].name }));
      return bySlot.get(slot);
    };
    for (const p of this.placements) {
      const e = this.entries.get(p.component), comp = this.kit.components[p.component];
      for (const m of e.meshes) {
        const M = toKit.clone().multiply(m.mesh.matrixWorld);
        const g = new THREE.BufferGeometry();
        const keep = this.heatOn && m.heat ? ['position', 'normal', 'color'] : ['position', 'normal'];
        for (const k of keep) if (m.mesh.geometry.attributes[k]) g.setAttribute(k, m.mesh.geometry.attributes[k].clone());
        if (m.mesh.geometry.index) g.setIndex(m.mesh.geometry.index.clone());
        g.applyMatrix4(M);
        if (M.determinant() < 0) flipWinding(g);
        const mat = this.heatOn && m.heat ? heat : slotMaterial(p.slot);
        const out = new THREE.Mesh(g, mat);
        out.name = `${this.kit.slots[p.slot].name}: ${comp.mesh} (${comp.id})`;
        root.add(out);
      }
    }
    root.updateMatrixWorld(true);
    return root;
  }

  async exportGlb() {
    const buf = await new GLTFExporter().parseAsync(this.exportGroup(), { binary: true });
    return new Uint8Array(buf);
  }

  exportStl() {
    const dv = new STLExporter().parse(this.exportGroup(), { binary: true });
    return new Uint8Array(dv.buffer, dv.byteOffset, dv.byteLength);
  }

  // ---- paint mode ----
  // rec: {name, mesh: {positions, indices}, weights: Float32Array|null}; onPaint(rec) after each stroke
  // step; onStroke(step) after each whole stroke (a drag, Fill or Clear) that changed a weight, with
  // what replayStroke needs to undo or redo it.
  enterPaint(rec, onPaint, onStroke) {
    this.exitPaint();
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(rec.mesh.positions, 3));
    g.setIndex(new THREE.BufferAttribute(rec.mesh.indices, 1));
    g.computeVertexNormals();
    g.computeBoundingBox();
    const n = rec.mesh.positions.length / 3, colours = new Float32Array(n * 3);
    for (let i = 0; i < n; ++i) paintColour(rec.weights ? rec.weights[i] : 1, colours, i);
    g.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    const mesh = new THREE.Mesh(g, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.8, metalness: 0, side: THREE.DoubleSide }));
    mesh.castShadow = true;
    const diag = g.boundingBox.getSize(new THREE.Vector3()).length();
    const cursor = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16),
      new THREE.MeshBasicMaterial({ color: 0xf76707, transparent: true, opacity: 0.28, depthWrite: false }));
    cursor.visible = false;
    this.chimera.visible = this.seams.visible = false;
    this.modelRoot.add(mesh, cursor);
    this.paint = { rec, mesh, cursor, diag, radiusPct: 8, value: 10, erase: false, down: false, onPaint, onStroke, stroke: null, ray: new THREE.Raycaster() };
    this.controls.mouseButtons = { LEFT: null, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.ROTATE };
    this.canvas.style.cursor = 'crosshair';
    this.onPointer ??= (ev) => this.paintPointer(ev);
    for (const t of ['pointerdown', 'pointermove', 'pointerup', 'pointerleave']) this.canvas.addEventListener(t, this.onPointer);
    this.updateGround(mesh);
    this.fitCamera();
  }

  setBrush({ radiusPct, value, erase }) {
    if (!this.paint) return;
    if (radiusPct !== undefined) this.paint.radiusPct = radiusPct;
    if (value !== undefined) this.paint.value = value;
    if (erase !== undefined) this.paint.erase = erase;
  }

  paintPointer(ev) {
    const P = this.paint;
    if (!P) return;
    if (ev.type === 'pointerdown' && ev.button === 0) {
      P.down = true;
      P.stroke = { wasNull: !P.rec.weights, before: new Map() };
      this.canvas.setPointerCapture?.(ev.pointerId);
    }
    if (ev.type === 'pointerup' || ev.type === 'pointerleave') { P.down = false; this.endStroke(); }
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2((ev.clientX - r.left) / r.width * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
    P.ray.setFromCamera(ndc, this.camera);
    const hit = P.ray.intersectObject(P.mesh, false)[0];
    const radius = P.diag * P.radiusPct / 100;
    P.cursor.visible = !!hit;
    if (hit) {
      const local = P.mesh.worldToLocal(hit.point.clone());
      P.cursor.position.copy(local);
      P.cursor.scale.setScalar(radius);
      if (P.down) this.paintAt(local, radius, P.erase ? 1 : P.value, hit.face);
    }
    this.requestRender();
  }

  // Sets the weight of every vertex within `radius` of p (mesh coordinates), and always of the hit
  // face's nearest corner, so that coarse meshes can be painted with a small brush.
  paintAt(p, radius, value, face) {
    const P = this.paint, pos = P.rec.mesh.positions, n = pos.length / 3;
    P.rec.weights ??= new Float32Array(n).fill(1);
    const w = P.rec.weights, col = P.mesh.geometry.attributes.color, r2 = radius * radius;
    const d2 = (i) => (pos[3 * i] - p.x) ** 2 + (pos[3 * i + 1] - p.y) ** 2 + (pos[3 * i + 2] - p.z) ** 2;
    const nearest = face ? [face.a, face.b, face.c].reduce((a, b) => (d2(b) < d2(a) ? b : a)) : -1;
    let changed = 0;
    for (let i = 0; i < n; ++i) {
      if ((i === nearest || d2(i) <= r2) && w[i] !== value) {
        if (P.stroke && !P.stroke.before.has(i)) P.stroke.before.set(i, w[i]);
        w[i] = value; paintColour(value, col.array, i); ++changed;
      }
    }
    if (changed) { col.needsUpdate = true; P.onPaint?.(P.rec); }
  }

  // A drag's step lists only the vertices it changed: {wasNull, isNull, indices, before, after}
  // (wasNull/isNull: the mesh carried no weights before/after, i.e. all 1 and not "painted").
  endStroke() {
    const P = this.paint, st = P?.stroke;
    if (!st) return;
    P.stroke = null;
    if (!st.before.size) return;
    const indices = Uint32Array.from(st.before.keys());
    P.onStroke?.({ wasNull: st.wasNull, isNull: false, indices, before: Float32Array.from(st.before.values()),
                   after: Float32Array.from(indices, (i) => P.rec.weights[i]) });
  }

  fillPaint(value) {
    const P = this.paint;
    if (!P) return;
    const n = P.rec.mesh.positions.length / 3, old = P.rec.weights;
    if (!old && value === 1) return;
    P.rec.weights = value === 1 ? null : new Float32Array(n).fill(value);
    const col = P.mesh.geometry.attributes.color;
    for (let i = 0; i < n; ++i) paintColour(value, col.array, i);
    col.needsUpdate = true;
    P.onPaint?.(P.rec);
    P.onStroke?.({ wasNull: !old, isNull: value === 1, indices: Uint32Array.from({ length: n }, (_, i) => i),
                   before: old ? old.slice() : new Float32Array(n).fill(1), after: new Float32Array(n).fill(value) });
    this.render();
  }

  // Undoes (undo = true) or redoes a step onStroke reported for the mesh being painted.
  replayStroke(step, undo) {
    const P = this.paint;
    if (!P) return;
    const n = P.rec.mesh.positions.length / 3, values = undo ? step.before : step.after;
    if (undo ? step.wasNull : step.isNull) P.rec.weights = null;
    else {
      P.rec.weights ??= new Float32Array(n).fill(1);
      step.indices.forEach((v, k) => { P.rec.weights[v] = values[k]; });
    }
    const col = P.mesh.geometry.attributes.color;
    for (let i = 0; i < n; ++i) paintColour(P.rec.weights ? P.rec.weights[i] : 1, col.array, i);
    col.needsUpdate = true;
    P.onPaint?.(P.rec);
    this.render();
  }

  exitPaint() {
    const P = this.paint;
    if (!P) return;
    this.endStroke();
    for (const t of ['pointerdown', 'pointermove', 'pointerup', 'pointerleave']) this.canvas.removeEventListener(t, this.onPointer);
    this.modelRoot.remove(P.mesh, P.cursor);
    for (const o of [P.mesh, P.cursor]) { o.geometry.dispose(); o.material.dispose(); }
    this.paint = null;
    this.controls.mouseButtons = { LEFT: THREE.MOUSE.ROTATE, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.PAN };
    this.canvas.style.cursor = '';
    this.chimera.visible = this.seams.visible = true;
    this.updateGround(this.chimera);
    if (this.kit) this.fitCamera(); else this.render();
  }
}

// Disposes what entries (prepareEntry) hold: geometries, materials and their textures, each once
// (`freed` remembers what was disposed already).
function freeEntries(entries, freed) {
  for (const e of entries) {
    for (const root of [e.group, e.heatGroup]) root?.traverse((o) => { if (o.isMesh) { free(o.geometry, freed); [o.material].flat().forEach((m) => freeMaterial(m, freed)); } });
    for (const m of e.meshes) [m.base, m.heat, m.loaded, m.lit?.material].forEach((x) => freeMaterial(x, freed));
  }
}

function free(x, freed) { if (x && !freed.has(x)) { freed.add(x); x.dispose(); } }

function freeMaterial(m, freed) {
  if (!m || freed.has(m)) return;
  for (const v of Object.values(m)) if (v?.isTexture) free(v, freed);
  free(m, freed);
}

// Nearest point queries on a uniform grid (cells hold ~2 points): rings of cells are searched
// outwards until the ring is farther than the best point found.
class NearestGrid {
  constructor(P) {
    this.P = P;
    const n = P.length / 3, lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < n; ++i) for (let k = 0; k < 3; ++k) { lo[k] = Math.min(lo[k], P[3 * i + k]); hi[k] = Math.max(hi[k], P[3 * i + k]); }
    const ext = hi.map((h, k) => Math.max(h - lo[k], 1e-9));
    const vol = ext[0] * ext[1] * ext[2];
    this.cell = Math.max(Math.cbrt(vol / Math.max(1, n / 2)), Math.max(...ext) / 128);
    this.lo = lo;
    this.dims = ext.map((e) => Math.min(256, Math.floor(e / this.cell) + 1));
    const cells = this.dims[0] * this.dims[1] * this.dims[2];
    this.head = new Int32Array(cells).fill(-1);
    this.next = new Int32Array(n);
    for (let i = 0; i < n; ++i) {
      const c = this.cellOf(P[3 * i], P[3 * i + 1], P[3 * i + 2]);
      this.next[i] = this.head[c];
      this.head[c] = i;
    }
  }
  coord(x, k) { return Math.min(this.dims[k] - 1, Math.max(0, Math.floor((x - this.lo[k]) / this.cell))); }
  cellOf(x, y, z) { return (this.coord(z, 2) * this.dims[1] + this.coord(y, 1)) * this.dims[0] + this.coord(x, 0); }
  nearest(x, y, z) {
    const [cx, cy, cz] = [this.coord(x, 0), this.coord(y, 1), this.coord(z, 2)], D = this.dims, P = this.P;
    let best = -1, bestD2 = Infinity;
    const maxR = Math.max(...D);
    for (let r = 0; r <= maxR; ++r) {
      for (let k = Math.max(0, cz - r); k <= Math.min(D[2] - 1, cz + r); ++k)
        for (let j = Math.max(0, cy - r); j <= Math.min(D[1] - 1, cy + r); ++j)
          for (let i = Math.max(0, cx - r); i <= Math.min(D[0] - 1, cx + r); ++i) {
            if (Math.max(Math.abs(i - cx), Math.abs(j - cy), Math.abs(k - cz)) !== r) continue;   // ring shell only
            for (let p = this.head[(k * D[1] + j) * D[0] + i]; p >= 0; p = this.next[p]) {
              const d2 = (P[3 * p] - x) ** 2 + (P[3 * p + 1] - y) ** 2 + (P[3 * p + 2] - z) ** 2;
              if (d2 < bestD2) { bestD2 = d2; best = p; }
            }
          }
      // every point outside the searched cube is at least r·cell away from the query
      if (best >= 0 && Math.sqrt(bestD2) <= r * this.cell) break;
    }
    return { index: best, distance: Math.sqrt(bestD2) };
  }
}

function blobTexture() {
  const c = document.createElement('canvas');
  c.width = c.height = 128;
  const g = c.getContext('2d'), grad = g.createRadialGradient(64, 64, 0, 64, 64, 64);
  grad.addColorStop(0, 'rgba(255,255,255,0.9)');
  grad.addColorStop(0.45, 'rgba(255,255,255,0.45)');
  grad.addColorStop(1, 'rgba(255,255,255,0)');
  g.fillStyle = grad;
  g.fillRect(0, 0, 128, 128);
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

function isSoftwareRenderer() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2') ?? document.createElement('canvas').getContext('webgl');
    if (!gl) return false;
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

// Creased vertex normals of a triangle list, as three.js's toCreasedNormals followed by
// mergeVertices gave them, in one pass over typed arrays (those two took most of a kit's opening:
// 9 of 13 s of the main thread under a profiler on a 13-mesh kit, mostly mergeVertices' string keys).
// positions: xyz per vertex; index: 3 vertex indices per face, or null for a plain list. Vertices
// at the same position (quantized to 1/100 unit, as toCreasedNormals does) share their faces; each
// face corner gets the mean of the unit normals of the faces around its vertex within creaseAngle
// of its own face's, and corners of one source vertex with the same normal stay one vertex.
// Returns {source: the source vertex of each new vertex, normals, index}.
export function creasedNormalArrays(positions, index, creaseAngle = CREASE_ANGLE) {
  const corners = index ? index.length : positions.length / 3, faces = Math.floor(corners / 3);
  const vertexCount = positions.length / 3, creaseDot = Math.cos(creaseAngle);
  const at = index ? (c) => index[c] : (c) => c;
  const fn = new Float64Array(faces * 3);
  for (let f = 0; f < faces; ++f) {
    const a = 3 * at(3 * f), b = 3 * at(3 * f + 1), c = 3 * at(3 * f + 2);
    const v1x = positions[c] - positions[b], v1y = positions[c + 1] - positions[b + 1], v1z = positions[c + 2] - positions[b + 2];
    const v2x = positions[a] - positions[b], v2y = positions[a + 1] - positions[b + 1], v2z = positions[a + 2] - positions[b + 2];
    const nx = v1y * v2z - v1z * v2y, ny = v1z * v2x - v1x * v2z, nz = v1x * v2y - v1y * v2x;
    const inv = 1 / (Math.sqrt(nx * nx + ny * ny + nz * nz) || 1);
    fn[3 * f] = nx * inv; fn[3 * f + 1] = ny * inv; fn[3 * f + 2] = nz * inv;
  }
  // an id per quantized position, for the vertices the faces use (open addressing; slots hold id + 1)
  const idOf = new Int32Array(vertexCount).fill(-1), mult = (1 + 1e-10) * 1e2;
  let size = 1;
  while (size < corners * 2) size <<= 1;
  const table = new Int32Array(size), quant = new Float64Array(Math.min(vertexCount, corners) * 3 + 3);
  let ids = 0;
  for (let c = 0; c < faces * 3; ++c) {
    const v = at(c);
    if (idOf[v] >= 0) continue;
    const qx = Math.trunc(positions[3 * v] * mult), qy = Math.trunc(positions[3 * v + 1] * mult), qz = Math.trunc(positions[3 * v + 2] * mult);
    for (let slot = (Math.imul(qx, 73856093) ^ Math.imul(qy, 19349663) ^ Math.imul(qz, 83492791)) & (size - 1); ; slot = (slot + 1) & (size - 1)) {
      const id = table[slot] - 1;
      if (id < 0) { quant[3 * ids] = qx; quant[3 * ids + 1] = qy; quant[3 * ids + 2] = qz; table[slot] = ids + 1; idOf[v] = ids++; break; }
      if (quant[3 * id] === qx && quant[3 * id + 1] === qy && quant[3 * id + 2] === qz) { idOf[v] = id; break; }
    }
  }
  // the faces around each position id
  const start = new Int32Array(ids + 1);
  for (let c = 0; c < faces * 3; ++c) ++start[idOf[at(c)] + 1];
  for (let i = 0; i < ids; ++i) start[i + 1] += start[i];
  const around = new Int32Array(faces * 3), fill = start.slice(0, ids);
  for (let c = 0; c < faces * 3; ++c) around[fill[idOf[at(c)]]++] = Math.floor(c / 3);
  // each corner's normal; the new vertices of a source vertex are a list (first, next)
  const first = new Int32Array(vertexCount).fill(-1), next = new Int32Array(faces * 3);
  const source = new Uint32Array(faces * 3), normals = new Float32Array(faces * 9), out = new Uint32Array(faces * 3);
  let made = 0;
  for (let c = 0; c < faces * 3; ++c) {
    const f3 = 3 * Math.floor(c / 3), nx = fn[f3], ny = fn[f3 + 1], nz = fn[f3 + 2], v = at(c), id = idOf[v];
    let sx = 0, sy = 0, sz = 0;
    for (let k = start[id], end = start[id + 1]; k < end; ++k) {
      const o = 3 * around[k], ox = fn[o], oy = fn[o + 1], oz = fn[o + 2];
      if (nx * ox + ny * oy + nz * oz > creaseDot) { sx += ox; sy += oy; sz += oz; }
    }
    const inv = 1 / (Math.sqrt(sx * sx + sy * sy + sz * sz) || 1);
    const x = Math.fround(sx * inv), y = Math.fround(sy * inv), z = Math.fround(sz * inv);
    let w = first[v];
    while (w >= 0 && !(normals[3 * w] === x && normals[3 * w + 1] === y && normals[3 * w + 2] === z)) w = next[w];
    if (w < 0) {
      w = made++;
      source[w] = v; normals[3 * w] = x; normals[3 * w + 1] = y; normals[3 * w + 2] = z;
      next[w] = first[v]; first[v] = w;
    }
    out[c] = w;
  }
  return { source: source.slice(0, made), normals: normals.slice(0, 3 * made), index: out };
}

// The geometry with creased vertex normals (creasedNormalArrays): one indexed mesh, split only at
// its creases, every other attribute (colours, texture coordinates) carried over.
function creasedNormals(g) {
  const pos = g.attributes.position;
  const positions = pos.isInterleavedBufferAttribute || pos.itemSize !== 3 || pos.normalized
    ? Float64Array.from({ length: pos.count * 3 }, (_, i) => pos.getComponent(Math.floor(i / 3), i % 3)) : pos.array;
  const { source, normals, index } = creasedNormalArrays(positions, g.index?.array ?? null);
  const out = new THREE.BufferGeometry();
  for (const [name, a] of Object.entries(g.attributes)) {
    const n = a.itemSize, values = new (a.isInterleavedBufferAttribute ? a.data.array.constructor : a.array.constructor)(source.length * n);
    if (a.isInterleavedBufferAttribute) source.forEach((v, i) => { for (let k = 0; k < n; ++k) values[i * n + k] = a.data.array[v * a.data.stride + a.offset + k]; });
    else for (let i = 0; i < source.length; ++i) for (let k = 0, from = source[i] * n; k < n; ++k) values[i * n + k] = a.array[from + k];
    out.setAttribute(name, new THREE.BufferAttribute(values, n, a.normalized));
  }
  out.setAttribute('normal', new THREE.BufferAttribute(normals, 3));
  out.setIndex(new THREE.BufferAttribute(source.length > 65535 ? index : Uint16Array.from(index), 1));
  out.name = g.name;
  out.userData = g.userData;
  g.dispose();
  return out;
}

function flipWinding(g) {
  if (g.index) {
    const a = g.index.array;
    for (let i = 0; i + 2 < a.length; i += 3) { const t = a[i + 1]; a[i + 1] = a[i + 2]; a[i + 2] = t; }
    g.index.needsUpdate = true;
    return;
  }
  for (const attr of Object.values(g.attributes)) {
    const a = attr.array, s = attr.itemSize;
    for (let v = 0; v + 2 < attr.count; v += 3) for (let k = 0; k < s; ++k) {
      const t = a[(v + 1) * s + k]; a[(v + 1) * s + k] = a[(v + 2) * s + k]; a[(v + 2) * s + k] = t;
    }
    attr.needsUpdate = true;
  }
}
