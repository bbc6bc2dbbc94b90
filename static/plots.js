// Small canvas plots of what a light's constants do: f_a(d) and the spot's falloff, with
// tick values and a marker where the light actually meets the object.  Each canvas keeps what
// it drew in data-* attributes (ticks, marker), for the tests and for screen readers' labels.

// Colours from the page's theme (light or dark), read when a plot is drawn.
function palette(canvas) {
  const css = getComputedStyle(canvas);
  const v = (name, fallback) => css.getPropertyValue(name).trim() || fallback;
  return { axis: v("--plot-axis", "#777"), text: v("--plot-text", "#bbb"), a: v("--plot-a", "#7fc8ff"), b: v("--plot-b", "#ffd27f"), mark: v("--plot-mark", "#ff6b6b") };
}

const PAD = { left: 34, right: 8, top: 8, bottom: 30 };

function frame(canvas) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  const colours = palette(canvas);
  ctx.clearRect(0, 0, w, h);
  ctx.strokeStyle = colours.axis;
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(PAD.left, PAD.top);
  ctx.lineTo(PAD.left, h - PAD.bottom);
  ctx.lineTo(w - PAD.right, h - PAD.bottom);
  ctx.stroke();
  ctx.fillStyle = colours.text;
  ctx.font = "10px sans-serif";
  const X = (t) => PAD.left + t * (w - PAD.left - PAD.right); // t in [0, 1]
  const Y = (v) => h - PAD.bottom - v * (h - PAD.top - PAD.bottom); // v in [0, 1]
  return { ctx, w, h, X, Y, colours };
}

function yTicks(f) {
  const { ctx, X, Y } = f;
  for (const v of [0, 0.5, 1]) {
    ctx.fillText(String(v), 6, Y(v) + 3);
    ctx.beginPath(); ctx.moveTo(X(0) - 3, Y(v)); ctx.lineTo(X(0), Y(v)); ctx.stroke();
  }
}

function xTick(f, t, label) {
  const { ctx, X, h } = f;
  ctx.beginPath(); ctx.moveTo(X(t), h - PAD.bottom); ctx.lineTo(X(t), h - PAD.bottom + 3); ctx.stroke();
  const width = ctx.measureText(label).width;
  ctx.fillText(label, Math.min(Math.max(X(t) - width / 2, 0), f.w - width), h - PAD.bottom + 13);
}

function polyline(f, ts, vs, colour) {
  const { ctx, X, Y } = f;
  ctx.strokeStyle = colour;
  ctx.lineWidth = 2;
  ctx.beginPath();
  ts.forEach((t, i) => (i ? ctx.lineTo(X(t), Y(vs[i])) : ctx.moveTo(X(t), Y(vs[i]))));
  ctx.stroke();
  ctx.lineWidth = 1;
}

function marker(f, t, label) {
  const { ctx, X, h, colours } = f;
  ctx.strokeStyle = colours.mark;
  ctx.setLineDash([3, 2]);
  ctx.beginPath(); ctx.moveTo(X(t), PAD.top); ctx.lineTo(X(t), h - PAD.bottom); ctx.stroke();
  ctx.setLineDash([]);
  ctx.fillStyle = colours.mark;
  const width = ctx.measureText(label).width;
  ctx.fillText(label, Math.min(Math.max(X(t) - width / 2, 0), f.w - width), h - 4);
  ctx.strokeStyle = colours.axis;
  ctx.fillStyle = colours.text;
}

const fmt = (x) => (x !== 0 && (x >= 1000 || x < 0.01) ? x.toExponential(1) : String(Number(x.toPrecision(3))));

// f_a(d) on a linear distance axis from 0 to the round number (1, 2 or 5 times a power of ten)
// at or past twice the light's distance, so the marker where the light meets the object sits
// in the plot's first half: the lecture's min(1 / (c1 + c2 d + c3 d²), 1), or a
// falloff form (docs/models.md): windowed (Filament) clamp(1 − (d/r)⁴, 0, 1)² / max(d², 1e-4),
// decay (three.js) 1 / max(d^decay, 0.01), windowed by the cutoff distance when it is > 0.
export function attenuationAt(att, d, clamp = true) {
  if (att.form === "windowed" || att.form === "decay") {
    const reach = att.form === "windowed" ? att.range : att.distance ?? 0;
    const w = reach > 0 ? Math.min(Math.max(1 - (d / reach) ** 4, 0), 1) ** 2 : 1;
    return att.form === "windowed" ? w / Math.max(d * d, 1e-4) : w / Math.max(d ** (att.decay ?? 2), 0.01);
  }
  const c1 = att.constant ?? 1, c2 = att.linear ?? 0, c3 = att.quadratic ?? 0;
  const denom = c1 + c2 * d + c3 * d * d;
  if (!(denom > 0)) return clamp ? 1 : Infinity;
  return clamp ? Math.min(1 / denom, 1) : 1 / denom;
}

// The round number (1, 2 or 5 × 10^k) at or above x.
export function roundUp(x) {
  const p = 10 ** Math.floor(Math.log10(x));
  return [1, 2, 5, 10].map((m) => m * p).find((v) => v >= x * (1 - 1e-12));
}

export function plotAttenuation(canvas, att, lightDistance, clamp = true) {
  const f = frame(canvas);
  const end = lightDistance > 0 ? roundUp(2 * lightDistance) : 10;
  const T = (d) => d / end;
  const ts = [], vs = [];
  for (let i = 0; i <= 200; i++) {
    ts.push(i / 200);
    vs.push(Math.min(attenuationAt(att, (end * i) / 200, clamp), 1)); // the plot's axis ends at 1
  }
  yTicks(f);
  const ticks = [];
  for (let k = 0; k <= 5; k++) { const d = Number(((end * k) / 5).toPrecision(6)); ticks.push(d); xTick(f, T(d), fmt(d)); }
  polyline(f, ts, vs, f.colours.a);
  f.ctx.fillText("f_a", PAD.left + 4, PAD.top + 8);
  f.ctx.fillText("d", f.w - 16, PAD.top + 8);
  let value = null;
  if (lightDistance > 0) {
    value = attenuationAt(att, lightDistance, clamp);
    marker(f, T(lightDistance), `d = ${fmt(lightDistance)}: f_a = ${fmt(value)}`);
  }
  Object.assign(canvas.dataset, { ticks: ticks.join(","), marker: lightDistance ? String(lightDistance) : "", value: value ?? "", axis: "linear" });
  canvas.setAttribute("aria-label", `f_a(d) for this light, distance axis from 0 to ${fmt(end)}` +
    (value != null ? `; at the object, d = ${fmt(lightDistance)}, f_a = ${fmt(value)}` : ""));
  return vs;
}

// The spot's angle axis: the first of these spans (with its tick step) that holds one and a
// half times the cutoff, so a small cone is not squashed into the left of a 0–90° axis.
const SPOT_AXES = [[5, 1], [10, 2], [15, 5], [20, 5], [30, 10], [45, 15], [60, 20], [90, 30]];

// f_spot over the angle from the axis, 0 to the span that fits the cutoff: cos^e inside the
// cutoff, 0 outside; markers at the cutoff and at the angle where the object is (named at the
// axis's end when it lies past it).
export function plotSpot(canvas, cutoffDeg, exponent, objectDeg) {
  const f = frame(canvas);
  const [end, step] = SPOT_AXES.find(([a]) => a >= 1.5 * cutoffDeg) || SPOT_AXES[SPOT_AXES.length - 1];
  const falloff = (a) => (a <= cutoffDeg ? (exponent === 0 ? 1 : Math.pow(Math.max(Math.cos((a * Math.PI) / 180), 0), exponent)) : 0);
  const ts = [], vs = [];
  for (let i = 0; i <= 360; i++) {
    const a = (end * i) / 360;
    ts.push(a / end);
    vs.push(falloff(a));
  }
  yTicks(f);
  const ticks = [];
  for (let a = 0; a <= end; a += step) { ticks.push(a); xTick(f, a / end, `${a}°`); }
  polyline(f, ts, vs, f.colours.b);
  f.ctx.fillText("f_spot", PAD.left + 4, PAD.top + 8);
  marker(f, Math.min(cutoffDeg, end) / end, `cutoff ${fmt(cutoffDeg)}°`);
  if (objectDeg != null && objectDeg <= end) {
    f.ctx.fillStyle = f.colours.mark;
    f.ctx.beginPath(); f.ctx.arc(f.X(objectDeg / end), f.Y(falloff(objectDeg)), 3, 0, 2 * Math.PI); f.ctx.fill();
    f.ctx.fillStyle = f.colours.text;
  } else if (objectDeg != null) {
    const label = `object at ${Number(objectDeg.toFixed(1))}° →`;
    f.ctx.fillText(label, f.w - PAD.right - f.ctx.measureText(label).width, PAD.top + 20);
  }
  Object.assign(canvas.dataset, { ticks: ticks.join(","), axisEnd: String(end), marker: String(cutoffDeg), object: objectDeg != null ? String(objectDeg) : "" });
  canvas.setAttribute("aria-label", `spot falloff across the cone, angle axis 0 to ${end}°: cutoff ${fmt(cutoffDeg)}°, exponent ${exponent}` +
    (objectDeg != null ? `; the object is ${Number(objectDeg.toFixed(1))}° off the axis` : ""));
  return vs;
}
