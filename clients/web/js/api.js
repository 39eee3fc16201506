// The pdeface HTTP API (proto/openapi.yaml) as the page uses it. Every call resolves to a
// value or throws an ApiError carrying the service's error shape
// {"error": {"code", "message", "field"}}; an aborted call throws a DOMException "AbortError",
// which callers ignore (a newer request replaced it).

export class ApiError extends Error {
  // status: HTTP status (0 for a network failure); code/field from the error body when present.
  constructor(status, code, message, field, route) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field;
    this.route = route;
  }
}

async function errorFrom(response, route) {
  let code = `http_${response.status}`, message = response.statusText || 'request failed', field = '';
  try {
    const body = await response.json();
    if (body && body.error) {
      code = body.error.code ?? code;
      message = body.error.message ?? message;
      field = body.error.field ?? '';
    }
  } catch {
    // Not JSON (a proxy's page, say): keep the status line.
  }
  return new ApiError(response.status, code, message, field, route);
}

async function send(route, init = {}) {
  let response;
  try {
    response = await fetch(route, init);
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(0, 'network', `cannot reach the service (${e.message})`, '', route);
  }
  if (!response.ok) throw await errorFrom(response, route);
  return response;
}

export async function getJson(route, signal) {
  const response = await send(route, { signal, headers: { accept: 'application/json' } });
  return response.json();
}

// Fetches a binary reply and measures it: bytes is the body's size, latencyMs the time from
// sending the request to the last byte, headers the reply's headers.
export async function fetchBinary(route, init) {
  const start = performance.now();
  const response = await send(route, init);
  const body = await response.arrayBuffer();
  return { body, bytes: body.byteLength, latencyMs: performance.now() - start, headers: response.headers, route };
}

// A JSON request POSTed to `route`, a glb back.
function postForGlb(route, request, signal) {
  return fetchBinary(route, {
    method: 'POST',
    signal,
    headers: { 'content-type': 'application/json', accept: 'model/gltf-binary' },
    body: JSON.stringify(request),
  });
}

export function synthesize(request, signal) {
  return postForGlb('/v1/synthesize', request, signal);
}

export function animate(request, signal) {
  return postForGlb('/v1/animate', request, signal);
}

export function rig(params, signal) {
  return fetchBinary('/v1/rig?' + new URLSearchParams(params), { signal, headers: { accept: 'model/gltf-binary' } });
}

// Lists arrive either bare or wrapped ({"models": [...]}); accept both so the page reads any
// version of the spec that keeps the element shape.
export function listOf(body, key) {
  if (Array.isArray(body)) return body;
  if (body && Array.isArray(body[key])) return body[key];
  return [];
}

// Runs `task(signal)` after `delayMs` of quiet; a newer call aborts the older one's timer and
// its request in flight, so only the latest request's reply is ever applied.
export class LatestOnly {
  constructor(delayMs) {
    this.delayMs = delayMs;
    this.timer = 0;
    this.pending = false;
    this.controller = null;
  }

  schedule(task, delayMs = this.delayMs) {
    clearTimeout(this.timer);
    this.pending = true;
    this.timer = setTimeout(() => {
      this.pending = false;
      if (this.controller) this.controller.abort();
      const controller = new AbortController();
      this.controller = controller;
      // The task reports its own errors; anything that escapes is a bug and goes to the console.
      task(controller.signal)
        .catch((e) => console.error(e))
        .finally(() => {
          if (this.controller === controller) this.controller = null;
        });
    }, delayMs);
  }

  // True when no request is waiting for its delay or in flight.
  idle() {
    return !this.pending && !this.controller;
  }

  cancel() {
    clearTimeout(this.timer);
    this.pending = false;
    if (this.controller) this.controller.abort();
    this.controller = null;
  }
}
