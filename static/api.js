// The REST API, as the playground uses it.  Every error is the service's one JSON shape.
// Every request carries the tab's token when it has one, and a 401 asks for one (auth.js).

import { tokenNeeded, withToken } from "./auth.js";

export class ApiError extends Error {
  constructor(body, status) {
    const where = body.loc && body.loc.length ? ` (at ${body.loc.join(".")})` : "";
    super(`${body.message}${where}`);
    this.body = body;
    this.status = status;
  }
}

// An error response's body (one that is not JSON, say from a proxy, becomes an "http_error").
// A request aborted while its error body arrives ends as the signal's AbortError, whatever
// the read threw, not as an "http_error" (the live preview ignores only AbortErrors).
async function errorBody(response, signal) {
  try {
    return await response.json();
  } catch {
    if (signal && signal.aborted) throw signal.reason;
    return { type: "http_error", message: `HTTP ${response.status}` };
  }
}

// fetch with the tab's token: the response if it is ok, else its error as an ApiError.  A 401
// "unauthorized" waits for a token (asked once however many requests wait) and sends again;
// a 403 "forbidden" is an error like any other.
async function send(path, init = {}) {
  for (;;) {
    const { init: authorized, token } = withToken(init);
    const response = await fetch(path, authorized);
    if (response.ok) return response;
    const body = await errorBody(response, init.signal);
    const error = new ApiError(body, response.status);
    if (response.status !== 401 || body.type !== "unauthorized") throw error;
    await tokenNeeded({ sent: token, response, message: body.message, error, signal: init.signal });
  }
}

export async function postJson(path, body, signal) {
  return send(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
    signal,
  });
}

export async function getJson(path) {
  return (await send(path)).json();
}

export async function uploadAsset(file, kind) {
  const form = new FormData();
  form.append("file", file);
  if (kind) form.append("kind", kind);
  return (await send("/v1/assets", { method: "POST", body: form })).json();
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
