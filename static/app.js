// A minimal client of the REST API: the scene JSON is what an autograding script would POST.
const sceneBox = document.getElementById("scene");
const image = document.getElementById("image");
const errorBox = document.getElementById("error");
const timing = document.getElementById("timing");
const glsl = document.getElementById("glsl");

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

async function post(path, scene) {
  const response = await fetch(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(scene),
  });
  if (!response.ok) {
    const err = await response.json();
    const where = err.loc ? ` (at ${err.loc.join(".")})` : "";
    throw new Error(`${err.message}${where}`);
  }
  return response;
}

async function render() {
  errorBox.textContent = "";
  try {
    const response = await post("/v1/render", currentScene());
    const blob = await response.blob();
    image.src = URL.createObjectURL(blob);
    timing.textContent = response.headers.get("Server-Timing") || "";
  } catch (e) {
    errorBox.textContent = e.message; // the last good image stays
  }
}

async function showShader() {
  errorBox.textContent = "";
  try {
    const data = await (await post("/v1/shader", currentScene())).json();
    glsl.textContent = `// key: ${JSON.stringify(data.key)}\n// --- vertex ---\n${data.vertex}\n// --- fragment ---\n${data.fragment}`;
  } catch (e) {
    errorBox.textContent = e.message;
  }
}

sceneBox.value = JSON.stringify(DEFAULT_SCENE, null, 2);
document.getElementById("render").addEventListener("click", render);
document.getElementById("shader").addEventListener("click", showShader);
render();
