// The REST API, as the playground uses it.  Every error is the service's one JSON shape.

export class ApiError extends Error {
  constructor(body, status) {
    const where = body.loc && body.loc.length ? ` (at ${body.loc.join(".")})` : "";
    super(`${body.message}${where}`);
    this.body = body;
    this.status = status;
  }
}

// The response, or its error as an ApiError (a body that is not JSON, say from a proxy,
// becomes an "http_error").
async function checked(response) {
  if (response.ok) return response;
  let payload;
  try {
    payload = await response.json();
  } catch {
    payload = { type: "http_error", message: `HTTP ${response.status}` };
  }
  throw new ApiError(payload, response.status);
}

export async function postJson(path, body, signal) {
  return checked(await fetch(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
    signal,
  }));
}

export async function getJson(path) {
  return (await checked(await fetch(path))).json();
}

export async function uploadAsset(file, kind) {
  const form = new FormData();
  form.append("file", file);
  if (kind) form.append("kind", kind);
  return (await checked(await fetch("/v1/assets", { method: "POST", body: form }))).json();
}

// "draw;dur=3.1, encode;dur=2.0" -> {draw: 3.1, encode: 2.0}
export function parseServerTiming(header) {
  const out = {};
  for (const part of (header || "").split(",")) {
    const m = part.trim().match(/^(\w+);dur=([0-9.]+)/);
    if (m) out[m[1]] = parseFloat(m[2]);
  }
  return out;
}
