// Orbit and zoom around camera.target, written back to camera.eye.

const sub = (a, b) => a.map((x, i) => x - b[i]);
const add = (a, b) => a.map((x, i) => x + b[i]);
const len = (a) => Math.hypot(...a);
const round = (v) => v.map((x) => Math.round(x * 1e4) / 1e4);

// The orbit's sensitivity: degrees per pixel of drag, and per arrow-key press.
export const DEG_PER_PX = 0.5;
export const DEG_PER_KEY = 5;
// The zoom's step: the eye's distance times 1.1 per wheel notch (100 units of deltaY) or key.
export const ZOOM_STEP = 1.1;

const DEFAULT = { eye: [0, 0, 3], target: [0, 0, 0] };

// Drag by (dx, dy) pixels: DEG_PER_PX around the world y axis and up/down.  Dragging right
// turns the eye to the left around the target, so the object turns with the pointer, like a
// turntable; dragging down lifts the eye.
export function orbit(camera, dx, dy, degPerUnit = DEG_PER_PX) {
  const target = camera.target || DEFAULT.target;
  const offset = sub(camera.eye || DEFAULT.eye, target);
  const r = len(offset);
  let theta = Math.atan2(offset[0], offset[2]);
  let phi = Math.acos(Math.max(-1, Math.min(1, offset[1] / r)));
  theta -= (dx * degPerUnit * Math.PI) / 180;
  phi = Math.max(0.05, Math.min(Math.PI - 0.05, phi - (dy * degPerUnit * Math.PI) / 180)); // never parallel to up
  const eye = [r * Math.sin(phi) * Math.sin(theta), r * Math.cos(phi), r * Math.sin(phi) * Math.cos(theta)];
  return { ...camera, eye: round(add(target, eye)) };
}

// Wheel or keys: ZOOM_STEP farther per notch for deltaY > 0, closer for deltaY < 0 (a
// trackpad's small deltas zoom in proportion); never through the target.
export function zoom(camera, deltaY) {
  const target = camera.target || DEFAULT.target;
  const offset = sub(camera.eye || DEFAULT.eye, target);
  const notches = Math.max(-5, Math.min(5, deltaY / 100));
  const r = Math.max(len(offset) * ZOOM_STEP ** notches, 1e-3);
  const scale = r / len(offset);
  return { ...camera, eye: round(add(target, offset.map((x) => x * scale))) };
}

// The service's view and projection (gluLookAt and gluPerspective, server/geometry/
// transforms.py; the same rays as server/reference/camera.py): forward f = target − eye,
// side s = f × up, up u = s × f.  A point's image position is (x, y) in [0, 1] across and
// down the picture, and its depth the distance in front of the eye along f (≤ 0: behind).
const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => a.map((x) => x / len(a));

function basis(camera) {
  const eye = camera.eye || DEFAULT.eye;
  const f = unit(sub(camera.target || DEFAULT.target, eye));
  const s = unit(cross(f, camera.up || [0, 1, 0]));
  return { eye, f, s, u: cross(s, f), t: Math.tan(((camera.fov_y_deg ?? 45) * Math.PI) / 360) };
}

export function project(camera, point, aspect) {
  const { eye, f, s, u, t } = basis(camera);
  const d = sub(point, eye);
  const depth = dot(d, f);
  const ndcX = dot(d, s) / (depth * t * aspect), ndcY = dot(d, u) / (depth * t);
  return { x: (ndcX + 1) / 2, y: (1 - ndcY) / 2, depth };
}

// The point at image position (x, y) and the given depth: the inverse of project, so a
// point dragged across the picture stays in its plane parallel to the image plane.
export function unproject(camera, x, y, depth, aspect) {
  const { eye, f, s, u, t } = basis(camera);
  const sx = (2 * x - 1) * depth * t * aspect, uy = (1 - 2 * y) * depth * t;
  return round(eye.map((e, i) => e + depth * f[i] + sx * s[i] + uy * u[i]));
}
