// Browser check of the engine in the page (clients/web/engine/, clients/web/js/local_engine.js) against
// the real pdeface-server, in Debian's chromium (playwright-core, headless):
//   - the module is served with its content types (application/wasm, JavaScript) and the
//     model file by GET /v1/models/{id}/file with ETag, Cache-Control and a 304 on revalidation;
//   - for both bundled models (ict-hifi and ict-thesis: format v2 with split curves and
//     openings) and several AU sets (FACS, one-sided AU12L / R6, ARKit and ICT names, an expression
//     with AUs, closed lids and parted lips) at the default and two other resolutions, the
//     positions the page computes equal the server's (POST /v1/synthesize, glb without
//     compression) within 1e-6 m, the triangles are the same, and the normals agree;
//   - the avatar: GET /v1/models/ict-hifi/avatar is the companion file with ETag and
//     304, a model without one is a 404 naming it; the page's engine assembles from it, for
//     several AU sets and two resolutions, every part the server's part=avatar glb has, with
//     the same positions (within 1e-6 m) and triangles; a damaged file is a data_loss error;
//   - a name the model lacks is the same error (code, field) locally as from the service;
//   - the page itself, in local mode, animates the face from the model file alone: slider
//     moves change the pixels with no mesh request.
// No wall-clock assertions: waits have deadlines only so that a hang fails.
//
// usage: node wasm_test.mjs --server BIN --web-root DIR --artifacts DIR [--chromium PATH]

import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { startServer, launchChromium, parseGlb, parseGlbMeshes } from './support.mjs';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const webRoot = path.resolve(args['web-root']);
const artifacts = path.resolve(args.artifacts || 'build/artifacts/wasm');
const WAIT = 90_000;
const TOLERANCE_M = 1e-6;
fs.mkdirSync(artifacts, { recursive: true });
const report = { checks: [], comparisons: [] };
const log = (...m) => console.log('[wasm-test]', ...m);
let failures = 0;
function check(name, ok, detail = '') {
  report.checks.push({ name, ok: !!ok, detail });
  log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? ': ' + detail : ''}`);
  if (!ok) failures++;
}

// AU sets as a client sends them (weights as numbers), each with the service's names.
const REQUESTS = [
  { label: 'neutral', aus: {} },
  { label: 'FACS', aus: { AU12: 0.8, AU6: 0.5, AU1: 0.3, AU26: 0.4 } },
  { label: 'one-sided', aus: { AU12L: 0.9, R6: 0.6, L45: 1, R2: 0.25 } },
  { label: 'ARKit and ICT names', aus: { mouthSmileLeft: 0.7, jawOpen: 0.6, browInnerUp: 0.5, eyeBlink_R: 1, tongueOut: 1 } },
  { label: 'expression + AUs', aus: { AU4: 0.3 }, expression: 'surprise', expression_weight: 0.7 },
  { label: 'lids closed, lips parted', aus: { AU45: 1, AU27: 1, AU20: 0.5 } },
];
const RESOLUTIONS = [{ u_per_patch: 12, v_samples: 73 }, { u_per_patch: 6, v_samples: 37 }, { u_per_patch: 24, v_samples: 145 }];

async function serverMesh(base, model, request, resolution) {
  const body = { model, aus: request.aus, format: 'glb', compression: 'none', resolution };
  if (request.expression) Object.assign(body, { expression: request.expression, expression_weight: request.expression_weight });
  const r = await fetch(base + '/v1/synthesize', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) });
  if (!r.ok) throw new Error(`POST /v1/synthesize ${r.status}: ${await r.text()}`);
  return { mesh: parseGlb(Buffer.from(await r.arrayBuffer())), skipped: r.headers.get('x-skipped-aus') || '' };
}

async function main() {
  const playwright = path.join(webRoot, 'node_modules/playwright-core/index.mjs');
  for (const f of ['wasm/pdeface_wasm.wasm', 'wasm/pdeface_wasm.js']) {
    if (!fs.existsSync(path.join(webRoot, f))) throw new Error(`${f} is missing from ${webRoot}: build it (scripts/setup.sh, or scripts/cmake_configure.sh wasm && ninja -C build-wasm)`);
  }
  const { chromium } = await import(pathToFileURL(playwright).href);
  const { child, base } = await startServer(args.server, webRoot, artifacts, WAIT);
  const browser = await launchChromium(chromium, args.chromium);
  const consoleErrors = [];
  try {
    // Content types and caching, as a browser sees them.
    const wasmHead = await fetch(base + '/wasm/pdeface_wasm.wasm');
    check('pdeface_wasm.wasm is served as application/wasm', wasmHead.ok && wasmHead.headers.get('content-type') === 'application/wasm',
      `${wasmHead.status} ${wasmHead.headers.get('content-type')}`);
    const glueHead = await fetch(base + '/wasm/pdeface_wasm.js');
    check('pdeface_wasm.js is served as JavaScript', glueHead.ok && /javascript/.test(glueHead.headers.get('content-type')),
      `${glueHead.headers.get('content-type')}`);
    const file = await fetch(base + '/v1/models/ict-hifi/file');
    const etag = file.headers.get('etag');
    const fileBytes = new Uint8Array(await file.arrayBuffer());
    check('GET /v1/models/ict-hifi/file: the .pdef with ETag and Cache-Control',
      file.ok && Buffer.from(fileBytes.slice(0, 4)).toString() === 'PDEF' && /^"[0-9a-f]{64}"$/.test(etag || '') &&
      file.headers.get('cache-control') === 'public, no-cache', `${fileBytes.length} B, ETag ${etag}`);
    const again = await fetch(base + '/v1/models/ict-hifi/file', { headers: { 'if-none-match': etag } });
    check('the model file revalidates with 304', again.status === 304, String(again.status));

    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
    // The page's document gives the module its import map (pako); the server mode keeps the
    // page itself from solving while the test drives the engine directly.
    await page.goto(base + '/?engine=server');
    await page.waitForFunction(() => window.pdeface && window.pdeface.state.model, null, { timeout: WAIT });
    await page.evaluate(async () => {
      const { loadEngine } = await import('/js/local_engine.js');
      window.testEngine = await loadEngine();
      window.testFaces = {};
    });

    for (const model of ['ict-hifi', 'ict-thesis']) {
      const info = await page.evaluate(async (id) => {
        const bytes = new Uint8Array(await (await fetch(`/v1/models/${id}/file`)).arrayBuffer());
        const face = window.testEngine.open(bytes);
        window.testFaces[id] = face;
        return { ...face.info, bytes: bytes.length, version: new DataView(bytes.buffer).getUint16(4, true) };
      }, model);
      check(`${model}: the page loads the .pdef (format v${info.version}, ${info.bytes} B)`, info.id === model,
        `${info.patches} patches, ${info.splits} splits, ${info.descriptors.length} descriptors`);
      for (const resolution of RESOLUTIONS) {
        for (const request of REQUESTS) {
          const server = await serverMesh(base, model, request, resolution);
          const local = await page.evaluate(({ id, request, resolution }) => {
            const face = window.testFaces[id];
            if (!face.resolution || face.resolution.u_per_patch !== resolution.u_per_patch ||
                face.resolution.v_samples !== resolution.v_samples) face.setResolution(resolution);
            face.solve(request);
            return { positions: Array.from(face.positions), normals: Array.from(face.normals), indices: Array.from(face.indices), skipped: face.skipped };
          }, { id: model, request, resolution });
          const s = server.mesh;
          let maxPos = 0, maxNormalDeg = 0;
          const sameCount = local.positions.length === s.positions.length;
          if (sameCount) {
            for (let i = 0; i < s.positions.length; i++) maxPos = Math.max(maxPos, Math.abs(local.positions[i] - s.positions[i]));
            for (let v = 0; v < s.normals.length; v += 3) {
              // atan2(|a x b|, a . b): acos of a float32 dot product near 1 would read 0.02 degrees
              // for two normals that differ in their last bit.
              const [ax, ay, az] = [local.normals[v], local.normals[v + 1], local.normals[v + 2]];
              const [bx, by, bz] = [s.normals[v], s.normals[v + 1], s.normals[v + 2]];
              const cross = Math.hypot(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx);
              maxNormalDeg = Math.max(maxNormalDeg, Math.atan2(cross, ax * bx + ay * by + az * bz) * 180 / Math.PI);
            }
          }
          const sameIndices = local.indices.length === s.indices.length && local.indices.every((x, i) => x === s.indices[i]);
          const label = `${model} ${resolution.u_per_patch}x${resolution.v_samples} ${request.label}`;
          report.comparisons.push({ label, vertices: s.positions.length / 3, max_position_error_m: maxPos, max_normal_error_deg: maxNormalDeg });
          check(`${label}: positions equal the server's within 1e-6 m`, sameCount && maxPos <= TOLERANCE_M,
            `${s.positions.length / 3} vertices, max |diff| ${maxPos.toExponential(2)} m`);
          check(`${label}: same triangles, normals within 1e-3 degrees`, sameIndices && maxNormalDeg <= 1e-3,
            `${s.indices.length / 3} triangles, max normal angle ${maxNormalDeg.toExponential(2)} deg`);
          check(`${label}: the same skipped names`, local.skipped.join(',') === server.skipped, `${local.skipped.join(',')} / ${server.skipped}`);
        }
      }
    }

    // The avatar: the companion file, served and revalidated; assembled here as the server does.
    const avatarFile = await fetch(base + '/v1/models/ict-hifi/avatar');
    const avatarEtag = avatarFile.headers.get('etag');
    const avatarBytes = new Uint8Array(await avatarFile.arrayBuffer());
    const facts = await (await fetch(base + '/v1/models/ict-hifi')).json();
    check('GET /v1/models/ict-hifi/avatar: the companion file (PDAV) with ETag and Cache-Control, its size in /v1/models/{id}',
      avatarFile.ok && Buffer.from(avatarBytes.slice(0, 4)).toString() === 'PDAV' && /^"[0-9a-f]{64}"$/.test(avatarEtag || '') &&
      avatarFile.headers.get('cache-control') === 'public, no-cache' && facts.avatar && facts.avatar.file_bytes === avatarBytes.length &&
      avatarEtag === `"${facts.avatar.file_sha256}"`, `${avatarBytes.length} B, ETag ${avatarEtag}`);
    const avatarAgain = await fetch(base + '/v1/models/ict-hifi/avatar', { headers: { 'if-none-match': avatarEtag } });
    check('the avatar file revalidates with 304', avatarAgain.status === 304, String(avatarAgain.status));
    const noAvatar = await fetch(base + '/v1/models/ict-thesis/avatar');
    const noAvatarError = noAvatar.status === 404 ? (await noAvatar.json()).error : {};
    check('a model without an avatar: 404 naming the model', noAvatar.status === 404 && noAvatarError.field === 'id' &&
      /ict-thesis/.test(noAvatarError.message), JSON.stringify(noAvatarError));
    const opened = await page.evaluate(async () => {
      const bytes = new Uint8Array(await (await fetch('/v1/models/ict-hifi/avatar')).arrayBuffer());
      window.testFaces['ict-hifi'].openAvatar(bytes);
      return window.testFaces['ict-hifi'].hasAvatar;
    });
    check('the page opens the avatar file', opened);
    for (const resolution of RESOLUTIONS.slice(0, 2)) {
      for (const request of REQUESTS.filter((r) => ['neutral', 'one-sided', 'expression + AUs', 'lids closed, lips parted'].includes(r.label))) {
        const body = { model: 'ict-hifi', part: 'avatar', aus: request.aus, format: 'glb', compression: 'none', resolution };
        if (request.expression) Object.assign(body, { expression: request.expression, expression_weight: request.expression_weight });
        const r = await fetch(base + '/v1/synthesize', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) });
        const server = parseGlbMeshes(Buffer.from(await r.arrayBuffer()));
        const local = await page.evaluate(({ request, resolution }) => {
          const face = window.testFaces['ict-hifi'];
          if (!face.resolution || face.resolution.u_per_patch !== resolution.u_per_patch ||
              face.resolution.v_samples !== resolution.v_samples) face.setResolution(resolution);
          face.solve(request).assembleAvatar();
          return face.avatarParts.map((p) => ({ name: p.name, material: p.material, positions: Array.from(p.positions), indices: Array.from(p.indices) }));
        }, { request, resolution });
        let maxPos = 0, same = local.length === server.length;
        for (let i = 0; same && i < server.length; i++) {
          const s = server[i], l = local[i];
          same = s.name === l.name && s.positions.length === l.positions.length && s.indices.length === l.indices.length &&
            l.indices.every((x, k) => x === s.indices[k]);
          for (let k = 0; same && k < s.positions.length; k++) maxPos = Math.max(maxPos, Math.abs(s.positions[k] - l.positions[k]));
        }
        const label = `avatar ${resolution.u_per_patch}x${resolution.v_samples} ${request.label}`;
        report.comparisons.push({ label, parts: server.length, vertices: server.reduce((n, m) => n + m.positions.length / 3, 0), max_position_error_m: maxPos });
        check(`${label}: the page's parts are the server's (names, triangles, positions within 1e-6 m)`, same && maxPos <= TOLERANCE_M,
          `${server.length} parts (${local.map((p) => p.name).join(', ')}), max |diff| ${maxPos.toExponential(2)} m`);
      }
    }
    const damaged = await page.evaluate(async () => {
      const bytes = new Uint8Array(await (await fetch('/v1/models/ict-hifi/avatar')).arrayBuffer());
      bytes[bytes.length >> 1] ^= 0xff;
      try {
        window.testEngine.open(new Uint8Array(await (await fetch('/v1/models/ict-hifi/file')).arrayBuffer())).openAvatar(bytes);
        return null;
      } catch (e) {
        return { code: e.code, message: e.message, field: e.field };
      }
    });
    check('a damaged avatar file is a clear error, not a crash', damaged && damaged.code === 'data_loss' && damaged.field === 'avatar',
      JSON.stringify(damaged));

    // An AU the model lacks and a bad weight: the same errors as the service's.
    for (const [aus, what] of [[{ AU99: 0.5 }, 'an AU the model lacks'], [{ AU12: 1.5 }, 'a weight over 1'], [{ AU12: 1, '12': 0.5 }, 'AUs adding past 1']]) {
      const r = await fetch(base + '/v1/synthesize', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ model: 'ict-hifi', aus }) });
      const serverError = (await r.json()).error;
      const localError = await page.evaluate((aus) => {
        try {
          window.testFaces['ict-hifi'].solve({ aus });
          return null;
        } catch (e) {
          return { name: e.name, code: e.code, field: e.field, message: e.message };
        }
      }, aus);
      check(`${what}: the same error locally (${serverError.code}, ${serverError.field})`,
        localError && localError.name === 'EngineError' && localError.code === serverError.code && localError.field === serverError.field,
        JSON.stringify(localError));
    }
    const corrupt = await page.evaluate(() => {
      try {
        window.testEngine.open(new TextEncoder().encode('PDEF not a model'));
        return null;
      } catch (e) {
        return { code: e.code, message: e.message, field: e.field };
      }
    });
    check('a corrupt model file is a clear error, not a crash', corrupt && corrupt.code === 'data_loss', JSON.stringify(corrupt));

    // The page in local mode: the face comes from the model file alone, slider moves change
    // the pixels and send no mesh request.
    const local = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    local.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(`local page: ${m.text()}`); });
    local.on('pageerror', (e) => consoleErrors.push(`local page error: ${e.message}`));
    const requests = [];
    local.on('request', (r) => requests.push(`${r.method()} ${new URL(r.url()).pathname}`));
    await local.goto(base + '/?engine=local');
    await local.waitForFunction(() => window.pdeface && window.pdeface.state.engine === 'local' && Number(document.body.dataset.meshSeq || 0) > 0,
      null, { timeout: WAIT });
    const mode = await local.evaluate(() => ({ checked: document.querySelector('input[name=engine]:checked').value, seq: Number(document.body.dataset.meshSeq) }));
    check('local mode: the first face is solved in the page', mode.checked === 'local' && !requests.some((r) => r.includes('/v1/synthesize')),
      requests.filter((r) => /wasm|\/file|synthesize/.test(r)).join(', '));
    check('local mode: the model came as its .pdef', requests.includes('GET /v1/models/ict-hifi/file'));
    const grab = () => local.evaluate(() => window.pdeface.viewer.fingerprint(64, 64));
    const before = await grab();
    await local.focus('#au-AU12');
    await local.keyboard.press('End');
    await local.waitForFunction((n) => Number(document.body.dataset.meshSeq) > n, mode.seq, { timeout: WAIT });
    await local.focus('#au-AU27');
    await local.keyboard.press('End');
    await local.waitForFunction((n) => Number(document.body.dataset.meshSeq) > n + 1, mode.seq, { timeout: WAIT });
    const after = await grab();
    const changed = before.filter((v, i) => Math.abs(v - after[i]) > 4).length;
    check('local mode: slider moves change the face with no mesh request', changed > 20 && !requests.some((r) => r.includes('/v1/synthesize')),
      `${changed}/4096 cells changed`);
    await local.screenshot({ path: path.join(artifacts, 'local-mode.png') });
    check('the console shows no errors', consoleErrors.length === 0, consoleErrors.join(' | '));
  } finally {
    await browser.close();
    child.kill('SIGTERM');
    fs.writeFileSync(path.join(artifacts, 'report.json'), JSON.stringify(report, null, 2));
  }
  const passed = report.checks.filter((c) => c.ok).length;
  console.log(`${passed} passed, ${failures} failed`);
  process.exit(failures ? 1 : 0);
}

main().catch((e) => {
  console.error('[wasm-test]', e);
  process.exit(1);
});
