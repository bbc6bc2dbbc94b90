// Small canvas plots of what a light's constants do: f_a(d) and the spot's falloff.

function axes(ctx, w, h) {
  ctx.clearRect(0, 0, w, h);
  ctx.strokeStyle = "#555";
  ctx.beginPath();
  ctx.moveTo(30, 5);
  ctx.lineTo(30, h - 20);
  ctx.lineTo(w - 5, h - 20);
  ctx.stroke();
  ctx.fillStyle = "#aaa";
  ctx.font = "10px sans-serif";
}

function curve(ctx, w, h, xs, ys, color) {
  ctx.strokeStyle = color;
  ctx.lineWidth = 2;
  ctx.beginPath();
  xs.forEach((x, i) => {
    const px = 30 + (x / xs[xs.length - 1]) * (w - 40);
    const py = h - 20 - ys[i] * (h - 30);
    if (i === 0) ctx.moveTo(px, py);
    else ctx.lineTo(px, py);
  });
  ctx.stroke();
}

// f_a(d) = min(1 / (c1 + c2 d + c3 d^2), 1) from d = 0 to dMax.
export function plotAttenuation(canvas, att, dMax = 10) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  axes(ctx, w, h);
  const c1 = att.constant ?? 1, c2 = att.linear ?? 0, c3 = att.quadratic ?? 0;
  const xs = [], ys = [];
  for (let i = 0; i <= 100; i++) {
    const d = (i / 100) * dMax;
    xs.push(d);
    const denom = c1 + c2 * d + c3 * d * d;
    ys.push(denom > 0 ? Math.min(1 / denom, 1) : 1);
  }
  curve(ctx, w, h, xs, ys, "#7fc8ff");
  ctx.fillText("f_a", 4, 12);
  ctx.fillText(`d = ${dMax}`, w - 40, h - 6);
  ctx.fillText("0", 22, h - 8);
  return ys;
}

// f_spot over the angle from the axis, 0..90°: cos^e inside the cutoff, 0 outside.
export function plotSpot(canvas, cutoffDeg, exponent) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  axes(ctx, w, h);
  const xs = [], ys = [];
  for (let i = 0; i <= 180; i++) {
    const a = i / 2;
    xs.push(a);
    const c = Math.cos((a * Math.PI) / 180);
    ys.push(a <= cutoffDeg ? (exponent === 0 ? 1 : Math.pow(Math.max(c, 0), exponent)) : 0);
  }
  curve(ctx, w, h, xs, ys, "#ffd27f");
  ctx.fillText("f_spot", 2, 12);
  ctx.fillText("90°", w - 25, h - 6);
  return ys;
}

// The trade-off plot: time (x) against RMSE (y), both on log axes; the frontier joined.
// Returns the points' canvas positions, for picking by click.
export function plotTradeoff(canvas, points, frontier, picked = -1) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, pad = 48;
  ctx.clearRect(0, 0, w, h);
  const lx = points.map((p) => Math.log10(p.time_ms)), ly = points.map((p) => Math.log10(Math.max(p.rmse, 1e-3)));
  const span = (v) => { const lo = Math.min(...v), hi = Math.max(...v); return [Math.floor(lo * 2) / 2, Math.max(Math.ceil(hi * 2) / 2, Math.floor(lo * 2) / 2 + 0.5)]; };
  const [x0, x1] = span(lx), [y0, y1] = span(ly);
  const X = (v) => pad + ((v - x0) / (x1 - x0)) * (w - 2 * pad);
  const Y = (v) => h - pad - ((v - y0) / (y1 - y0)) * (h - 2 * pad);
  ctx.strokeStyle = "#777"; ctx.fillStyle = "#ccc"; ctx.font = "11px sans-serif";
  ctx.strokeRect(pad, pad, w - 2 * pad, h - 2 * pad);
  for (let e = Math.ceil(x0); e <= x1; e++) ctx.fillText(`${10 ** e} ms`, X(e) - 12, h - pad + 14);
  for (let e = Math.ceil(y0); e <= y1; e++) ctx.fillText(`${10 ** e}`, 4, Y(e) + 4);
  ctx.fillText("render time (median, log)", w / 2 - 60, h - 8);
  ctx.save(); ctx.translate(12, h / 2 + 40); ctx.rotate(-Math.PI / 2); ctx.fillText("RMSE, 1/255 (log)", 0, 0); ctx.restore();
  ctx.strokeStyle = "#c33"; ctx.beginPath();
  frontier.forEach((i, k) => (k ? ctx.lineTo(X(lx[i]), Y(ly[i])) : ctx.moveTo(X(lx[i]), Y(ly[i]))));
  ctx.stroke();
  const at = points.map((_, i) => [X(lx[i]), Y(ly[i])]);
  at.forEach(([x, y], i) => {
    ctx.fillStyle = i === picked ? "#06c" : points[i].pareto ? "#c33" : "#999";
    ctx.beginPath(); ctx.arc(x, y, i === picked ? 6 : 3.5, 0, 2 * Math.PI); ctx.fill();
  });
  return at;
}
