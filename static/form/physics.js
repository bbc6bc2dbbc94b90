// What the server does to a light, computed again only to show it in the form: the
// attenuation it applies and the default intensity of a physically based model's light.
// What the server owns (which models are physically based, their default attenuation, the
// conventions' defaults) comes from the schema (GET /v1/schema, its "x-shadeplay" block).

import { attenuationAt } from "../plots.js";

export const sig = (x) => Number(x.toPrecision(4));
export const distance = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

// Where a light meets the object: the model's translation.
export const objectCentre = (scene) => (scene.model && scene.model.translate) || [0, 0, 0];

// The attenuation the server applies to a point or spot light: its falloff form when it gives
// a windowed or decay one, else (c1, c2, c3): its own, the physically based models' default
// (the inverse square) with such a model, else the schema's default.
export function effectiveAttenuation(light, lighting, schema) {
  if (light.falloff && light.falloff.form && light.falloff.form !== "lecture") return { ...light.falloff };
  const base = schema.defaults("Attenuation");
  if (light.attenuation) return { ...base, ...light.attenuation };
  return schema.isPhysical(lighting) ? schema.physicalDefaultAttenuation() : base;
}

// Whether f_a is clamped to 1 in this scene (its conventions, else the server's default).
export const clampsAttenuation = (scene, schema) => schema.conventions(scene).clamp_attenuation !== false;

// The colour the server gives a physically based model's light that leaves diffuse or specular
// unset (docs/models.md, "Default intensities"): I = π / f(d) W/sr, d from the light to the
// object's centre, so that the object receives E = π; a directional light's E = π W/m².  The
// service computes it; this is the same formula, for showing the value in the form.
export function defaultIntensity(light, scene, schema) {
  if (light.type === "directional") return Math.PI;
  const position = light.position || schema.lightDefaults(light.type).position;
  const f = attenuationAt(effectiveAttenuation(light, scene.lighting, schema), distance(position, objectCentre(scene)), clampsAttenuation(scene, schema));
  return f > 0 ? Math.PI / Math.max(f, 1e-20) : Math.PI;
}

// The law that (c1, c2, c3) stand for, in words: "the inverse square" for (0, 0, 1).
export function attenuationLaw({ constant, linear, quadratic }) {
  if (constant === 0 && linear === 0 && quadratic === 1) return "the inverse square";
  return `1 / (${constant} + ${linear}·d + ${quadratic}·d²)`;
}
