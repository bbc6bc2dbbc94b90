// What each term of the form and the toolbar means, in one line with its units, and the
// tooltip that shows it.  A field finds its line by its JSON path (indices as "*": every
// light shares "lights.*.exponent"), else by its last key, so a control made by any section
// module gets its explanation through widgets.js.  Static text marks a term with
// data-term="KEY" (index.html).  The tooltip is a visible element that the control names
// with aria-describedby; it opens on hover and on keyboard focus, and Escape closes it.

import { attenuationAt } from "./plots.js";
import { clampsAttenuation, defaultIntensity, distance, effectiveAttenuation, objectCentre, sig } from "./form/physics.js";

const RGB = "RGB, 0–1 each";

export const TERMS = {
  // What is drawn, and from where.
  mesh: "The object drawn: a primitive, the Utah teapot, or a mesh you upload (listed under its file name).",
  "mesh.subdivisions": "Icosphere subdivision level: each level splits every triangle in four (a rounder silhouette, finer Gouraud shading, 4× the triangles).",
  "mesh.segments": "Grid cells along each side of the plane: Gouraud shading needs vertices inside the plane to show a point light's spot.",
  "mesh.major_radius": "Torus: from its centre to the middle of the tube, in world units.",
  "mesh.minor_radius": "Torus: the tube's radius, in world units.",
  "mesh.major_sections": "Torus: segments around the ring (more: rounder, more triangles).",
  "mesh.minor_sections": "Torus: segments around the tube (more: rounder, more triangles).",
  "mesh.asset": "Upload a mesh (.obj, .ply, .stl or .glb); the Mesh menu lists it under its file name.",
  model: "M = T·Rz·Ry·Rx·S, the model matrix, read right to left: each vertex is scaled (S), rotated about x, then y, then z (Rx, Ry, Rz), then moved (T).",
  "model.translate": "T: where the model's origin moves to, in world units (x, y, z).",
  "model.rotate_deg": "Rx, Ry, Rz: rotations about x, then y, then z, in degrees (counter-clockwise looking down each axis towards the origin).",
  "model.scale": "S: scale factors along x, y and z (no units; 1 is the model's own size).",
  "camera.eye": "Where the camera is, in world units (x, y, z). Dragging the image moves it around the target.",
  "camera.target": "The point the camera looks at, in world units; the orbit turns around it.",
  "camera.up": "Which way is up on screen, as a direction (x, y, z), usually (0, 1, 0); any length.",
  "camera.fov_y_deg": "Vertical field of view in degrees: smaller zooms in (telephoto), larger shows more (wide angle).",
  "camera.clip": "The clipping planes: only what lies between near and far (distances from the eye, in world units) is drawn.",
  "camera.near": "Near plane: the distance from the eye (world units) in front of which nothing is drawn. Too small a near/far ratio costs depth precision.",
  "camera.far": "Far plane: the distance from the eye (world units) beyond which nothing is drawn.",
  // How the image is made.
  shading: "Where the lighting is computed: flat, once per triangle; Gouraud, per vertex, colours interpolated; Phong, per pixel, from interpolated normals.",
  lighting: "The reflection model: lambert (diffuse only), phong and blinn_phong (the lecture's), cel (bands of colour), and the energy-normalised ones (normalized_phong, normalized_blinn_phong, ggx), whose lights are in W/sr.",
  space: "Lighting space: the coordinates the lighting is computed in. Eye space puts the camera at the origin (V = normalize(−P)); world space passes the eye's position. Same image up to rounding; your shader's inputs differ.",
  quality: "What the image costs: its size in pixels and MSAA. Bigger and more samples: smoother, slower.",
  width: "The image's width in pixels (px).",
  height: "The image's height in pixels (px).",
  msaa: "MSAA (multisample anti-aliasing): N coverage samples per pixel smooth triangle edges; lighting is still computed once per pixel. 0: off.",
  background: `The colour behind the object, ${RGB}; written as it is (no exposure or display transform).`,
  // The material.
  "material.preset": "A named material (GET /v1/materials): its k_a, k_d, k_s and n. Editing one of them makes it (custom).",
  "material.ambient": `k_a, the ambient reflectance: the share of the light's I_a reflected, ${RGB}, no units. Term: k_a·I_a.`,
  "material.diffuse": `k_d, the diffuse reflectance (the surface's colour; GGX's base colour), ${RGB}, no units. Term: k_d·I_d·max(N·L, 0).`,
  "material.specular": `k_s, the specular reflectance (the highlight's colour), ${RGB}, no units. Term: k_s·I_s·max(R·V, 0)^n (Phong) or max(N·H, 0)^n (Blinn-Phong).`,
  "material.shininess": "Shininess n, the highlight's exponent, no units: larger n, a smaller and sharper highlight (about 1–10 broad and dull, 100 and up a small glint).",
  "material.roughness": "GGX roughness, 0–1 (α = roughness², at least 0.045): 0 a sharp, mirror-like highlight, 1 a broad matte one.",
  "material.metallic": "0: a dielectric (plastic, paint: a white highlight over a coloured diffuse); 1: a metal (no diffuse, the highlight takes the base colour).",
  "material.reflectance": "A dielectric's reflectance facing the viewer, f0 = 0.16·reflectance² (0.5 gives 4 %, most plastics and glass).",
  "material.diffuse_map": "A texture whose texels multiply k_d at each point of the surface (sampled per fragment).",
  "material.normal_map.texture": "A normal map: an image whose RGB encodes a tilt of the surface normal per texel, so the lighting shows detail the mesh does not have.",
  "material.normal_map.space": "tangent: the map tilts the mesh's own normal (the usual bluish maps); object: the map is the normal, in the object's coordinates.",
  "material.normal_map.strength": "Scales the map's tilt (tangent space) or blends the map in (object space); 0 is the mesh's own normal. No units.",
  "material.bump_map.texture": "A height map (white is high), turned into a normal map once: the lighting shows bumps the mesh does not have.",
  "material.bump_map.strength": "The height of a black-to-white step, in texels: larger is steeper bumps.",
  "material.upload": "Upload a .png or .jpg; it is then offered in the texture, normal map and bump map menus.",
  // The lights.
  "lights.*.type": "point: light from a position, in every direction; spot: a point light limited to a cone; directional: parallel light from far away (the sun), with no position and no attenuation.",
  "lights.*.position": "Where the light is, in world units (x, y, z); its distance d to the object sets f_a(d).",
  "lights.*.direction": "A direction (x, y, z), any length: where a directional light travels, or a spot's cone axis D.",
  "lights.*.cutoff_deg": "Cutoff: the spot's cone half-angle, in degrees from its axis D; outside the cone the spot gives no light (f_spot = 0).",
  "lights.*.inner_cutoff_deg": "Inner cutoff, in degrees: the light fades from full at this half-angle to nothing at the cutoff (a soft edge).",
  "lights.*.exponent": "Spot exponent, no units: inside the cone f_spot = (cos γ)^exponent, γ the angle from the axis; 0 is an even disc of light, larger fades towards the edge.",
  "lights.*.ambient": `I_a, the light's ambient colour, ${RGB}: adds k_a·I_a everywhere, whatever the direction.`,
  "lights.*.diffuse": "I_d, the light's diffuse colour, RGB: 0–1 in the lecture's models; a radiant intensity in W/sr (a directional light's irradiance, W/m²) in the energy-normalised ones.",
  "lights.*.specular": "I_s, the light's colour in the highlight, RGB, in the same units as I_d.",
  "lights.*.attenuation.constant": "c1, the constant term of f_a(d) = 1 / (c1 + c2·d + c3·d²), clamped to 1; no units. c1 = 1, c2 = c3 = 0: no attenuation.",
  "lights.*.attenuation.linear": "c2, the linear term of f_a(d) = 1 / (c1 + c2·d + c3·d²), per world unit of the distance d: with c1 = 1, f_a is ½ at d = 1/c2.",
  "lights.*.attenuation.quadratic": "c3, the quadratic term of f_a(d) = 1 / (c1 + c2·d + c3·d²), per world unit²: c1 = c2 = 0, c3 = 1 is the inverse-square law.",
  "lights.*.falloff.form": "How the light dims with distance: lecture (f_a with c1, c2, c3), windowed (Filament: 1/d², faded to zero at a range), decay (three.js: 1/d^decay).",
  "lights.*.falloff.range": "r, in world units: the windowed falloff reaches zero at d = r.",
  "lights.*.falloff.decay": "The exponent of d in 1/d^decay, no units (2: the inverse square).",
  "lights.*.falloff.distance": "Where the decay falloff is cut to zero, in world units (0: never).",
  // Cel shading.
  "cel.bands": "How many colour bands: empty uses the lecture's four reds; n makes band i the colour k_d·(i + 1)/n.",
  "cel.exponent": "tc = (N·L)^exponent picks the band, no units: larger shrinks the bright bands towards where the light hits square on.",
  "cel.gradient": "Multiply each band by tc·0.8 + 0.2 (the lecture's enhancement): a shade within each band.",
  "cel.outline.width_px": "Outline width in pixels (0: none): the back faces drawn pushed outwards, behind the object (an inverted hull).",
  "cel.outline.color": `The outline's colour, ${RGB}.`,
  // Output and environment.
  output: "What happens to a pixel's radiance before it is written: exposure, then a display transform, then a clamp to 0–1.",
  "output.exposure": "Exposure in stops: the radiance is multiplied by 2^exposure (+1 doubles it, −1 halves it).",
  "output.transform": "How radiance becomes a pixel: none (linear, clamped: SCENE.md), srgb (the sRGB encoding: brighter mid-tones), aces (a filmic curve that rolls highlights off instead of clipping them).",
  environment: "A cubemap around the scene: drawn behind the object (the skybox) and reflected in it.",
  "environment.cubemap": "A cubemap: six images of the surroundings, for the skybox and reflections.",
  "environment.skybox": "Draw the cubemap behind the object instead of the background colour.",
  "environment.reflect.strength": "How much of the environment the surface shows, 0–1: mix(lit, tint ⊙ environment, strength); with GGX, the strength of the image-based lighting.",
  "environment.reflect.tint": `The reflection's colour filter, ${RGB} (the lecture's gold: 0.95, 0.80, 0.45).`,
  // Words of the page outside the form (data-term in index.html).
  timing: "The last image: its quality, then times in milliseconds: draw (the GPU's work), encode (the PNG), server (all of the server's work), round trip (as this page saw it). compiled: this render built its shader program (the first with these features, slower); cached: it reused one (the X-Shadeplay-Program header).",
  preview: "While you drag, each frame is a quick preview (fewer pixels, no MSAA) so that frames come fast; the full-quality image follows when you let go.",
  flip: "FLIP: a perceptual difference between two images, 0 (identical) to 1, weighing what a viewer notices (colour, edges); the heatmap shows it per pixel.",
  psnr: "PSNR, peak signal-to-noise ratio, in dB: 10·log10(1/MSE) on 0–1 values; higher is closer (above about 40 dB, hard to see).",
  ssim: "SSIM, structural similarity, −1 to 1 (1: identical): local brightness, contrast and structure compared in small windows.",
  max_abs: "max abs: the largest difference of any channel of any pixel, in 8-bit levels (0–255).",
  over: "% over 2/255: the share of pixels with a channel that differs by more than 2 of 255 levels.",
  pareto: "Pareto frontier: the settings that no other setting beats on both time and error; a point off the line is slower or worse than one on it.",
  supersampling: "Supersampling (s×): render at s times the width and height, then average each s×s block: smoother edges and shading, s² times the pixels.",
  baked: "Baked maps: the lighting computed once into a texture, then drawn unlit: cheap, but wrong once the camera moves (the highlight stays put).",
  tessellation: "Tessellation: how many triangles approximate the surface (the subdivision level): more, a rounder silhouette and finer Gouraud shading.",
  rmse: "RMSE, root-mean-square error against the float64 reference, on 0–1 values: lower is more accurate.",
  "copy-curl": "The exact POST /v1/render of this scene, as a shell command: it returns the same PNG bytes as the image shown.",
  "copy-link": "The page's address, which holds the scene and your shader: whoever opens it sees this image.",
  "download-json": "The scene as JSON: what an autograding script would POST to /v1/render.",
  reset: "Back to the scene the playground starts with (it asks first when you have a shader of your own).",
};

// The path's line: its own (indices as "*"), else its last key's.
export function termFor(path) {
  const parts = (Array.isArray(path) ? path : String(path).split(".")).map((k) => (/^\d+$/.test(String(k)) ? "*" : String(k)));
  return TERMS[parts.join(".")] ?? TERMS[parts[parts.length - 1]];
}

// A plain-words scale for a physically based model's light: the irradiance it gives the
// object, E = I·f_a(d) in W/m², against E = π, which lights a white surface facing the
// light to white (k_d/π·E = k_d).  null for the lecture's models (their colours are 0–1).
export function lightScale(light, scene, schema) {
  if (!light || !schema.isPhysical(scene.lighting)) return null;
  const colour = light.diffuse;
  const I = colour ? Math.max(...colour) : defaultIntensity(light, scene, schema);
  let E, lead;
  if (light.type === "directional") {
    E = I;
    lead = `E = ${sig(E)} W/m² on a surface facing the light`;
  } else {
    const d = distance(light.position || schema.lightDefaults(light.type).position, objectCentre(scene));
    E = I * attenuationAt(effectiveAttenuation(light, scene.lighting, schema), d, clampsAttenuation(scene, schema));
    lead = `${sig(I)} W/sr at d = ${sig(d)} from the object: E = I·f_a(d) = ${sig(E)} W/m²`;
  }
  const ratio = E / Math.PI;
  const scale = Math.abs(ratio - 1) < 0.005 ? " = π, which lights a white surface facing the light to white (k_d/π·E = k_d)"
    : `, ${sig(ratio * 100)} % of π (E = π lights a white surface facing the light to white${ratio > 1 ? "; more clips" : ""})`;
  return `${lead}${scale}.`;
}

// Lines that depend on the scene, shown beside a field and refreshed as the scene changes
// (form.js): (form, path) => text or null.
const NOTES = {
  "lights.*.diffuse": (f, path) => lightScale((f.getScene().lights || [])[path[1]], f.getScene(), f.schema),
};

export function noteFor(path) {
  const key = path.map((k) => (typeof k === "number" ? "*" : k)).join(".");
  return NOTES[key];
}

// The tooltips: each a visible element of its own under #tips (outside the form, so a
// re-render or a text line that is rewritten does not take it away), placed beside its anchor.
let uid = 0, shown = null, hideTimer = 0;
const tips = new Map(); // tip element -> anchor

function container() {
  let c = document.getElementById("tips");
  if (!c) {
    c = document.createElement("div");
    c.id = "tips";
    document.body.append(c);
    document.addEventListener("keydown", (e) => { if (e.key === "Escape" && shown) hide(shown); });
    // The tip follows its anchor when the page scrolls (focus scrolls a control into view).
    window.addEventListener("scroll", () => { if (shown) place(shown); }, { passive: true, capture: true });
  }
  return c;
}

function show(tip) {
  clearTimeout(hideTimer);
  if (shown && shown !== tip) shown.hidden = true;
  shown = tip;
  tip.hidden = false;
  place(tip);
}

// Below its anchor, else above it; within the window.
function place(tip) {
  const r = tips.get(tip).getBoundingClientRect();
  const w = tip.offsetWidth, h = tip.offsetHeight;
  tip.style.left = `${Math.max(4, Math.min(r.left, innerWidth - w - 4))}px`;
  tip.style.top = `${r.bottom + h + 4 <= innerHeight ? r.bottom + 2 : Math.max(4, r.top - h - 2)}px`;
}

function hide(tip) {
  tip.hidden = true;
  if (shown === tip) shown = null;
}

// The tip of `text` for `anchor`: shown while the pointer is on the anchor (or on the tip
// itself: it may be read), and while one of `focusables` has the keyboard's focus, which
// name it with aria-describedby.  Returns the tip.
export function attachTip(anchor, text, focusables = [anchor]) {
  const tip = document.createElement("span");
  Object.assign(tip, { id: `tip-${uid++}`, className: "tip", hidden: true, textContent: text });
  tip.setAttribute("role", "tooltip");
  tips.set(tip, anchor);
  container().append(tip);
  anchor.classList.add("has-tip");
  const later = () => { clearTimeout(hideTimer); hideTimer = setTimeout(() => hide(tip), 200); };
  anchor.addEventListener("mouseenter", () => show(tip));
  anchor.addEventListener("mouseleave", later);
  tip.addEventListener("mouseenter", () => clearTimeout(hideTimer));
  tip.addEventListener("mouseleave", later);
  for (const f of focusables) {
    f.setAttribute("aria-describedby", [f.getAttribute("aria-describedby"), tip.id].filter(Boolean).join(" "));
    f.addEventListener("focus", () => show(tip));
    f.addEventListener("blur", () => hide(tip));
  }
  return tip;
}

// Drops the tips whose anchors have left the page (the form drew itself again).
export function pruneTips() {
  for (const [tip, anchor] of tips) {
    if (!anchor.isConnected) {
      tips.delete(tip);
      tip.remove();
      if (shown === tip) shown = null;
    }
  }
}

// The page's own words: every [data-term] element gets its line; one that is not a control
// becomes focusable, so that a keyboard reaches its explanation too.
export function explainPage(root = document) {
  for (const e of root.querySelectorAll("[data-term]")) {
    const text = TERMS[e.dataset.term];
    if (!text) continue;
    // A label's words are read where its control has the focus.
    const control = e.matches("label") ? document.getElementById(e.htmlFor)
      : e.matches("button, select, input, a[href], summary, [tabindex]") ? e : null;
    if (!control) e.tabIndex = 0;
    attachTip(e, text, [control || e]);
  }
}
