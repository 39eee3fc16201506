// Builds the action-unit sliders from a model's facts (GET /v1/models/{id}) and the FACS
// catalogue (GET /v1/aus): one row per AU number, grouped upper face / lower face, with
// left and right sliders where the model has one-sided descriptors (L12, R12).

// Tolerant readers: the catalogue's entries are keyed by name ("AU12") or number (12).
function auNumber(name) {
  const m = /^(?:AU|L|R)?(\d+)[LR]?$/i.exec(String(name));
  return m ? Number(m[1]) : NaN;
}

function sideOf(entry) {
  if (entry.side === 'left' || /^L\d/.test(entry.name)) return 'left';
  if (entry.side === 'right' || /^R\d/.test(entry.name)) return 'right';
  return 'both';
}

function catalogueIndex(catalogue) {
  const index = new Map();
  for (const a of catalogue) {
    const n = a.number ?? auNumber(a.name ?? a.au ?? '');
    if (Number.isFinite(n)) index.set(n, a);
  }
  return index;
}

function regionOf(entry, facs) {
  const r = entry.region || (facs && (facs.region || (facs.upper_face === true ? 'upper' : facs.upper_face === false ? 'lower' : '')));
  if (r) return r;
  // The FACS split when neither source says: AUs 1-7 and 41-46 are the upper face.
  const n = auNumber(entry.name);
  return n <= 7 || (n >= 41 && n <= 46) ? 'upper' : 'lower';
}

// Groups a model's descriptors by AU number: [{number, facsName, region, curves, both, left, right}]
// where both/left/right are canonical descriptor names or null.
export function groupAus(modelAus, catalogue) {
  const facsIndex = catalogueIndex(catalogue);
  const groups = new Map();
  for (const entry of modelAus) {
    const n = auNumber(entry.name);
    if (!Number.isFinite(n)) continue;
    const facs = facsIndex.get(n);
    let g = groups.get(n);
    if (!g) {
      g = {
        number: n,
        facsName: entry.facs_name || (facs && (facs.facs_name || facs.name_facs || facs.label || (facs.name && !/^AU\d+$/.test(facs.name) ? facs.name : ''))) || '',
        region: regionOf(entry, facs),
        curves: [],
        both: null, left: null, right: null,
      };
      groups.set(n, g);
    }
    g[sideOf(entry)] = entry.name;
    for (const c of entry.curves || []) if (!g.curves.includes(c)) g.curves.push(c);
  }
  return [...groups.values()].sort((a, b) => a.number - b.number);
}

function slider(id, label, onInput) {
  const input = document.createElement('input');
  input.type = 'range';
  input.id = id;
  input.min = '0';
  input.max = '1';
  input.step = '0.05';
  input.value = '0';
  const out = document.createElement('output');
  out.htmlFor = id;
  out.textContent = '0.00';
  input.addEventListener('input', () => {
    out.textContent = Number(input.value).toFixed(2);
    input.setAttribute('aria-valuetext', Number(input.value).toFixed(2));
    onInput();
  });
  if (label) input.setAttribute('aria-label', label);
  return { input, out };
}

// Renders the groups into the upper/lower containers. onChange() fires on every slider move;
// onFocus(group) when a slider of a group gets focus (the curves view highlights its curves).
// Returns {read(): {name: weight} of the non-zero sliders, reset(), inputs: Map name -> input}.
export function renderAuControls(groups, upper, lower, { onChange, onFocus }) {
  upper.replaceChildren();
  lower.replaceChildren();
  const inputs = new Map();
  for (const g of groups) {
    const box = document.createElement('div');
    box.className = 'au';
    box.dataset.au = String(g.number);
    const title = `AU${g.number}${g.facsName ? ' ' + g.facsName : ''}`;
    const main = document.createElement('div');
    main.className = 'main';
    const bothName = g.both;
    if (bothName) {
      const { input, out } = slider(`au-${bothName}`, null, onChange);
      const label = document.createElement('label');
      label.htmlFor = input.id;
      label.innerHTML = `<span class="name"></span> <span class="facs"></span>`;
      label.querySelector('.name').textContent = `AU${g.number}`;
      label.querySelector('.facs').textContent = g.facsName;
      main.append(label, input, out);
      inputs.set(bothName, input);
    } else {
      const label = document.createElement('span');
      label.innerHTML = `<span class="name"></span> <span class="facs"></span>`;
      label.querySelector('.name').textContent = `AU${g.number}`;
      label.querySelector('.facs').textContent = g.facsName + ' (one side only)';
      main.append(label);
    }
    box.append(main);
    if (g.left || g.right) {
      const sides = document.createElement('div');
      sides.className = 'sides';
      for (const [side, name] of [['L', g.left], ['R', g.right]]) {
        if (!name) continue;
        const fullSide = side === 'L' ? 'left' : 'right';
        const { input, out } = slider(`au-${name}`, `${title}, ${fullSide} side only (${name})`, onChange);
        const label = document.createElement('label');
        label.htmlFor = input.id;
        label.textContent = side;
        label.title = `${fullSide} side (${name})`;
        sides.append(label, input, out);
        inputs.set(name, input);
      }
      box.append(sides);
    }
    box.addEventListener('focusin', () => {
      for (const el of document.querySelectorAll('.au.active')) el.classList.remove('active');
      box.classList.add('active');
      onFocus(g);
    });
    (g.region === 'upper' ? upper : lower).append(box);
  }
  for (const container of [upper, lower]) {
    if (!container.children.length) {
      const p = document.createElement('p');
      p.className = 'hint';
      p.textContent = 'This model has no action units here.';
      container.append(p);
    }
  }
  return {
    inputs,
    read() {
      const aus = {};
      for (const [name, input] of inputs) {
        const w = Number(input.value);
        if (w > 0) aus[name] = w;
      }
      return aus;
    },
    reset() {
      for (const input of inputs.values()) {
        input.value = '0';
        input.setAttribute('aria-valuetext', '0.00');
        const out = input.nextElementSibling;
        if (out && out.tagName === 'OUTPUT') out.textContent = '0.00';
      }
    },
  };
}

// An expression's recipe as {AU name: weight} at expression weight 1. The service lists AUs
// either as [{au, weight}] or as an object {AU6: 1, ...}.
export function recipeOf(expression) {
  const aus = expression && (expression.aus ?? expression.recipe);
  const out = {};
  if (Array.isArray(aus)) {
    for (const a of aus) {
      if (typeof a === 'string') out[a] = 1;
      else out[a.au ?? a.name] = a.weight ?? 1;
    }
  } else if (aus && typeof aus === 'object') {
    Object.assign(out, aus);
  }
  return out;
}

// "happy = AU6 + AU12 (thesis 5.5)", and which AUs the model lacks (the service lists them
// per model under expression.models[id].missing).
export function describeRecipe(expression, modelId) {
  const r = recipeOf(expression);
  const parts = Object.entries(r).map(([au, w]) => (w === 1 ? au : `${au}×${w}`));
  const src = expression.source ? ` (${expression.source})` : '';
  const missing = expression.models && modelId && expression.models[modelId] ? expression.models[modelId].missing || [] : [];
  const note = missing.length ? `; this model lacks ${missing.join(', ')}` : '';
  return parts.length ? `${expression.name} = ${parts.join(' + ')}${src}${note}` : '';
}
