// A trade-off point in words: its setting (the sweep's knobs, server/quality/tradeoff.py) and
// its two numbers, for the chart's tooltip, the keyboard's live text and the picked panel.

const SHADING = { flat: "flat", gouraud: "Gouraud", phong: "Phong" };
// A render target's precision: [its value, a phrase].
const PRECISION = { rgba8: ["8 bits a channel (rgba8)", "8-bit precision"], rgba32f: ["32-bit float (rgba32f)", "float precision"] };

// Each knob: [its term, its value in words, the value in a list of the setting].
const KNOBS = {
  msaa: (v) => ["MSAA", v ? `${v}×` : "off", v ? `MSAA ${v}×` : "no MSAA"],
  supersample: (v) => ["supersampling", v > 1 ? `${v}×` : "off", v > 1 ? `supersampling ${v}×` : "no supersampling"],
  tessellation: (v) => ["tessellation", `${v} subdivisions`, `tessellation ${v}`],
  shading: (v) => ["shading", SHADING[v] || v, `${SHADING[v] || v} shading`],
  precision: (v) => ["precision", ...(PRECISION[v] || [v, `${v} precision`])],
  environment: (v) => (v === "prefiltered"
    ? ["environment", "prefiltered (mip lookup)", "prefiltered environment"]
    : ["environment", `Monte Carlo, ${v} samples`, `environment ${v} samples`]),
  bake: (v) => ["lighting", v ? `baked into a ${v}² map` : "computed live", v ? `baked ${v}²` : "lit live"],
};

const words = (name, value) => (KNOBS[name] ? KNOBS[name](value) : [name, String(value), `${name} ${value}`]);

// "MSAA 4×, no supersampling, tessellation 5, Phong shading, …"
export function settingInWords(settings) {
  return Object.entries(settings).map(([k, v]) => words(k, v)[2]).join(", ");
}

// [[term, value]] of the setting's knobs, for a definition list.
export function settingRows(settings) {
  return Object.entries(settings).map(([k, v]) => words(k, v).slice(0, 2));
}

// The two numbers, as the chart's axes have them.
export const timeInWords = (p) => `${p.time_ms.toFixed(2)} ms`;
export const errorInWords = (p) => `RMSE ${p.rmse.toFixed(3)}/255`;

export function pointInWords(p) {
  return `${settingInWords(p.settings)}: ${timeInWords(p)}, ${errorInWords(p)} against the float64 reference${p.pareto ? " (on the frontier)" : ""}`;
}
