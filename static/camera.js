// Orbit and zoom around camera.target, written back to camera.eye.

const sub = (a, b) => a.map((x, i) => x - b[i]);
const add = (a, b) => a.map((x, i) => x + b[i]);
const len = (a) => Math.hypot(...a);
const round = (v) => v.map((x) => Math.round(x * 1e4) / 1e4);

// Drag by (dx, dy) pixels: 0.5° per pixel around the world y axis and up/down.
export function orbit(camera, dx, dy) {
  const target = camera.target || [0, 0, 0];
  const offset = sub(camera.eye || [0, 0, 3], target);
  const r = len(offset);
  let theta = Math.atan2(offset[0], offset[2]);
  let phi = Math.acos(Math.max(-1, Math.min(1, offset[1] / r)));
  theta -= (dx * 0.5 * Math.PI) / 180;
  phi = Math.max(0.05, Math.min(Math.PI - 0.05, phi - (dy * 0.5 * Math.PI) / 180)); // never parallel to up
  const eye = [r * Math.sin(phi) * Math.sin(theta), r * Math.cos(phi), r * Math.sin(phi) * Math.cos(theta)];
  return { ...camera, eye: round(add(target, eye)) };
}

// Wheel: 10 % closer or farther per notch, never through the target.
export function zoom(camera, deltaY) {
  const target = camera.target || [0, 0, 0];
  const offset = sub(camera.eye || [0, 0, 3], target);
  const factor = deltaY > 0 ? 1.1 : 1 / 1.1;
  const r = Math.max(len(offset) * factor, 1e-3);
  const scale = r / len(offset);
  return { ...camera, eye: round(add(target, offset.map((x) => x * scale))) };
}
