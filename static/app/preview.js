// The live preview: the LiveRenderer (live.js) posting the scene to /v1/render, and what an
// answer does to the page (the image, the quality badge, the timings, errors cleared).

import { postJson, parseServerTiming } from "../api.js";
import { LiveRenderer } from "../live.js";
import { $ } from "./dom.js";

// app: {state, form, image, requests, errors, shaderPanel, pg}; returns the LiveRenderer.
export function livePreview(app) {
  const { pg } = app;
  const image = $("image");
  let shownUrl = null;

  const live = new LiveRenderer({
    body: (quality) => app.requests.cleaned(app.state.scene, quality),
    send: (body, signal) => postJson("/v1/render", body, signal),
    show: async (blob, response, job, body) => {
      const url = app.image.trackUrl(blob);
      const previous = shownUrl;
      shownUrl = url;
      image.src = url;
      try { await image.decode(); } catch { /* replaced by a newer image meanwhile */ }
      app.image.revoke(previous);
      image.dataset.scene = JSON.stringify(body);
      image.dataset.quality = job.full ? "full" : "preview";
      const t = parseServerTiming(response.headers.get("Server-Timing"));
      const server = ["validate", "queue", "compile", "draw", "readback", "encode"].reduce((a, k) => a + (t[k] || 0), 0);
      const badge = `${job.full ? "full quality" : "preview"} · ${body.width}×${body.height} · MSAA ${response.headers.get("X-Shadeplay-Samples") ?? body.msaa}`;
      $("quality-badge").textContent = badge;
      $("quality-badge").dataset.quality = image.dataset.quality;
      live.stats.rtt.push([performance.now() - job.t0, server, job.full]);
      $("timing").textContent = `${badge} · draw ${(t.draw || 0).toFixed(1)} ms · encode ${(t.encode || 0).toFixed(1)} ms · server ${server.toFixed(1)} ms · round trip ${(performance.now() - job.t0).toFixed(0)} ms · ${response.headers.get("X-Shadeplay-Program") || ""}`;
      $("error").replaceChildren();
      app.form.clearErrors();
      if (job.full) {
        app.shaderPanel.showCompileErrors([]);
        app.shaderPanel.refreshComposed();
      }
      pg.applied += 1;
      pg.lastScene = image.dataset.scene;
      pg.lastQuality = image.dataset.quality;
      if (job.full) { pg.appliedFull = (pg.appliedFull || 0) + 1; pg.lastFullScene = image.dataset.scene; }
    },
    fail: (e) => app.showApiError(e),
  });
  pg.live = live;
  pg.scene = () => app.state.scene;

  $("preview-quality").addEventListener("change", () => {
    live.previewScale = Number($("preview-quality").value);
    pg.previewScale = live.previewScale;
  });
  return live;
}
