// A client of the REST API: the scene JSON is what an autograding script would POST.
const $ = (id) => document.getElementById(id);
const sceneBox = $("scene");
const image = $("image");
const errorBox = $("error");

const DEFAULT_SCENE = {
  mesh: { primitive: "sphere", subdivisions: 5 },
  material: { ambient: [0, 0, 0], diffuse: [0.5, 0.2, 0.7], specular: [0.7, 0.7, 0.7], shininess: 200 },
  lights: [{ type: "point", position: [100, 100, 100] }],
  shading: "phong",
  lighting: "blinn_phong",
  width: 512,
  height: 512,
};

function currentScene() {
  return JSON.parse(sceneBox.value);
}

class ApiError extends Error {
  constructor(body) {
    const where = body.loc && body.loc.length ? ` (at ${body.loc.join(".")})` : "";
    super(`${body.message}${where}`);
    this.body = body;
  }
}

async function post(path, body) {
  const response = await fetch(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
  if (!response.ok) throw new ApiError(await response.json());
  return response;
}

async function showImage(response) {
  const blob = await response.blob();
  image.src = URL.createObjectURL(blob);
  $("timing").textContent = response.headers.get("Server-Timing") || "";
}

async function render() {
  errorBox.textContent = "";
  try {
    await showImage(await post("/v1/render", currentScene()));
  } catch (e) {
    errorBox.textContent = e.message; // the last good image stays
  }
}

async function showShader() {
  errorBox.textContent = "";
  try {
    const data = await (await post("/v1/shader", currentScene())).json();
    $("glsl").textContent = `// key: ${JSON.stringify(data.key)}\n// --- vertex ---\n${data.vertex}\n// --- fragment ---\n${data.fragment}`;
  } catch (e) {
    errorBox.textContent = e.message;
  }
}

// --- the student's shader -----------------------------------------------------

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
  for (const stage of stages) {
    if ($(stage).value.trim()) shader[stage] = $(stage).value;
  }
  return Object.keys(shader).length ? shader : null;
}

function sceneWithShader() {
  const scene = currentScene();
  const shader = studentShader();
  if (shader) scene.shader = shader;
  return scene;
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
  errorBox.textContent = "";
  showCompileErrors([]);
  try {
    await showImage(await post("/v1/render", sceneWithShader()));
  } catch (e) {
    if (e.body && e.body.type === "shader_compile_error") showCompileErrors(e.body.errors);
    else errorBox.textContent = e.message;
  }
}

async function compareWithBuiltin() {
  errorBox.textContent = "";
  const builtin = currentScene();
  delete builtin.shader;
  builtin.lighting = $("variant").value;
  try {
    const data = await (await post("/v1/compare", { a: builtin, b: sceneWithShader() })).json();
    const s = data.scores;
    $("m-flip").textContent = s.flip.toPrecision(3);
    $("m-psnr").textContent = s.psnr.toFixed(2);
    $("m-max").textContent = String(s.max_abs);
    $("m-ssim").textContent = s.ssim.toFixed(4);
    $("m-over").textContent = s.over_tolerance_pct.toFixed(2);
    $("metrics").hidden = false;
    $("heatmap").src = data.heatmap;
    $("heatmap").hidden = false;
  } catch (e) {
    if (e.body && e.body.type === "shader_compile_error") showCompileErrors(e.body.errors);
    else errorBox.textContent = e.message;
  }
}

async function loadExample() {
  const response = await fetch("/examples/blinn_phong.frag");
  $("fragment").value = await response.text();
  drawGutter("fragment");
}

sceneBox.value = JSON.stringify(DEFAULT_SCENE, null, 2);
$("render").addEventListener("click", render);
$("shader").addEventListener("click", showShader);
$("run-shader").addEventListener("click", runShader);
$("compare").addEventListener("click", compareWithBuiltin);
$("example").addEventListener("click", loadExample);
for (const stage of stages) {
  $(stage).addEventListener("input", () => drawGutter(stage));
  $(stage).addEventListener("scroll", () => { $(`${stage}-gutter`).scrollTop = $(stage).scrollTop; });
  drawGutter(stage);
}
render();
