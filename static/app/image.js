// The image: its box keeps the scene's aspect ratio, and the blob URLs of the images shown
// and downloaded are counted and revoked.

import { $ } from "./dom.js";

// app: {state, schema, pg}; returns {updateBox, trackUrl, revoke}.
export function imageBox(app) {
  const { schema, pg } = app;
  const image = $("image");
  pg.urls = { created: 0, revoked: 0 };

  function updateBox() {
    const scene = app.state.scene;
    const w = scene.width ?? schema.default(["width"]), h = scene.height ?? schema.default(["height"]);
    if (image.width === w && image.height === h) return;
    image.width = w;
    image.height = h;
    image.style.setProperty("--ar", String(w / h));
  }

  function trackUrl(blob) {
    pg.urls.created += 1;
    return URL.createObjectURL(blob);
  }

  function revoke(url) {
    if (url) { URL.revokeObjectURL(url); pg.urls.revoked += 1; }
  }

  return { updateBox, trackUrl, revoke };
}
