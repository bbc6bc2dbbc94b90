// Controls for every field of the scene contract, bound to JSON paths.  Each control's
// wrapper carries data-loc (the path joined by "."), so an API error's loc finds it.

import { getPath, setPath, locKey, toHex, fromHex } from "./scene-path.js";
import { plotAttenuation, plotSpot } from "./plots.js";

// SCENE.md's defaults, and docs/scene.md's for what it leaves open.
// The scene contract's shading frequencies and lighting models (docs/scene.md).
export const SHADINGS = ["flat", "gouraud", "phong"];
export const LIGHTING_MODELS = ["lambert", "phong", "blinn_phong", "cel", "normalized_phong", "normalized_blinn_phong", "ggx", "unlit"];

export const LIGHT_DEFAULTS = {
  directional: { type: "directional", direction: [-1, -1, -1], ambient: [0, 0, 0], diffuse: [1, 1, 1], specular: [1, 1, 1] },
  point: { type: "point", position: [100, 100, 100], ambient: [0, 0, 0], diffuse: [1, 1, 1], specular: [1, 1, 1],
           attenuation: { constant: 1, linear: 0, quadratic: 0 } },
  spot: { type: "spot", position: [0, 0, 5], direction: [0, 0, -1], cutoff_deg: 30, exponent: 1, ambient: [0, 0, 0],
          diffuse: [1, 1, 1], specular: [1, 1, 1], attenuation: { constant: 1, linear: 0, quadratic: 0 } },
};

export const DEFAULT_SCENE = {
  mesh: { primitive: "sphere", subdivisions: 5 },
  model: { translate: [0, 0, 0], rotate_deg: [0, 0, 0], scale: [1, 1, 1] },
  camera: { eye: [0, 0, 3], target: [0, 0, 0], up: [0, 1, 0], fov_y_deg: 45, near: 0.1, far: 100 },
  material: { ambient: [0, 0, 0], diffuse: [0.5, 0.2, 0.7], specular: [0.7, 0.7, 0.7], shininess: 200 },
  lights: [{ type: "point", position: [100, 100, 100] }],
  shading: "phong",
  lighting: "blinn_phong",
  space: "eye",
  width: 512,
  height: 512,
  msaa: 4,
  background: [0.1, 0.1, 0.1],
};

const MESH_DEFAULTS = {
  sphere: { primitive: "sphere", subdivisions: 5 },
  cube: { primitive: "cube" },
  plane: { primitive: "plane", segments: 16 },
  torus: { primitive: "torus", major_radius: 0.7, minor_radius: 0.3, major_sections: 64, minor_sections: 32 },
};

let uid = 0;

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k === "dataset") Object.assign(e.dataset, v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children) if (c != null) e.append(c);
  return e;
}

export class SceneForm {
  constructor(container, getScene, onChange) {
    this.container = container;
    this.getScene = getScene; // () => the scene object (mutated in place)
    this.onChange = onChange; // (structural) => void
    this.assets = { images: [], cubemaps: [], meshes: [] };
    this.materials = [];
  }

  value(path, fallback) {
    const v = getPath(this.getScene(), path);
    return v === undefined ? fallback : v;
  }

  set(path, value, structural = false) {
    setPath(this.getScene(), path, value);
    this.onChange(structural);
  }

  field(path, label, ...inputs) {
    return el("div", { class: "field", dataset: { loc: locKey(path) } },
      el("label", { for: inputs[0].id }, label), ...inputs, el("span", { class: "field-error", role: "alert" }));
  }

  number(path, label, { min, max, step = "any", fallback = 0, structural = false } = {}) {
    const id = `f${uid++}`;
    const input = el("input", { type: "number", id, min, max, step, value: this.value(path, fallback) });
    input.addEventListener("input", () => {
      if (input.value === "" || Number.isNaN(Number(input.value))) return;
      this.set(path, Number(input.value), structural);
    });
    return this.field(path, label, input);
  }

  integer(path, label, opts = {}) {
    const f = this.number(path, label, { step: 1, ...opts });
    const input = f.querySelector("input");
    input.addEventListener("input", () => {
      if (input.value !== "" && Number.isInteger(Number(input.value))) this.set(path, parseInt(input.value, 10), opts.structural);
    });
    return f;
  }

  slider(path, label, { min, max, step, fallback }) {
    const id = `f${uid++}`;
    const current = this.value(path, fallback);
    const range = el("input", { type: "range", id, min, max, step, value: current });
    const box = el("input", { type: "number", min, max, step: "any", value: current, "aria-label": `${label} (exact value)` });
    range.addEventListener("input", () => { box.value = range.value; this.set(path, Number(range.value)); });
    box.addEventListener("input", () => {
      if (box.value === "" || Number.isNaN(Number(box.value))) return;
      range.value = box.value;
      this.set(path, Number(box.value));
    });
    return this.field(path, label, range, box);
  }

  vec3(path, label, fallback = [0, 0, 0]) {
    const current = this.value(path, fallback);
    const inputs = ["x", "y", "z"].map((axis, i) => {
      const input = el("input", { type: "number", step: "any", id: `f${uid++}`, value: current[i], "aria-label": `${label} ${axis}` });
      input.addEventListener("input", () => {
        if (input.value === "" || Number.isNaN(Number(input.value))) return;
        const v = [...this.value(path, fallback)];
        v[i] = Number(input.value);
        this.set(path, v);
      });
      return input;
    });
    return this.field(path, label, ...inputs);
  }

  color(path, label, fallback = [1, 1, 1]) {
    const f = this.vec3(path, label, fallback);
    const picker = el("input", { type: "color", value: toHex(this.value(path, fallback)), "aria-label": `${label} colour picker` });
    picker.addEventListener("input", () => {
      const rgb = fromHex(picker.value);
      f.querySelectorAll("input[type=number]").forEach((inp, i) => { inp.value = rgb[i]; });
      this.set(path, rgb);
    });
    f.insertBefore(picker, f.querySelector(".field-error"));
    return f;
  }

  select(path, label, options, { fallback, structural = true, onPick } = {}) {
    const id = `f${uid++}`;
    const current = String(this.value(path, fallback));
    const s = el("select", { id });
    for (const o of options) {
      const [value, text] = Array.isArray(o) ? o : [o, o];
      const opt = el("option", { value }, text);
      if (String(value) === current) opt.selected = true;
      s.append(opt);
    }
    s.addEventListener("change", () => (onPick ? onPick(s.value) : this.set(path, s.value, structural)));
    return this.field(path, label, s);
  }

  checkbox(path, label, fallback = false) {
    const id = `f${uid++}`;
    const box = el("input", { type: "checkbox", id });
    box.checked = Boolean(this.value(path, fallback));
    box.addEventListener("change", () => this.set(path, box.checked));
    return this.field(path, label, box);
  }

  section(title, ...children) {
    return el("fieldset", {}, el("legend", {}, title), ...children);
  }

  // --- the sections ---------------------------------------------------------------

  meshSection() {
    const scene = this.getScene();
    const mesh = scene.mesh || MESH_DEFAULTS.sphere;
    const kind = mesh.asset ? mesh.asset : mesh.primitive || "sphere";
    const options = [["sphere", "sphere"], ["cube", "cube"], ["plane", "plane"], ["torus", "torus"], ["builtin:teapot", "Utah teapot"],
      ...this.assets.meshes.map((m) => [m.id, `uploaded ${m.id.slice(7, 15)}… (${m.faces} faces)`])];
    const pick = this.select(["mesh"], "Mesh", options, {
      fallback: kind,
      onPick: (v) => this.set(["mesh"], MESH_DEFAULTS[v] ? { ...MESH_DEFAULTS[v] } : { asset: v }, true),
    });
    const parts = [pick];
    if (!mesh.asset && (mesh.primitive || "sphere") === "sphere") parts.push(this.integer(["mesh", "subdivisions"], "Subdivisions", { min: 0, max: 7, fallback: 5 }));
    if (mesh.primitive === "plane") parts.push(this.integer(["mesh", "segments"], "Segments", { min: 1, max: 512, fallback: 16 }));
    if (mesh.primitive === "torus") {
      parts.push(this.number(["mesh", "major_radius"], "Major radius", { min: 0, fallback: 0.7 }));
      parts.push(this.number(["mesh", "minor_radius"], "Minor radius", { min: 0, fallback: 0.3 }));
      parts.push(this.integer(["mesh", "major_sections"], "Major sections", { min: 3, max: 1024, fallback: 64 }));
      parts.push(this.integer(["mesh", "minor_sections"], "Minor sections", { min: 3, max: 1024, fallback: 32 }));
    }
    const upload = el("input", { type: "file", id: `f${uid++}`, accept: ".obj,.ply,.stl,.glb" });
    upload.addEventListener("change", () => upload.files[0] && this.onUpload(upload.files[0], "mesh"));
    parts.push(this.field(["mesh", "asset"], "Upload a mesh", upload));
    return this.section("Mesh", ...parts);
  }

  modelSection() {
    return this.section("Model transform (M = T·Rz·Ry·Rx·S)",
      this.vec3(["model", "translate"], "Translate"),
      this.vec3(["model", "rotate_deg"], "Rotate (degrees)"),
      this.vec3(["model", "scale"], "Scale", [1, 1, 1]));
  }

  cameraSection() {
    return this.section("Camera (drag the image to orbit, wheel to zoom)",
      this.vec3(["camera", "eye"], "Eye", [0, 0, 3]),
      this.vec3(["camera", "target"], "Target"),
      this.vec3(["camera", "up"], "Up", [0, 1, 0]),
      this.number(["camera", "fov_y_deg"], "Vertical field of view (°)", { min: 1, max: 179, fallback: 45 }),
      this.number(["camera", "near"], "Near", { min: 0, fallback: 0.1 }),
      this.number(["camera", "far"], "Far", { min: 0, fallback: 100 }));
  }

  materialSection() {
    const lighting = this.value(["lighting"], "blinn_phong");
    const presets = [["", "(custom)"], ...this.materials.map((m) => [m.name, `${m.name} — ${m.source}`])];
    const parts = [
      this.select(["material", "preset"], "Preset", presets, {
        fallback: "",
        onPick: (name) => {
          const m = this.materials.find((x) => x.name === name);
          if (!m) return;
          const mat = this.getScene().material || {};
          Object.assign(mat, { ambient: m.ambient, diffuse: m.diffuse, specular: m.specular, shininess: m.shininess });
          delete mat.preset;
          this.set(["material"], mat, true);
        },
      }),
      this.color(["material", "ambient"], "k_a (ambient)", [0, 0, 0]),
      this.color(["material", "diffuse"], lighting === "ggx" ? "Base colour (k_d)" : "k_d (diffuse)", [0.5, 0.2, 0.7]),
    ];
    if (!["ggx", "cel", "lambert", "unlit"].includes(lighting)) {
      parts.push(this.color(["material", "specular"], "k_s (specular)", [0.7, 0.7, 0.7]));
      parts.push(this.slider(["material", "shininess"], "Shininess n", { min: 0, max: 1000, step: 1, fallback: 200 }));
    }
    if (lighting === "ggx") {
      parts.push(this.slider(["material", "roughness"], "Roughness", { min: 0, max: 1, step: 0.01, fallback: 0.5 }));
      parts.push(this.slider(["material", "metallic"], "Metallic", { min: 0, max: 1, step: 0.01, fallback: 0 }));
      parts.push(this.slider(["material", "reflectance"], "Reflectance", { min: 0, max: 1, step: 0.01, fallback: 0.5 }));
    }
    const images = [["", "none"], ...this.assets.images.map((a) => [a.id, a.id.startsWith("builtin:") ? a.id : `uploaded ${a.id.slice(7, 15)}…`])];
    parts.push(this.select(["material", "diffuse_map"], "Diffuse texture", images, {
      fallback: this.value(["material", "diffuse_map"], ""),
      onPick: (v) => this.set(["material", "diffuse_map"], v || undefined, true),
    }));
    const nm = this.value(["material", "normal_map"], null);
    parts.push(this.select(["material", "normal_map", "texture"], "Normal map", images, {
      fallback: nm ? nm.texture : "",
      onPick: (v) => this.set(["material", "normal_map"], v ? { texture: v, space: "tangent", strength: 1 } : undefined, true),
    }));
    if (nm) {
      parts.push(this.select(["material", "normal_map", "space"], "Normal map space", ["tangent", "object"], { fallback: "tangent", structural: false }));
      parts.push(this.slider(["material", "normal_map", "strength"], "Normal map strength", { min: 0, max: 4, step: 0.05, fallback: 1 }));
    }
    const bm = this.value(["material", "bump_map"], null);
    parts.push(this.select(["material", "bump_map", "texture"], "Bump (height) map", images, {
      fallback: bm ? bm.texture : "",
      onPick: (v) => this.set(["material", "bump_map"], v ? { texture: v, strength: 4 } : undefined, true),
    }));
    if (bm) parts.push(this.slider(["material", "bump_map", "strength"], "Bump strength (texels)", { min: 0, max: 32, step: 0.5, fallback: 4 }));
    const upload = el("input", { type: "file", id: `f${uid++}`, accept: ".png,.jpg,.jpeg" });
    upload.addEventListener("change", () => upload.files[0] && this.onUpload(upload.files[0], "image"));
    parts.push(this.field(["material", "upload"], "Upload a texture", upload));
    return this.section("Material", ...parts);
  }

  lightSection(light, i) {
    const base = ["lights", i];
    const type = light.type;
    const parts = [
      this.select([...base, "type"], "Type", ["directional", "point", "spot"], {
        fallback: type,
        onPick: (t) => {
          const lights = this.getScene().lights;
          lights[i] = JSON.parse(JSON.stringify(LIGHT_DEFAULTS[t]));
          this.onChange(true);
        },
      }),
    ];
    const d = LIGHT_DEFAULTS[type];
    if (type !== "directional") parts.push(this.vec3([...base, "position"], "Position", d.position));
    if (type !== "point") parts.push(this.vec3([...base, "direction"], type === "spot" ? "Direction (cone axis D)" : "Direction (travels)", d.direction));
    if (type === "spot") {
      parts.push(this.slider([...base, "cutoff_deg"], "Cutoff (half-angle, °)", { min: 0.5, max: 90, step: 0.5, fallback: 30 }));
      parts.push(this.slider([...base, "exponent"], "Spot exponent", { min: 0, max: 128, step: 0.5, fallback: 1 }));
    }
    parts.push(this.color([...base, "ambient"], "I_a (ambient)", d.ambient));
    parts.push(this.color([...base, "diffuse"], "I_d (diffuse)", d.diffuse));
    parts.push(this.color([...base, "specular"], "I_s (specular)", d.specular));
    if (type !== "directional") {
      parts.push(this.number([...base, "attenuation", "constant"], "c1 (constant)", { min: 0, fallback: 1 }));
      parts.push(this.number([...base, "attenuation", "linear"], "c2 (linear)", { min: 0, fallback: 0 }));
      parts.push(this.number([...base, "attenuation", "quadratic"], "c3 (quadratic)", { min: 0, fallback: 0 }));
      parts.push(el("canvas", { class: "plot attenuation-plot", width: 220, height: 90, role: "img", "aria-label": "f_a(d) for this light", dataset: { light: i } }));
    }
    if (type === "spot") parts.push(el("canvas", { class: "plot spot-plot", width: 220, height: 90, role: "img", "aria-label": "spot falloff across the cone", dataset: { light: i } }));
    const remove = el("button", { type: "button", class: "remove-light" }, `Remove light ${i + 1}`);
    remove.addEventListener("click", () => { this.getScene().lights.splice(i, 1); this.onChange(true); });
    parts.push(remove);
    return this.section(`Light ${i + 1}: ${type}`, ...parts);
  }

  lightsSection() {
    const lights = this.getScene().lights || (this.getScene().lights = []);
    const add = el("button", { type: "button", id: "add-light" }, "Add a light");
    const kind = el("select", { id: "add-light-type", "aria-label": "Type of the light to add" },
      el("option", { value: "point" }, "point"), el("option", { value: "directional" }, "directional"), el("option", { value: "spot" }, "spot"));
    add.disabled = lights.length >= 8;
    add.addEventListener("click", () => {
      lights.push(JSON.parse(JSON.stringify(LIGHT_DEFAULTS[kind.value])));
      this.onChange(true);
    });
    return this.section(`Lights (${lights.length} of at most 8)`, ...lights.map((l, i) => this.lightSection(l, i)),
      el("div", { class: "field", dataset: { loc: "lights" } }, kind, add, el("span", { class: "field-error", role: "alert" })));
  }

  variantSection() {
    const lighting = this.value(["lighting"], "blinn_phong");
    const parts = [
      this.select(["shading"], "Shading", SHADINGS, { fallback: "phong" }),
      this.select(["lighting"], "Lighting model", LIGHTING_MODELS, {
        fallback: "blinn_phong",
        onPick: (v) => {
          const scene = this.getScene();
          scene.lighting = v;
          if (v !== "cel") delete scene.cel;
          this.onChange(true);
        },
      }),
      this.select(["space"], "Lighting space", ["eye", "world"], { fallback: "eye", structural: false }),
      this.integer(["width"], "Width (px)", { min: 1, max: 4096, fallback: 512 }),
      this.integer(["height"], "Height (px)", { min: 1, max: 4096, fallback: 512 }),
      this.select(["msaa"], "MSAA samples", ["0", "2", "4", "8"], { fallback: 4, onPick: (v) => this.set(["msaa"], Number(v)) }),
      this.color(["background"], "Background", [0.1, 0.1, 0.1]),
    ];
    if (lighting === "cel") {
      parts.push(this.integer(["cel", "bands"], "Cel bands (empty: the lecture's four reds)", { min: 1, max: 256, fallback: "" }));
      parts.push(this.number(["cel", "exponent"], "Cel exponent", { min: 0, fallback: 5 }));
      parts.push(this.checkbox(["cel", "gradient"], "Gradient enhancement (tc·0.8 + 0.2)", true));
      parts.push(this.number(["cel", "outline", "width_px"], "Outline width (px, 0: none)", { min: 0, max: 64, fallback: 0 }));
      parts.push(this.color(["cel", "outline", "color"], "Outline colour", [0, 0, 0]));
    }
    return this.section("Variant and image", ...parts);
  }

  environmentSection() {
    const env = this.value(["environment"], null);
    const cubes = [["", "none"], ...this.assets.cubemaps.map((a) => [a.id, a.id])];
    const parts = [this.select(["environment", "cubemap"], "Cubemap", cubes, {
      fallback: env ? env.cubemap : "",
      onPick: (v) => this.set(["environment"], v ? { cubemap: v, skybox: true } : undefined, true),
    })];
    if (env) {
      parts.push(this.checkbox(["environment", "skybox"], "Draw the skybox", true));
      parts.push(this.slider(["environment", "reflect", "strength"], "Mirror reflection strength", { min: 0, max: 1, step: 0.01, fallback: 0 }));
      parts.push(this.color(["environment", "reflect", "tint"], "Reflection tint (the lecture's gold: 0.95 0.80 0.45)", [1, 1, 1]));
    }
    return this.section("Environment", ...parts);
  }

  render() {
    this.container.replaceChildren(this.meshSection(), this.modelSection(), this.cameraSection(), this.materialSection(),
      this.lightsSection(), this.variantSection(), this.environmentSection());
    this.drawPlots();
  }

  drawPlots() {
    const lights = this.getScene().lights || [];
    this.container.querySelectorAll(".attenuation-plot").forEach((c) => {
      const l = lights[Number(c.dataset.light)];
      if (l) plotAttenuation(c, l.attenuation || {});
    });
    this.container.querySelectorAll(".spot-plot").forEach((c) => {
      const l = lights[Number(c.dataset.light)];
      if (l) plotSpot(c, l.cutoff_deg ?? 30, l.exponent ?? 1);
    });
  }

  // Errors beside the control at fault: the longest data-loc that prefixes the error's loc.
  showError(loc, message) {
    this.clearErrors();
    const key = locKey(loc || []);
    let best = null;
    for (const f of this.container.querySelectorAll(".field")) {
      const l = f.dataset.loc;
      if ((key === l || key.startsWith(`${l}.`)) && (!best || l.length > best.dataset.loc.length)) best = f;
    }
    if (!best) return false;
    best.querySelector(".field-error").textContent = message;
    best.querySelectorAll("input, select").forEach((i) => i.setAttribute("aria-invalid", "true"));
    return true;
  }

  clearErrors() {
    this.container.querySelectorAll(".field-error").forEach((e) => { e.textContent = ""; });
    this.container.querySelectorAll("[aria-invalid]").forEach((e) => e.removeAttribute("aria-invalid"));
  }
}
