// Speed against accuracy: POST /v1/tradeoff over the scene at a small size, plotted; a click
// on a point applies its setting to the scene.

import { postJson } from "../api.js";
import { plotTradeoff } from "../plots.js";
import { $ } from "./dom.js";

// app: {state, requests, changed, showApiError, pg}.
export function tradeoffPanel(app) {
  const { pg } = app;
  let trade = null;

  async function measure() {
    const size = Number($("tradeoff-size").value);
    const sweep = app.requests.cleaned(app.state.scene);
    sweep.width = sweep.height = size;
    delete sweep.shader;
    $("tradeoff-status").textContent = "measuring…";
    try {
      const request = { scene: sweep, repeats: 3 };
      // With baked maps: 24 settings, so that the sweep stays within the service's 96.
      if ($("tradeoff-bake").checked) request.knobs = { msaa: [0, 4], tessellation: [3, 5], shading: ["gouraud", "phong"], bake: [0, 256, 1024] };
      const data = await (await postJson("/v1/tradeoff", request)).json();
      trade = { data, at: plotTradeoff($("tradeoff-plot"), data.points, data.frontier) };
      $("tradeoff-status").textContent = `${data.points.length} settings, ${data.frontier.length} on the frontier`;
      pg.tradeoff = { count: data.points.length, at: trade.at, frontier: data.frontier, points: data.points };
    } catch (e) {
      $("tradeoff-status").textContent = "";
      app.showApiError(e);
    }
  }

  function pick(event) {
    if (!trade) return;
    const r = event.target.getBoundingClientRect();
    const x = (event.clientX - r.left) * (event.target.width / r.width), y = (event.clientY - r.top) * (event.target.height / r.height);
    let best = -1, dist = 12 * 12;
    trade.at.forEach(([px, py], i) => { const d = (px - x) ** 2 + (py - y) ** 2; if (d < dist) { dist = d; best = i; } });
    if (best < 0) return;
    const p = trade.data.points[best];
    plotTradeoff($("tradeoff-plot"), trade.data.points, trade.data.frontier, best);
    $("tradeoff-picked").textContent = `${JSON.stringify(p.settings)}: ${p.time_ms.toFixed(2)} ms, RMSE ${p.rmse.toFixed(3)}/255, max ${p.max_abs.toFixed(1)}, FLIP ${p.flip.toFixed(4)}`;
    const scene = app.state.scene;
    if (p.settings.bake) {
      // A baked point is its own scene (unlit, the stored map); size and camera stay the user's.
      app.state.scene = Object.assign(structuredClone(p.scene), { width: scene.width, height: scene.height, camera: scene.camera });
      app.changed({ structural: true, path: ["tradeoff"] });
      return;
    }
    // Apply the setting's fields to the scene (its size stays the user's own).
    for (const key of ["msaa", "shading", "mesh"]) if (key in p.scene) scene[key] = structuredClone(p.scene[key]);
    scene.quality = Object.assign({}, scene.quality, p.scene.quality || {});
    app.changed({ structural: true, path: ["tradeoff"] });
  }

  $("tradeoff-run").addEventListener("click", measure);
  $("tradeoff-plot").addEventListener("click", pick);
}
