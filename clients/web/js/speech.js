// The speech panel: text to a speaking avatar. The avatar is the service's TalkingHead profile
// (GET /v1/avatar?profile=talkinghead: the ARKit, viseme and extra targets on every part),
// fetched once per model; POST /v1/speak answers with the WAV (eSpeak NG on the server) and a
// glTF-style LINEAR sampler of the targets it moves (visemes with coarticulation, blinks, small
// gaze moves), which the page plays on the avatar's morph targets against the audio clock, so
// the mouth follows the sound however the frames fall. Speech is made on the server in both
// solve modes: the page's WebAssembly engine has no speech synthesiser.

import { ApiError, fetchBinary } from './api.js';

function decodeBase64(text) {
  const bin = atob(text);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out.buffer;
}

// The weights of a LINEAR sampler {targets, times, values (key-major)} at time t (seconds).
export function sampleAnimation(a, t) {
  const n = a.targets.length, times = a.times;
  let k = 0;
  while (k + 1 < times.length && times[k + 1] <= t) k++;
  const k1 = Math.min(k + 1, times.length - 1);
  const span = times[k1] - times[k];
  const f = span > 0 ? Math.min(1, Math.max(0, (t - times[k]) / span)) : 0;
  const out = {};
  for (let c = 0; c < n; c++) out[a.targets[c]] = a.values[k * n + c] * (1 - f) + a.values[k1 * n + c] * f;
  return out;
}

export class SpeechPanel {
  // ctx: {viewer, $, state, showError, setStatus, afterShow()}
  constructor(ctx) {
    this.ctx = ctx;
    this.avatars = new Map(); // model id -> parsed glTF of the talkinghead profile
    this.audio = null;        // {context, source}
    this.playing = null;      // the reply being played
    const { $ } = ctx;
    this.el = { text: $('speak-text'), go: $('speak-go'), stop: $('speak-stop'), message: $('speak-message') };
    this.el.go.addEventListener('click', () => this.speak());
    this.el.stop.addEventListener('click', () => this.stopSpeaking());
  }

  say(text) {
    this.el.message.textContent = text;
  }

  async avatarFor(model) {
    if (this.avatars.has(model)) return this.avatars.get(model);
    const reply = await fetchBinary(`/v1/avatar?profile=talkinghead&model=${encodeURIComponent(model)}`);
    const gltf = await this.ctx.viewer.parse(reply.body);
    gltf.bytes = reply.bytes;
    // The profile stands at a person's height (Hips 1 m up): put it back in the scan's frame,
    // where the page's camera looks.
    const lift = (gltf.asset && gltf.asset.extras && gltf.asset.extras.pdeface && gltf.asset.extras.pdeface.lift_m) || [0, 0, 0];
    gltf.scene.position.set(-lift[0], -lift[1], -lift[2]);
    this.avatars.set(model, gltf);
    return gltf;
  }

  async speak() {
    const { state, viewer } = this.ctx;
    if (!state.model) return;
    const text = this.el.text.value;
    this.stopSpeaking();
    this.el.go.disabled = true;
    try {
      this.say('Asking the service to speak…');
      const [gltf, response] = await Promise.all([
        this.avatarFor(state.model.id),
        fetch('/v1/speak', {
          method: 'POST',
          headers: { 'content-type': 'application/json', accept: 'application/json' },
          body: JSON.stringify({ text, model: state.model.id, profile: 'talkinghead' }),
        }),
      ]);
      const reply = await response.json();
      if (!response.ok) {
        const e = reply.error || {};
        throw new ApiError(response.status, e.code, e.message, e.field, '/v1/speak');
      }
      state.mode = 'speech';
      viewer.show(gltf);
      this.ctx.afterShow();
      const context = new AudioContext();
      const buffer = await context.decodeAudioData(decodeBase64(reply.audio.base64));
      const source = context.createBufferSource();
      source.buffer = buffer;
      source.connect(context.destination);
      this.audio = { context, source };
      this.playing = reply;
      const start = context.currentTime + 0.05;
      source.start(start);
      this.el.stop.disabled = false;
      this.say(`Speaking ${reply.words.length} words, ${reply.duration_s.toFixed(2)} s (${reply.animation.targets.length} targets moving).`);
      const frame = () => {
        if (!this.audio || this.audio.source !== source) return;
        const t = context.currentTime - start;
        const weights = sampleAnimation(reply.animation, Math.max(0, t));
        viewer.setMorphWeights(weights);
        // The open mouth now (the largest viseme weight but silence's), for tests and screen readers' logs.
        let mouth = 0;
        for (const [name, w] of Object.entries(weights)) if (name.startsWith('viseme_') && name !== 'viseme_sil') mouth = Math.max(mouth, w);
        this.el.message.dataset.mouth = mouth.toFixed(3);
        if (t < reply.duration_s) {
          requestAnimationFrame(frame);
        } else {
          this.finish();
        }
      };
      requestAnimationFrame(frame);
    } catch (e) {
      this.say('');
      this.ctx.showError(e);
    } finally {
      this.el.go.disabled = false;
    }
  }

  finish() {
    this.ctx.viewer.setMorphWeights({});
    this.el.stop.disabled = true;
    if (this.playing) this.say(`Spoke ${this.playing.words.length} words.`);
    this.playing = null;
  }

  stopSpeaking() {
    if (this.audio) {
      try {
        this.audio.source.stop();
      } catch {
        // not started yet
      }
      this.audio.context.close();
    }
    this.audio = null;
    if (this.playing) this.finish();
  }

  // Back to live synthesis: the speech stops; the caller shows the live face.
  leave() {
    this.stopSpeaking();
    if (this.ctx.state.mode === 'speech') this.ctx.state.mode = 'live';
  }
}
