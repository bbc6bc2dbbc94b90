// The form's lights: one section per light (its type's fields, colours, falloff and
// attenuation, with plots of f_a(d) and of the spot's cone), and the list with "Add a light".

import { setPath } from "../scene-path.js";
import { attenuationAt, plotAttenuation, plotSpot } from "../plots.js";
import { STARTING_LIGHTS } from "../schema.js";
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
    el("p", { class: "starting-note" }, startingNote(f.schema)),
    ...lights.map((l, i) => lightSection(f, l, i)),
    el("div", { class: "field", dataset: { loc: "lights" } }, kind, add, el("span", { class: "field-error", role: "alert" })));
}

// Where the playground's starting lights differ from the contract's default (SCENE.md), the
// page says so: a request that sets no lights gets the service's own.
function startingNote(schema) {
  const [point, spot] = STARTING_LIGHTS;
  const own = schema.lightDefaults("point").position;
  return `The playground starts with a point light at (${point.position.join(", ")}), ${sig(Math.hypot(...point.position)).toFixed(1)} units from the sphere, ` +
    `and a spot aimed at it whose ${spot.cutoff_deg}° cone lights part of it; the service's own default light (a request that sets no lights) is one point light at (${own.join(", ")}).`;
}

// What the attenuation caption says: where (c1, c2, c3) come from, the law, and f_a where the
// light meets the object.  Redrawn with the plots, so that it follows every edit.
function attenuationCaption(light, scene, schema) {
  const lighting = scene.lighting ?? schema.default(["lighting"]);
  const att = effectiveAttenuation(light, lighting, schema);
  const law = attenuationLaw(att);
  const origin = light.attenuation ? `this light's own, ${law}`
    : schema.isPhysical(lighting) ? `${law}: ${lighting}'s default for a light that sets none` : `the default, ${law}`;
  const d = light.position ? distance(light.position, objectCentre(scene)) : 0;
  const at = d > 0 ? `; at the object (d = ${sig(d)}), f_a = ${sig(attenuationAt(att, d, clampsAttenuation(scene, schema)))}` : "";
  return `Attenuation: ${origin}${at}`;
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
        // What still means something for the new type is kept (convertLight, below).
        const scene = f.getScene();
        scene.lights[i] = convertLight(scene.lights[i], t, scene, f.schema);
        f.onChange(true, { path: [...base, "type"] });
      },
    }),
  ];
  if (type !== "directional") parts.push(positionSliders(f, [...base, "position"], "Position"));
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
    parts.push(el("p", { class: "attenuation-origin", dataset: { light: i } }, attenuationCaption(light, f.getScene(), f.schema)));
    parts.push(f.number([...base, "attenuation", "constant"], "c1 (constant)", { fallback: att.constant, write: write("constant") }));
    parts.push(f.number([...base, "attenuation", "linear"], "c2 (linear)", { fallback: att.linear, write: write("linear") }));
    parts.push(f.number([...base, "attenuation", "quadratic"], "c3 (quadratic)", { fallback: att.quadratic, write: write("quadratic") }));
  }
  if (type !== "directional") {
    parts.push(el("canvas", { class: "plot attenuation-plot", width: 260, height: 110, role: "img", "aria-label": "f_a(d) for this light over distance", dataset: { light: i } }));
  }
  if (type === "spot") parts.push(el("canvas", { class: "plot spot-plot", width: 260, height: 110, role: "img", "aria-label": "spot falloff across the cone", dataset: { light: i } }));
  // The plots in a row of their own and the button on the next, clear of their tick labels.
  const plots = parts.filter((p) => p.tagName === "CANVAS");
  if (plots.length) parts.splice(parts.indexOf(plots[0]), plots.length, el("div", { class: "light-plots" }, ...plots));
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

// The lights' plots and captions, redrawn for the scene as it is (cheaper than rebuilding the form).
export function drawLightPlots(f) {
  const scene = f.getScene();
  const lights = scene.lights || [];
  const lighting = f.value(["lighting"]);
  const centre = objectCentre(scene);
  f.container.querySelectorAll(".attenuation-origin").forEach((p) => {
    const l = lights[Number(p.dataset.light)];
    if (l) p.textContent = attenuationCaption(l, scene, f.schema);
  });
  // The position's ranges and boxes follow a move made elsewhere (the handle in the image, the
  // JSON, undo), the control in the user's hand left alone.
  f.container.querySelectorAll(".position-field").forEach((field) => {
    const l = lights[Number(field.dataset.loc.split(".")[1])];
    if (!l || !l.position) return;
    field.querySelectorAll(".position-axis").forEach((row, k) => {
      for (const input of row.querySelectorAll("input")) if (input !== document.activeElement) input.value = l.position[k];
    });
  });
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

// A light switched to another type keeps what still means something there: its colours
// always; between point and spot its position, attenuation and falloff, a spot gaining a cone
// aimed at the object (the schema's cutoff and exponent); to a directional light its position
// becomes the direction from there to the object, and back, a position up that direction, one
// unit farther from the object than the camera (near enough for attenuation to show).
export function convertLight(old, type, scene, schema) {
  const light = { type };
  for (const k of ["ambient", "diffuse", "specular"]) if (old[k]) light[k] = [...old[k]];
  const d = schema.lightDefaults(type), centre = objectCentre(scene);
  const unit = (v) => { const n = Math.hypot(...v) || 1; return v.map((x) => sig(x / n)); };
  if (old.type === "directional") {
    const travels = unit(old.direction || schema.lightDefaults("directional").direction);
    const eye = (scene.camera && scene.camera.eye) || schema.default(["camera", "eye"], scene) || [0, 0, 3];
    const r = distance(eye, centre) + 1;
    if (type === "directional") light.direction = travels;
    else light.position = centre.map((c, k) => sig(c - travels[k] * r));
    if (type === "spot") light.direction = travels;
  } else {
    const position = old.position || schema.lightDefaults(old.type).position;
    // A light at the object's centre points nowhere in particular: the type's default direction.
    const away = centre.map((c, k) => c - position[k]);
    const toObject = Math.hypot(...away) > 0 ? unit(away) : [...(d.direction || schema.lightDefaults("directional").direction)];
    if (type === "directional") light.direction = toObject;
    else {
      light.position = [...position];
      for (const k of ["attenuation", "falloff"]) if (old[k]) light[k] = structuredClone(old[k]);
      if (type === "spot") light.direction = toObject;
    }
  }
  if (type === "spot") for (const k of ["cutoff_deg", "exponent"]) if (d[k] !== undefined) light[k] = d[k];
  return light;
}

// The position: for each axis a range to drag (centred on the object, spanning 1.5 times the
// farther of the light and the camera from it, at least ±5) beside its number box.  The span
// is fixed when the form is built, so it stays put while dragging.
function positionSliders(f, path, label) {
  const centre = objectCentre(f.getScene());
  const position = f.value(path) || [0, 0, 0];
  const eye = f.value(["camera", "eye"]) || [0, 0, 3];
  const half = Math.ceil(Math.max(5, 1.5 * Math.max(distance(position, centre), distance(eye, centre))));
  const step = 10 ** Math.floor(Math.log10(half / 50));
  const field = f.vec3(path, label);
  field.classList.add("position-field");
  const rows = el("span", { class: "position-axes" });
  field.querySelectorAll("input[type=number]").forEach((box, k) => {
    const axis = "xyz"[k];
    const range = el("input", { type: "range", min: sig(centre[k] - half), max: sig(centre[k] + half), step, value: position[k], "aria-label": `${label} ${axis} (slider)` });
    range.addEventListener("input", () => {
      box.value = range.value;
      const v = [...(f.value(path) || [0, 0, 0])];
      v[k] = Number(range.value);
      f.set(path, v, false, true);
    });
    box.addEventListener("input", () => { if (box.value !== "" && !Number.isNaN(Number(box.value))) range.value = box.value; });
    rows.append(el("span", { class: "position-axis" }, el("span", { class: "axis-name", "aria-hidden": "true" }, axis), range, box));
  });
  field.insertBefore(rows, field.querySelector(".field-error"));
  return field;
}
