// Shared by the browser tests (web_test.mjs, wasm_test.mjs) and the engine's benchmark
// (bench/wasm_bench.mjs): the real server on a loopback port, Debian's chromium, glb parsing.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

async function waitReady(base, child, waitMs) {
  const deadline = Date.now() + waitMs;
  while (Date.now() < deadline) {
    if (child.exitCode !== null) return false;
    try {
      const r = await fetch(base + '/readyz');
      if (r.ok) return true;
    } catch {
      // not answering yet
    }
    await new Promise((r) => setTimeout(r, 100));
  }
  return false;
}

// Starts pdeface-server on port 0 (the bundled models) and reads the port the kernel gave it
// from its log ("listening on http://127.0.0.1:PORT"), so a test can never reach another
// process that took a probed port.
export async function startServer(serverBin, webRoot, artifacts, waitMs = 90_000) {
  if (!serverBin || !fs.existsSync(serverBin)) throw new Error(`no server binary at ${serverBin}`);
  const child = spawn(serverBin, ['--bind', '127.0.0.1', '--port', '0', '--web-root', webRoot], { stdio: ['ignore', 'pipe', 'pipe'] });
  const out = fs.createWriteStream(path.join(artifacts, 'server.log'));
  child.stdout.pipe(out);
  child.stderr.pipe(out);
  const port = await new Promise((resolve) => {
    let text = '';
    const timer = setTimeout(() => resolve(null), waitMs);
    const onData = (chunk) => {
      text += chunk;
      const m = /listening on http:\/\/[0-9.]+:(\d+)/.exec(text);
      if (m) {
        clearTimeout(timer);
        child.stderr.off('data', onData);
        resolve(Number(m[1]));
      }
    };
    child.stderr.on('data', onData);
    child.on('exit', () => {
      clearTimeout(timer);
      resolve(null);
    });
  });
  const base = `http://127.0.0.1:${port}`;
  if (port !== null && (await waitReady(base, child, waitMs))) return { child, base };
  child.kill('SIGKILL');
  throw new Error('pdeface-server did not become ready (see server.log)');
}

export function launchChromium(chromium, executablePath = '/usr/bin/chromium', extraArgs = []) {
  return chromium.launch({
    executablePath,
    headless: true,
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      ...extraArgs,
    ],
  });
}

// Every mesh of an uncompressed glb (an avatar's parts): name, and its first primitive's
// POSITION, NORMAL and indices.
export function parseGlbMeshes(buf) {
  const jsonLength = buf.readUInt32LE(12);
  const gltf = JSON.parse(buf.subarray(20, 20 + jsonLength).toString('utf8'));
  return gltf.meshes.map((m, i) => ({ name: m.name, ...parseGlb(buf, i) }));
}

// POSITION, NORMAL and the indices of the first primitive of an uncompressed glb (of mesh
// `meshIndex`, the first by default).
export function parseGlb(buf, meshIndex = 0) {
  if (buf.readUInt32LE(0) !== 0x46546c67) throw new Error('not a glb');
  const jsonLength = buf.readUInt32LE(12);
  const gltf = JSON.parse(buf.subarray(20, 20 + jsonLength).toString('utf8'));
  const binStart = 20 + jsonLength + 8;
  const prim = gltf.meshes[meshIndex].primitives[0];
  const read = (accessorIndex, Type, components) => {
    const a = gltf.accessors[accessorIndex];
    const view = gltf.bufferViews[a.bufferView];
    const offset = binStart + (view.byteOffset || 0) + (a.byteOffset || 0);
    const bytes = buf.subarray(offset, offset + a.count * components * Type.BYTES_PER_ELEMENT);
    return new Type(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
  };
  const indexAccessor = gltf.accessors[prim.indices];
  const IndexType = { 5125: Uint32Array, 5123: Uint16Array, 5121: Uint8Array }[indexAccessor.componentType];
  return {
    positions: read(prim.attributes.POSITION, Float32Array, 3),
    normals: read(prim.attributes.NORMAL, Float32Array, 3),
    indices: Array.from(read(prim.indices, IndexType, 1)),
    extras: gltf.meshes[meshIndex].extras,
  };
}
