// The engine in the page against the server's meshes, measured in headless chromium
// (docs/BENCHMARKS.md section (6)). Prints:
//   - bytes to first face in local mode: pdeface_wasm.wasm, its JS glue, local_engine.js and
//     pako's inflate, and the model file, each as served (encodedBodySize: after the
//     server's gzip where it compresses), against GET /v1/rig plain and meshopt (gzip asked);
//   - the local solve per frame at the default resolution (face.solve: core's fast path and
//     build_mesh in wasm; and the whole frame's script: solve, attribute upload, render call),
//     median and p95 over FRAMES slider frames (one input event per animation frame);
//   - frames per second of that slider drag (faces shown per second);
//   - the server mode's time per face for the same moves without the page's 120 ms debounce
//     (POST /v1/synthesize, Draco, decode and show), median and p95 over SERVER_FACES faces.
// usage: node bench/wasm_bench.mjs --server build/server/pdeface-server --web-root clients/web
//        [--model ict-hifi] [--frames 600] [--server-faces 60] [--viewport 1280x720] [--out FILE.json]
// The page renders with software WebGL here (SwiftShader): the drag's frame rate is bounded by
// rasterizing the canvas, which --viewport shows.

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { startServer, launchChromium } from '../tests/web/support.mjs';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const webRoot = path.resolve(args['web-root'] || 'clients/web');
const model = args.model || 'ict-hifi';
const FRAMES = Number(args.frames || 600);
const SERVER_FACES = Number(args['server-faces'] || 60);
const [VIEW_W, VIEW_H] = (args.viewport || '1280x720').split('x').map(Number);
const artifacts = fs.mkdtempSync(path.join(os.tmpdir(), 'pdeface-wasm-bench-'));

const quantile = (xs, q) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
};

async function main() {
  const { chromium } = await import(pathToFileURL(path.join(webRoot, 'node_modules/playwright-core/index.mjs')).href);
  const { child, base } = await startServer(args.server, webRoot, artifacts);
  const browser = await launchChromium(chromium, args.chromium);
  const out = { model, frames: FRAMES, viewport: `${VIEW_W}x${VIEW_H}`, load_average: os.loadavg().map((x) => +x.toFixed(2)) };
  try {
    const page = await browser.newPage({ viewport: { width: VIEW_W, height: VIEW_H } });
    await page.goto(`${base}/?engine=local`);
    await page.evaluate((id) => { document.getElementById('model').value = id; }, model);
    await page.waitForFunction(() => window.pdeface && window.pdeface.state.engine === 'local' && Number(document.body.dataset.meshSeq || 0) > 0,
      null, { timeout: 120_000 });
    if ((await page.evaluate(() => window.pdeface.state.model.id)) !== model) {
      await page.selectOption('#model', model);
      await page.waitForFunction((id) => window.pdeface.state.model.id === id && window.pdeface.state.local.faces.has(id), model, { timeout: 120_000 });
    }

    // Bytes to first face, as served to this browser (it sends Accept-Encoding: gzip, deflate, br).
    out.bytes = await page.evaluate(async (id) => {
      const entries = performance.getEntriesByType('resource');
      const size = (suffix) => {
        // The largest entry: the page's HEAD probe of the .wasm has an empty body.
        const e = entries.filter((x) => new URL(x.name).pathname.endsWith(suffix))
          .sort((a, b) => b.encodedBodySize - a.encodedBodySize)[0];
        return e ? { encoded: e.encodedBodySize, decoded: e.decodedBodySize } : null;
      };
      const parts = {
        wasm: size('/wasm/pdeface_wasm.wasm'),
        glue: size('/wasm/pdeface_wasm.js'),
        local_engine: size('/js/local_engine.js'),
        pako_inflate: size('/pako_inflate.esm.min.mjs'),
        model_file: size(`/v1/models/${id}/file`),
      };
      const rig = async (query) => {
        const url = `/v1/rig?model=${id}${query}`;
        await (await fetch(url)).arrayBuffer();
        const e = performance.getEntriesByType('resource').filter((x) => x.name.endsWith(url)).pop();
        return { encoded: e.encodedBodySize, decoded: e.decodedBodySize };
      };
      return { parts, rig_plain: await rig(''), rig_meshopt: await rig('&compression=meshopt') };
    }, model);
    const p = out.bytes.parts;
    out.bytes.local_total = Object.values(p).reduce((s, x) => s + (x ? x.encoded : NaN), 0);
    out.bytes.ratio_to_meshopt = out.bytes.local_total / out.bytes.rig_meshopt.encoded;

    // A slider drag: one input event per animation frame, FRAMES frames, AU12 swept 0 -> 1 -> 0.
    const drag = await page.evaluate(async (frames) => {
      const state = window.pdeface.state, viewer = window.pdeface.viewer;
      const slider = document.getElementById('au-AU12');
      const face = state.local.faces.get(state.model.id);
      // Time the whole frame's script too: wrap the viewer's update.
      const frameMs = [];
      const show = viewer.showSolved.bind(viewer);
      viewer.showSolved = (f) => {
        const t0 = performance.now();
        const r = show(f);
        frameMs.push(performance.now() - t0);
        return r;
      };
      state.localSolveMs.length = 0;
      const seq0 = Number(document.body.dataset.meshSeq);
      await new Promise((resolve) => requestAnimationFrame(resolve));
      const t0 = performance.now();
      await new Promise((resolve) => {
        let i = 0;
        const step = () => {
          const x = (i % 200) / 100;
          slider.value = String(x <= 1 ? x : 2 - x);
          slider.dispatchEvent(new Event('input', { bubbles: true }));
          if (++i < frames) requestAnimationFrame(step);
          else requestAnimationFrame(() => requestAnimationFrame(resolve));
        };
        requestAnimationFrame(step);
      });
      const elapsed = performance.now() - t0;
      viewer.showSolved = show;
      const faces = Number(document.body.dataset.meshSeq) - seq0;
      return { solveMs: state.localSolveMs.slice(), uploadAndRenderMs: frameMs, faces, elapsedMs: elapsed, vertices: face.vertexCount };
    }, FRAMES);
    const solves = drag.solveMs.slice(-FRAMES);
    const frameTotals = solves.map((s, i) => s + (drag.uploadAndRenderMs[drag.uploadAndRenderMs.length - solves.length + i] || 0));
    out.local = {
      vertices: drag.vertices,
      solves: solves.length,
      solve_ms_median: quantile(solves, 0.5),
      solve_ms_p95: quantile(solves, 0.95),
      frame_script_ms_median: quantile(frameTotals, 0.5),
      frame_script_ms_p95: quantile(frameTotals, 0.95),
      faces_shown: drag.faces,
      drag_seconds: drag.elapsedMs / 1000,
      fps: drag.faces / (drag.elapsedMs / 1000),
    };

    // The server mode's time per face for the same kind of move, without the debounce.
    const server = await page.evaluate(async (n) => {
      const { synthesize } = await import('/js/api.js');
      const viewer = window.pdeface.viewer;
      const request = window.pdeface.meshRequest();
      request.compression = 'draco';
      const ms = [];
      for (let i = 0; i < n; i++) {
        request.aus = { AU12: (i % 20) / 20 + 0.025 };
        const t0 = performance.now();
        const reply = await synthesize(request);
        viewer.show(await viewer.parse(reply.body));
        ms.push(performance.now() - t0);
      }
      return { ms, bytes: 0 };
    }, SERVER_FACES);
    out.server = {
      faces: server.ms.length,
      face_ms_median: quantile(server.ms, 0.5),
      face_ms_p95: quantile(server.ms, 0.95),
    };
    out.local_faster = out.local.frame_script_ms_median < out.server.face_ms_median;
  } finally {
    await browser.close();
    child.kill('SIGTERM');
  }
  const kb = (b) => `${b.toLocaleString('en')} B`;
  const p = out.bytes.parts;
  console.log(`model ${model}, viewport ${out.viewport}, load average ${out.load_average.join(' ')}`);
  console.log(`bytes to first face (local, as served): ${kb(out.bytes.local_total)} = wasm ${kb(p.wasm.encoded)} + glue ${kb(p.glue.encoded)} + local_engine.js ${kb(p.local_engine.encoded)} + pako inflate ${kb(p.pako_inflate.encoded)} + model file ${kb(p.model_file.encoded)}`);
  console.log(`/v1/rig plain ${kb(out.bytes.rig_plain.encoded)}, meshopt ${kb(out.bytes.rig_meshopt.encoded)}: local / meshopt = ${out.bytes.ratio_to_meshopt.toFixed(4)} (goal <= 0.05: ${out.bytes.ratio_to_meshopt <= 0.05 ? 'met' : 'MISSED'})`);
  console.log(`local solve per frame (${out.local.vertices} vertices, ${out.local.solves} frames): median ${out.local.solve_ms_median.toFixed(2)} ms, p95 ${out.local.solve_ms_p95.toFixed(2)} ms (goal <= 4 ms: ${out.local.solve_ms_p95 <= 4 ? 'met' : out.local.solve_ms_median <= 4 ? 'met at the median, MISSED at p95' : 'MISSED'})`);
  console.log(`whole frame's script (solve + upload + render call): median ${out.local.frame_script_ms_median.toFixed(2)} ms, p95 ${out.local.frame_script_ms_p95.toFixed(2)} ms`);
  console.log(`slider drag: ${out.local.faces_shown} faces in ${out.local.drag_seconds.toFixed(2)} s = ${out.local.fps.toFixed(1)} fps (goal >= 60: ${out.local.fps >= 59.5 ? 'met' : 'MISSED'})`);
  console.log(`server mode, per face without the debounce (${out.server.faces} faces): median ${out.server.face_ms_median.toFixed(1)} ms, p95 ${out.server.face_ms_p95.toFixed(1)} ms; local faster: ${out.local_faster}`);
  if (args.out) fs.writeFileSync(args.out, JSON.stringify(out, null, 2));
  fs.rmSync(artifacts, { recursive: true, force: true });
}

main().catch((e) => {
  console.error('[wasm-bench]', e);
  process.exit(1);
});
