// The form's material section: a preset, the lecture's k_a, k_d, k_s and n (or GGX's
// parameters), and the maps (diffuse texture, normal map, bump map) with an upload.

import { assetLabel, el } from "./widgets.js";
import { logSlider } from "./log-slider.js";

export function materialSection(f) {
  const lighting = f.value(["lighting"]);
  const material = f.getScene().material || {};
  // The menu shows the preset the material still equals (or names), else "(custom)".
  const same = (a, b) => a && b && a.length === b.length && a.every((x, i) => Math.abs(x - b[i]) < 1e-9);
  const matching = material.preset || (f.materials.find((m) => same(m.ambient, material.ambient) && same(m.diffuse, material.diffuse)
    && same(m.specular, material.specular) && m.shininess === material.shininess) || {}).name || "";
  const presets = [["", "(custom)"], ...f.materials.map((m) => [m.name, m.name])];
  const presetField = f.select(["material", "preset"], "Preset", presets, {
    fallback: matching,
    cls: "preset",
    onPick: (name) => {
      const m = f.materials.find((x) => x.name === name);
      if (!m) return;
      const mat = f.getScene().material || {};
      Object.assign(mat, { ambient: m.ambient, diffuse: m.diffuse, specular: m.specular, shininess: m.shininess });
      delete mat.preset;
      f.set(["material"], mat, true);
    },
  });
  presetField.querySelector("select").value = matching;
  const source = (f.materials.find((m) => m.name === matching) || {}).source;
  if (source) presetField.insertBefore(el("span", { class: "preset-source" }, source), presetField.querySelector(".field-error"));
  const parts = [
    presetField,
    f.color(["material", "ambient"], "k_a (ambient)"),
    f.color(["material", "diffuse"], lighting === "ggx" ? "Base colour (k_d)" : "k_d (diffuse)"),
  ];
  if (!["ggx", "cel", "lambert", "unlit"].includes(lighting)) {
    parts.push(f.color(["material", "specular"], "k_s (specular)"));
    // On a log track: 1–100, where the lecture's highlights are, take two thirds of it.
    parts.push(logSlider(f, ["material", "shininess"], "Shininess n", { max: 1000 }));
  }
  if (lighting === "ggx") {
    parts.push(f.slider(["material", "roughness"], "Roughness", { min: 0, max: 1, step: 0.01 }));
    parts.push(f.slider(["material", "metallic"], "Metallic", { min: 0, max: 1, step: 0.01 }));
    parts.push(f.slider(["material", "reflectance"], "Reflectance", { min: 0, max: 1, step: 0.01 }));
  }
  const images = [["", "none"], ...f.assets.images.map((a) => [a.id, assetLabel(a)])];
  parts.push(f.select(["material", "diffuse_map"], "Diffuse texture", images, {
    fallback: f.value(["material", "diffuse_map"], ""),
    onPick: (v) => f.set(["material", "diffuse_map"], v || undefined, true),
  }));
  // A scene has a normal map or a bump map, not both: picking one takes the other away.
  const pickMap = (key, value) => {
    const mat = { ...(f.getScene().material || {}) };
    if (value === undefined) delete mat[key];
    else {
      mat[key] = value;
      delete mat[key === "normal_map" ? "bump_map" : "normal_map"];
    }
    f.set(["material"], mat, true);
  };
  const nm = f.value(["material", "normal_map"], null);
  parts.push(f.select(["material", "normal_map", "texture"], "Normal map", images, {
    fallback: nm ? nm.texture : "",
    onPick: (v) => pickMap("normal_map", v ? f.schema.defaults("NormalMap", { texture: v }) : undefined),
  }));
  if (nm) {
    parts.push(f.select(["material", "normal_map", "space"], "Normal map space", null, { structural: false }));
    parts.push(f.slider(["material", "normal_map", "strength"], "Normal map strength", { min: 0, max: 4, step: 0.05 }));
  }
  const bm = f.value(["material", "bump_map"], null);
  parts.push(f.select(["material", "bump_map", "texture"], "Bump (height) map", images, {
    fallback: bm ? bm.texture : "",
    onPick: (v) => pickMap("bump_map", v ? f.schema.defaults("BumpMap", { texture: v }) : undefined),
  }));
  if (bm) parts.push(f.slider(["material", "bump_map", "strength"], "Bump strength (texels)", { min: 0, max: 32, step: 0.5 }));
  parts.push(f.upload(["material", "upload"], "Upload a texture", ".png,.jpg,.jpeg", "image"));
  return f.section("Material", ...parts);
}
