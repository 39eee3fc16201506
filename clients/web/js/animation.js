// The animation panel: a rig (GET /v1/rig: the neutral face with one exact morph target per
// action unit) and animations (POST /v1/animate: a glb whose animation drives the morph
// weights) played here with three.js's AnimationMixer, with a timeline. Blends go between any
// two expressions, or the current sliders, in action-unit space.
//
// Those routes come with the rigs issue; a server without them answers 404 and the panel
// says so instead of failing. With the avatar shown ("Show: Avatar"), the rig and the
// animations are the avatar's (part=avatar: one node and mesh per part, each with its own
// morph targets, all driven by the same weights); a server whose rig routes do not know
// part answers 400 naming it, and the panel then animates the face alone and says so.

import { ApiError, animate, rig } from './api.js';
import { renderLastReply } from './storage.js';

const NEUTRAL = 'neutral';
const SLIDERS = '(the sliders now)';

export class AnimationPanel {
  // ctx: {viewer, $, state, showError, setStatus, resolution(), currentAus(), currentPreset(),
  //       recipes(), backToLive(), afterShow(), currentPart()}
  constructor(ctx) {
    this.ctx = ctx;
    this.rigCache = new Map(); // "model|u|v" -> parsed glTF of the rig
    this.available = null;     // null unknown, true, false (routes answered 404)
    this.avatarRigs = null;    // null unknown, true, false (part=avatar answered 400 naming part)
    this.controller = null;
    const { $ } = ctx;
    this.el = {
      message: $('anim-message'), from: $('anim-from'), to: $('anim-to'), duration: $('anim-duration'),
      interp: $('anim-interp'), blend: $('anim-blend'), sequence: $('anim-sequence'), play: $('anim-play'),
      time: $('anim-time'), timeOut: $('anim-time-out'), loop: $('anim-loop'), rigLocal: $('anim-rig-local'),
      stop: $('anim-stop'), mix: $('anim-mix'), mixOut: $('anim-mix-out'),
    };
    const el = this.el;
    el.blend.addEventListener('click', () => this.blend());
    el.sequence.addEventListener('click', () => this.sequence());
    el.play.addEventListener('click', () => this.setPlaying(!ctx.viewer.playing));
    el.time.addEventListener('input', () => {
      ctx.viewer.seek(Number(el.time.value));
      this.showTime(Number(el.time.value));
    });
    el.loop.addEventListener('change', () => ctx.viewer.setLoop(el.loop.checked));
    el.rigLocal.addEventListener('click', () => this.enterRig());
    el.mix.addEventListener('input', () => {
      el.mixOut.textContent = Number(el.mix.value).toFixed(2);
      this.mixRig(Number(el.mix.value));
    });
    el.stop.addEventListener('click', () => {
      this.leave();
      ctx.backToLive();
    });
    ctx.viewer.onFrame = (t, duration, ended) => {
      el.time.value = String(t);
      this.showTime(t);
      if (ended) this.markPlaying(false);
    };
  }

  setModel(model, groups) {
    this.model = model;
    this.groups = groups;
    const names = [NEUTRAL, ...this.ctx.state.expressions.map((e) => e.name), SLIDERS];
    for (const [select, chosen] of [[this.el.from, NEUTRAL], [this.el.to, names.includes('happy') ? 'happy' : names[1]]]) {
      const keep = select.value;
      select.replaceChildren();
      for (const n of names) {
        const o = document.createElement('option');
        o.value = n;
        o.textContent = n;
        select.append(o);
      }
      select.value = names.includes(keep) ? keep : chosen;
    }
  }

  // Asks whether the server has the rig routes (HEAD /v1/rig on a tiny rig). A 404 disables
  // the panel with a message; anything else leaves it on (errors then show on use).
  async probe() {
    if (!this.model) return;
    const first = (this.model.aus || [])[0];
    const params = new URLSearchParams({ model: this.model.id, u_per_patch: '3', v_samples: '19' });
    if (first) params.set('aus', first.name);
    try {
      const r = await fetch('/v1/rig?' + params, { method: 'HEAD' });
      this.setAvailable(r.status !== 404);
    } catch {
      this.setAvailable(true);
    }
  }

  // The part the rig and animations are of: the avatar's when it is shown and the server's
  // rig routes know part=avatar.
  part() {
    return this.ctx.currentPart && this.ctx.currentPart() === 'avatar' && this.avatarRigs !== false ? 'avatar' : 'face';
  }

  // A 400 naming part to a part=avatar rig or animation: this server's rig routes have no
  // avatar yet. Remembered (the panel then asks for the face) and said; true when so.
  avatarRefused(e, part) {
    if (part !== 'avatar' || !(e instanceof ApiError) || e.status !== 400 || e.field !== 'part') return false;
    this.avatarRigs = false;
    document.body.dataset.avatarRigs = 'unavailable';
    this.noteAvatar();
    return true;
  }

  noteAvatar() {
    if (this.available === false) return;
    const shown = this.ctx.currentPart && this.ctx.currentPart() === 'avatar';
    this.el.message.textContent = shown && this.avatarRigs === false
      ? 'This server\'s rig routes do not know part=avatar yet (400 naming part): rigs and animations show the face alone.'
      : '';
  }

  setAvailable(yes) {
    this.available = yes;
    for (const b of [this.el.blend, this.el.sequence, this.el.rigLocal]) b.disabled = !yes;
    this.el.message.textContent = yes ? ''
      : 'Animation is not available from this server: /v1/rig and /v1/animate answered 404 (they come with the rigs issue). Everything else on the page works without them.';
    document.body.dataset.animation = yes ? 'available' : 'unavailable';
  }

  keyframe(t, which) {
    if (which === SLIDERS) {
      const k = { t, aus: this.ctx.currentAus() };
      const preset = this.ctx.currentPreset();
      if (preset) {
        k.expression = preset.name;
        k.expression_weight = preset.weight;
      }
      return k;
    }
    return { t, expression: which };
  }

  blend() {
    const d = Math.min(10, Math.max(0.2, Number(this.el.duration.value) || 1.5));
    this.play([this.keyframe(0, this.el.from.value), this.keyframe(d, this.el.to.value)]);
  }

  // The thesis's four generated expressions one after another, each straight into the next
  // (the transition the thesis's blendshapes could not make without passing neutral): the
  // service's "thesis" preset, neutral -> happy -> sad -> fear -> disgust -> neutral.
  sequence() {
    this.play({ preset: 'thesis' });
  }

  // POST /v1/animate's body for keyframes (an array) or a preset ({preset: name}).
  body(keys) {
    // Morph targets cannot be Draco-compressed; EXT_meshopt_compression (decoded by three's
    // MeshoptDecoder) makes the rig 2-3.5x smaller than plain float32 buffers.
    const body = { model: this.model.id, interpolation: this.el.interp.value, resolution: this.ctx.resolution(), compression: 'meshopt' };
    if (this.part() === 'avatar') body.part = 'avatar';
    if (Array.isArray(keys)) body.keyframes = keys;
    else Object.assign(body, keys);
    return body;
  }

  async play(keyframes) {
    const { viewer, setStatus, showError, state } = this.ctx;
    if (this.controller) this.controller.abort();
    const controller = (this.controller = new AbortController());
    setStatus('Fetching the animation…');
    try {
      let reply;
      const body = this.body(keyframes);
      try {
        reply = await animate(body, controller.signal);
      } catch (e) {
        if (!this.avatarRefused(e, body.part)) throw e;
        reply = await animate(this.body(keyframes), controller.signal);
      }
      document.body.dataset.animationPart = this.part();
      const gltf = await viewer.parse(reply.body);
      if (controller.signal.aborted) return;
      if (!gltf.animations.length) throw new Error('the animation reply holds no animation');
      state.mode = 'animation';
      viewer.show(gltf);
      this.ctx.afterShow();
      const clip = gltf.animations[0];
      viewer.playClip(clip, { loop: this.el.loop.checked });
      this.el.time.max = String(clip.duration);
      this.el.time.step = String(Math.max(0.01, clip.duration / 200));
      this.el.time.value = '0';
      this.el.time.disabled = false;
      this.el.play.disabled = false;
      this.el.stop.disabled = false;
      this.el.mix.disabled = true;
      this.showTime(0);
      renderLastReply(this.ctx.$('last-reply-list'), reply, [['duration', `${clip.duration.toFixed(2)} s`], ['morph targets', String((viewer.mesh.morphTargetInfluences || []).length)]]);
      document.body.dataset.animationLoaded = String(clip.duration);
      const skipped = reply.headers.get('x-skipped-aus');
      const what = Array.isArray(keyframes) ? keyframes.map((k) => k.expression || 'sliders').join(' → ') : `preset ${keyframes.preset}`;
      setStatus(`Animation: ${what}, ${clip.duration.toFixed(2)} s. Press Play or move the timeline.` +
        (skipped ? ` The model lacks ${skipped.split(',').join(', ')}; made without them.` : ''));
      showError(null);
    } catch (e) {
      if (e.name === 'AbortError') return;
      if (e instanceof ApiError && e.status === 404 && e.route === '/v1/animate') this.setAvailable(false);
      setStatus('The animation request failed.');
      showError(e);
    }
  }

  // Downloads the rig (once per model and resolution) and shows it; the sliders then set its
  // morph weights locally, with no request per move.
  async enterRig() {
    const { viewer, setStatus, showError, state } = this.ctx;
    const res = this.ctx.resolution();
    let part = this.part();
    const key = `${this.model.id}|${res.u_per_patch}|${res.v_samples}|${part}`;
    try {
      let gltf = this.rigCache.get(key);
      if (!gltf) {
        setStatus('Fetching the rig…');
        const names = (this.model.aus || []).map((a) => a.name);
        const params = {
          model: this.model.id, aus: names.join(','), names: 'facs', compression: 'meshopt',
          u_per_patch: res.u_per_patch, v_samples: res.v_samples,
        };
        if (part === 'avatar') params.part = 'avatar';
        let reply;
        try {
          reply = await rig(params);
        } catch (e) {
          if (!this.avatarRefused(e, part)) throw e;
          delete params.part;
          part = 'face';
          reply = await rig(params);
        }
        gltf = await viewer.parse(reply.body);
        this.rigCache.set(`${this.model.id}|${res.u_per_patch}|${res.v_samples}|${part}`, gltf);
        renderLastReply(this.ctx.$('last-reply-list'), reply, [['morph targets', String(names.length)]]);
      }
      state.mode = 'rig';
      viewer.show(gltf);
      this.ctx.afterShow();
      this.el.stop.disabled = false;
      this.el.play.disabled = true;
      this.el.time.disabled = true;
      this.el.mix.disabled = false;
      this.driveRig();
      const n = viewer.mesh.morphTargetInfluences ? viewer.mesh.morphTargetInfluences.length : 0;
      const parts = viewer.parts.filter((m) => m.morphTargetInfluences).length;
      document.body.dataset.rigPart = part;
      setStatus(`Rig${part === 'avatar' ? ' of the avatar' : ''}: ${n} morph targets${parts ? ` on the face, and its own on ${parts} further parts` : ''}. The sliders now drive it here, with no requests.`);
      showError(null);
    } catch (e) {
      if (e instanceof ApiError && e.status === 404 && e.route.startsWith('/v1/rig')) this.setAvailable(false);
      showError(e);
    }
  }

  // Morph weights from the sliders plus the preset's recipe times its weight.
  driveRig() {
    this.ctx.viewer.setMorphWeights(this.weightsOf(SLIDERS));
  }

  // The face's weights for a From/To choice: an expression's recipe, neutral, or the sliders.
  weightsOf(which) {
    if (which === NEUTRAL) return {};
    if (which === SLIDERS) {
      const w = { ...this.ctx.currentAus() };
      const preset = this.ctx.currentPreset();
      if (preset) {
        for (const [au, x] of Object.entries(this.ctx.recipes().get(preset.name) || {})) w[au] = (w[au] || 0) + x * preset.weight;
      }
      return w;
    }
    return { ...(this.ctx.recipes().get(which) || {}) };
  }

  // Linear blend in AU space between From and To at s in [0, 1], set on the rig locally.
  mixRig(s) {
    if (this.ctx.state.mode !== 'rig') return;
    const a = this.weightsOf(this.el.from.value), b = this.weightsOf(this.el.to.value);
    const w = {};
    for (const au of new Set([...Object.keys(a), ...Object.keys(b)])) w[au] = (1 - s) * (a[au] || 0) + s * (b[au] || 0);
    this.ctx.viewer.setMorphWeights(w);
  }

  setPlaying(playing) {
    this.ctx.viewer.setPlaying(playing);
    this.markPlaying(playing);
  }

  markPlaying(playing) {
    this.el.play.setAttribute('aria-pressed', String(playing));
    this.el.play.textContent = playing ? 'Pause' : 'Play';
  }

  showTime(t) {
    this.el.timeOut.textContent = `${t.toFixed(2)} s`;
    this.el.time.setAttribute('aria-valuetext', `${t.toFixed(2)} seconds`);
  }

  leave() {
    this.ctx.viewer.stopAnimation();
    this.markPlaying(false);
    this.el.play.disabled = true;
    this.el.time.disabled = true;
    this.el.stop.disabled = true;
    this.el.mix.disabled = true;
    delete document.body.dataset.animationLoaded;
  }
}
