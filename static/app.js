// The playground: every knob of the scene, rendered live by the service.
import { ApiError, getJson, postJson, parseServerTiming, uploadAsset } from "./api.js";
import { DEFAULT_SCENE, LIGHTING_MODELS, SHADINGS, SceneForm } from "./form.js";
import { orbit, zoom } from "./camera.js";
import { plotTradeoff } from "./plots.js";

const $ = (id) => document.getElementById(id);
const image = $("image");
const errorBox = $("error");
const sceneBox = $("scene");

// --- state: the scene is the one source of truth; the form and the JSON both edit it ---

let scene = loadFromHash() || structuredClone(DEFAULT_SCENE);
const form = new SceneForm($("controls"), () => scene, (structural) => changed({ structural }));

function loadFromHash() {
  if (!location.hash || location.hash.length < 2) return null;
  try {
    return JSON.parse(decodeURIComponent(location.hash.slice(1)));
  } catch {
    return null;
  }
}

// What is sent: optional blocks a control left empty are dropped, not sent half-filled.
function cleaned(s) {
  const out = structuredClone(s);
  if (out.cel) {
    if (out.cel.bands === "" || out.cel.bands == null) delete out.cel.bands;
    if (out.cel.outline && !(out.cel.outline.width_px > 0)) delete out.cel.outline;
  }
  if (out.environment && out.environment.reflect && !(out.environment.reflect.strength > 0)) delete out.environment.reflect;
  const shader = studentShader();
  if (shader && $("use-shader").checked) out.shader = shader;
  else delete out.shader;
  return out;
}

function changed({ structural = false, fromJson = false } = {}) {
  if (structural) form.render();
  else form.drawPlots();
  if (!fromJson) sceneBox.value = JSON.stringify(scene, null, 2);
  history.replaceState(null, "", `#${encodeURIComponent(JSON.stringify(scene))}`);
  scheduleRender();
}

sceneBox.addEventListener("input", () => {
  try {
    scene = JSON.parse(sceneBox.value);
  } catch (e) {
    errorBox.textContent = `The scene JSON does not parse yet: ${e.message}`;
    return;
  }
  errorBox.textContent = "";
  changed({ structural: true, fromJson: true });
});

// --- live preview: debounced, and a newer request aborts the older one ---------------

let timer = null;
let inflight = null;
let renderSeq = 0;
window.__playground = { applied: 0, lastScene: null }; // for the browser tests

function scheduleRender() {
  clearTimeout(timer);
  timer = setTimeout(render, 100);
}

async function render() {
  if (inflight) inflight.abort();
  const controller = new AbortController();
  inflight = controller;
  const seq = ++renderSeq;
  const body = cleaned(scene);
  try {
    const t0 = performance.now();
    const response = await postJson("/v1/render", body, controller.signal);
    const blob = await response.blob();
    if (seq !== renderSeq) return; // superseded while reading
    image.src = URL.createObjectURL(blob);
    image.dataset.scene = JSON.stringify(body);
    const t = parseServerTiming(response.headers.get("Server-Timing"));
    const server = ["validate", "queue", "compile", "draw", "readback", "encode"].reduce((a, k) => a + (t[k] || 0), 0);
    $("timing").textContent = `draw ${(t.draw || 0).toFixed(1)} ms · encode ${(t.encode || 0).toFixed(1)} ms · server ${server.toFixed(1)} ms · round trip ${(performance.now() - t0).toFixed(0)} ms · ${response.headers.get("X-Shadeplay-Program") || ""}`;
    errorBox.textContent = "";
    form.clearErrors();
    showCompileErrors([]);
    window.__playground.applied += 1;
    window.__playground.lastScene = image.dataset.scene;
  } catch (e) {
    if (e.name === "AbortError") return;
    if (seq !== renderSeq) return;
    if (e instanceof ApiError && e.body.type === "shader_compile_error") {
      showCompileErrors(e.body.errors);
    } else if (e instanceof ApiError) {
      // Beside the control at fault when there is one; the last good image stays.
      if (!form.showError(e.body.loc, e.body.message)) errorBox.textContent = e.message;
      else errorBox.textContent = `Not rendered: ${e.message}`;
    } else {
      errorBox.textContent = String(e);
    }
  } finally {
    if (inflight === controller) inflight = null;
  }
}

// --- camera: drag to orbit, wheel to zoom (written back to camera.eye) ---------------

let drag = null;
image.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; image.setPointerCapture(e.pointerId); });
image.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  drag = { x: e.clientX, y: e.clientY };
  scene.camera = orbit(scene.camera || structuredClone(DEFAULT_SCENE.camera), dx, dy);
  changed({ structural: true });
});
image.addEventListener("pointerup", () => { drag = null; });
image.addEventListener("wheel", (e) => {
  e.preventDefault();
  scene.camera = zoom(scene.camera || structuredClone(DEFAULT_SCENE.camera), e.deltaY);
  changed({ structural: true });
}, { passive: false });

// --- compare two variants (the compare endpoint: FLIP, PSNR, heatmap) ----------------

async function compareVariants() {
  const field = $("compare-field").value;
  const a = cleaned(scene), b = cleaned(scene);
  a[field] = $("compare-a").value;
  b[field] = $("compare-b").value;
  try {
    const [ra, rb] = await Promise.all([postJson("/v1/render", a), postJson("/v1/render", b)]);
    $("compare-image-a").src = URL.createObjectURL(await ra.blob());
    $("compare-image-b").src = URL.createObjectURL(await rb.blob());
    const data = await (await postJson("/v1/compare", { a, b })).json();
    showMetrics(data, "cmp");
    $("compare-heatmap").src = data.heatmap;
    $("compare-results").hidden = false;
  } catch (e) {
    errorBox.textContent = e.message;
  }
}

function fillCompareChoices() {
  const field = $("compare-field").value;
  const choices = field === "shading" ? SHADINGS : LIGHTING_MODELS;
  for (const [id, pick] of [["compare-a", field === "shading" ? "gouraud" : "phong"], ["compare-b", field === "shading" ? "phong" : "blinn_phong"]]) {
    $(id).replaceChildren(...choices.map((c) => { const o = document.createElement("option"); o.value = c; o.textContent = c; o.selected = c === pick; return o; }));
  }
}

function showMetrics(data, prefix) {
  const s = data.scores;
  $(`${prefix}-flip`).textContent = s.flip.toPrecision(3);
  $(`${prefix}-psnr`).textContent = s.psnr.toFixed(2);
  $(`${prefix}-max`).textContent = String(s.max_abs);
  $(`${prefix}-ssim`).textContent = s.ssim.toFixed(4);
  $(`${prefix}-over`).textContent = s.over_tolerance_pct.toFixed(2);
}

// --- speed against accuracy: /v1/tradeoff, plotted; a click applies a point ---------

let trade = null;

async function measureTradeoff() {
  const size = Number($("tradeoff-size").value);
  const sweep = cleaned(scene);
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
    window.__playground.tradeoff = { count: data.points.length, at: trade.at, frontier: data.frontier, points: data.points };
  } catch (e) {
    $("tradeoff-status").textContent = "";
    errorBox.textContent = e.message;
  }
}

function pickTradeoff(event) {
  if (!trade) return;
  const r = event.target.getBoundingClientRect();
  const x = (event.clientX - r.left) * (event.target.width / r.width), y = (event.clientY - r.top) * (event.target.height / r.height);
  let best = -1, dist = 12 * 12;
  trade.at.forEach(([px, py], i) => { const d = (px - x) ** 2 + (py - y) ** 2; if (d < dist) { dist = d; best = i; } });
  if (best < 0) return;
  const p = trade.data.points[best];
  plotTradeoff($("tradeoff-plot"), trade.data.points, trade.data.frontier, best);
  $("tradeoff-picked").textContent = `${JSON.stringify(p.settings)}: ${p.time_ms.toFixed(2)} ms, RMSE ${p.rmse.toFixed(3)}/255, max ${p.max_abs.toFixed(1)}, FLIP ${p.flip.toFixed(4)}`;
  if (p.settings.bake) {
    // A baked point is its own scene (unlit, the stored map); size and camera stay the user's.
    scene = Object.assign(structuredClone(p.scene), { width: scene.width, height: scene.height, camera: scene.camera });
    changed({ structural: true });
    return;
  }
  // Apply the setting's fields to the scene (its size stays the user's own).
  for (const key of ["msaa", "shading", "mesh"]) if (key in p.scene) scene[key] = structuredClone(p.scene[key]);
  scene.quality = Object.assign({}, scene.quality, p.scene.quality || {});
  changed({ structural: true });
}

// --- show the work: the composed GLSL -------------------------------------------------

async function showShader() {
  try {
    const data = await (await postJson("/v1/shader", cleaned(scene))).json();
    $("glsl").textContent = `// key: ${JSON.stringify(data.key)}\n// --- vertex ---\n${data.vertex}\n// --- fragment ---\n${data.fragment}`;
  } catch (e) {
    errorBox.textContent = e.message;
  }
}

// --- the student's shader -------------------------------------------------------------

const stages = ["fragment", "vertex"];

function drawGutter(stage, errorLines = new Set()) {
  const count = $(stage).value.split("\n").length;
  const gutter = $(`${stage}-gutter`);
  gutter.replaceChildren();
  for (let i = 1; i <= count; i++) {
    const span = document.createElement("span");
    span.textContent = `${i}\n`;
    span.dataset.line = String(i);
    if (errorLines.has(i)) span.className = "error-line";
    gutter.appendChild(span);
  }
}

function studentShader() {
  const shader = {};
  for (const stage of stages) if ($(stage).value.trim()) shader[stage] = $(stage).value;
  return Object.keys(shader).length ? shader : null;
}

function showCompileErrors(errors) {
  const list = $("compile-errors");
  list.replaceChildren();
  const byStage = { fragment: new Set(), vertex: new Set() };
  for (const e of errors) {
    const item = document.createElement("li");
    item.textContent = e.line ? `${e.stage} line ${e.line}: ${e.message}` : `${e.stage}: ${e.message}`;
    list.appendChild(item);
    if (e.line && byStage[e.stage]) byStage[e.stage].add(e.line);
  }
  for (const stage of stages) drawGutter(stage, byStage[stage]);
}

async function runShader() {
  $("use-shader").checked = true;
  changed();
}

async function compareWithBuiltin() {
  const builtin = cleaned(scene);
  delete builtin.shader;
  builtin.lighting = $("variant").value;
  const mine = cleaned(scene);
  if (studentShader()) mine.shader = studentShader();
  try {
    const data = await (await postJson("/v1/compare", { a: builtin, b: mine })).json();
    showMetrics(data, "m");
    $("metrics").hidden = false;
    $("heatmap").src = data.heatmap;
    $("heatmap").hidden = false;
  } catch (e) {
    if (e instanceof ApiError && e.body.type === "shader_compile_error") showCompileErrors(e.body.errors);
    else errorBox.textContent = e.message;
  }
}

async function loadExample() {
  $("fragment").value = await (await fetch("/examples/blinn_phong.frag")).text();
  drawGutter("fragment");
}

// --- assets ---------------------------------------------------------------------------

async function refreshAssets() {
  const listing = await getJson("/v1/assets");
  const all = [...listing.builtin];
  for (const id of listing.uploaded) {
    try { all.push(await getJson(`/v1/assets/${id}`)); } catch { /* gone */ }
  }
  form.assets = {
    images: all.filter((a) => a.kind === "image"),
    cubemaps: all.filter((a) => a.kind === "cubemap"),
    meshes: all.filter((a) => a.kind === "mesh" && !a.builtin),
  };
}

form.onUpload = async (file, kind) => {
  try {
    const meta = await uploadAsset(file, kind);
    await refreshAssets();
    if (kind === "mesh") scene.mesh = { asset: meta.id };
    else scene.material = { ...(scene.material || {}), diffuse_map: meta.id };
    changed({ structural: true });
  } catch (e) {
    errorBox.textContent = e.message;
  }
};

// --- wiring ---------------------------------------------------------------------------

$("render").addEventListener("click", render);
$("shader").addEventListener("click", showShader);
$("run-shader").addEventListener("click", runShader);
$("use-shader").addEventListener("change", () => changed());
$("compare").addEventListener("click", compareWithBuiltin);
$("example").addEventListener("click", loadExample);
$("compare-field").addEventListener("change", fillCompareChoices);
$("compare-variants").addEventListener("click", compareVariants);
$("tradeoff-run").addEventListener("click", measureTradeoff);
$("tradeoff-plot").addEventListener("click", pickTradeoff);
$("copy-json").addEventListener("click", () => navigator.clipboard && navigator.clipboard.writeText(sceneBox.value));
for (const stage of stages) {
  $(stage).addEventListener("input", () => drawGutter(stage));
  $(stage).addEventListener("scroll", () => { $(`${stage}-gutter`).scrollTop = $(stage).scrollTop; });
  drawGutter(stage);
}
fillCompareChoices();

(async () => {
  try {
    form.materials = (await getJson("/v1/materials")).materials;
    await refreshAssets();
  } catch (e) {
    errorBox.textContent = e.message;
  }
  form.render();
  sceneBox.value = JSON.stringify(scene, null, 2);
  render();
})();
