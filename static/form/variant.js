// The form's sections for how the image is made: the variant (shading, lighting model,
// space, size, MSAA, background, cel's parameters) and the output transform.

import { el } from "./widgets.js";

export function variantSection(f) {
  const lighting = f.value(["lighting"]);
  const parts = [
    f.select(["shading"], "Shading", null),
    f.select(["lighting"], "Lighting model", null, {
      onPick: (v) => {
        const scene = f.getScene();
        scene.lighting = v;
        if (v !== "cel") delete scene.cel;
        // One mechanism: the server's documented default (docs/models.md, "Default
        // intensities"); the playground changes no colour.
        const unset = (scene.lights || []).filter((l) => !l.diffuse || !l.specular).length;
        f.note = f.schema.isPhysical(v)
          ? `${v} reads a light's colour as a radiant intensity (W/sr; a directional light's as irradiance, W/m²) falling off as 1/d². ` +
            (unset ? `A light that leaves its colours unset gets the server's default, π/f_a(d) (π·d² under the inverse square, π for a directional light), so the object receives E = π: the lecture's image.` : "")
          : "";
        f.onChange(true, { path: ["lighting"] });
      },
    }),
    f.select(["space"], "Lighting space", null, { structural: false }),
    f.integer(["width"], "Width (px)", { max: 4096 }),
    f.integer(["height"], "Height (px)", { max: 4096 }),
    f.select(["msaa"], "MSAA samples", null, { onPick: (v) => f.set(["msaa"], Number(v)) }),
    f.color(["background"], "Background"),
  ];
  if (lighting === "cel") {
    parts.push(f.integer(["cel", "bands"], "Cel bands (empty: the lecture's four reds)", { fallback: "" }));
    parts.push(f.number(["cel", "exponent"], "Cel exponent", { fallback: f.schema.defaults("Cel").exponent }));
    parts.push(f.checkbox(["cel", "gradient"], "Gradient enhancement (tc·0.8 + 0.2)", f.schema.defaults("Cel").gradient));
    parts.push(f.number(["cel", "outline", "width_px"], "Outline width (px, 0: none)", { min: 0, max: 64, fallback: 0 }));
    parts.push(f.color(["cel", "outline", "color"], "Outline colour", f.schema.defaults("Outline").color));
  }
  return f.section("Variant and image", ...parts);
}

// The output transform (docs/scene.md, "Output"): exposure in stops and the display curve,
// both from the schema (its range, its enum and defaults).
export function outputSection(f) {
  const d = f.schema.defaults("Output");
  return f.section("Output (exposure and display transform)",
    f.slider(["output", "exposure"], "Exposure (stops: radiance × 2^exposure)", { min: -8, max: 8, step: 0.1, fallback: d.exposure }),
    f.select(["output", "transform"], "Display transform", null, { fallback: d.transform, structural: false }),
    el("p", { class: "output-note" }, "none: linear and clamped (SCENE.md); srgb: the sRGB encoding; aces: Narkowicz's ACES filmic fit, then sRGB. The background colour is written as it is."));
}
