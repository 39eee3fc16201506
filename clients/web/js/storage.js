// The storage panel: GET /v1/storage's byte counts as bars (model bytes against mesh bytes,
// with the thesis's own figures beside them), and the last reply's size and latency.
// The bars are drawn on a log scale: the model is kilobytes, the meshes are up to megabytes.

// Decimal units, as the thesis writes its figures (93 KB, 3-5 MB).
export function formatBytes(n) {
  if (!Number.isFinite(n)) return String(n);
  if (n < 1000) return `${n} B`;
  if (n < 1e6) return `${(n / 1e3).toFixed(1)} kB`;
  return `${(n / 1e6).toFixed(2)} MB`;
}

// Every numeric leaf whose path names bytes, as {path, value}; ratios separately.
function leaves(value, path = [], out = { bytes: [], ratios: [] }) {
  if (value && typeof value === 'object') {
    for (const [k, v] of Object.entries(value)) leaves(v, path.concat(Array.isArray(value) ? [] : [k]), out);
  } else if (typeof value === 'number') {
    const key = path.join('.').toLowerCase();
    if (/ratio|saving|percent|efficiency/.test(key)) out.ratios.push({ path, value });
    else if (/byte|size|kb|mb/.test(key)) out.bytes.push({ path, value });
  }
  return out;
}

function kindOf(path) {
  const key = path.join('.').toLowerCase();
  if (/thesis/.test(key)) return 'thesis';
  if (/obj|glb|gltf|draco|mesh/.test(key)) return 'mesh';
  return 'model';
}

function labelOf(path) {
  return path.join(' ').replace(/_/g, ' ').replace(/\bbytes\b/gi, '').replace(/\s+/g, ' ').trim() || 'bytes';
}

function barList(items, max) {
  const list = document.createElement('ul');
  list.className = 'bars';
  for (const { label, value, kind } of items) {
    const li = document.createElement('li');
    li.className = kind;
    const name = document.createElement('span');
    name.textContent = label;
    const num = document.createElement('span');
    num.className = 'num';
    num.textContent = formatBytes(value);
    const bar = document.createElement('span');
    bar.className = 'bar';
    bar.setAttribute('aria-hidden', 'true');
    const fill = document.createElement('span');
    const frac = value > 1 ? Math.log10(value) / Math.log10(max) : 0;
    fill.style.width = `${Math.max(1, Math.min(100, frac * 100)).toFixed(1)}%`;
    bar.append(fill);
    li.append(name, num, bar);
    list.append(li);
  }
  return list;
}

function heading(text) {
  const h = document.createElement('h4');
  h.textContent = text;
  return h;
}

// GET /v1/storage as the service writes it: {models: [{model, in_memory: {...}, pdef_file_bytes,
// face: {obj_bytes, glb_bytes, draco_glb_bytes, vertices, ...}, ratios}], thesis: {...}}.
// The entry of `modelId` is shown; any other shape falls back to a list of its byte counts.
export function renderStorage(container, storage, modelId) {
  container.replaceChildren();
  const entries = storage && Array.isArray(storage.models) ? storage.models : null;
  const entry = entries && (entries.find((m) => m.model === modelId) || entries[0]);
  if (!entry || !entry.face) return renderGeneric(container, storage);
  const mem = entry.in_memory || {};
  const face = entry.face;
  const thesis = storage.thesis || {};
  const model = [];
  if (entry.pdef_file_bytes) model.push({ label: '.pdef model file', value: entry.pdef_file_bytes, kind: 'model' });
  if (mem.neutral_bytes) model.push({ label: 'neutral curves (in memory)', value: mem.neutral_bytes, kind: 'model' });
  if (mem.descriptors_bytes) {
    const n = Array.isArray(mem.descriptors) ? ` (${mem.descriptors.length})` : '';
    model.push({ label: `AU descriptors${n} (in memory)`, value: mem.descriptors_bytes, kind: 'model' });
  }
  const mesh = [
    { label: 'OBJ text', value: face.obj_bytes, kind: 'mesh' },
    { label: 'glb, uncompressed', value: face.glb_bytes, kind: 'mesh' },
    { label: 'glb, Draco', value: face.draco_glb_bytes, kind: 'mesh' },
  ].filter((x) => x.value);
  const book = [];
  if (thesis.neutral_bytes) book.push({ label: 'thesis: neutral PDE face', value: thesis.neutral_bytes, kind: 'thesis' });
  if (thesis.mesh_bytes_min) book.push({ label: 'thesis: scanned mesh, from', value: thesis.mesh_bytes_min, kind: 'thesis' });
  if (thesis.mesh_bytes_max) book.push({ label: 'thesis: scanned mesh, to', value: thesis.mesh_bytes_max, kind: 'thesis' });
  // The avatar: its companion file beside the .pdef, and the happy avatar as meshes.
  const avatar = entry.avatar || null;
  const avatarBars = !avatar ? [] : [
    { label: '.avatar companion file', value: avatar.file_bytes, kind: 'model' },
    { label: 'avatar glb, uncompressed', value: avatar.glb_bytes, kind: 'mesh' },
    { label: 'avatar glb, Draco', value: avatar.draco_glb_bytes, kind: 'mesh' },
  ].filter((x) => x.value);
  const max = Math.max(1, ...[...model, ...mesh, ...book, ...avatarBars].map((x) => x.value));
  container.append(heading(`Model ${entry.model}${entry.synthetic ? ' (synthetic)' : ''}`), barList(model, max));
  const what = [face.expression, face.vertices && `${Number(face.vertices).toLocaleString('en')} vertices`].filter(Boolean).join(', ');
  container.append(heading(`The same face as a mesh${what ? ` (${what})` : ''}`), barList(mesh, max));
  if (avatarBars.length) {
    const n = avatar.vertices ? ` (${face.expression || 'happy'}, ${Number(avatar.vertices).toLocaleString('en')} vertices)` : '';
    container.append(heading(`The avatar: head, eyes, teeth, mouth${n}`), barList(avatarBars, max));
  }
  if (book.length) container.append(heading('The thesis’s figures'), barList(book, max));
  const r = entry.ratios || {};
  const lines = [];
  const x = (v) => `${Number(v).toPrecision(3)}×`;
  if (r.obj_per_pdef_file) lines.push(`OBJ = ${x(r.obj_per_pdef_file)} the .pdef file`);
  if (r.draco_glb_per_pdef_file) lines.push(`Draco glb = ${x(r.draco_glb_per_pdef_file)} the .pdef file`);
  if (r.obj_per_draco_glb) lines.push(`OBJ = ${x(r.obj_per_draco_glb)} the Draco glb`);
  if (r.obj_per_neutral_in_memory) lines.push(`OBJ = ${x(r.obj_per_neutral_in_memory)} the neutral curves in memory`);
  if (lines.length) {
    const p = document.createElement('p');
    p.className = 'ratios';
    p.textContent = lines.join('; ') + '. Bars on a log scale.';
    container.append(p);
  }
}

function renderGeneric(container, storage) {
  const { bytes, ratios } = leaves(storage);
  if (!bytes.length) {
    container.innerHTML = '<p class="hint">The service reported no byte counts.</p>';
    return;
  }
  const max = Math.max(...bytes.map((b) => b.value), 1);
  const order = { model: 0, mesh: 1, thesis: 2 };
  bytes.sort((a, b) => order[kindOf(a.path)] - order[kindOf(b.path)]);
  container.append(barList(bytes.map((b) => ({ label: `${kindOf(b.path)}: ${labelOf(b.path)}`, value: b.value, kind: kindOf(b.path) })), max));
  if (ratios.length) {
    const p = document.createElement('p');
    p.className = 'ratios';
    p.textContent = ratios.map((r) => `${labelOf(r.path)}: ${Number(r.value.toPrecision(3))}`).join('; ');
    container.append(p);
  }
}

// A Server-Timing header ("solve;dur=0.61, draco;dur=7.80, build;dur=8.52" or
// 'cache;desc="hit"') in words, or null without one.
function serverTiming(header) {
  if (!header) return null;
  const labels = { solve: 'solve', draco: 'Draco', build: 'build' };
  const parts = [];
  for (const metric of header.split(',')) {
    const [name, ...params] = metric.trim().split(';');
    const dur = params.map((p) => /^dur=([0-9.]+)$/.exec(p.trim())).find(Boolean);
    if (name === 'cache') parts.push('cache hit');
    else if (dur && labels[name]) parts.push(`${labels[name]}\u00a0${Number(dur[1]).toFixed(1)}\u00a0ms`);  // kept on one line
  }
  return parts.length ? parts.join(' · ') : null;
}

// reply: {bytes, latencyMs, headers, route}; extra: [[term, value]...] appended.
export function renderLastReply(list, reply, extra = []) {
  const rows = [
    ['route', reply.route.split('?')[0]],
    ['size', formatBytes(reply.bytes), `${reply.bytes.toLocaleString('en')} bytes`],
    ['latency', `${reply.latencyMs.toFixed(0)} ms`],
  ];
  const h = reply.headers;
  const vertices = h.get('x-vertex-count') ?? h.get('x-pdeface-vertices') ?? h.get('x-vertices');
  const triangles = h.get('x-triangle-count') ?? h.get('x-pdeface-triangles') ?? h.get('x-triangles');
  if (vertices) rows.push(['vertices', vertices]);
  if (triangles) rows.push(['triangles', triangles]);
  const cache = h.get('x-cache');
  if (cache) rows.push(['cache', cache]);
  const timing = serverTiming(h.get('server-timing'));
  if (timing) rows.push(['server', timing, 'Server-Timing: where the server spent its time on this reply']);
  rows.push(...extra);
  renderTermList(list, rows);
}

// Replaces a <dl>'s entries with rows of [term, value, title?] (the title a tooltip).
export function renderTermList(list, rows) {
  list.replaceChildren();
  for (const [term, value, title] of rows) {
    const dt = document.createElement('dt');
    dt.textContent = term;
    const dd = document.createElement('dd');
    dd.textContent = value;
    if (title) dd.title = title;
    list.append(dt, dd);
  }
}
