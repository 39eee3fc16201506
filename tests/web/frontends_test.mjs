// The avatar profiles in the front-ends they are for, unmodified, from npm (clients/web's
// package-lock.json), in Debian's chromium (playwright-core, headless, software WebGL), against
// the real pdeface-server:
//   - GET /v1/avatar?profile=talkinghead|vrm|arkit: 0 errors from the Khronos glTF-Validator;
//   - TalkingHead 1.7 (@met4citizen/talkinghead) loads the talkinghead profile with showAvatar,
//     and speakAudio with POST /v1/speak's WAV, words and visemes moves the viseme targets
//     (influences read back from the meshes while it plays) and blinks;
//   - three-vrm (@pixiv/three-vrm) loads the vrm profile as VRM 1.0, and its expressions aa,
//     blink and happy move the face (vertices of the morphed face read back, and pixels);
//   - the page's own speech panel speaks (its morph weights move while the audio plays).
// Screenshots of each go to --artifacts.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

import validator from 'gltf-validator';

import { launchChromium, startServer } from './support.mjs';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const webRoot = path.resolve(args['web-root']);
const artifacts = path.resolve(args.artifacts || 'build/artifacts/frontends');
const WAIT = 120_000;
fs.mkdirSync(artifacts, { recursive: true });
const report = { checks: [] };
const log = (...m) => console.log('[frontends]', ...m);

function check(name, ok, detail = '') {
  report.checks.push({ name, ok: !!ok, detail });
  log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? ': ' + detail : ''}`);
  if (!ok) throw new Error(`check failed: ${name} ${detail}`);
}

const IMPORTS = {
  three: '/node_modules/three/build/three.module.js',
  'three/addons/': '/node_modules/three/examples/jsm/',
  'three/examples/jsm/': '/node_modules/three/examples/jsm/',
  '@pixiv/three-vrm': '/node_modules/@pixiv/three-vrm/lib/three-vrm.module.js',
};
const page = (body) => `<!doctype html><html><head><meta charset="utf-8">
<script type="importmap">${JSON.stringify({ imports: IMPORTS })}</script>
<style>html,body{margin:0;background:#202428}#stage{width:400px;height:400px}</style></head>
<body><div id="stage"></div><script type="module">${body}</script></body></html>`;

// TalkingHead as its README starts it, then speech from the service.
const TALKINGHEAD = `
import { TalkingHead } from '/node_modules/@met4citizen/talkinghead/modules/talkinghead.mjs';
window.run = async (text) => {
  const head = new TalkingHead(document.getElementById('stage'), {
    lipsyncModules: ['en'], lipsyncLang: 'en', cameraView: 'head', modelFPS: 30,
    lightAmbientIntensity: 0.8, lightDirectIntensity: 6,  // an untextured skin: less light than RPM's textures take
  });
  window.head = head;
  await head.showAvatar({ url: '/v1/avatar?profile=talkinghead', body: 'F', avatarMood: 'neutral', lipsyncLang: 'en' });
  const reply = await (await fetch('/v1/speak', { method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ text, rate: 110 }) })).json();
  const bin = atob(reply.audio.base64), bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  await head.audioCtx.resume();
  const audio = await head.audioCtx.decodeAudioData(bytes.buffer);
  const names = head.morphs.map((m) => Object.keys(m.morphTargetDictionary));
  const read = (name) => {
    let v = 0;
    for (const m of head.morphs) {
      const i = m.morphTargetDictionary[name];
      if (i !== undefined) v = Math.max(v, m.morphTargetInfluences[i]);
    }
    return v;
  };
  const visemes = ['viseme_PP','viseme_FF','viseme_TH','viseme_DD','viseme_kk','viseme_CH','viseme_SS','viseme_nn',
    'viseme_RR','viseme_aa','viseme_E','viseme_I','viseme_O','viseme_U'];
  const seen = {}, blink = { max: 0 };
  let frames = 0;
  // Read the weights each time TalkingHead draws a frame (what is on the screen), not on a timer.
  const render = head.renderer.render.bind(head.renderer);
  head.renderer.render = (...a) => {
    frames++;
    for (const v of visemes) seen[v] = Math.max(seen[v] || 0, read(v));
    blink.max = Math.max(blink.max, read('eyeBlinkLeft'));
    return render(...a);
  };
  const started = performance.now();
  head.speakAudio({ audio, words: reply.words, wtimes: reply.wtimes, wdurations: reply.wdurations,
    visemes: reply.visemes, vtimes: reply.vtimes, vdurations: reply.vdurations });
  await new Promise((resolve) => {
    const timer = setInterval(() => {
      const t = performance.now() - started;
      if (t > reply.duration_s * 1000 + 500 && (blink.max > 0.5 || t > reply.duration_s * 1000 + 25000)) {
        clearInterval(timer);
        resolve();
      }
    }, 100);
  });
  head.renderer.render = render;
  return { meshes: head.morphs.length, names, seen, blink: blink.max, frames, duration: reply.duration_s,
           words: reply.words.length, armature: !!head.armature, height: head.avatarHeight };
};
window.pose = async () => {
  const head = window.head;
  head.stopSpeaking && head.stopSpeaking();
  head.setFixedValue('viseme_aa', 1);
  await new Promise((r) => setTimeout(r, 1500));
};`;

const VRM = `
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setSize(640, 640);
document.getElementById('stage').appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color('#202428');
scene.add(new THREE.HemisphereLight('#ffffff', '#404040', 1.5));
const key = new THREE.DirectionalLight('#ffffff', 2.0);
key.position.set(0.5, 0.8, 1.5);
scene.add(key);
const camera = new THREE.PerspectiveCamera(30, 1, 0.01, 20);
window.run = async () => {
  const loader = new GLTFLoader();
  loader.register((parser) => new VRMLoaderPlugin(parser));
  const gltf = await loader.loadAsync('/v1/avatar?profile=vrm');
  const vrm = gltf.userData.vrm;
  scene.add(vrm.scene);
  const head = vrm.humanoid.getNormalizedBoneNode('head') || vrm.humanoid.getRawBoneNode('head');
  const eye = new THREE.Vector3();
  vrm.humanoid.getRawBoneNode('leftEye').getWorldPosition(eye);
  camera.position.set(0, eye.y - 0.03, eye.z + 0.75);
  camera.lookAt(0, eye.y - 0.04, eye.z);
  const face = vrm.scene.getObjectByName('face');
  // The face's vertices as three.js morphs them on the CPU (the same sum the shader makes).
  const morphed = () => {
    const pos = face.geometry.attributes.position, out = new Float32Array(pos.count * 3), v = new THREE.Vector3();
    for (let i = 0; i < pos.count; i++) {
      face.getVertexPosition(i, v);
      out.set([v.x, v.y, v.z], 3 * i);
    }
    return out;
  };
  const shot = () => { vrm.update(0.016); renderer.render(scene, camera); return renderer.domElement.toDataURL('image/png'); };
  const result = { meta: vrm.meta && vrm.meta.metaVersion, name: vrm.meta && vrm.meta.name,
                   licence: vrm.meta && vrm.meta.otherLicenseUrl, bones: Object.keys(vrm.humanoid.humanBones).length,
                   expressions: vrm.expressionManager.expressions.map((e) => e.expressionName), moved: {}, shots: {} };
  vrm.update(0.016);
  const rest = morphed();
  result.shots.neutral = shot();
  for (const name of ['aa', 'blink', 'happy']) {
    vrm.expressionManager.resetValues();
    vrm.expressionManager.setValue(name, 1.0);
    vrm.update(0.016);
    const now = morphed();
    let max = 0;
    for (let i = 0; i < now.length; i++) max = Math.max(max, Math.abs(now[i] - rest[i]));
    result.moved[name] = max;
    result.shots[name] = shot();
  }
  vrm.expressionManager.resetValues();
  vrm.update(0.016);
  return result;
};`;

async function validate(base) {
  const sizes = {};
  for (const profile of ['talkinghead', 'vrm', 'arkit']) {
    const r = await fetch(`${base}/v1/avatar?profile=${profile}`);
    check(`GET /v1/avatar?profile=${profile}`, r.ok, `status ${r.status}`);
    const bytes = new Uint8Array(await r.arrayBuffer());
    sizes[profile] = bytes.length;
    fs.writeFileSync(path.join(artifacts, `${profile}.glb`), bytes);
    const v = await validator.validateBytes(bytes, { uri: `${profile}.glb`, maxIssues: 20,
      externalResourceFunction: () => Promise.reject(new Error('no external resources expected')) });
    const errors = v.issues.messages.filter((m) => m.severity === 0).map((m) => `${m.code} ${m.pointer}`);
    check(`${profile}: Khronos glTF-Validator`, v.issues.numErrors === 0,
      `${v.issues.numErrors} errors, ${v.issues.numWarnings} warnings, ${bytes.length} bytes ${errors.join('; ')}`);
  }
  // POST /v1/speak refuses bad input with a 4xx naming the field.
  const speak = (body) => fetch(`${base}/v1/speak`, { method: 'POST', headers: { 'content-type': 'application/json' },
    body: typeof body === 'string' ? body : JSON.stringify(body) });
  for (const [name, body, status, field] of [
    ['empty text', { text: '' }, 400, 'text'],
    ['no text', {}, 400, 'text'],
    ['600 bytes of text', { text: 'a'.repeat(600) }, 400, 'text'],
    ['100 KB of text', { text: 'a'.repeat(100_000) }, 413, 'body'],
    ['a control character', { text: 'a\u0007b' }, 400, 'text'],
    ['an unknown voice', { text: 'hi', voice: 'xx-nope' }, 404, 'voice'],
    ['a path as voice', { text: 'hi', voice: '../etc' }, 400, 'voice'],
    ['a rate of 5', { text: 'hi', rate: 5 }, 400, 'rate'],
  ]) {
    const r = await speak(body);
    const e = await r.json();
    check(`/v1/speak with ${name}: ${status} naming ${field}`, r.status === status && e.error.field === field,
      `${r.status} ${JSON.stringify(e.error)}`);
  }
  const bad = await fetch(`${base}/v1/avatar?profile=unreal`);
  const body = await bad.json();
  check('an unknown profile is a 400 naming profile', bad.status === 400 && body.error.field === 'profile', JSON.stringify(body));
  return sizes;
}

async function talkinghead(browser, base) {
  // Software WebGL draws a few frames a second: a small stage leaves time to read the weights.
  const p = await browser.newPage({ viewport: { width: 400, height: 400 } });
  p.on('console', (m) => { if (m.type() === 'error') log('talkinghead console:', m.text()); });
  p.on('pageerror', (e) => log('talkinghead page error:', e.message));
  await p.route(`${base}/th.html`, (route) => route.fulfill({ contentType: 'text/html', body: page(TALKINGHEAD) }));
  await p.goto(`${base}/th.html`);
  await p.waitForFunction(() => typeof window.run === 'function', null, { timeout: WAIT });
  const r = await p.evaluate((text) => window.run(text), 'Hello there. Peter picked five big apples, and we ate them.');
  log('talkinghead:', JSON.stringify({ ...r, names: r.names.map((n) => n.length) }));
  check('TalkingHead showAvatar accepted the talkinghead profile', r.armature && r.meshes > 0, `${r.meshes} meshes with targets`);
  const moved = Object.entries(r.seen).filter(([, v]) => v > 0.2).map(([k]) => k);
  check('speakAudio moved the viseme targets', moved.length >= 2,
    `${moved.length} visemes above 0.2: ${moved.join(', ')} (max ${Math.max(...Object.values(r.seen)).toFixed(2)}) in ${r.frames} frames over ${r.duration} s, ${r.words} words`);
  check('TalkingHead blinked (eyeBlinkLeft read back)', r.blink > 0.5, `max ${r.blink.toFixed(2)}`);
  await p.evaluate(() => window.pose());
  await p.screenshot({ path: path.join(artifacts, 'talkinghead.png') });
  await p.close();
  return r;
}

async function vrm(browser, base) {
  const p = await browser.newPage({ viewport: { width: 640, height: 640 } });
  p.on('pageerror', (e) => log('vrm page error:', e.message));
  p.on('console', (m) => { if (m.type() === 'error' || m.type() === 'warning') log('vrm console:', m.text()); });
  await p.route(`${base}/vrm.html`, (route) => route.fulfill({ contentType: 'text/html', body: page(VRM) }));
  await p.goto(`${base}/vrm.html`);
  await p.waitForFunction(() => typeof window.run === 'function', null, { timeout: WAIT });
  const r = await p.evaluate(() => window.run());
  for (const [name, url] of Object.entries(r.shots)) {
    fs.writeFileSync(path.join(artifacts, `vrm-${name}.png`), Buffer.from(url.split(',')[1], 'base64'));
  }
  log('vrm:', JSON.stringify({ ...r, shots: Object.keys(r.shots) }));
  check('three-vrm loaded the vrm profile as VRM 1.0', r.meta === '1' && r.bones >= 15, `meta ${r.meta}, ${r.bones} humanoid bones, licence ${r.licence}`);
  for (const name of ['aa', 'blink', 'happy']) {
    check(`VRM expression ${name} moves the face`, r.moved[name] > 0.002, `${(r.moved[name] * 1000).toFixed(1)} mm at most`);
  }
  await p.close();
  return r;
}

async function pageSpeaks(browser, base, engine) {
  const p = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  p.on('pageerror', (e) => log('page error:', e.message));
  await p.goto(`${base}/?engine=${engine}`);
  await p.waitForFunction(() => document.getElementById('status').textContent.includes('Ready') ||
    document.querySelector('#view') && window.performance.now() > 5000, null, { timeout: WAIT });
  await p.fill('#speak-text', 'My mouth follows the words.');
  await p.click('#speak-go');
  await p.waitForFunction(() => /Speaking/.test(document.getElementById('speak-message').textContent), null, { timeout: WAIT });
  await p.screenshot({ path: path.join(artifacts, `page-speaks-${engine}.png`) });
  const seen = await p.evaluate(async () => {
    let max = 0;
    for (let i = 0; i < 60; i++) {
      await new Promise((r) => setTimeout(r, 30));
      max = Math.max(max, Number(document.getElementById('speak-message').dataset.mouth || 0));
    }
    return max;
  });
  const mode = await p.evaluate(() => document.querySelector('input[name=engine]:checked').value);
  check(`the page speaks (solve mode ${mode}, asked ${engine}): its viseme weights move while the audio plays`, seen > 0.2,
    `largest viseme weight ${seen.toFixed(2)}`);
  await p.close();
}

async function main() {
  const { child, base } = await startServer(args.server, webRoot, artifacts);
  let browser;
  try {
    report.sizes = await validate(base);
    const playwright = path.join(webRoot, 'node_modules/playwright-core/index.mjs');
    const { chromium } = await import(pathToFileURL(playwright).href);
    browser = await launchChromium(chromium, args.chromium || '/usr/bin/chromium', ['--autoplay-policy=no-user-gesture-required']);
    report.talkinghead = await talkinghead(browser, base);
    report.vrm = await vrm(browser, base);
    await pageSpeaks(browser, base, 'server');
    // The page's own engine (WebAssembly) solves the face; speech still comes from the server.
    await pageSpeaks(browser, base, 'local');
  } finally {
    if (browser) await browser.close();
    child.kill('SIGTERM');
    fs.writeFileSync(path.join(artifacts, 'report.json'), JSON.stringify(report, (k, v) => (k === 'shots' ? undefined : v), 1));
  }
  log('all checks passed');
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
