// The form's sections for how the image is made: shading and the lighting model (with cel's
// parameters, and the lighting space collapsed), the image's size and quality, and the output
// transform; the last two collapsed, left for later by a first-timer.

import { el } from "./widgets.js";

export function shadingSection(f) {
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
  ];
  if (lighting === "cel") {
    parts.push(f.line(celNote, "cel-note"));
    parts.push(f.integer(["cel", "bands"], "Cel bands (empty: the lecture's four reds)", { fallback: "" }));
    parts.push(f.number(["cel", "exponent"], "Cel exponent", { fallback: f.schema.defaults("Cel").exponent }));
    parts.push(f.checkbox(["cel", "gradient"], "Gradient enhancement (tc·0.8 + 0.2)", f.schema.defaults("Cel").gradient));
    parts.push(f.number(["cel", "outline", "width_px"], "Outline width (px, 0: none)", { min: 0, max: 64, fallback: 0 }));
    parts.push(f.color(["cel", "outline", "color"], "Outline colour", f.schema.defaults("Outline").color));
  }
  parts.push(f.section({ title: "Lighting space", advanced: true, key: "space" },
    f.select(["space"], "Lighting space", null, { structural: false })));
  return f.section("Shading and lighting model", ...parts);
}

// Where cel's colours come from (docs/models.md, "cel"; the server's reflection_cel chunk):
// a table indexed by tc = (N·L)^exponent, by default the lecture's four reds whatever the
// material, or with bands n the material's k_d scaled by (i + 1)/n (i/n with quantize "floor").
function celNote(f) {
  const cel = f.value(["cel"], null) || {};
  const kd = (f.value(["material", "diffuse"]) || []).map((x) => Number(x.toPrecision(3))).join(", ");
  const colours = cel.table ? `this scene's own table of ${cel.table.length} colours (cel.table in the JSON); the material's k_d is not used`
    : cel.bands && cel.quantize === "floor" ? `${cel.bands} bands of the material's k_d (${kd}): band i is k_d·i/${cel.bands} (quantize "floor", the GLSL Cookbook's toon), so the first band is black`
    : cel.bands ? `${cel.bands} bands of the material's k_d (${kd}): band i is k_d·(i + 1)/${cel.bands}, so the brightest band is k_d itself`
      : "the lecture's four reds, (0.267, 0, 0), (0.533, 0, 0), (0.8, 0, 0) and (1, 0, 0), whatever the material's k_d " +
        "(so changing k_d changes nothing); give a number of bands to shade in k_d instead: band i of n is k_d·(i + 1)/n";
  const gradient = (cel.gradient ?? f.schema.defaults("Cel").gradient) ? ", times tc·0.8 + 0.2 (the gradient)" : "";
  return `Cel's colours: ${colours}. tc = (N·L)^exponent picks the band${gradient}, times the light's I_d, plus k_a·I_a; k_s and n are not used.`;
}

// The image's size and what its edges and pixels cost (a render's quality).
export function qualitySection(f) {
  return f.section({ title: "Quality and image size (width, height, MSAA, background)", advanced: true, key: "quality" },
    f.integer(["width"], "Width (px)", { max: 4096 }),
    f.integer(["height"], "Height (px)", { max: 4096 }),
    f.select(["msaa"], "MSAA samples", null, { onPick: (v) => f.set(["msaa"], Number(v)) }),
    f.color(["background"], "Background"));
}

// The output transform (docs/scene.md, "Output"): exposure in stops and the display curve,
// both from the schema (its range, its enum and defaults).
export function outputSection(f) {
  const d = f.schema.defaults("Output");
  return f.section({ title: "Output (exposure and display transform)", advanced: true, key: "output" },
    f.slider(["output", "exposure"], "Exposure (stops: radiance × 2^exposure)", { min: -8, max: 8, step: 0.1, fallback: d.exposure }),
    f.select(["output", "transform"], "Display transform", null, { fallback: d.transform, structural: false }),
    el("p", { class: "output-note" }, "none: linear and clamped (SCENE.md); srgb: the sRGB encoding; aces: Narkowicz's ACES filmic fit, then sRGB. The background colour is written as it is."));
}
