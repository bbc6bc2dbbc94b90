// A handle over the image at the first point or spot light: drag it (or focus it and press
// the arrows) to move the light across the picture, in the plane through the light parallel
// to the image plane, so its depth in front of the camera stays.  A light in front of the
// camera but outside the picture (a lamp up and to the right of the eye, the usual set-up)
// has its handle pinned to the picture's edge, hollow; moving it brings the light to the
// handle first (in its plane), so the handle stays under the pointer.  A drag previews like an orbit; the handle is the image's sibling, so
// dragging it never orbits.

import { project, unproject } from "../camera.js";
import { $ } from "./dom.js";
import { el } from "../form/widgets.js";

// An arrow press moves the light this many CSS pixels of the image (Shift: five times).
export const PX_PER_KEY = 10;

const SIZE = 22; // the handle's diameter in CSS pixels, as css/lights.css draws it

// app: {state, schema, live, changed, form, pg}; returns {update}.
export function lightHandle(app) {
  const { pg } = app;
  const image = $("image");
  const handle = el("button", { type: "button", id: "light-handle", class: "light-handle", hidden: "" });
  // Its look is css/lights.css's .light-handle (a ring readable on any picture); only where
  // it sits, and whether it is filled (inside the picture) or hollow (pinned), are set here.
  image.after(handle);
  let drag = null;

  // The light the handle moves: the first one with a position.
  function target() {
    const lights = app.state.scene.lights || [];
    const i = lights.findIndex((l) => l.type === "point" || l.type === "spot");
    if (i < 0) return null;
    const light = lights[i];
    return { i, light, position: light.position || app.schema.lightDefaults(light.type).position };
  }
  // Where the handle is drawn, as a fraction of the picture: the light's position, kept a
  // handle's radius inside the edges so that all of it can be seen and grabbed.
  const shownAt = (v, size) => Math.max(SIZE / 2 / size, Math.min(1 - SIZE / 2 / size, v));
  const camera = () => ({ ...app.schema.default(["camera"]), ...(app.state.scene.camera || {}) });
  const aspect = () => {
    const s = app.state.scene;
    return (s.width ?? app.schema.default(["width"])) / (s.height ?? app.schema.default(["height"]));
  };

  // Place the handle over the light's image position, or on the edge nearest it; hidden
  // without such a light, or when the light is not in front of the camera (its plane
  // parallel to the picture would not cross the view).
  function update() {
    const t = target();
    const p = t && project(camera(), t.position, aspect());
    const visible = Boolean(p && p.depth > 1e-9 && Number.isFinite(p.x) && Number.isFinite(p.y));
    handle.hidden = !visible;
    if (!visible) { pg.lightHandle = null; return; }
    const inside = p.x >= 0 && p.x <= 1 && p.y >= 0 && p.y <= 1;
    pg.lightHandle = { light: t.i, x: p.x, y: p.y, depth: p.depth, inside, position: [...t.position] };
    handle.style.left = `${image.offsetLeft + shownAt(p.x, image.offsetWidth) * image.offsetWidth}px`;
    handle.style.top = `${image.offsetTop + shownAt(p.y, image.offsetHeight) * image.offsetHeight}px`;
    handle.classList.toggle("pinned", !inside);
    const name = `Light ${t.i + 1} (${t.light.type}) at (${t.position.map((x) => +x.toFixed(2)).join(", ")})${inside ? "" : ", outside the picture"}`;
    handle.setAttribute("aria-label", `${name}: drag, or use the arrow keys, to move it across the picture`);
    handle.title = `${name}: drag to move it across the picture (its depth stays)`;
  }

  // Move the light to image position (x, y), 0…1 inside the picture, at the given depth.
  function moveTo(x, y, depth, continuous) {
    const t = target();
    if (!t) return;
    const position = unproject(camera(), x, y, depth, aspect());
    t.light.position = position;
    // A change to a light redraws the form's plots, and its position's controls follow there.
    app.changed({ path: ["lights", t.i, "position"], continuous });
    update();
  }

  handle.addEventListener("pointerdown", (e) => {
    if (e.button !== 0 || handle.hidden) return;
    e.preventDefault();
    handle.focus({ preventScroll: true });
    update(); // from the scene as it is now (an edit may not have an image yet)
    const h = pg.lightHandle;
    if (!h) return;
    // The light moves with the pointer from where the handle is shown (grabbed off-centre,
    // it does not jump to the pointer).
    drag = { id: e.pointerId, depth: h.depth, x: shownAt(h.x, image.offsetWidth), y: shownAt(h.y, image.offsetHeight), px: e.clientX, py: e.clientY, moved: 0 };
    handle.setPointerCapture(e.pointerId);
    app.live.hold(true);
  });
  handle.addEventListener("pointermove", (e) => {
    if (!drag || e.pointerId !== drag.id || !(e.buttons & 1)) return;
    const box = image.getBoundingClientRect();
    moveTo(drag.x + (e.clientX - drag.px) / box.width, drag.y + (e.clientY - drag.py) / box.height, drag.depth, drag.moved++ === 0 ? "new" : true);
  });
  function endDrag(e) {
    if (!drag || (e && e.pointerId !== drag.id)) return;
    drag = null;
    app.live.hold(false);
  }
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) handle.addEventListener(type, endDrag);

  handle.addEventListener("keydown", (e) => {
    const k = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] }[e.key];
    if (!k) return;
    update(); // from the scene as it is now
    if (!pg.lightHandle) return;
    e.preventDefault();
    const step = PX_PER_KEY * (e.shiftKey ? 5 : 1), h = pg.lightHandle;
    moveTo(shownAt(h.x, image.offsetWidth) + (k[0] * step) / image.offsetWidth, shownAt(h.y, image.offsetHeight) + (k[1] * step) / image.offsetHeight, h.depth);
  });

  // It follows every image shown (an orbit, an edit, undo) and the image's box.
  image.addEventListener("load", update);
  new ResizeObserver(update).observe(image);
  update();
  return { update };
}
