// Browser test of the web front-end (clients/web) against the real pdeface-server.
//
// Starts build/server/pdeface-server on a free loopback port with --web-root clients/web,
// drives Debian's chromium (playwright-core, headless, software WebGL) and checks that:
//   - the page loads from the server and shows a face (a mesh request, a rendering), with
//     three.js and the Draco decoder served by the server itself (no CDN);
//   - the default view is the avatar: the request asks for part avatar, the scene
//     holds the head, teeth and eyeball meshes, the eye openings show the irises and pupils instead of
//     the background, and seen from the side the head fills what the face alone leaves empty;
//     "Face only" shows the face alone (the same pixels are then the background), and back;
//     the same in local mode (the wasm engine assembling the avatar from the companion file);
//     a model without an avatar disables the toggle and says why;
//   - the storage panel shows model bytes against mesh bytes and the last reply's size and latency;
//   - every control has an accessible name and is reachable with Tab;
//   - a slider moved by keyboard sends a new mesh request and changes the rendering (pixels);
//   - rapid slider moves leave the latest request's face on screen (debounced, latest wins);
//   - a preset sends the expression; the patch and curve views draw 10 patches and 31 curves;
//   - a request the service rejects shows its error (code, message, field) to the user;
//   - the animation plays (AnimationMixer, timeline) when /v1/rig and /v1/animate exist, and
//     the rig follows the sliders with no request; otherwise the page says so visibly;
//   - the camera orbits by keyboard; another model's sliders and face replace the first's;
//   - at 375x667 the page does not scroll sideways and the face stays on screen;
//   - the console shows no errors beyond the 404/400 replies the test itself provokes.
// Screenshots and a report go to the artifacts directory.
//
// usage: node web_test.mjs --server BIN --web-root DIR --artifacts DIR [--chromium PATH]
// No wall-clock assertions: waits have generous deadlines only so that a hang fails.

import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

import { launchChromium, startServer } from './support.mjs';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const serverBin = args.server;
const webRoot = path.resolve(args['web-root']);
const artifacts = path.resolve(args.artifacts || 'build/artifacts/web');
const chromiumPath = args.chromium || '/usr/bin/chromium';
const WAIT = 90_000; // deadline for any one wait; software WebGL on a shared machine is slow

fs.mkdirSync(artifacts, { recursive: true });
// Only this run's screenshots stay: an older run's (say, of a server without the rig routes)
// would mislead.
for (const f of fs.readdirSync(artifacts)) if (f.endsWith('.png')) fs.rmSync(path.join(artifacts, f));
const report = { checks: [], notes: [] };
const log = (...m) => console.log('[web-test]', ...m);

function check(name, ok, detail = '') {
  report.checks.push({ name, ok: !!ok, detail });
  log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? ': ' + detail : ''}`);
  if (!ok) throw new Error(`check failed: ${name} ${detail}`);
}

// Pixels that differ between two RGBA captures of the same size (any channel by more than 8).
function pixelDiff(a, b) {
  if (a.length !== b.length) return Infinity;
  let n = 0;
  for (let i = 0; i < a.length; i += 4) {
    if (Math.abs(a[i] - b[i]) > 8 || Math.abs(a[i + 1] - b[i + 1]) > 8 || Math.abs(a[i + 2] - b[i + 2]) > 8) n++;
  }
  return n;
}

// Installed in every page before its own scripts (page.addInitScript): pdefaceCanvasCopy()
// copies the view canvas's last frame (the renderer keeps its drawing buffer) into a 2D canvas
// and returns its size, all() (the RGBA bytes) and at(ndc) (the canvas pixel of a point in
// normalized device coordinates, clamped to the canvas, and its colour).
function canvasHelpers() {
  window.pdefaceCanvasCopy = () => {
    const c = document.getElementById('view');
    const t = document.createElement('canvas');
    t.width = c.width;
    t.height = c.height;
    const g = t.getContext('2d');
    g.drawImage(c, 0, 0);
    return {
      width: t.width,
      height: t.height,
      all: () => Array.from(g.getImageData(0, 0, t.width, t.height).data),
      at: (ndc) => {
        const x = Math.round((ndc.x + 1) / 2 * t.width), y = Math.round((1 - ndc.y) / 2 * t.height);
        const d = g.getImageData(Math.min(t.width - 1, Math.max(0, x)), Math.min(t.height - 1, Math.max(0, y)), 1, 1).data;
        return { x, y, rgb: [d[0], d[1], d[2]] };
      },
    };
  };
}

// The face's openings as the page draws them: the mesh's boundary loops other than its outer
// rim (the longest), each with its centroid projected to canvas pixels and the colour read
// back there. An opening shows the dark background through it; skin is lit.
async function openingPixels(page) {
  return page.evaluate(() => {
    const viewer = window.pdeface.viewer;
    const mesh = viewer.mesh;
    const index = mesh.geometry.index;
    const pos = mesh.geometry.attributes.position;
    const uses = new Map();
    const key = (a, b) => (a < b ? a * 4194304 + b : b * 4194304 + a);
    for (let t = 0; t < index.count; t += 3) {
      for (let e = 0; e < 3; e++) {
        const a = index.getX(t + e), b = index.getX(t + (e + 1) % 3);
        uses.set(key(a, b), (uses.get(key(a, b)) || 0) + 1);
      }
    }
    const adj = new Map();
    for (const [k, n] of uses) {
      if (n !== 1) continue;
      const a = Math.floor(k / 4194304), b = k % 4194304;
      if (!adj.has(a)) adj.set(a, []);
      if (!adj.has(b)) adj.set(b, []);
      adj.get(a).push(b);
      adj.get(b).push(a);
    }
    const seen = new Set(), loops = [];
    for (const start of adj.keys()) {
      if (seen.has(start)) continue;
      const loop = [];
      const stack = [start];
      while (stack.length) {
        const v = stack.pop();
        if (seen.has(v)) continue;
        seen.add(v);
        loop.push(v);
        for (const w of adj.get(v)) if (!seen.has(w)) stack.push(w);
      }
      loops.push(loop);
    }
    loops.sort((a, b) => b.length - a.length);
    const frame = window.pdefaceCanvasCopy();
    mesh.updateMatrixWorld();
    return loops.slice(1).map((loop) => {
      const p = viewer.camera.position.clone().set(0, 0, 0);
      for (const v of loop) p.x += pos.getX(v) / loop.length, p.y += pos.getY(v) / loop.length, p.z += pos.getZ(v) / loop.length;
      const world = p.clone().applyMatrix4(mesh.matrixWorld);
      const { x, y, rgb } = frame.at(world.clone().project(viewer.camera));
      return { vertices: loop.length, x, y, centre: [p.x, p.y, p.z], rgb };
    });
  });
}

// The canvas's pixels (the renderer keeps its drawing buffer, so this reads the last frame).
async function capture(page) {
  return page.evaluate(() => window.pdefaceCanvasCopy().all());
}

async function shot(page, name, opts = {}) {
  const file = path.join(artifacts, name);
  await page.screenshot({ path: file, ...opts });
  return file;
}

// The avatar as the page shows it: the part chosen, the meshes of the scene and the request
// the controls describe.
async function shownParts(page) {
  return page.evaluate(() => {
    const v = window.pdeface.viewer;
    return { part: window.pdeface.currentPart(), meshes: [v.mesh.name, ...v.parts.map((m) => m.name)], request: window.pdeface.meshRequest() };
  });
}

// Points inside the avatar's head behind the face (model frame, m): above the ears, a sixth and
// a third of the head's depth behind its middle. From the side the head covers them; the face
// alone (a sheet at the front) leaves the background there.
async function headPoints(page) {
  return page.evaluate(() => {
    const head = window.pdeface.viewer.parts.find((m) => m.name === 'head');
    if (!head) return null;
    head.geometry.computeBoundingBox();
    const b = head.geometry.boundingBox;
    const c = [(b.min.x + b.max.x) / 2, (b.min.y + b.max.y) / 2, (b.min.z + b.max.z) / 2];
    const h = b.max.y - b.min.y, d = b.max.z - b.min.z;
    return [[c[0], c[1] + 0.15 * h, c[2] - d / 6], [c[0], c[1] + 0.15 * h, c[2] - d / 3]];
  });
}

// The colours at `points` with the camera turned a quarter round the target (the subject's
// left), then the camera put back. Optionally a screenshot of that view.
async function sidePixels(page, points, file) {
  const rgb = await page.evaluate((points) => {
    const v = window.pdeface.viewer;
    const saved = [v.camera.position.clone(), v.controls.target.clone()];
    v.orbit(-Math.PI / 2);
    v.render();
    const frame = window.pdefaceCanvasCopy();
    window.pdefaceSaved = saved;
    return points.map((p) => frame.at(v.camera.position.clone().set(p[0], p[1], p[2]).project(v.camera)).rgb);
  }, points);
  if (file) await shot(page, file);
  await page.evaluate(() => {
    const v = window.pdeface.viewer;
    v.camera.position.copy(window.pdefaceSaved[0]);
    v.controls.target.copy(window.pdefaceSaved[1]);
    v.controls.update();
    v.render();
  });
  return rgb;
}

const isDark = (rgb) => Math.max(...rgb) < 40; // the background, #0c0e11; lit surfaces are brighter

// What the camera sees first through each eye opening's centre (the openings above the nose
// tip): the name of the nearest mesh a ray from the camera through it meets, or '' for none.
async function openingHits(page) {
  const centres = (await openingPixels(page)).filter((o) => o.centre[1] > 0.01).map((o) => o.centre);
  return page.evaluate(async (points) => {
    const THREE = await import('three');
    const v = window.pdeface.viewer;
    const meshes = [v.mesh, ...v.parts];
    for (const m of meshes) m.updateMatrixWorld();
    return points.map((c) => {
      const ndc = new THREE.Vector3(...c).applyMatrix4(v.mesh.matrixWorld).project(v.camera);
      const ray = new THREE.Raycaster();
      ray.setFromCamera(new THREE.Vector2(ndc.x, ndc.y), v.camera);
      const hit = ray.intersectObjects(meshes, false)[0];
      return hit ? hit.object.name : '';
    });
  }, centres);
}

// The avatar's checks, and with `faceOnly` their opposites (which shows that they can fail):
// the part meshes, the eye openings' pixels, the head behind the face from the side.
async function checkAvatarShown(page, label, points, faceOnly = false) {
  const shown = await shownParts(page);
  const eyes = (await openingPixels(page)).filter((o) => o.centre[1] > 0.01);
  const side = await sidePixels(page, points, `${label.replace(/[^a-z0-9]+/gi, '-')}-${faceOnly ? 'face-only' : 'avatar'}-side.png`);
  if (!faceOnly) {
    check(`${label}: the avatar is shown, with head, teeth and eyeballs`, shown.part === 'avatar' && shown.request.part === 'avatar' &&
      ['face', 'head', 'teeth', 'eyeball_left', 'eyeball_right'].every((n) => shown.meshes.includes(n)), shown.meshes.join(', '));
    const hits = await openingHits(page);
    check(`${label}: the eye openings show the irises and pupils, not the background`,
      hits.length >= 2 && hits.every((n) => /^(iris|pupil)_/.test(n)) && eyes.every((o) => !isDark(o.rgb) || /^pupil_/.test(hits[eyes.indexOf(o)])),
      `${hits.join(', ')}; ${JSON.stringify(eyes.map((o) => o.rgb))}`);
    check(`${label}: from the side, the head fills the space behind the face`, side.every((c) => !isDark(c)), JSON.stringify(side));
  } else {
    check(`${label}: face only: one mesh, no part in the request`, shown.part === 'face' && !('part' in shown.request) &&
      shown.meshes.length === 1, shown.meshes.join(', '));
    const hits = await openingHits(page);
    check(`${label}: face only: the background shows through the eye openings`,
      eyes.length >= 2 && eyes.every((o) => isDark(o.rgb)) && hits.every((n) => n === ''), `${hits.join(', ')}; ${JSON.stringify(eyes.map((o) => o.rgb))}`);
    check(`${label}: face only: from the side, the background behind the face`, side.every((c) => isDark(c)), JSON.stringify(side));
  }
}

async function choosePart(page, part) {
  const seq = await meshSeq(page);
  await page.check(`#part-${part}`);
  return waitMesh(page, seq);
}

async function meshSeq(page) {
  return Number(await page.evaluate(() => document.body.dataset.meshSeq || 0));
}

async function waitMesh(page, after) {
  await page.waitForFunction((n) => Number(document.body.dataset.meshSeq || 0) > n && window.pdeface.idle(), after, { timeout: WAIT });
  return meshSeq(page);
}

// The avatar's rig (GET /v1/rig?part=avatar): every part an AU moves has its own morph
// targets, and the sliders drive them all with no request. Skipped, and logged, only while
// the server's rig routes answer 400 naming part (they come with the avatar rigs).
async function avatarRig(page, synthRequests) {
  if ((await page.evaluate(() => document.body.dataset.animation)) === 'unavailable') return;
  const probe = await page.evaluate(async () => {
    const r = await fetch('/v1/rig?model=ict-hifi&aus=AU27&u_per_patch=3&v_samples=19&part=avatar', { method: 'HEAD' });
    return r.status;
  });
  if (probe === 400) {
    report.notes.push('avatar rig not checked: GET /v1/rig answers 400 for part=avatar on this server');
    log('note: avatar rig not checked: GET /v1/rig answers 400 for part=avatar on this server');
    return;
  }
  const n0 = synthRequests.length;
  await page.focus('#anim-rig-local');
  await page.keyboard.press('Enter');
  await page.waitForFunction(() => window.pdeface.state.mode === 'rig', null, { timeout: WAIT });
  const rigged = await page.evaluate(() => {
    const v = window.pdeface.viewer;
    return { part: document.body.dataset.rigPart, meshes: [v.mesh, ...v.parts].filter((m) => m.morphTargetInfluences).map((m) => m.name) };
  });
  check('the avatar\'s rig: the face and the parts the AUs move have morph targets',
    rigged.part === 'avatar' && rigged.meshes.length >= 2 && rigged.meshes.includes('teeth'), rigged.meshes.join(', '));
  const teeth = () => page.evaluate(() => Array.from(window.pdeface.viewer.parts.find((m) => m.name === 'teeth').morphTargetInfluences));
  const t0 = await teeth();
  await page.focus('#au-AU27');
  await page.keyboard.press('End');
  await page.waitForTimeout(200);
  const t1 = await teeth();
  check('the avatar\'s rig: AU27 drives the teeth\'s morph weights, with no request',
    synthRequests.length === n0 && t1.some((w, i) => w !== t0[i]), `${t1.filter((w) => w > 0).length} weights set`);
  await shot(page, 'wide-avatar-rig-AU27.png');
  await page.keyboard.press('Home');
  await page.click('#anim-stop');
  await waitMesh(page, await meshSeq(page));
}

async function main() {
  const playwright = path.join(webRoot, 'node_modules/playwright-core/index.mjs');
  if (!fs.existsSync(playwright)) throw new Error(`${playwright} is missing: run scripts/setup.sh (npm ci --prefix clients/web)`);
  if (!fs.existsSync(path.join(webRoot, 'node_modules/three/build/three.module.js'))) throw new Error('three is missing from clients/web/node_modules: run scripts/setup.sh');
  if (!fs.existsSync(chromiumPath)) throw new Error(`${chromiumPath} is missing: run scripts/setup.sh (Debian package chromium, scripts/packages.d/web.txt)`);
  if (!serverBin || !fs.existsSync(serverBin)) throw new Error(`no server binary at ${serverBin}`);
  const { chromium } = await import(pathToFileURL(playwright).href);
  const { child, base } = await startServer(serverBin, webRoot, artifacts, WAIT);
  log('server at', base);
  // Playwright's launch() gives chromium a fresh, empty --user-data-dir of its own.
  const browser = await launchChromium(chromium, chromiumPath);
  const consoleErrors = [];
  // Replies the test provokes on purpose (a rejected request, a missing route) make chromium
  // log "Failed to load resource"; those are expected, and only those.
  const expectedFailures = [];
  const watch = (page, label) => {
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      const url = (m.location() && m.location().url) || '';
      const expected = /Failed to load resource/.test(m.text()) && expectedFailures.some((re) => re.test(url));
      if (!expected) consoleErrors.push(`${label}: ${m.text()} ${url}`);
      else report.notes.push(`expected console message (${label}): ${m.text()} ${url}`);
    });
    page.on('pageerror', (e) => consoleErrors.push(`${label}: page error: ${e.message}`));
  };

  try {
    // ---- 1280 x 720 -------------------------------------------------------------------
    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    await page.addInitScript(canvasHelpers);
    watch(page, 'wide');
    const synthRequests = [];
    page.on('request', (r) => {
      if (r.url().endsWith('/v1/synthesize') && r.method() === 'POST') synthRequests.push(JSON.parse(r.postData() || '{}'));
    });
    // The page asks HEAD /v1/rig to learn whether animation exists; a 404 there is expected.
    expectedFailures.push(/\/v1\/rig\?/);
    await page.goto(base + '/?engine=server');
    check('index.html served by pdeface-server', (await page.title()).includes('pdeface'));
    const first = await waitMesh(page, 0);
    check('first face shown after a mesh request', first >= 1 && synthRequests.length >= 1, `${synthRequests.length} request(s)`);
    const threeServedLocally = await page.evaluate(() => performance.getEntriesByType('resource').map((e) => e.name).filter((n) => /three|draco/.test(n)));
    check('three.js, GLTFLoader, DRACOLoader served from the server (no CDN)',
      threeServedLocally.length > 0 && threeServedLocally.every((n) => n.startsWith(base + '/')), `${threeServedLocally.length} files`);

    // The avatar by default (ict-hifi has one), then the face alone with the toggle.
    check('the first request asks for the avatar', synthRequests[0].part === 'avatar', JSON.stringify(synthRequests[0]));
    const points = await headPoints(page);
    check('the avatar has a head', !!points);
    await shot(page, 'wide-avatar-front.png');
    await page.evaluate(() => window.pdeface.viewer.orbit(-Math.PI / 5));
    await shot(page, 'wide-avatar-three-quarter.png');
    await page.evaluate(() => window.pdeface.viewer.frame());
    await checkAvatarShown(page, 'server', points);
    await choosePart(page, 'face');
    await checkAvatarShown(page, 'server', points, true);
    await shot(page, 'wide-initial.png');
    const before = await capture(page);
    const nonBackground = await page.evaluate(() => {
      const fp = window.pdeface.viewer.fingerprint(64, 64);
      return fp.filter((v) => v > 30).length;
    });
    check('the face is rendered (WebGL draws pixels)', nonBackground > 200, `${nonBackground}/4096 lit cells`);
    // Openings: two eyes and the mouth are holes of the face; at neutral the eyes are open (the
    // background shows at their centres) and the lips meet.
    const openings = await openingPixels(page);
    const dark = (o) => Math.max(...o.rgb) < 40;
    const eyes = openings.filter((o) => o.centre[1] > 0.01 && dark(o));
    check('the face has eye and mouth openings (holes in the mesh)', openings.length >= 3,
      JSON.stringify(openings.map((o) => ({ n: o.vertices, at: o.centre.map((x) => +x.toFixed(3)), rgb: o.rgb }))));
    check('both eyes are open: the background shows through them', eyes.length >= 2 &&
      eyes.some((o) => o.centre[0] < 0) && eyes.some((o) => o.centre[0] > 0), JSON.stringify(eyes.map((o) => o.rgb)));

    // The storage panel: model bytes against mesh bytes, and the last reply's size and latency.
    await page.waitForSelector('#storage .bars li', { timeout: WAIT });
    const storage = await page.evaluate(() => ({
      bars: [...document.querySelectorAll('#storage .bars li')].map((li) => li.className),
      reply: document.getElementById('last-reply-list').textContent,
    }));
    check('storage panel: model bytes against mesh bytes', storage.bars.includes('model') && storage.bars.includes('mesh'),
      `${storage.bars.length} bars`);
    check('storage panel: the last reply\'s size and latency', /\d kB|\d MB|\d B/.test(storage.reply) && /\d+ ms/.test(storage.reply));
    check('storage panel: the server\'s own timing (Server-Timing)', /server(solve\s[\d.]+\sms · (Draco\s[\d.]+\sms · )?build\s[\d.]+\sms|cache hit)/.test(storage.reply), storage.reply);
    await page.locator('#storage-panel').screenshot({ path: path.join(artifacts, 'wide-storage-panel.png') });

    // Every control has an accessible name.
    const unlabeled = await page.evaluate(() => [...document.querySelectorAll('input, select, button, textarea')]
      .filter((el) => {
        const name = (el.labels && [...el.labels].map((l) => l.textContent).join(' ').trim())
          || el.getAttribute('aria-label') || (el.getAttribute('aria-labelledby') && document.getElementById(el.getAttribute('aria-labelledby'))?.textContent)
          || (el.tagName === 'BUTTON' && el.textContent.trim());
        return !name;
      }).map((el) => el.id || el.outerHTML.slice(0, 60)));
    check('every control has a label', unlabeled.length === 0, unlabeled.join(', '));

    // Every visible control is reachable with Tab (radio groups: one stop for the group).
    const targets = await page.evaluate(() => {
      const out = new Set();
      for (const el of document.querySelectorAll('input, select, button, summary, canvas[tabindex]')) {
        if (el.disabled || !el.checkVisibility()) continue;
        if (el.type === 'radio') { if (el.checked) out.add(`radio:${el.name}`); continue; }
        out.add(el.id || el.textContent.trim());
      }
      return [...out];
    });
    const reached = new Set();
    await page.evaluate(() => document.activeElement && document.activeElement.blur());
    for (let i = 0; i < targets.length * 2 + 10; i++) {
      await page.keyboard.press('Tab');
      const id = await page.evaluate(() => {
        const el = document.activeElement;
        if (!el || el === document.body) return '';
        return el.type === 'radio' ? `radio:${el.name}` : el.id || el.textContent.trim();
      });
      reached.add(id);
    }
    const missed = targets.filter((t) => !reached.has(t));
    check('every visible control is reachable with Tab', missed.length === 0, missed.length ? `missed ${missed.join(', ')}` : `${targets.length} controls`);

    // A slider moved by keyboard: a new mesh request and a changed rendering.
    const sliderId = await page.evaluate(() => {
      const want = ['au-AU12', 'au-AU6', 'au-AU1'];
      for (const id of want) if (document.getElementById(id)) return id;
      const any = document.querySelector('#aus-lower input[type=range], #aus-upper input[type=range]');
      return any && any.id;
    });
    check('the model has action-unit sliders', !!sliderId, sliderId || '');
    const auName = sliderId.slice(3);
    const nBefore = synthRequests.length;
    const seq1 = await meshSeq(page);
    await page.focus('#' + sliderId);
    await page.keyboard.press('End');
    const seq2 = await waitMesh(page, seq1);
    const sent = synthRequests.slice(nBefore);
    check(`keyboard (End on ${sliderId}) sends a new mesh request with ${auName} = 1`,
      sent.length >= 1 && sent[sent.length - 1].aus && sent[sent.length - 1].aus[auName] === 1, JSON.stringify(sent[sent.length - 1]));
    const after = await capture(page);
    const changed = pixelDiff(before, after);
    check('the rendering changed', changed > 20, `${changed} pixels differ`);
    await shot(page, 'wide-slider-moved.png');

    // Rapid moves: the face shown is the latest request's (the older ones were aborted or dropped).
    await page.keyboard.press('Home');
    for (let i = 0; i < 6; i++) await page.keyboard.press('ArrowRight');
    await waitMesh(page, seq2); // and no request waiting or in flight
    const lastSent = synthRequests[synthRequests.length - 1];
    const shownFor = await page.evaluate(() => window.pdeface.meshRequest());
    check('after rapid moves the latest request wins', Math.abs((lastSent.aus[auName] ?? 0) - 0.3) < 1e-9 &&
      JSON.stringify(lastSent) === JSON.stringify(shownFor), `last sent ${auName}=${lastSent.aus[auName]}`);

    // A preset with its weight.
    const presets = await page.evaluate(() => [...document.querySelectorAll('#preset option')].map((o) => o.value).filter(Boolean));
    check('the thesis\'s four expressions and Table 5-3\'s six are presets',
      ['happy', 'sad', 'fear', 'disgust'].every((n) => presets.includes(n)) && presets.length >= 10, presets.join(', '));
    let seq = await meshSeq(page);
    await page.selectOption('#preset', 'happy');
    seq = await waitMesh(page, seq);
    const withPreset = synthRequests[synthRequests.length - 1];
    check('a preset sends its expression and weight', withPreset.expression === 'happy' && withPreset.expression_weight === 1);
    await shot(page, 'wide-preset-happy.png');
    // Surprise opens the jaw (AU26 + AU27): the background shows through the mouth.
    await page.selectOption('#preset', 'surprise');
    seq = await waitMesh(page, seq);
    const mouth = (await openingPixels(page)).filter((o) => o.centre[1] < -0.02);
    check('surprise opens the mouth: the background shows through it', mouth.some((o) => Math.max(...o.rgb) < 40),
      JSON.stringify(mouth.map((o) => ({ at: o.centre.map((x) => +x.toFixed(3)), rgb: o.rgb }))));
    await shot(page, 'wide-preset-surprise.png');

    // Views of the method, chosen with the keyboard (arrow keys move within the radio group).
    await page.focus('input[name=view][value=shaded]');
    await page.keyboard.press('ArrowRight'); // wireframe
    await page.waitForTimeout(100);
    await shot(page, 'wide-wireframe.png');
    await page.keyboard.press('ArrowRight'); // patches: an uncompressed request (grid order)
    seq = await waitMesh(page, seq);
    const patches = await page.evaluate(() => window.pdeface.viewer.grid);
    const facts = await page.evaluate(() => ({ patches: window.pdeface.state.model.patches, curves: window.pdeface.state.model.curves }));
    check('patch view: the grid is known and has the model\'s patches', patches && patches.patches === facts.patches,
      JSON.stringify(patches));
    check('patch view asked for the mesh uncompressed', synthRequests[synthRequests.length - 1].compression === 'none');
    await shot(page, 'wide-patches.png');
    await page.keyboard.press('ArrowRight'); // curves
    await page.waitForFunction(() => window.pdeface.viewer.curveCount > 0, null, { timeout: WAIT });
    const curves = await page.evaluate(() => window.pdeface.viewer.curveCount);
    check('curve view draws the model\'s boundary curves', curves === facts.curves, `${curves} curves (model: ${facts.curves})`);
    await page.focus('#' + sliderId); // highlights the curves this AU moves
    await page.waitForTimeout(100);
    await shot(page, 'wide-curves.png');
    await page.focus('input[name=view][value=curves]');
    await page.keyboard.press('ArrowRight'); // wraps round to shaded
    seq = await waitMesh(page, seq);

    // A request the service rejects: its error is shown. A v_samples beyond the service's cap
    // is added to the select by hand (the page offers none).
    expectedFailures.push(/\/v1\/synthesize$/);
    await page.focus('.mesh-options summary');
    await page.keyboard.press('Enter'); // opens "Mesh options"
    await page.evaluate(() => document.getElementById('v-samples').add(new Option('100000', '100000')));
    await page.selectOption('#v-samples', '100000');
    await page.waitForSelector('#error:not([hidden])', { timeout: WAIT });
    const errorText = await page.textContent('#error');
    check('a rejected request shows the service\'s error to the user', /Error 4\d\d/.test(errorText) && /v_samples/.test(errorText), errorText.trim());
    await shot(page, 'wide-error.png');
    await page.selectOption('#v-samples', '73');
    seq = await waitMesh(page, seq);
    check('the error goes away with the next good reply', await page.isHidden('#error'));
    expectedFailures.pop();

    // Animation.
    const anim = await page.evaluate(() => document.body.dataset.animation);
    if (anim === 'unavailable') {
      const msg = await page.textContent('#anim-message');
      check('without the rig routes the page says so visibly', (await page.isVisible('#anim-message')) && /404/.test(msg), msg);
      report.notes.push('animation not played: /v1/rig answered 404 on this server');
      await page.locator('#anim-message').scrollIntoViewIfNeeded();
      await shot(page, 'wide-animation-unavailable.png');
    } else {
      await page.selectOption('#anim-from', 'neutral');
      await page.selectOption('#anim-to', 'happy');
      await page.focus('#anim-blend');
      await page.keyboard.press('Enter');
      await page.waitForFunction(() => document.body.dataset.animationLoaded, null, { timeout: WAIT });
      const duration = Number(await page.evaluate(() => document.body.dataset.animationLoaded));
      check('an animation from /v1/animate is loaded with a timeline', duration > 0, `${duration} s`);
      const a0 = await capture(page);
      await shot(page, 'wide-animation-start.png');
      await page.focus('#anim-play');
      await page.keyboard.press('Enter');
      await page.waitForFunction(() => Number(document.getElementById('anim-time').value) > 0, null, { timeout: WAIT });
      check('Play runs the AnimationMixer (the timeline advances)', true);
      await page.keyboard.press('Enter'); // pause
      await page.focus('#anim-time');
      await page.keyboard.press('End');
      await page.waitForTimeout(100);
      const a1 = await capture(page);
      const moved = pixelDiff(a0, a1);
      check('the animation\'s last frame differs from its first', moved > 20, `${moved} pixels differ`);
      await shot(page, 'wide-animation-end.png');
      // The rig driven locally: no mesh request per slider move. Start from neutral.
      await page.click('#anim-stop');
      seq = await waitMesh(page, seq);
      await page.focus('#reset-aus');
      await page.keyboard.press('Enter');
      seq = await waitMesh(page, seq);
      const n0 = synthRequests.length;
      await page.focus('#anim-rig-local');
      await page.keyboard.press('Enter');
      await page.waitForFunction(() => window.pdeface.state.mode === 'rig', null, { timeout: WAIT });
      const r0 = await capture(page);
      await page.focus('#' + sliderId);
      await page.keyboard.press('End');
      await page.waitForTimeout(300);
      const r1 = await capture(page);
      check('the rig follows the sliders locally, with no request', synthRequests.length === n0 && pixelDiff(r0, r1) > 20,
        `${pixelDiff(r0, r1)} pixels differ`);
      await shot(page, 'wide-rig-local.png');
      // A blend between two expressions on the rig, here, in AU space.
      await page.selectOption('#anim-from', 'happy');
      await page.selectOption('#anim-to', 'sad');
      await page.focus('#anim-mix');
      await page.keyboard.press('Home');
      const m0 = await capture(page);
      await page.keyboard.press('End');
      const m1 = await capture(page);
      check('From -> To blends happy into sad on the rig, with no request', synthRequests.length === n0 && pixelDiff(m0, m1) > 20,
        `${pixelDiff(m0, m1)} pixels differ`);
      await shot(page, 'wide-rig-blend-sad.png');
      // The thesis's four expressions in sequence (the service's "thesis" preset).
      await page.focus('#anim-sequence');
      await page.keyboard.press('Enter');
      await page.waitForFunction((d) => document.body.dataset.animationLoaded && document.body.dataset.animationLoaded !== d, String(duration), { timeout: WAIT });
      const seqDuration = Number(await page.evaluate(() => document.body.dataset.animationLoaded));
      check('the thesis\'s four expressions play in sequence', seqDuration > duration, `${seqDuration} s`);
      await page.click('#anim-stop');
      await waitMesh(page, seq);
    }
    // The camera by keyboard: Shift+arrows orbit when the face has focus, and the buttons.
    const o0 = await capture(page);
    await page.focus('#view');
    for (let i = 0; i < 8; i++) await page.keyboard.press('Shift+ArrowLeft');
    const o1 = await capture(page);
    check('the face orbits by keyboard (Shift+arrows on the focused view)', pixelDiff(o0, o1) > 20, `${pixelDiff(o0, o1)} pixels differ`);
    await page.focus('#reset-view');
    await page.keyboard.press('Enter');
    await page.focus('#orbit-right');
    await page.keyboard.press('Enter');
    await page.keyboard.press('Enter');
    const o2 = await capture(page);
    check('the orbit buttons work from the keyboard', pixelDiff(o0, o2) > 20, `${pixelDiff(o0, o2)} pixels differ`);
    await shot(page, 'wide-orbited.png');

    // Back to the avatar with the toggle (the sliders as they are: the last face's AUs).
    const s0 = await meshSeq(page);
    await page.focus('#reset-aus');
    await page.keyboard.press('Enter');
    await waitMesh(page, s0);
    await choosePart(page, 'avatar');
    await checkAvatarShown(page, 'server, toggled back', points);
    await avatarRig(page, synthRequests);

    // Another model: its sliders replace the first's and the next request names it.
    const models = await page.evaluate(() => [...document.querySelectorAll('#model option')].map((o) => o.value));
    if (models.length > 1) {
      const current = synthRequests[synthRequests.length - 1].model;
      const other = models.find((m) => m !== current);
      seq = await meshSeq(page);
      await page.selectOption('#model', other);
      seq = await waitMesh(page, seq);
      const asked = synthRequests[synthRequests.length - 1];
      const shownModel = await page.evaluate(() => window.pdeface.state.model.id);
      check('choosing another model rebuilds the sliders and asks for its face', asked.model === other && shownModel === other, other);
      await shot(page, 'wide-other-model.png');
      // ict-thesis has no avatar: the face, the toggle disabled, and the reason on the page.
      const toggle = await page.evaluate(() => ({
        disabled: document.getElementById('part-avatar').disabled, note: document.getElementById('part-note').textContent,
        avatar: window.pdeface.state.model.avatar, part: window.pdeface.currentPart(), meshes: 1 + window.pdeface.viewer.parts.length,
      }));
      if (toggle.avatar === null) {
        check(`${other} has no avatar: the face alone, the toggle disabled with the reason`, toggle.disabled && toggle.part === 'face' &&
          toggle.meshes === 1 && !('part' in asked) && /no avatar/.test(toggle.note), toggle.note);
      }
      seq = await meshSeq(page);
      await page.selectOption('#model', current);
      seq = await waitMesh(page, seq);
    }

    // Local mode (the wasm engine in the page) on the same page, where the server has it.
    if (await page.evaluate(() => !document.getElementById('engine-local').disabled)) {
      const n0 = synthRequests.length;
      await page.check('#engine-local');
      await page.waitForFunction(() => window.pdeface.state.engine === 'local' && window.pdeface.viewer.mesh.userData.localFace, null, { timeout: WAIT });
      await waitMesh(page, (await meshSeq(page)) - 1);
      await page.evaluate(() => window.pdeface.viewer.frame());
      await checkAvatarShown(page, 'local', points);
      await shot(page, 'wide-local-avatar.png');
      // The page's avatar against the server's (plain glb, the same request): every part's
      // positions within float rounding.
      const agree = await page.evaluate(async () => {
        const request = { ...window.pdeface.meshRequest(), compression: 'none' };
        const r = await fetch('/v1/synthesize', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(request) });
        const gltf = await window.pdeface.viewer.parse(await r.arrayBuffer());
        const server = new Map();
        gltf.scene.traverse((o) => { if (o.isMesh) server.set(o.name, o.geometry.attributes.position.array); });
        const v = window.pdeface.viewer;
        let max = 0, compared = 0;
        const missing = [];
        for (const m of [v.mesh, ...v.parts]) {
          const s = server.get(m.name), l = m.geometry.attributes.position.array;
          if (!s || s.length !== l.length) { missing.push(m.name); continue; }
          for (let i = 0; i < l.length; i++) max = Math.max(max, Math.abs(s[i] - l[i]));
          compared++;
        }
        return { max, compared, parts: server.size, missing };
      });
      check('local: the page\'s avatar equals the server\'s part by part (positions within 1e-6 m)',
        agree.missing.length === 0 && agree.compared === agree.parts && agree.max <= 1e-6,
        `${agree.compared}/${agree.parts} parts, max |diff| ${agree.max.toExponential(2)} m${agree.missing.length ? `, missing ${agree.missing}` : ''}`);
      await choosePart(page, 'face');
      await checkAvatarShown(page, 'local', points, true);
      await choosePart(page, 'avatar');
      check('local: the avatar came from the companion file, with no mesh request',
        synthRequests.length === n0 + 1 && await page.evaluate(() => performance.getEntriesByType('resource').some((e) => e.name.endsWith('/v1/models/ict-hifi/avatar'))),
        `${synthRequests.length - n0} POST /v1/synthesize (the test's own comparison)`);
      await page.check('#engine-server');
      await waitMesh(page, (await meshSeq(page)) - 1);
    } else {
      report.notes.push('local mode not checked: this server has no WebAssembly build (clients/web/wasm/)');
      log('note: local mode not checked (no wasm build)');
    }
    await page.close();

    // ---- 375 x 667 (a phone) -------------------------------------------------------------
    const phone = await browser.newPage({ viewport: { width: 375, height: 667 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
    await phone.addInitScript(canvasHelpers);
    watch(phone, 'phone');
    await phone.goto(base + '/');
    await waitMesh(phone, 0);
    const layout = await phone.evaluate(() => {
      const c = document.getElementById('view').getBoundingClientRect();
      const wide = [...document.querySelectorAll('input, select, button')].filter((el) => el.checkVisibility())
        .filter((el) => el.getBoundingClientRect().right > window.innerWidth + 1).map((el) => el.id || el.textContent);
      return { scrollWidth: document.documentElement.scrollWidth, canvasH: c.height, canvasW: c.width, wide };
    });
    check('phone: no sideways scrolling', layout.scrollWidth <= 375, `scrollWidth ${layout.scrollWidth}`);
    check('phone: every control fits the width', layout.wide.length === 0, layout.wide.join(', '));
    check('phone: the face is on screen', layout.canvasH >= 150 && layout.canvasW >= 300, `${layout.canvasW}x${layout.canvasH}`);
    await shot(phone, 'phone.png');
    // The face stays in view while the sliders scroll under it.
    await phone.focus('#' + sliderId);
    await phone.keyboard.press('End');
    await waitMesh(phone, 1);
    const phoneView = await phone.evaluate((id) => {
      const c = document.getElementById('view').getBoundingClientRect();
      const stage = document.querySelector('.stage').getBoundingClientRect();
      const s = document.getElementById(id).getBoundingClientRect();
      return { face: c.top >= -1 && c.bottom <= window.innerHeight + 1, slider: s.top >= stage.bottom - 1 && s.bottom <= window.innerHeight + 1 };
    }, sliderId);
    check('phone: the face stays in view while a slider is used', phoneView.face);
    check('phone: the focused slider is not hidden under the face', phoneView.slider);
    await shot(phone, 'phone-slider.png');
    await shot(phone, 'phone-full.png', { fullPage: true });
    await phone.close();

    check('no console errors', consoleErrors.length === 0, consoleErrors.join(' | '));
  } finally {
    fs.writeFileSync(path.join(artifacts, 'report.json'), JSON.stringify(report, null, 2));
    await browser.close();
    child.kill('SIGTERM');
  }
}

main().then(
  () => {
    log(`passed ${report.checks.length} checks; screenshots in ${artifacts}`);
    process.exit(0);
  },
  (e) => {
    console.error('[web-test] FAILED:', e.message);
    try {
      fs.writeFileSync(path.join(artifacts, 'report.json'), JSON.stringify({ ...report, error: e.message }, null, 2));
    } catch {
      // best effort
    }
    process.exit(1);
  },
);
