// The speed–accuracy chart: render time against RMSE on log axes, the Pareto frontier joined
// by a line.  A setting rendered live is a circle, a baked one a square, so that the two
// differ by shape and not only by colour; the picked point is larger and blue, and the point
// the keyboard is on has a ring.

export const MARK = { live: 4, baked: 5 }; // circle radius, square half-side (canvas px)
export const COLOURS = { frontier: "#c33", other: "#999", picked: "#06c" };

function theme(canvas) {
  const css = getComputedStyle(canvas);
  const v = (name, fallback) => css.getPropertyValue(name).trim() || fallback;
  return { axis: v("--plot-axis", "#777"), text: v("--plot-text", "#bbb"), ring: v("--accent", "#7fc8ff") };
}

// Draws the chart and returns each point's centre in canvas pixels, in the points' order.
export function drawTradeoff(canvas, points, frontier, { picked = -1, focused = -1 } = {}) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, pad = 48;
  ctx.clearRect(0, 0, w, h);
  const lx = points.map((p) => Math.log10(p.time_ms)), ly = points.map((p) => Math.log10(Math.max(p.rmse, 1e-3)));
  // Each axis spans whole half-decades around the values, at least one.
  const span = (v) => { const lo = Math.min(...v), hi = Math.max(...v); return [Math.floor(lo * 2) / 2, Math.max(Math.ceil(hi * 2) / 2, Math.floor(lo * 2) / 2 + 0.5)]; };
  const [x0, x1] = span(lx), [y0, y1] = span(ly);
  const X = (v) => pad + ((v - x0) / (x1 - x0)) * (w - 2 * pad);
  const Y = (v) => h - pad - ((v - y0) / (y1 - y0)) * (h - 2 * pad);
  const colours = theme(canvas);
  ctx.lineWidth = 1; ctx.strokeStyle = colours.axis; ctx.fillStyle = colours.text; ctx.font = "11px sans-serif";
  ctx.strokeRect(pad, pad, w - 2 * pad, h - 2 * pad);
  for (let e = Math.ceil(x0); e <= x1; e++) ctx.fillText(`${10 ** e} ms`, X(e) - 12, h - pad + 14);
  // The y ticks right-aligned to the axis, clear of the rotated axis title.
  ctx.textAlign = "right";
  for (let e = Math.ceil(y0); e <= y1; e++) ctx.fillText(`${10 ** e}`, pad - 4, Y(e) + 4);
  ctx.textAlign = "left";
  ctx.fillText("render time (median, log)", w / 2 - 60, h - 8);
  ctx.save(); ctx.translate(12, h / 2 + 40); ctx.rotate(-Math.PI / 2); ctx.fillText("RMSE, 1/255 (log)", 0, 0); ctx.restore();
  ctx.strokeStyle = COLOURS.frontier; ctx.beginPath();
  frontier.forEach((i, k) => (k ? ctx.lineTo(X(lx[i]), Y(ly[i])) : ctx.moveTo(X(lx[i]), Y(ly[i]))));
  ctx.stroke();
  const at = points.map((_, i) => [X(lx[i]), Y(ly[i])]);
  // The picked point last, so that it is on top.
  const order = at.map((_, i) => i).filter((i) => i !== picked).concat(picked >= 0 ? [picked] : []);
  for (const i of order) {
    const [x, y] = at[i], grow = i === picked ? 2 : 0;
    ctx.fillStyle = i === picked ? COLOURS.picked : points[i].pareto ? COLOURS.frontier : COLOURS.other;
    ctx.beginPath();
    if (points[i].settings.bake) { const s = MARK.baked + grow; ctx.rect(x - s, y - s, 2 * s, 2 * s); }
    else ctx.arc(x, y, MARK.live + grow, 0, 2 * Math.PI);
    ctx.fill();
  }
  if (focused >= 0) {
    const [x, y] = at[focused];
    ctx.strokeStyle = colours.ring; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x, y, 11, 0, 2 * Math.PI); ctx.stroke();
  }
  return at;
}
