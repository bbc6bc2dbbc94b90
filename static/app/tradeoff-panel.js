// Speed against accuracy: POST /v1/tradeoff over the scene at a small size, plotted; hovering
// a point (or moving to it with the arrow keys) says its setting, time and error, and a click
// (or Enter) applies its setting to the scene.

import { postJson } from "../api.js";
import { drawTradeoff } from "../tradeoff-plot.js";
import { $ } from "./dom.js";
import { errorInWords, pointInWords, settingInWords, settingRows, timeInWords } from "./tradeoff-words.js";

// An element with its properties and children.
function el(tag, props = {}, ...children) {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
}

// The chart's companions, made here since index.html has only the canvas and a line: a box
// for the tooltip to sit in, the tooltip, a live line for screen readers, a legend, and the
// picked point's panel (a <div>, as a definition list may not sit in a <p>).
function chartParts(canvas) {
  const box = el("div", { className: "tradeoff-chart" });
  canvas.replaceWith(box);
  const tip = el("div", { id: "tradeoff-tip", className: "tradeoff-tip", hidden: true });
  tip.setAttribute("aria-hidden", "true"); // the live line says the same to a screen reader
  box.append(canvas, tip);
  canvas.tabIndex = 0;
  const live = el("p", { id: "tradeoff-focus", className: "visually-hidden" });
  live.setAttribute("aria-live", "polite");
  const legend = el("ul", { className: "tradeoff-legend", id: "tradeoff-legend" },
    el("li", {}, el("span", { className: "mark mark-live" }), " lit live"),
    el("li", {}, el("span", { className: "mark mark-baked" }), " baked into a map"),
    el("li", {}, el("span", { className: "mark mark-frontier" }), " on the Pareto frontier (nothing else is both faster and more accurate)"),
    el("li", {}, el("span", { className: "mark mark-picked" }), " applied"),
    el("li", { className: "tradeoff-hint" }, "Hover a point, or focus the chart and use the arrow keys; click or Enter applies it."));
  box.after(live, legend);
  const old = $("tradeoff-picked"), picked = el("div", { id: "tradeoff-picked", className: "tradeoff-picked" });
  picked.setAttribute("aria-live", "polite");
  old.replaceWith(picked);
  return { tip, live, picked };
}

// The picked point's panel: its setting in words, then a definition list of each knob and
// the numbers.
function showPicked(panel, p, repeats) {
  const rows = settingRows(p.settings).concat([
    ["render time", `${timeInWords(p)} (median of ${repeats})`],
    ["RMSE", `${p.rmse.toFixed(3)}/255 against the float64 reference`],
    ["max error", `${p.max_abs.toFixed(1)}/255`],
    ["FLIP", p.flip.toFixed(4)],
    ["frontier", p.pareto ? "on the Pareto frontier" : "not on the frontier"],
  ]);
  const dl = el("dl");
  for (const [term, value] of rows) dl.append(el("dt", { textContent: term }), el("dd", { textContent: value }));
  panel.replaceChildren(el("p", { textContent: `Applied: ${settingInWords(p.settings)}` }), dl);
}

// app: {state, requests, changed, showApiError, pg}.
export function tradeoffPanel(app) {
  const { pg } = app;
  const canvas = $("tradeoff-plot");
  const parts = chartParts(canvas);
  let trade = null; // {data, at, picked, focused}

  function redraw() {
    trade.at = drawTradeoff(canvas, trade.data.points, trade.data.frontier, { picked: trade.picked, focused: trade.focused });
    pg.tradeoff.at = trade.at;
  }

  // The tooltip beside point i (canvas pixels scaled to the canvas's CSS size), or hidden.
  function tip(i) {
    if (i < 0) { parts.tip.hidden = true; if (pg.tradeoff) pg.tradeoff.tip = -1; return; }
    const p = trade.data.points[i], [x, y] = trade.at[i];
    const sx = canvas.clientWidth / canvas.width, sy = canvas.clientHeight / canvas.height;
    parts.tip.replaceChildren(el("strong", { textContent: settingInWords(p.settings) }), el("br"),
      `${timeInWords(p)}, ${errorInWords(p)} against the float64 reference`);
    parts.tip.hidden = false;
    // Left of the point in the chart's right half, so that it stays inside the chart.
    const left = x * sx, right = x > canvas.width / 2;
    parts.tip.style.left = right ? "" : `${left + 12}px`;
    parts.tip.style.right = right ? `${canvas.clientWidth - left + 12}px` : "";
    parts.tip.style.top = `${Math.max(0, y * sy - 12)}px`;
    pg.tradeoff.tip = i;
  }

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
      pg.tradeoff = { count: data.points.length, frontier: data.frontier, points: data.points, data, tip: -1, picked: -1 };
      trade = { data, at: [], picked: -1, focused: -1 };
      redraw();
      tip(-1);
      $("tradeoff-status").textContent = `${data.points.length} settings, ${data.frontier.length} on the frontier`;
      canvas.setAttribute("aria-label", `render time against RMSE, log axes: ${data.points.length} settings; focus it and use the arrow keys to read each`);
    } catch (e) {
      $("tradeoff-status").textContent = "";
      app.showApiError(e);
    }
  }

  // The point nearest a mouse event, within 12 canvas pixels, or -1.
  function nearest(event) {
    const r = canvas.getBoundingClientRect();
    const x = (event.clientX - r.left) * (canvas.width / r.width), y = (event.clientY - r.top) * (canvas.height / r.height);
    let best = -1, dist = 12 * 12;
    trade.at.forEach(([px, py], i) => { const d = (px - x) ** 2 + (py - y) ** 2; if (d < dist) { dist = d; best = i; } });
    return best;
  }

  function pick(best) {
    const p = trade.data.points[best];
    trade.picked = pg.tradeoff.picked = best;
    redraw();
    showPicked(parts.picked, p, trade.data.repeats);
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

  // Arrow keys: left and right step through the points by time, up and down by where they
  // sit on the chart; Home and End go to the fastest and the slowest.
  function step(key) {
    const at = trade.at, n = at.length, f = trade.focused;
    const byX = [...at.keys()].sort((a, b) => at[a][0] - at[b][0] || at[a][1] - at[b][1]);
    const byY = [...at.keys()].sort((a, b) => at[a][1] - at[b][1] || at[a][0] - at[b][0]);
    const move = (order, d) => (f < 0 ? order[d > 0 ? 0 : n - 1] : order[Math.min(n - 1, Math.max(0, order.indexOf(f) + d))]);
    return { ArrowRight: () => move(byX, 1), ArrowLeft: () => move(byX, -1), ArrowDown: () => move(byY, 1), ArrowUp: () => move(byY, -1),
             Home: () => byX[0], End: () => byX[n - 1] }[key]?.();
  }

  function keydown(event) {
    if (!trade || !trade.at.length) return;
    if ((event.key === "Enter" || event.key === " ") && trade.focused >= 0) { event.preventDefault(); pick(trade.focused); return; }
    if (event.key === "Escape") { tip(-1); return; }
    const next = step(event.key);
    if (next === undefined) return;
    event.preventDefault();
    trade.focused = next;
    redraw();
    tip(next);
    parts.live.textContent = pointInWords(trade.data.points[next]);
  }

  canvas.addEventListener("click", (event) => { if (!trade) return; const i = nearest(event); if (i >= 0) pick(i); });
  canvas.addEventListener("mousemove", (event) => { if (trade) tip(nearest(event)); });
  canvas.addEventListener("mouseleave", () => { if (trade) tip(document.activeElement === canvas ? trade.focused : -1); });
  canvas.addEventListener("keydown", keydown);
  canvas.addEventListener("blur", () => { if (trade) { trade.focused = -1; redraw(); tip(-1); } });
  $("tradeoff-run").addEventListener("click", measure);
}
