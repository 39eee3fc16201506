// The storage panel: GET /v1/storage's byte counts as bars (model bytes against mesh bytes,
// with the thesis's own figures beside them), and the last reply's size and latency.
// The bars are drawn on a log scale: the model is kilobytes, the meshes are up to megabytes.

export function formatBytes(n) {
  if (!Number.isFinite(n)) return String(n);
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KiB`;
  return `${(n / 1024 / 1024).toFixed(2)} MiB`;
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

export function renderStorage(container, storage) {
  container.replaceChildren();
  const { bytes, ratios } = leaves(storage);
  if (!bytes.length) {
    container.innerHTML = '<p class="hint">The service reported no byte counts.</p>';
    return;
  }
  const max = Math.max(...bytes.map((b) => b.value), 1);
  const order = { model: 0, mesh: 1, thesis: 2 };
  bytes.sort((a, b) => order[kindOf(a.path)] - order[kindOf(b.path)]);
  const list = document.createElement('ul');
  list.className = 'bars';
  list.setAttribute('aria-label', 'Bytes, on a log scale');
  for (const b of bytes) {
    const kind = kindOf(b.path);
    const li = document.createElement('li');
    li.className = kind;
    const name = document.createElement('span');
    name.textContent = `${kind === 'thesis' ? '' : kind + ': '}${labelOf(b.path)}`;
    const num = document.createElement('span');
    num.className = 'num';
    // The thesis's figures are in decimal kilobytes and megabytes; keep them readable as such.
    num.textContent = formatBytes(b.value);
    const bar = document.createElement('span');
    bar.className = 'bar';
    const fill = document.createElement('span');
    const frac = b.value > 1 ? Math.log10(b.value) / Math.log10(max) : 0;
    fill.style.width = `${Math.max(1, Math.min(100, frac * 100)).toFixed(1)}%`;
    bar.append(fill);
    bar.setAttribute('aria-hidden', 'true');
    li.append(name, num, bar);
    list.append(li);
  }
  container.append(list);
  if (ratios.length) {
    const p = document.createElement('p');
    p.className = 'ratios';
    p.textContent = ratios.map((r) => `${labelOf(r.path)}: ${Number(r.value.toPrecision(3))}`).join('; ');
    container.append(p);
  }
}

// reply: {bytes, latencyMs, headers, route}; extra: [[term, value]...] appended.
export function renderLastReply(list, reply, extra = []) {
  const rows = [
    ['route', reply.route.split('?')[0]],
    ['size', `${formatBytes(reply.bytes)} (${reply.bytes.toLocaleString('en')} bytes)`],
    ['latency', `${reply.latencyMs.toFixed(0)} ms`],
  ];
  const h = reply.headers;
  const vertices = h.get('x-vertex-count') ?? h.get('x-pdeface-vertices') ?? h.get('x-vertices');
  const triangles = h.get('x-triangle-count') ?? h.get('x-pdeface-triangles') ?? h.get('x-triangles');
  if (vertices) rows.push(['vertices', vertices]);
  if (triangles) rows.push(['triangles', triangles]);
  const cache = h.get('x-cache');
  if (cache) rows.push(['cache', cache]);
  rows.push(...extra);
  list.replaceChildren();
  for (const [term, value] of rows) {
    const dt = document.createElement('dt');
    dt.textContent = term;
    const dd = document.createElement('dd');
    dd.textContent = value;
    list.append(dt, dd);
  }
}
