// Every change goes through here: it is recorded for undo, the form and its plots follow, the
// JSON box and the URL follow, and the live preview is told.  Editing the JSON box is a change
// like any other.

import { $ } from "./dom.js";
import { encodeShader, writeHash } from "../share.js";

// app: {state, form, history, live, image, pg}; returns {changed, saveHash}.
export function changes(app) {
  const { state, pg } = app;
  const sceneBox = $("scene");

  function changed({ structural = false, fromJson = false, path = null, continuous = false, record = true } = {}) {
    if (record) app.history.record(path, continuous);
    if (path) state.lastEdited = path;
    if (structural) app.form.render();
    else if (!path || ["lights", "model", "lighting", "json"].includes(path[0])) app.form.drawPlots();
    if (!fromJson) showJson();
    app.image.updateBox();
    saveHash(continuous);
    app.live.changed({ continuous });
  }

  // The JSON box follows once per frame, however many changes the frame saw.
  let jsonFrame = 0;
  function showJson() {
    if (jsonFrame) return;
    jsonFrame = requestAnimationFrame(() => { jsonFrame = 0; sceneBox.value = JSON.stringify(state.scene, null, 2); });
  }

  // The URL follows the scene: at once after an edit, at most every 300 ms during a drag
  // (history.replaceState costs ~5 ms of the main thread here).
  let hashTimer = null, hashAt = -Infinity;
  function saveHash(continuous = false) {
    if (hashTimer) return;
    const wait = continuous ? Math.max(0, hashAt + 300 - performance.now()) : 0;
    hashTimer = setTimeout(async () => {
      const shader = state.shader.fragment || state.shader.vertex ? await encodeShader(state.shader) : null;
      hashTimer = null;
      hashAt = performance.now();
      history.replaceState(null, "", writeHash(state.scene, shader));
      pg.hashSaved = (pg.hashSaved || 0) + 1;
    }, wait);
  }

  sceneBox.addEventListener("input", () => {
    let parsed;
    try {
      parsed = JSON.parse(sceneBox.value);
    } catch (e) {
      $("error").textContent = `The scene JSON does not parse yet: ${e.message}`;
      return;
    }
    state.scene = parsed;
    $("error").textContent = "";
    changed({ structural: true, fromJson: true, path: ["json"] });
  });

  return { changed, saveHash };
}
