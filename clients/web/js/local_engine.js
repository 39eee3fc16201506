// The engine in the page: core/'s own C++ (loader, request resolution, fast-path solver and
// build_mesh), compiled to WebAssembly (clients/web/engine/, written to ../wasm/ by the wasm build), fed
// a model file (GET /v1/models/{id}/file, about 15 KB). A solve is the server's solve, so
// the positions equal the server's mesh for the same weights and resolution (float32).
//
//   const engine = await loadEngine();                 // fetches ../wasm/pdeface_wasm.{js,wasm}
//   const face = engine.open(new Uint8Array(await (await fetch('/v1/models/ict-hifi/file')).arrayBuffer()));
//   face.setResolution({ u_per_patch: 12, v_samples: 73 });
//   face.solve({ aus: { AU12: 0.8, L6: 0.4, jawOpen: 0.2 } });
//   face.writeGeometry(geometry);                      // a THREE.BufferGeometry, reused frame to frame
//
// The avatar (the face joined to the head, eyes, teeth and mouth interior) from the
// model's companion file (GET /v1/models/{id}/avatar, about 450 KB, fetched once):
//   face.openAvatar(new Uint8Array(await (await fetch('/v1/models/ict-hifi/avatar')).arrayBuffer()));
//   face.solve({ aus: { AU27: 1 } }).assembleAvatar();  // core's assemble_avatar, the server's part=avatar
//   for (const part of face.avatarParts) part.writeGeometry(new THREE.BufferGeometry(), THREE);
//
// Errors are EngineError with the service's shape: code, message, field.

import { inflate } from 'pako';

export class EngineError extends Error {
  constructor(code, message, field) {
    super(message);
    this.name = 'EngineError';
    this.code = code;
    this.field = field || '';
  }
}

const WASM_DIR = new URL('../wasm/', import.meta.url);

// True when the page's server has the wasm build (an image without emscripten does not).
export async function engineAvailable(dir = WASM_DIR) {
  try {
    const r = await fetch(new URL('pdeface_wasm.wasm', dir), { method: 'HEAD' });
    return r.ok;
  } catch {
    return false;
  }
}

// Loads the module (its JS glue by dynamic import, then the .wasm, compiled while streaming).
export async function loadEngine(dir = WASM_DIR) {
  const glue = new URL('pdeface_wasm.js', dir).href;
  const { default: create } = await import(glue);
  const module = await create({
    // clients/web/engine/zlib_shim.cpp inflates the model's payload with this (Debian has no wasm zlib).
    inflate: (bytes) => inflate(bytes),
    locateFile: (file) => new URL(file, dir).href,
  });
  return new Engine(module);
}

export class Engine {
  constructor(module) {
    this.m = module;
  }

  // A model from the bytes of a .pdef file (Uint8Array or ArrayBuffer). Throws EngineError.
  open(bytes) {
    const m = this.m;
    const data = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
    const ptr = m._malloc(Math.max(1, data.length));
    m.HEAPU8.set(data, ptr);
    const handle = m._pdeface_open(ptr, data.length);
    m._free(ptr);
    const face = new LocalFace(m, handle);
    if (m.UTF8ToString(m._pdeface_error_code(handle)) !== 'ok') {
      const error = face.error();
      face.close();
      throw error;
    }
    face.info = JSON.parse(m.UTF8ToString(m._pdeface_model_info(handle)));
    return face;
  }
}

// One part of an assembled avatar: views into the module's memory, valid until the next
// assembleAvatar (copy what you keep).
// Writes a solved mesh (`mesh`: vertexCount, positions, normals, indices, and uvs when
// `withUvs`) into a THREE.BufferGeometry: positions and normals in place when `inPlace` (the
// geometry holds this mesh's topology: one upload each), new attributes and index otherwise,
// tagged with geometry.userData[tag] = version. `THREE` is the three.js module (passed in so
// this file needs no import map entry for it).
function writeMeshGeometry(geometry, THREE, mesh, inPlace, withUvs, tag, version) {
  if (inPlace) {
    const pos = geometry.getAttribute('position');
    pos.array.set(mesh.positions);
    pos.needsUpdate = true;
    const nrm = geometry.getAttribute('normal');
    nrm.array.set(mesh.normals);
    nrm.needsUpdate = true;
  } else {
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(mesh.positions), 3));
    geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(mesh.normals), 3));
    if (withUvs) {
      const uvs = mesh.uvs;
      if (uvs.length === 2 * mesh.vertexCount) geometry.setAttribute('uv', new THREE.BufferAttribute(new Float32Array(uvs), 2));
    }
    geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(mesh.indices), 1));
    geometry.userData[tag] = version;
  }
  geometry.computeBoundingSphere();
  geometry.computeBoundingBox();
  return geometry;
}

export class AvatarPart {
  constructor(face, index, name, material) {
    this.face = face;
    this.index = index;
    this.name = name;          // "face", "head", "teeth", "eyeball_left", ...
    this.material = material;  // "skin", "eye", "iris", "pupil", "teeth", "mouth"
  }

  get vertexCount() {
    return this.face.m._pdeface_avatar_vertex_count(this.face.h, this.index);
  }

  view(Type, ptr, count) {
    return new Type(Type === Uint32Array ? this.face.m.HEAPU32.buffer : this.face.m.HEAPF32.buffer, ptr, count);
  }

  get positions() {
    return this.view(Float32Array, this.face.m._pdeface_avatar_positions(this.face.h, this.index), 3 * this.vertexCount);
  }

  get normals() {
    return this.view(Float32Array, this.face.m._pdeface_avatar_normals(this.face.h, this.index), 3 * this.vertexCount);
  }

  get uvs() {
    const n = this.face.m._pdeface_avatar_uv_count(this.face.h, this.index);
    return this.view(Float32Array, this.face.m._pdeface_avatar_uvs(this.face.h, this.index), 2 * n);
  }

  get indices() {
    const m = this.face.m;
    return this.view(Uint32Array, m._pdeface_avatar_indices(this.face.h, this.index), m._pdeface_avatar_index_count(this.face.h, this.index));
  }

  // Writes the part into a THREE.BufferGeometry: positions and normals in place when the
  // geometry was made from this part at the same assembly version, everything otherwise.
  writeGeometry(geometry, THREE) {
    const pos = geometry.getAttribute('position');
    const inPlace = Boolean(pos) && geometry.userData.pdefaceAvatarVersion === this.face.avatarVersion && pos.count === this.vertexCount;
    return writeMeshGeometry(geometry, THREE, this, inPlace, true, 'pdefaceAvatarVersion', this.face.avatarVersion);
  }
}

export class LocalFace {
  constructor(m, handle) {
    this.m = m;
    this.h = handle;
    this.info = null;
    this.resolution = null;
    this.scratch = { names: 0, namesBytes: 0, weights: 0, weightsCount: 0, expr: 0, exprBytes: 0 };
    this.skipped = [];
    this.openings = [];
    this.indexVersion = 0;  // counts the solves whose triangles differ from the one before
    this.hasAvatar = false;
    this.avatarParts = [];  // AvatarPart per part of the last assembleAvatar, the face first
    this.avatarVersion = 0; // counts the assemblies whose parts or triangles differ from the one before
  }

  // Opens the model's avatar companion file (Uint8Array or ArrayBuffer): loaded whole and
  // checked against the model, or an EngineError (data_loss for damaged bytes, field avatar).
  openAvatar(bytes) {
    const m = this.m;
    const data = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
    const ptr = m._malloc(Math.max(1, data.length));
    m.HEAPU8.set(data, ptr);
    const rc = m._pdeface_open_avatar(this.h, ptr, data.length);
    m._free(ptr);
    this.check(rc);
    this.hasAvatar = true;
    this.avatarParts = [];
    return this;
  }

  // The avatar of the last solve: core's assemble_avatar (the server's part=avatar), its parts
  // in avatarParts (names and materials as the server's glb nodes). Throws EngineError.
  assembleAvatar() {
    const m = this.m;
    this.check(m._pdeface_assemble_avatar(this.h));
    if (m._pdeface_avatar_indices_changed(this.h) || !this.avatarParts.length) {
      const info = JSON.parse(m.UTF8ToString(m._pdeface_avatar_parts(this.h)));
      this.avatarParts = info.map((p, i) => new AvatarPart(this, i, p.name, p.material));
      this.avatarVersion += 1;
    }
    return this;
  }

  // The handle's last error as an EngineError.
  error() {
    const m = this.m;
    return new EngineError(m.UTF8ToString(m._pdeface_error_code(this.h)), m.UTF8ToString(m._pdeface_error_message(this.h)),
      m.UTF8ToString(m._pdeface_error_field(this.h)));
  }

  check(rc) {
    if (rc !== 0) throw this.error();
  }

  // {u_per_patch, v_samples}, the service's ranges. Builds the solver tables (a few ms).
  setResolution(resolution) {
    this.check(this.m._pdeface_set_resolution(this.h, resolution.u_per_patch, resolution.v_samples));
    this.resolution = { u_per_patch: resolution.u_per_patch, v_samples: resolution.v_samples };
  }

  // Solves {aus: {name: weight}, expression, expression_weight} (POST /v1/synthesize's
  // fields, weights as numbers) at the current resolution. Throws EngineError naming the field.
  solve({ aus = {}, expression = '', expression_weight = 1 } = {}) {
    const m = this.m;
    const entries = Object.entries(aus);
    const names = entries.map(([n]) => n).join('\n');
    const s = this.scratch;
    const namesBytes = m.lengthBytesUTF8(names) + 1;
    if (namesBytes > s.namesBytes) {
      if (s.names) m._free(s.names);
      s.names = m._malloc(namesBytes);
      s.namesBytes = namesBytes;
    }
    m.stringToUTF8(names, s.names, namesBytes);
    if (entries.length > s.weightsCount) {
      if (s.weights) m._free(s.weights);
      s.weights = m._malloc(8 * entries.length);
      s.weightsCount = entries.length;
    }
    for (let i = 0; i < entries.length; i++) {
      const w = entries[i][1];
      if (typeof w !== 'number') throw new EngineError('invalid_argument', 'weight must be a number', `aus.${entries[i][0]}`);
      m.HEAPF64[(s.weights >> 3) + i] = w;
    }
    const exprBytes = m.lengthBytesUTF8(expression || '') + 1;
    if (exprBytes > s.exprBytes) {
      if (s.expr) m._free(s.expr);
      s.expr = m._malloc(exprBytes);
      s.exprBytes = exprBytes;
    }
    m.stringToUTF8(expression || '', s.expr, exprBytes);
    this.check(m._pdeface_solve(this.h, s.names, s.weights, entries.length, s.expr, Number(expression_weight)));
    const skipped = m.UTF8ToString(m._pdeface_skipped(this.h));
    this.skipped = skipped ? skipped.split('\n') : [];
    if (m._pdeface_indices_changed(this.h)) {
      this.openings = JSON.parse(m.UTF8ToString(m._pdeface_openings(this.h)));
      this.indexVersion += 1;
    }
    return this;
  }

  get vertexCount() {
    return this.m._pdeface_vertex_count(this.h);
  }

  // Views into the module's memory, valid until the next solve (copy what you keep).
  get positions() {
    return new Float32Array(this.m.HEAPF32.buffer, this.m._pdeface_positions(this.h), 3 * this.vertexCount);
  }

  get normals() {
    return new Float32Array(this.m.HEAPF32.buffer, this.m._pdeface_normals(this.h), 3 * this.vertexCount);
  }

  get indices() {
    return new Uint32Array(this.m.HEAPU32.buffer, this.m._pdeface_indices(this.h), this.m._pdeface_index_count(this.h));
  }

  // What the service writes in mesh.extras.pdeface (the viewer's patch and curve views read it).
  get meta() {
    return { model: this.info.id, resolution: this.resolution, openings: this.openings, local: true };
  }

  // Writes the last solve into a THREE.BufferGeometry: positions and normals in place when
  // the vertex count and the index are unchanged, new attributes and index otherwise.
  writeGeometry(geometry, THREE) {
    const pos = geometry.getAttribute('position');
    const inPlace = Boolean(pos) && pos.count === this.vertexCount && Boolean(geometry.index) &&
      geometry.userData.pdefaceIndexVersion === this.indexVersion;
    return writeMeshGeometry(geometry, THREE, this, inPlace, false, 'pdefaceIndexVersion', this.indexVersion);
  }

  close() {
    const m = this.m, s = this.scratch;
    for (const p of [s.names, s.weights, s.expr]) if (p) m._free(p);
    this.scratch = { names: 0, namesBytes: 0, weights: 0, weightsCount: 0, expr: 0, exprBytes: 0 };
    if (this.h) m._pdeface_close(this.h);
    this.h = 0;
  }
}
