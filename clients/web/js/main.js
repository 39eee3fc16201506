// Wires the page: loads the catalogue (models, AUs, expressions, storage), builds the
// controls, and makes a new face whenever they change, in one of two ways:
//   - local (the default when the server has the WebAssembly build): core/ compiled to wasm
//     (js/local_engine.js) solves the face from the model file (GET /v1/models/{id}/file,
//     fetched once), at most once per animation frame, with no request per change;
//   - server: POST /v1/synthesize (debounced; the latest request wins, older ones are aborted).
// ?engine=server or ?engine=local in the page's URL picks one. Errors are shown as they come:
// code, message and the field they name.
// What is shown is the avatar (the face joined to the head, eyes, teeth and mouth interior)
// when the model has one (/v1/models/{id} "avatar"), else the face; the "Show" toggle picks
// "Face only" (?part=face in the page's URL starts there). Server: "part": "avatar" on /v1/synthesize. Local: the companion file
// (GET /v1/models/{id}/avatar, fetched once) in the wasm engine, assembled per solve.

import { ApiError, fetchBinary, getJson, listOf, synthesize, LatestOnly } from './api.js';
import { Viewer, patchColour } from './viewer.js';
import { groupAus, renderAuControls, recipeOf, describeRecipe } from './controls.js';
import { renderStorage, renderLastReply, renderTermList } from './storage.js';
import { AnimationPanel } from './animation.js';
import { SpeechPanel } from './speech.js';
import { engineAvailable, loadEngine, EngineError } from './local_engine.js';

const $ = (id) => document.getElementById(id);

const state = {
  models: [],
  model: null,        // GET /v1/models/{id}
  catalogue: [],      // GET /v1/aus
  expressions: [],    // GET /v1/expressions
  groups: [],
  aus: null,          // slider set from renderAuControls
  meshSeq: 0,         // faces shown so far (tests wait on it)
  requestSeq: 0,
  mode: 'live',       // 'live' | 'animation' | 'rig' (what the viewer shows)
  engine: 'server',   // 'server' | 'local': who solves the live face
  local: null,        // {engine, faces: Map model id -> LocalFace, fileBytes: Map id -> bytes} once loaded
  localSolveMs: [],   // the last local solves' times (ms), newest last
  partChoice: 'avatar', // the "Show" toggle: 'avatar' | 'face' (the avatar only where the model has one)
};

// The part shown: the avatar when chosen and the model has one.
export function currentPart() {
  return state.partChoice === 'avatar' && state.model && state.model.avatar ? 'avatar' : 'face';
}

// Without WebGL there is nothing to draw on: say so rather than leave "Loading…" up.
function makeViewer() {
  try {
    return new Viewer($('view'));
  } catch (e) {
    setStatus('This browser cannot show the face.');
    showError(new Error(`WebGL is not available here (${e.message}); the service's API still works, see the links below.`));
    throw e;
  }
}
const viewer = makeViewer();
const latest = new LatestOnly(120);

export function showError(e) {
  const box = $('error');
  if (!e) {
    box.hidden = true;
    box.replaceChildren();
    return;
  }
  box.replaceChildren();
  const strong = document.createElement('strong');
  const coded = e instanceof ApiError || e instanceof EngineError;
  strong.textContent = e instanceof ApiError ? (e.status ? `Error ${e.status}` : 'Network error') : 'Error';
  box.append(strong, ' ');
  if (coded && e.code) {
    const code = document.createElement('code');
    code.textContent = e.code;
    box.append(code, ': ');
  }
  box.append(e.message || String(e));
  if (coded && e.field) {
    box.append(' (field ');
    const f = document.createElement('code');
    f.textContent = e.field;
    box.append(f, ')');
  }
  if (e instanceof ApiError && e.route) box.append(` — ${e.route.split('?')[0]}`);
  box.hidden = false;
}

function setStatus(text) {
  $('status').textContent = text;
}

function resolution() {
  return { u_per_patch: Number($('u-per-patch').value), v_samples: Number($('v-samples').value) };
}

function currentView() {
  return document.querySelector('input[name=view]:checked').value;
}

// The request the controls describe (POST /v1/synthesize's body).
export function meshRequest() {
  const request = { model: state.model.id, aus: state.aus.read(), format: 'glb', resolution: resolution() };
  if (currentPart() === 'avatar') request.part = 'avatar';
  const preset = $('preset').value;
  if (preset) {
    request.expression = preset;
    request.expression_weight = Number($('preset-weight').value);
  }
  // Patches and curves are found by the vertices' grid order, which Draco's edgebreaker
  // reorders: those views ask for the mesh uncompressed.
  const view = currentView();
  request.compression = view === 'patches' || view === 'curves' ? 'none' : $('compression').value;
  return request;
}

// The local engine and the model's file, fetched once per model (the browser revalidates the
// file by its ETag on later visits); with `avatar`, the model's avatar companion file too.
async function localFace(id, avatar = false) {
  if (!state.local) state.local = { engine: await loadEngine(), faces: new Map(), fileBytes: new Map(), avatarBytes: new Map() };
  if (!state.local.faces.has(id)) {
    const file = await fetchBinary(`/v1/models/${encodeURIComponent(id)}/file`);
    state.local.faces.set(id, state.local.engine.open(file.body));
    state.local.fileBytes.set(id, file.bytes);
  }
  const face = state.local.faces.get(id);
  if (avatar && !face.hasAvatar) {
    const file = await fetchBinary(`/v1/models/${encodeURIComponent(id)}/avatar`);
    face.openAvatar(file.body);
    state.local.avatarBytes.set(id, file.bytes);
  }
  return face;
}

let localFrame = 0;

// Local mode: one solve per animation frame however many inputs arrived in it.
function scheduleLocalSolve() {
  if (localFrame) return;
  localFrame = requestAnimationFrame(() => {
    localFrame = 0;
    solveLocally();
  });
}

function solveLocally() {
  const face = state.local && state.local.faces.get(state.model.id);
  if (!face) return;
  const request = meshRequest();
  try {
    const res = request.resolution;
    if (!face.resolution || face.resolution.u_per_patch !== res.u_per_patch || face.resolution.v_samples !== res.v_samples) {
      face.setResolution(res);
    }
    const avatar = request.part === 'avatar' && face.hasAvatar;
    const t0 = performance.now();
    face.solve(request);
    if (avatar) face.assembleAvatar();
    const solveMs = performance.now() - t0;
    if (avatar) viewer.showSolvedAvatar(face);
    else viewer.showSolved(face);
    state.localSolveMs.push(solveMs);
    if (state.localSolveMs.length > 600) state.localSolveMs.shift();
    updateViewNote();
    state.meshSeq += 1;
    document.body.dataset.meshSeq = String(state.meshSeq);
    renderLocalSolve(face, solveMs);
    const skipped = face.skipped.length ? ` The model lacks ${face.skipped.join(', ')}; made without them.` : '';
    const n = Object.keys(request.aus).length;
    setStatus(`${avatar ? 'Avatar' : 'Face'} ${state.meshSeq}: ${n} action unit${n === 1 ? '' : 's'}` +
      `${request.expression ? ` + ${request.expression} × ${request.expression_weight}` : ''}, solved in the page.${skipped}`);
    showError(null);
  } catch (e) {
    if (!(e instanceof EngineError)) throw e;
    setStatus('The last change could not be solved; the face shown is the one before it.');
    showError(e);
  }
}

function renderLocalSolve(face, solveMs) {
  const rows = [
    ['solved', 'in this page (WebAssembly)'],
    ['model file', `${state.local.fileBytes.get(state.model.id).toLocaleString('en')} bytes, fetched once`],
    ['solve', `${solveMs.toFixed(1)} ms`, 'core\'s fast path and build_mesh, as on the server'],
    ['vertices', String(face.vertexCount)],
    ['triangles', String(face.indices.length / 3)],
  ];
  if (viewer.isAvatar) {
    const parts = face.avatarParts;
    rows.push(['avatar file', `${state.local.avatarBytes.get(state.model.id).toLocaleString('en')} bytes, fetched once`]);
    rows.push(['avatar', `${parts.length} parts, ${parts.reduce((n, p) => n + p.vertexCount, 0)} vertices`, 'core\'s assemble_avatar, as the server\'s part=avatar']);
  }
  renderTermList($('last-reply-list'), rows);
}

function requestMesh(delayMs) {
  if (!state.model) return;
  if (state.mode === 'rig') {
    animation.driveRig();
    return;
  }
  if (state.mode === 'animation') animation.leave();
  if (state.mode === 'speech') speech.leave();
  if (state.engine === 'local') {
    latest.cancel();
    scheduleLocalSolve();
    return;
  }
  latest.schedule(async (signal) => {
    const request = meshRequest();
    const seq = ++state.requestSeq;
    setStatus('Synthesizing…');
    try {
      const reply = await synthesize(request, signal);
      const gltf = await viewer.parse(reply.body);
      if (signal.aborted || seq !== state.requestSeq) return;
      viewer.show(gltf);
      updateViewNote();
      state.meshSeq += 1;
      document.body.dataset.meshSeq = String(state.meshSeq);
      renderLastReply($('last-reply-list'), reply, [['compression', request.compression], ['part', request.part || 'face']]);
      const meta = viewer.mesh.userData.pdeface || {};
      const missing = reply.headers.get('x-skipped-aus') ? reply.headers.get('x-skipped-aus').split(',') : meta.skipped || [];
      const skipped = missing.length ? ` The model lacks ${missing.join(', ')}; made without them.` : '';
      const n = Object.keys(request.aus).length;
      setStatus(`${request.part === 'avatar' ? 'Avatar' : 'Face'} ${state.meshSeq}: ${n} action unit${n === 1 ? '' : 's'}` +
        `${request.expression ? ` + ${request.expression} × ${request.expression_weight}` : ''}.${skipped}`);
      showError(null);
    } catch (e) {
      if (e.name === 'AbortError' || signal.aborted) return;
      setStatus('The last request failed; the face shown is the one before it.');
      showError(e);
    }
  }, delayMs);
}

function updateViewNote() {
  const view = currentView();
  const note = viewer.setView(view);
  let text = note;
  if (!note && view === 'curves') text = `${viewer.curveCount} boundary curves; yellow: curves shared by two patches; red: curves the focused action unit moves.`;
  if (!note && view === 'patches' && viewer.grid) text = `${viewer.grid.patches} patches of ${viewer.grid.uPerPatch} grid rows each.`;
  $('view-note').textContent = text;
  const legend = $('legend');
  legend.hidden = view !== 'patches' || !viewer.grid;
  const patches = viewer.grid ? viewer.grid.patches : 0;
  if (view === 'patches' && patches && legend.children.length !== patches) {
    legend.replaceChildren();
    for (let i = 0; i < patches; i++) {
      const item = document.createElement('span');
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = patchColour(i);
      const word = document.createElement('span');
      word.className = 'word';
      word.textContent = 'patch ';
      item.append(sw, word, String(i + 1));
      legend.append(item);
    }
  }
}

function onViewChange() {
  const view = currentView();
  const needsGrid = view === 'patches' || view === 'curves';
  // Leaving or entering a grid view changes the compression asked for: fetch again if the
  // mesh shown cannot be drawn that way.
  if (state.mode === 'live' && state.engine === 'local') {
    requestMesh(0);
  } else if (state.mode === 'live' && ((needsGrid && !viewer.grid) || (!needsGrid && viewer.grid && $('compression').value === 'draco'))) {
    requestMesh(0);
  }
  updateViewNote();
}

async function loadModel(id) {
  const model = await getJson(`/v1/models/${encodeURIComponent(id)}`);
  if (state.engine === 'local') await localFace(id, state.partChoice === 'avatar' && !!model.avatar);
  state.model = model;
  updatePartControls();
  state.groups = groupAus(model.aus || [], state.catalogue);
  state.aus = renderAuControls(state.groups, $('aus-upper'), $('aus-lower'), {
    onChange: () => requestMesh(),
    onFocus: (g) => viewer.setTouchedCurves(g.curves),
  });
  animation.setModel(model, state.groups);
  $('view-patches-label').textContent = `${model.patches ?? ''} patches`.trim();
  $('view-curves-label').textContent = `${model.curves ?? ''} boundary curves`.trim();
  if (state.storage) renderStorage($('storage'), state.storage, model.id);
}

// The "Show" toggle: Avatar is offered where the model has one, and says why where not.
function updatePartControls() {
  const model = state.model;
  const has = !!(model && model.avatar);
  $('part-avatar').disabled = !has;
  $(`part-${currentPart()}`).checked = true;
  document.body.dataset.part = currentPart();
  $('part-note').textContent = !model ? ''
    : has ? (currentPart() === 'avatar'
      ? `Avatar: the PDE face joined to the scan's head, eyes, teeth and mouth interior (${model.avatar.parts.length} parts).`
      : 'Face only: the PDE surface alone, as the service sends it by default.')
      : `Avatar not available: model ${model.id} has no avatar companion file on this server (/v1/models/${model.id} says "avatar": null), so the face alone is shown.`;
  animation.noteAvatar();
}

async function setPart(part) {
  state.partChoice = part;
  if (state.mode !== 'live') {
    animation.leave();
    state.mode = 'live';
  }
  if (state.engine === 'local' && state.model && currentPart() === 'avatar') await localFace(state.model.id, true);
  updatePartControls();
  viewer.framed = false; // the head and the face alone want different framings
  requestMesh(0);
}

function fillPresets() {
  const select = $('preset');
  for (const e of state.expressions) {
    const o = document.createElement('option');
    o.value = e.name;
    o.textContent = e.name + (e.source ? ` — ${e.source}` : '');
    select.append(o);
  }
}

const animation = new AnimationPanel({
  viewer,
  $,
  state,
  showError,
  setStatus,
  resolution,
  currentAus: () => state.aus.read(),
  currentPreset: () => ($('preset').value ? { name: $('preset').value, weight: Number($('preset-weight').value) } : null),
  currentPart: () => currentPart(),
  recipes: () => new Map(state.expressions.map((e) => [e.name, recipeOf(e)])),
  backToLive: () => {
    state.mode = 'live';
    viewer.framed = true;
    requestMesh(0);
  },
  afterShow: () => updateViewNote(),
});

const speech = new SpeechPanel({ viewer, $, state, showError, setStatus, afterShow: () => updateViewNote() });

function wire() {
  for (const input of document.querySelectorAll('input[name=view]')) input.addEventListener('change', onViewChange);
  $('preset').addEventListener('change', () => {
    const e = state.expressions.find((x) => x.name === $('preset').value);
    $('preset-recipe').textContent = e ? describeRecipe(e, state.model && state.model.id) : '';
    requestMesh();
  });
  $('preset-weight').addEventListener('input', () => {
    $('preset-weight-out').textContent = Number($('preset-weight').value).toFixed(2);
    if ($('preset').value) requestMesh();
  });
  $('reset-aus').addEventListener('click', () => {
    state.aus.reset();
    $('preset').value = '';
    $('preset-recipe').textContent = '';
    requestMesh(0);
  });
  for (const id of ['u-per-patch', 'v-samples', 'compression']) $(id).addEventListener('change', () => requestMesh(0));
  $('model').addEventListener('change', async () => {
    try {
      await loadModel($('model').value);
      viewer.framed = false;
      requestMesh(0);
    } catch (e) {
      showError(e);
    }
  });
  for (const input of document.querySelectorAll('input[name=part]')) {
    input.addEventListener('change', () => setPart(input.value).catch(showError));
  }
  for (const input of document.querySelectorAll('input[name=engine]')) {
    input.addEventListener('change', () => setEngine(input.value).catch(showError));
  }
  $('orbit-left').addEventListener('click', () => viewer.orbit(-Math.PI / 12));
  $('orbit-right').addEventListener('click', () => viewer.orbit(Math.PI / 12));
  $('zoom-in').addEventListener('click', () => viewer.zoom(0.85));
  $('zoom-out').addEventListener('click', () => viewer.zoom(1 / 0.85));
  $('reset-view').addEventListener('click', () => viewer.frame());
}

// Switches who solves the live face. Local needs the wasm build and the model file; when
// either fails the page stays on (or goes back to) the server.
async function setEngine(engine) {
  if (engine === 'local') {
    try {
      if (state.model) await localFace(state.model.id, currentPart() === 'avatar');
    } catch (e) {
      $('engine-server').checked = true;
      state.engine = 'server';
      $('engine-note').textContent = `Solving in the page failed (${e.message}); the server solves.`;
      if (state.model) requestMesh(0);
      throw e;
    }
  }
  state.engine = engine;
  $(`engine-${engine}`).checked = true;
  $('engine-note').textContent = engine === 'local'
    ? 'Every change is solved here by the same C++ as the server\'s, compiled to WebAssembly.'
    : 'Every change is a request; the server sends the mesh.';
  if (state.model) requestMesh(0);
}

// Local by default where the server has the wasm build (docs/BENCHMARKS.md section (6): a
// local solve per slider frame is faster than a request per change), unless ?engine= says.
async function chooseEngine() {
  const asked = new URLSearchParams(location.search).get('engine');
  const available = await engineAvailable();
  if (!available) {
    $('engine-local').disabled = true;
    $('engine-note').textContent = 'This server has no WebAssembly build of the engine (scripts/setup.sh builds it): the server solves.';
    return 'server';
  }
  return asked === 'server' ? 'server' : 'local';
}

async function start() {
  wire();
  if (new URLSearchParams(location.search).get('part') === 'face') state.partChoice = 'face';
  try {
    const [models, catalogue, expressions] = await Promise.all([
      getJson('/v1/models'), getJson('/v1/aus'), getJson('/v1/expressions'),
    ]);
    state.models = listOf(models, 'models');
    state.catalogue = listOf(catalogue, 'aus');
    state.expressions = listOf(expressions, 'expressions');
    const select = $('model');
    for (const m of state.models) {
      const o = document.createElement('option');
      o.value = m.id;
      o.textContent = m.name ? `${m.name} (${m.id})` : m.id;
      select.append(o);
    }
    const preferred = (models && models.default) || (state.models.find((m) => m.default) || state.models[0] || {}).id;
    if (!preferred) throw new Error('the service lists no models');
    select.value = preferred;
    fillPresets();
    const engine = await chooseEngine();
    await loadModel(preferred);
    await setEngine(engine).catch((e) => showError(e));
  } catch (e) {
    setStatus('The page could not load the service’s catalogue.');
    showError(e);
  }
  getJson('/v1/storage')
    .then((s) => {
      state.storage = s;
      renderStorage($('storage'), s, state.model && state.model.id);
    })
    .catch((e) => {
      $('storage').textContent = `Storage figures unavailable: ${e.message}`;
    });
  animation.probe();
}

// For tests and for curious developers in the console.
window.pdeface = { state, viewer, meshRequest, currentPart, idle: () => latest.idle() && !localFrame };
start();
