// The tab's bearer token (RFC 6750).  It lives in sessionStorage, so it lasts as long as
// the tab (a reload keeps it, another tab asks afresh), and goes out as
// `Authorization: Bearer …` only once there is one: with auth off nothing is ever sent.  A
// 401 "unauthorized" asks for a token; every request that gets one while the question is
// open waits on the same question, so there is one dialog however many requests failed.

import { askForToken } from "./token-dialog.js";

export const TOKEN_KEY = "shadeplay.token";

// "stored", "forgotten" or "declined", for the controls that show whether the tab holds a token.
export const tokenEvents = new EventTarget();

let unstored = null; // where the token stays when the browser refuses sessionStorage (until a reload)

export function storedToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY);
  } catch {
    return unstored;
  }
}

function keep(token) {
  unstored = token;
  try { sessionStorage.setItem(TOKEN_KEY, token); } catch { /* refused: `unstored` holds it */ }
  tokenEvents.dispatchEvent(new Event("stored"));
}

export function forgetToken() {
  unstored = null;
  try { sessionStorage.removeItem(TOKEN_KEY); } catch { /* refused: nothing was stored */ }
  tokenEvents.dispatchEvent(new Event("forgotten"));
}

// fetch's init with the tab's token added to its headers, and the token it sent (null: none).
export function withToken(init = {}) {
  const token = storedToken();
  if (!token) return { init, token };
  return { init: { ...init, headers: { ...(init.headers || {}), Authorization: `Bearer ${token}` } }, token };
}

let question = null; // the open dialog's promise of a token (null: cancelled)
// The user said "not now": requests fail with their 401 instead of asking again, until
// signIn() (the page's "Sign in" button) asks.
let declined = false;

function ask(reason) {
  if (!question) {
    question = askForToken(reason).then((token) => {
      declined = !token;
      if (token) keep(token);
      else tokenEvents.dispatchEvent(new Event("declined"));
      return token;
    }).finally(() => { question = null; });
  }
  return question;
}

// Ask for a token now (the "Sign in" button); resolves with it, or null if cancelled.
export function signIn() {
  return ask("Enter the token your instructor gave you.");
}

// The promise, rejected with the signal's reason if it aborts first (the dialog stays open
// for the other requests waiting on it).
function unlessAborted(promise, signal) {
  if (!signal) return promise;
  if (signal.aborted) return Promise.reject(signal.reason);
  return new Promise((resolve, reject) => {
    const abort = () => reject(signal.reason);
    signal.addEventListener("abort", abort, { once: true });
    promise.then(resolve, reject).finally(() => signal.removeEventListener("abort", abort));
  });
}

// After a 401 "unauthorized" to a request that sent `sent` (a token, or null): resolves
// once the tab holds a token worth sending again, or throws `error` if the user cancels.
// A sent token the server turned down is forgotten and the dialog says why; a token that
// another request's dialog stored meanwhile is simply sent again.
export async function tokenNeeded({ sent, response, message, error, signal }) {
  const rejected = sent !== null || /error="invalid_token"/.test(response.headers.get("WWW-Authenticate") || "");
  if (sent !== null && storedToken() === sent) forgetToken();
  if (storedToken()) return;
  if (declined) throw error;
  const reason = rejected ? `The service did not accept that token: ${message}` : message;
  if (!(await unlessAborted(ask(reason), signal))) throw error;
}
