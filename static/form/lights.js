// The form's lights: one section per light (its type's fields, colours, falloff and
// attenuation, with plots of f_a(d) and of the spot's cone), and the list with "Add a light".

import { setPath } from "../scene-path.js";
import { plotAttenuation, plotSpot } from "../plots.js";
import { el } from "./widgets.js";
import { attenuationLaw, clampsAttenuation, defaultIntensity, distance, effectiveAttenuation, objectCentre, sig } from "./physics.js";

export function lightsSection(f) {
  const lights = f.getScene().lights || (f.getScene().lights = []);
  const add = el("button", { type: "button", id: "add-light" }, "Add a light");
  const kind = el("select", { id: "add-light-type", "aria-label": "Type of the light to add" },
    ...["point", ...f.schema.lightTypes().filter((t) => t !== "point")].map((t) => el("option", { value: t }, t)));
  const max = f.schema.json.properties.lights.maxItems ?? 8;
  add.disabled = lights.length >= max;
  add.addEventListener("click", () => {
    lights.push(newLight(f.schema, kind.value));
    f.onChange(true, { path: ["lights"] });
  });
  return f.section(`Lights (${lights.length} of at most ${max})`,
    el("p", { id: "lights-note", role: "status" }, f.note),
    ...lights.map((l, i) => lightSection(f, l, i)),
    el("div", { class: "field", dataset: { loc: "lights" } }, kind, add, el("span", { class: "field-error", role: "alert" })));
}

function lightSection(f, light, i) {
  const base = ["lights", i];
  const type = light.type;
  const lighting = f.value(["lighting"]);
  const physical = f.schema.isPhysical(lighting);
  const parts = [
    f.select([...base, "type"], "Type", f.schema.lightTypes(), {
      fallback: type,
      onPick: (t) => {
        f.getScene().lights[i] = newLight(f.schema, t);
        f.onChange(true, { path: [...base, "type"] });
      },
    }),
  ];
  if (type !== "directional") parts.push(f.vec3([...base, "position"], "Position"));
  if (type !== "point") parts.push(f.vec3([...base, "direction"], type === "spot" ? "Direction (cone axis D)" : "Direction (travels)"));
  if (type === "spot") {
    parts.push(f.slider([...base, "cutoff_deg"], "Cutoff (half-angle, °)", { min: 0.5, max: 90, step: 0.5 }));
    parts.push(f.slider([...base, "exponent"], "Spot exponent", { min: 0, max: 128, step: 0.5 }));
  }
  const unit = physical ? (type === "directional" ? " (irradiance E, W/m²)" : " (intensity I, W/sr)") : "";
  parts.push(f.color([...base, "ambient"], "I_a (ambient)"));
  // Under a physically based model an unset colour is the server's default intensity: shown
  // as such (the value the server applies), written only when the user edits it.
  const intensity = physical ? defaultIntensity(light, f.getScene(), f.schema) : null;
  const shown = intensity != null ? [intensity, intensity, intensity].map(sig) : undefined;
  parts.push(f.color([...base, "diffuse"], `I_d (diffuse)${unit}`, light.diffuse ? undefined : shown));
  parts.push(f.color([...base, "specular"], `I_s (specular)${unit}`, light.specular ? undefined : shown));
  if (physical && (!light.diffuse || !light.specular)) {
    const formula = type === "directional" ? "E = π" : "π / f_a(d), so that the object receives E = π";
    parts.push(el("p", { class: "intensity-origin", dataset: { light: i } },
      `Unset colours: the server's default, ${sig(intensity)} (${formula}; docs/models.md).`));
  }
  if (type !== "directional") parts.push(...falloffFields(f, light, i));
  if (type !== "directional" && !(light.falloff && light.falloff.form !== "lecture")) {
    // What the server applies, not what the light happens to spell out.
    const att = effectiveAttenuation(light, lighting, f.schema);
    // One constant edited writes all three (what the form shows), and names the one edited.
    const write = (key) => (v) => {
      setPath(f.getScene(), [...base, "attenuation"], { ...effectiveAttenuation(f.getScene().lights[i], lighting, f.schema), [key]: v });
      f.onChange(false, { path: [...base, "attenuation", key] });
    };
    const origin = light.attenuation ? "this light's own"
      : physical ? `${attenuationLaw(f.schema.physicalDefaultAttenuation())}: ${lighting}'s default for a light that sets none` : "the default";
    parts.push(el("p", { class: "attenuation-origin", dataset: { light: i } }, `Attenuation: ${origin}`));
    parts.push(f.number([...base, "attenuation", "constant"], "c1 (constant)", { fallback: att.constant, write: write("constant") }));
    parts.push(f.number([...base, "attenuation", "linear"], "c2 (linear)", { fallback: att.linear, write: write("linear") }));
    parts.push(f.number([...base, "attenuation", "quadratic"], "c3 (quadratic)", { fallback: att.quadratic, write: write("quadratic") }));
  }
  if (type !== "directional") {
    parts.push(el("canvas", { class: "plot attenuation-plot", width: 260, height: 110, role: "img", "aria-label": "f_a(d) for this light, log distance axis", dataset: { light: i } }));
  }
  if (type === "spot") parts.push(el("canvas", { class: "plot spot-plot", width: 260, height: 110, role: "img", "aria-label": "spot falloff across the cone", dataset: { light: i } }));
  const remove = el("button", { type: "button", class: "remove-light" }, `Remove light ${i + 1}`);
  remove.addEventListener("click", () => { f.getScene().lights.splice(i, 1); f.onChange(true, { path: ["lights"] }); });
  parts.push(remove);
  return f.section(`Light ${i + 1}: ${type}`, ...parts);
}

// The falloff forms of a point or spot light, from the schema's tagged union (lecture,
// windowed, decay), and the fields of the one the light uses.  The lecture's form is no
// falloff field at all: the light's attenuation constants.
function falloffForms(f, path) {
  return f.schema.branches(f.schema.node(path, f.getScene())).filter((b) => b.properties && b.properties.form);
}

function falloffFields(f, light, i) {
  const base = ["lights", i];
  const forms = falloffForms(f, [...base, "falloff"]);
  if (!forms.length) return [];
  const form = (light.falloff && light.falloff.form) || "lecture";
  const centre = objectCentre(f.getScene());
  const parts = [f.select([...base, "falloff", "form"], "Falloff", forms.map((b) => b.properties.form.const), {
    fallback: form,
    onPick: (v) => {
      const l = f.getScene().lights[i];
      if (v === "lecture") delete l.falloff;
      else {
        const branch = forms.find((b) => b.properties.form.const === v);
        l.falloff = f.schema.defaults(branch);
        // A windowed light needs its range: twice its distance to the object to begin with.
        if (branch.required && branch.required.includes("range") && l.falloff.range === undefined) {
          l.falloff.range = sig(2 * distance(l.position || f.schema.lightDefaults(l.type).position, centre) || 10);
        }
        delete l.attenuation; // the form replaces the lecture's constants
      }
      f.onChange(true, { path: [...base, "falloff"] });
    },
  })];
  const branch = forms.find((b) => b.properties.form.const === form);
  for (const [key, p] of Object.entries((branch && branch.properties) || {})) {
    if (key === "form") continue;
    parts.push(f.number([...base, "falloff", key], `${key}${p.description ? ` (${p.description})` : ""}`));
  }
  return parts;
}

// A light of a type with the schema's defaults for position and direction (the rest left
// to the server: under a physically based model, its default intensity).
function newLight(schema, type) {
  const d = schema.lightDefaults(type);
  const light = { type };
  for (const k of ["position", "direction", "cutoff_deg", "exponent"]) if (k in d) light[k] = d[k];
  return light;
}

// The lights' plots, redrawn for the scene as it is (cheaper than rebuilding the form).
export function drawLightPlots(f) {
  const scene = f.getScene();
  const lights = scene.lights || [];
  const lighting = f.value(["lighting"]);
  const centre = objectCentre(scene);
  f.container.querySelectorAll(".attenuation-plot").forEach((c) => {
    const l = lights[Number(c.dataset.light)];
    if (l && l.position) plotAttenuation(c, effectiveAttenuation(l, lighting, f.schema), distance(l.position, centre), clampsAttenuation(scene, f.schema));
  });
  f.container.querySelectorAll(".spot-plot").forEach((c) => {
    const l = lights[Number(c.dataset.light)];
    if (!l) return;
    const d = f.schema.lightDefaults("spot");
    // The angle from the cone's axis to the object, where the light meets it.
    const axis = l.direction || d.direction, pos = l.position || d.position;
    const to = centre.map((x, k) => x - pos[k]);
    const cos = (axis[0] * to[0] + axis[1] * to[1] + axis[2] * to[2]) / (Math.hypot(...axis) * Math.hypot(...to) || 1);
    plotSpot(c, l.cutoff_deg ?? d.cutoff_deg, l.exponent ?? d.exponent, (Math.acos(Math.max(-1, Math.min(1, cos))) * 180) / Math.PI);
  });
}
