// The three.js view: a lit, orbitable face, and the method's views of it (wireframe, the ten
// patches in distinct colours as in the thesis's figure 4-8a, the 31 boundary curves as lines).
// An avatar (part=avatar: the face joined to the head, eyes, teeth and mouth interior) is the
// face plus one mesh per further part, each drawn with its material (skin, eye, iris, pupil, teeth,
// mouth); the method's views apply to the face, the rest stays shaded (wireframe: all parts).
// Renders on demand (camera moves, new mesh, animation frames) rather than in a constant loop,
// so an idle page costs nothing.

import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

// Distinct colours for the patches, forehead first (Sasha Trubetskoy's 20 distinct colours, in
// his order, so that neighbouring patches contrast); models with more patches cycle them.
export const PATCH_COLOURS = [
  '#e6194b', '#3cb44b', '#ffe119', '#4363d8', '#f58231', '#911eb4', '#42d4f4', '#f032e6', '#bfef45', '#fabed4',
  '#469990', '#dcbeff', '#9a6324', '#fffac8', '#800000', '#aaffc3', '#808000', '#ffd8b1', '#000075', '#a9a9a9',
];
export const patchColour = (p) => PATCH_COLOURS[p % PATCH_COLOURS.length];
const SKIN = new THREE.Color('#d9a68a');
const WIRE = new THREE.Color('#a8d4ff');
const CURVE_COLOUR = new THREE.Color('#ffffff');
const SHARED_CURVE_COLOUR = new THREE.Color('#ffd166');
const TOUCHED_CURVE_COLOUR = new THREE.Color('#ff3b3b');
// The avatar's materials (core/request/face_mesh.cpp encode_avatar's, linear RGB, and whether both
// sides show); skin is the face's own colour so that head and face match.
export const AVATAR_MATERIALS = {
  skin: { color: SKIN, roughness: 0.6, doubleSided: true },
  eye: { color: new THREE.Color().setRGB(0.9, 0.88, 0.85), roughness: 0.15, doubleSided: false },
  teeth: { color: new THREE.Color().setRGB(0.85, 0.82, 0.72), roughness: 0.3, doubleSided: false },
  mouth: { color: new THREE.Color().setRGB(0.45, 0.12, 0.12), roughness: 0.5, doubleSided: true },
  iris: { color: new THREE.Color().setRGB(0.16, 0.24, 0.34), roughness: 0.15, doubleSided: false },
  pupil: { color: new THREE.Color().setRGB(0.01, 0.01, 0.012), roughness: 0.1, doubleSided: false },
};

export class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    // preserveDrawingBuffer lets tests (and users' screenshots) read the canvas after a frame.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#0c0e11');
    this.camera = new THREE.PerspectiveCamera(30, 1, 0.01, 20);
    this.camera.position.set(0, 0, 1);

    this.scene.add(new THREE.HemisphereLight('#ffffff', '#3a3030', 1.2));
    const key = new THREE.DirectionalLight('#ffffff', 2.2);
    key.position.set(0.6, 0.8, 1.2);
    this.scene.add(key);
    const fill = new THREE.DirectionalLight('#b0c8ff', 0.8);
    fill.position.set(-1, 0.2, 0.6);
    this.scene.add(fill);

    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.listenToKeyEvents(canvas);
    this.controls.addEventListener('change', () => this.render());

    const draco = new DRACOLoader();
    draco.setDecoderPath('./node_modules/three/examples/jsm/libs/draco/');
    this.loader = new GLTFLoader();
    this.loader.setDRACOLoader(draco);
    // Rigs carry morph targets, which Draco cannot: the service may send them with
    // EXT_meshopt_compression instead.
    this.loader.setMeshoptDecoder(MeshoptDecoder);

    this.root = new THREE.Group(); // what is shown: the face and its overlays
    this.scene.add(this.root);
    this.mesh = null;          // THREE.Mesh of the face shown
    this.parts = [];           // the avatar's other meshes (head, teeth, eyeballs, ...), none for a face
    this.grid = null;          // {rows, cols, uPerPatch} when the vertex order is the grid's
    this.view = 'shaded';
    this.touchedCurves = [];   // 1-based curve numbers to highlight in the curves view
    this.framed = false;
    this.mixer = null;
    this.lastTick = 0;         // performance.now() of the last animation frame
    this.onFrame = null;       // called with the mixer time while an animation plays
    this.renderCount = 0;

    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.renderCount += 1;
  }

  parse(buffer) {
    return this.loader.parseAsync(buffer, './');
  }

  // Shows a parsed glTF: its mesh named "face" (an avatar's) or else its first mesh becomes
  // the face, any other meshes the avatar's parts, known by their glTF material's name. The
  // first face shown frames the camera; later ones keep the user's view.
  show(gltf) {
    this.stopAnimation();
    this.clear();
    const meshes = [];
    gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
    if (!meshes.length) throw new Error('the reply holds no mesh');
    const mesh = meshes.find((o) => o.name === 'face') || meshes[0];
    for (const o of meshes) {
      if (o.userData.avatarMaterial === undefined) o.userData.avatarMaterial = (o.material && o.material.name) || 'skin';
    }
    this.gltfScene = gltf.scene;
    this.mesh = mesh;
    this.parts = meshes.filter((o) => o !== mesh);
    this.root.add(gltf.scene);
    this.grid = gridOf(mesh);
    this.applyView();
    if (!this.framed) {
      this.frame();
      this.framed = true;
    }
    this.render();
    return mesh;
  }

  // Shows the face the page solved itself (local_engine.js's LocalFace, after solve()). The
  // shaded and wireframe views update the geometry in place (two attribute uploads per frame);
  // the patch and curve views, which de-index the geometry or draw lines from it, rebuild.
  showSolved(face) {
    const mesh = this.mesh;
    const inPlace = mesh && mesh.userData.localFace && !this.parts.length && !mesh.userData.patchColoured &&
      this.view !== 'curves' && mesh.geometry.userData.pdefaceIndexVersion === face.indexVersion;
    if (inPlace) {
      face.writeGeometry(mesh.geometry, THREE);
      mesh.userData.pdeface = face.meta;
      this.render();
      return mesh;
    }
    const geometry = face.writeGeometry(new THREE.BufferGeometry(), THREE);
    const solved = new THREE.Mesh(geometry);
    solved.userData.pdeface = face.meta;
    solved.userData.localFace = true;
    const scene = new THREE.Group();
    scene.add(solved);
    return this.show({ scene });
  }

  // Shows the avatar the page assembled itself (LocalFace.assembleAvatar() after solve()): the
  // face and one mesh per part, as the server's part=avatar glb has them. Updated in place
  // (two attribute uploads per part) while the parts and their triangles stay the same.
  showSolvedAvatar(face) {
    const parts = face.avatarParts;
    const mesh = this.mesh;
    const inPlace = mesh && mesh.userData.localAvatar === face.avatarVersion && mesh.userData.localEngine === face &&
      !mesh.userData.patchColoured && this.view !== 'curves' && this.parts.length + 1 === parts.length;
    if (inPlace) {
      parts[0].writeGeometry(mesh.geometry, THREE);
      mesh.userData.pdeface = face.meta;
      for (let i = 1; i < parts.length; i++) parts[i].writeGeometry(this.parts[i - 1].geometry, THREE);
      this.render();
      return mesh;
    }
    const scene = new THREE.Group();
    for (const part of parts) {
      const m = new THREE.Mesh(part.writeGeometry(new THREE.BufferGeometry(), THREE));
      m.name = part.name;
      m.userData.avatarMaterial = part.material;
      scene.add(m);
    }
    const solved = scene.children[0];
    solved.userData.pdeface = face.meta;
    solved.userData.localFace = true;
    solved.userData.localAvatar = face.avatarVersion;
    solved.userData.localEngine = face;
    return this.show({ scene });
  }

  // True when an avatar (the face and further parts) is shown.
  get isAvatar() {
    return this.parts.length > 0;
  }

  clear() {
    for (const child of [...this.root.children]) {
      this.root.remove(child);
      child.traverse((o) => {
        if (o.geometry) o.geometry.dispose();
        if (o.material) [].concat(o.material).forEach((m) => m.dispose());
      });
    }
    this.mesh = null;
    this.parts = [];
    this.overlay = null;
  }

  frame() {
    const box = new THREE.Box3().setFromObject(this.root);
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    this.controls.target.copy(centre);
    // Fit the face's height and width in the view with a margin, from in front of its depth.
    const t = Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2));
    const distance = Math.max(size.y / (2 * t), size.x / (2 * t * this.camera.aspect)) * 1.2 + size.z / 2;
    this.camera.position.set(centre.x, centre.y, centre.z + distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.render();
  }

  orbit(radians) {
    const offset = this.camera.position.clone().sub(this.controls.target);
    offset.applyAxisAngle(new THREE.Vector3(0, 1, 0), radians);
    this.camera.position.copy(this.controls.target).add(offset);
    this.controls.update();
  }

  zoom(factor) {
    const offset = this.camera.position.clone().sub(this.controls.target).multiplyScalar(factor);
    this.camera.position.copy(this.controls.target).add(offset);
    this.controls.update();
  }

  // view: 'shaded' | 'wireframe' | 'patches' | 'curves'. Returns a note for the user when the
  // view cannot be drawn from this mesh (patches and curves need grid vertex order).
  setView(view) {
    this.view = view;
    const note = this.applyView();
    this.render();
    return note;
  }

  setTouchedCurves(curves) {
    this.touchedCurves = curves || [];
    if (this.view === 'curves') {
      this.applyView();
      this.render();
    }
  }

  applyView() {
    const mesh = this.mesh;
    if (!mesh) return '';
    if (this.overlay) {
      this.overlay.removeFromParent();
      this.overlay.geometry.dispose();
      this.overlay.material.dispose();
      this.overlay = null;
    }
    const morphs = !!mesh.morphTargetInfluences;
    const wantPatches = this.view === 'patches' && this.grid;
    const material = new THREE.MeshStandardMaterial({
      color: wantPatches ? '#ffffff' : this.view === 'wireframe' ? WIRE : SKIN,
      roughness: 0.6,
      metalness: 0.0,
      side: THREE.DoubleSide,
      wireframe: this.view === 'wireframe',
      vertexColors: !!wantPatches,
      flatShading: false,
    });
    if (mesh.material) [].concat(mesh.material).forEach((m) => m.dispose());
    mesh.material = material;
    for (const part of this.parts) {
      const look = AVATAR_MATERIALS[part.userData.avatarMaterial] || AVATAR_MATERIALS.skin;
      if (part.material) [].concat(part.material).forEach((m) => m.dispose());
      part.material = new THREE.MeshStandardMaterial({
        name: part.userData.avatarMaterial,
        color: this.view === 'wireframe' ? WIRE : look.color,
        roughness: look.roughness,
        metalness: 0.0,
        side: look.doubleSided || this.view === 'wireframe' ? THREE.DoubleSide : THREE.FrontSide,
        wireframe: this.view === 'wireframe',
      });
    }
    if (wantPatches) {
      this.ensurePatchColours();
    }
    if (this.view === 'curves' && this.grid) {
      this.overlay = this.curveLines();
      mesh.add(this.overlay);
    }
    if ((this.view === 'patches' || this.view === 'curves') && !this.grid) {
      return morphs ? 'The animated rig is not in grid order: patch and curve views need a live face.'
        : 'This mesh is not in grid order, so patches and curves cannot be drawn.';
    }
    return '';
  }

  // Colours each vertex by its patch. Triangles of the grid share vertices only within a
  // patch band except on the shared rows, so the geometry is de-indexed and each triangle is
  // coloured by the patch its lowest row belongs to: the seams are crisp, as in figure 4-8a.
  ensurePatchColours() {
    const mesh = this.mesh;
    if (mesh.userData.patchColoured) return;
    const { rowPatch, vertexRow } = this.grid;
    const indexed = mesh.geometry;
    const index = indexed.index;
    if (!index) return;
    // The grid's vertex order is gone from the de-indexed geometry: keep the grid positions
    // and normals for the curve lines.
    mesh.userData.gridPositions = this.gridPositions;
    mesh.userData.gridNormals = this.gridNormals;
    const flat = indexed.toNonIndexed();
    const colours = new Float32Array(flat.attributes.position.count * 3);
    const palette = PATCH_COLOURS.map((c) => new THREE.Color(c));
    for (let t = 0; t < index.count / 3; t++) {
      let minRow = Infinity;
      for (let k = 0; k < 3; k++) minRow = Math.min(minRow, vertexRow[index.getX(3 * t + k)]);
      const c = palette[rowPatch[minRow] % palette.length];
      for (let k = 0; k < 3; k++) colours.set([c.r, c.g, c.b], (3 * t + k) * 3);
    }
    flat.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    mesh.geometry = flat;
    indexed.dispose();
    mesh.userData.patchColoured = true;
  }

  // The boundary curves of the solved surface: patch p's curves lie at u = 0, 1/3, 2/3, 1, i.e.
  // grid rows p*u + k*u/3. Shared curves (4, 7, ..., 28) are drawn in a second colour, and the
  // curves the focused action unit touches in a third.
  curveLines() {
    const { rows, cols, uPerPatch, rowPatch, rowStep, gridVertex } = this.grid;
    const pos = this.gridPositions;
    const nrm = this.gridNormals;
    const vertices = [], colours = [];
    const touched = new Set(this.touchedCurves);
    // Curve rows: rows at u = 0, 1/3, 2/3 of each patch and the last curve; a split curve is
    // two rows (upper and lower margin), both drawn.
    const curveRows = [];
    for (let r = 0; r < rows; r++) {
      const i = rowStep[r];
      if ([0, uPerPatch / 3, 2 * uPerPatch / 3].some((u) => Math.round(u) === i) || (i === uPerPatch)) curveRows.push(r);
    }
    const patches = this.grid.patches;
    let curve = 0, splits = 0;
    for (const row of curveRows) {
      // The model's curve number (1-based coefficient row): a split's lower margin is row
      // 3P + 1 + s of the model, after the patch curves.
      const p = rowPatch[row], i = rowStep[row];
      let k = 3 * p + Math.round((3 * i) / uPerPatch);
      if (i === 0 && row > 0 && rowStep[row - 1] === uPerPatch) k = 3 * patches + 1 + splits++;
      const number = k + 1;
      curve += 1;
      const shared = (k % 3 === 0 && k < 3 * patches && row > 0 && row < rows - 1) || k > 3 * patches;
      const colour = touched.has(number) ? TOUCHED_CURVE_COLOUR : shared ? SHARED_CURVE_COLOUR : CURVE_COLOUR;
      for (let c = 0; c + 1 < cols; c++) {
        for (const j of [gridVertex[row * cols + c], gridVertex[row * cols + c + 1]]) {
          // Lift the line a fraction of a millimetre off the surface so it is not hidden by it.
          vertices.push(pos[3 * j] + nrm[3 * j] * 4e-4, pos[3 * j + 1] + nrm[3 * j + 1] * 4e-4, pos[3 * j + 2] + nrm[3 * j + 2] * 4e-4);
          colours.push(colour.r, colour.g, colour.b);
        }
      }
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(vertices, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(colours, 3));
    const lines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ vertexColors: true, depthTest: true }));
    lines.userData.curveCount = curve;
    return lines;
  }

  // The grid-ordered positions and normals of the face shown (kept aside once the patch view
  // de-indexes the geometry).
  get gridPositions() {
    return this.mesh.userData.gridPositions || this.mesh.geometry.attributes.position.array;
  }

  get gridNormals() {
    return this.mesh.userData.gridNormals || this.mesh.geometry.attributes.normal.array;
  }

  get curveCount() {
    return this.overlay ? this.overlay.userData.curveCount : 0;
  }

  // Plays a clip of the shown glTF with an AnimationMixer. onFrame(time) follows it.
  playClip(clip, { loop = true } = {}) {
    this.stopAnimation();
    this.mixer = new THREE.AnimationMixer(this.gltfScene);
    this.action = this.mixer.clipAction(clip);
    this.action.setLoop(loop ? THREE.LoopRepeat : THREE.LoopOnce, Infinity);
    this.action.clampWhenFinished = true;
    this.action.play();
    this.action.paused = true;
    this.mixer.setTime(0);
    this.render();
  }

  setPlaying(playing) {
    if (!this.action) return;
    this.action.paused = !playing;
    if (playing) {
      if (!this.action.isRunning() && this.action.time >= this.action.getClip().duration) this.seek(0);
      this.action.paused = false;
      this.action.enabled = true;
      this.lastTick = performance.now();
      this.renderer.setAnimationLoop(() => this.tick());
    } else {
      this.renderer.setAnimationLoop(null);
    }
  }

  get playing() {
    return !!this.action && !this.action.paused;
  }

  setLoop(loop) {
    if (this.action) this.action.setLoop(loop ? THREE.LoopRepeat : THREE.LoopOnce, Infinity);
  }

  tick() {
    const now = performance.now();
    this.mixer.update((now - this.lastTick) / 1000);
    this.lastTick = now;
    this.render();
    const clip = this.action.getClip();
    if (this.onFrame) this.onFrame(this.action.time, clip.duration);
    if (this.action.paused || !this.action.isRunning()) {
      this.renderer.setAnimationLoop(null);
      if (this.onFrame) this.onFrame(this.action.time, clip.duration, true);
    }
  }

  seek(time) {
    if (!this.action) return;
    const wasPaused = this.action.paused;
    this.action.reset();
    this.action.play();
    // A looping action at exactly its duration wraps round to 0: stop just short of the end
    // so that the timeline's last position shows the last pose.
    const duration = this.action.getClip().duration;
    this.mixer.setTime(Math.max(0, Math.min(time, duration - 1e-4)));
    this.action.paused = wasPaused;
    this.render();
  }

  stopAnimation() {
    this.renderer.setAnimationLoop(null);
    if (this.mixer) this.mixer.stopAllAction();
    this.mixer = null;
    this.action = null;
  }

  // Sets morph-target weights by name on the shown rig (local animation, no request): on the
  // face and, for an avatar's rig, on every part that has morph targets (each its own names).
  setMorphWeights(weights) {
    if (!this.mesh) return;
    for (const mesh of [this.mesh, ...this.parts]) {
      if (!mesh.morphTargetDictionary) continue;
      mesh.morphTargetInfluences.fill(0);
      for (const [name, w] of Object.entries(weights)) {
        const i = mesh.morphTargetDictionary[name];
        if (i !== undefined) mesh.morphTargetInfluences[i] = w;
      }
    }
    this.render();
  }

  // A small grey-level fingerprint of what is on the canvas (for tests and for the page's
  // own "did it change" checks): w x h values in 0..255.
  fingerprint(w = 64, h = 64) {
    const c = document.createElement('canvas');
    c.width = w;
    c.height = h;
    const g = c.getContext('2d', { willReadFrequently: true });
    g.drawImage(this.canvas, 0, 0, w, h);
    const px = g.getImageData(0, 0, w, h).data;
    const out = new Array(w * h);
    for (let i = 0; i < w * h; i++) out[i] = Math.round((px[4 * i] + px[4 * i + 1] + px[4 * i + 2]) / 3);
    return out;
  }
}

// The grid of a mesh from the service, when its vertices are still in grid order (row-major,
// rows = patches * u_per_patch + 1): plain glb keeps that order, Draco's edgebreaker does not.
// The resolution comes from mesh.extras.pdeface (the service writes it there).
function gridOf(mesh) {
  const meta = mesh.userData && mesh.userData.pdeface;
  const res = meta && meta.resolution;
  const geometry = mesh.geometry;
  if (!res || !geometry.index || mesh.morphTargetInfluences) return null;
  const uPerPatch = res.u_per_patch, cols = res.v_samples;
  const count = geometry.attributes.position.count;
  if (!(uPerPatch > 0 && cols > 0)) return null;
  // Openings (split curves): each split's upper margin is a grid row of its own, welded to the
  // next row outside its openings; the mesh leaves out those welded samples.
  const parted = new Map(); // upper row -> Set of parted columns
  const splitCurves = new Set();
  for (const o of (meta.openings || [])) {
    if (!parted.has(o.upper_row)) parted.set(o.upper_row, new Set());
    for (let c = o.columns[0]; c <= o.columns[1]; c++) parted.get(o.upper_row).add(c);
    splitCurves.add(o.curve);
  }
  let welded = 0;
  for (const set of parted.values()) welded += cols - set.size;
  if ((count + welded) % cols !== 0) return null;
  const rows = (count + welded) / cols;
  if ((rows - 1 - parted.size) % uPerPatch !== 0) return null;
  const patches = (rows - 1 - parted.size) / uPerPatch;
  // Grid rows as core/surface/tessellate.h lays them out: patch and step of each row.
  const rowPatch = [], rowStep = [];
  for (let p = 0; p < patches; p++) {
    for (let i = 0; i < uPerPatch; i++) { rowPatch.push(p); rowStep.push(i); }
    if (p + 1 === patches || splitCurves.has(3 * (p + 1))) { rowPatch.push(p); rowStep.push(uPerPatch); }
  }
  if (rowPatch.length !== rows) return null;
  // Mesh vertex of each grid sample, and grid row of each mesh vertex.
  const gridVertex = new Int32Array(rows * cols);
  const vertexRow = new Int32Array(count);
  let next = 0;
  const isWelded = (g) => parted.has(Math.floor(g / cols)) && !parted.get(Math.floor(g / cols)).has(g % cols);
  for (let g = 0; g < rows * cols; g++) {
    if (isWelded(g)) continue;
    gridVertex[g] = next;
    vertexRow[next] = Math.floor(g / cols);
    next++;
  }
  for (let g = rows * cols - 1; g >= 0; g--) if (isWelded(g)) gridVertex[g] = gridVertex[g + cols];
  // Grid order check: every triangle joins samples of one row or two neighbouring rows, at
  // neighbouring columns. Draco-reordered meshes fail this at once.
  const index = geometry.index;
  for (let t = 0; t < index.count; t += 3) {
    const a = index.getX(t), b = index.getX(t + 1), c = index.getX(t + 2);
    if (a >= count || b >= count || c >= count) return null;
    const lo = Math.min(vertexRow[a], vertexRow[b], vertexRow[c]), hi = Math.max(vertexRow[a], vertexRow[b], vertexRow[c]);
    if (hi - lo > 2) return null;
  }
  return { rows, cols, uPerPatch, patches, rowPatch, rowStep, gridVertex, vertexRow };
}
