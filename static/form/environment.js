// The form's environment section: a cubemap, the skybox, and the reflection (with GGX,
// image-based lighting) it gives.

import { assetLabel } from "./widgets.js";

export function environmentSection(f) {
  const env = f.value(["environment"], null);
  const cubes = [["", "none"], ...f.assets.cubemaps.map((a) => [a.id, assetLabel(a)])];
  const parts = [f.select(["environment", "cubemap"], "Cubemap", cubes, {
    fallback: env ? env.cubemap : "",
    onPick: (v) => f.set(["environment"], v ? f.schema.defaults("Environment", { cubemap: v }) : undefined, true),
  })];
  if (env) {
    parts.push(f.checkbox(["environment", "skybox"], "Draw the skybox"));
    // With GGX the reflection is image-based lighting: the environment lights the surface
    // through the material's roughness and Fresnel; strength and tint scale that light.
    const ggx = f.value(["lighting"]) === "ggx";
    parts.push(f.slider(["environment", "reflect", "strength"], ggx ? "Environment light strength (image-based lighting)" : "Mirror reflection strength", { min: 0, max: 1, step: 0.01, fallback: 0 }));
    parts.push(f.color(["environment", "reflect", "tint"], ggx ? "Environment light tint" : "Reflection tint (the lecture's gold: 0.95 0.80 0.45)", f.schema.defaults("Reflect").tint));
  }
  return f.section({ title: "Environment (cubemap, skybox, reflection)", advanced: true, key: "environment" }, ...parts);
}
