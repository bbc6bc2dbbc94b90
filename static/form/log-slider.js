// A slider on a logarithmic track, for a value whose useful range spans decades (Phong's
// shininess n: 1–100 is where the lecture's highlights live, 1000 a near-mirror).  The
// range's own value is a position on the track; the number box beside it holds the exact
// value.  Position 0 is n = 0 (a log scale has no 0, and n = 0 is the lecture's "no
// highlight" case); positions 1…TRACK are n = 1…max on a log scale, so with max = 1000
// each decade takes a third of the track.

import { el } from "./widgets.js";

export const TRACK = 1000;

// A position on the track (0…TRACK) from n, and n from a position.
export function toPosition(n, max = 1000) {
  if (!(n > 0)) return 0;
  const p = 1 + ((TRACK - 1) * Math.log(Math.max(n, 1))) / Math.log(max);
  return Math.min(TRACK, Math.round(p));
}

export function fromPosition(p, max = 1000) {
  if (p <= 0) return 0;
  return roundNice(max ** ((Math.min(p, TRACK) - 1) / (TRACK - 1)));
}

// What dragging gives: whole numbers from 10 up, one decimal below (the box takes any value).
function roundNice(n) {
  return n >= 10 ? Math.round(n) : Math.round(n * 10) / 10;
}

// The keyboard's stops: the values students try, 1-1.5-2-3-4-5-7 per decade.
const STOPS = [0];
for (let d = 1; d < 1e6; d *= 10) STOPS.push(...[1, 1.5, 2, 3, 4, 5, 7].map((m) => m * d));

function stopsUpTo(max) {
  return [...STOPS.filter((s) => s < max), max];
}

// The next value a key moves n to: arrows step one stop, Page Up/Down a decade, Home/End the ends.
export function keyStep(n, key, max = 1000) {
  const stops = stopsUpTo(max);
  const up = stops.find((s) => s > n + 1e-9), down = [...stops].reverse().find((s) => s < n - 1e-9);
  switch (key) {
    case "ArrowRight": case "ArrowUp": return up ?? max;
    case "ArrowLeft": case "ArrowDown": return down ?? 0;
    case "PageUp": return stops.find((s) => s >= Math.max(n * 10, 1) - 1e-9) ?? max;
    case "PageDown": return n <= 1 ? 0 : [...stops].reverse().find((s) => s <= n / 10 + 1e-9) ?? 0;
    case "Home": return 0;
    case "End": return max;
    default: return null;
  }
}

let uid = 0;

// f: the form's Widgets (value, set, bounds, field).  Like Widgets.slider, a drag is a
// continuous edit (previews) and a number typed is a discrete one.
export function logSlider(f, path, label, { max = 1000, fallback } = {}) {
  const id = `log${uid++}`;
  const current = Number(f.value(path, fallback) ?? 0);
  const range = el("input", { type: "range", id, min: 0, max: TRACK, step: 1, value: toPosition(current, max), class: "log-slider" });
  const b = f.bounds(path, {});
  const box = el("input", { type: "number", min: b.min, max: b.max, step: "any", value: current, "aria-label": `${label} (exact value)` });
  // A screen reader reads n, not the track's position.
  const describe = (n) => range.setAttribute("aria-valuetext", `${n} (logarithmic scale, 0 to ${max})`);
  describe(current);
  range.addEventListener("input", () => {
    const n = fromPosition(Number(range.value), max);
    box.value = n;
    describe(n);
    f.set(path, n, false, true);
  });
  range.addEventListener("keydown", (e) => {
    const n = keyStep(Number(box.value) || 0, e.key, max);
    if (n === null || e.altKey || e.ctrlKey || e.metaKey) return;
    e.preventDefault(); // the native step (one position, 0.7 %) is too small to feel
    range.value = toPosition(n, max);
    box.value = n;
    describe(n);
    f.set(path, n, false, true);
  });
  box.addEventListener("input", () => {
    if (box.value === "" || Number.isNaN(Number(box.value))) return;
    const n = Number(box.value);
    range.value = toPosition(n, max);
    describe(n);
    f.set(path, n);
  });
  return f.field(path, label, range, box);
}
