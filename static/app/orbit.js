// The camera from the image: drag to orbit, wheel to zoom, arrows and +/− when the image has
// focus.  A drag, like a slider held down, previews until it is released.

import { DEG_PER_KEY, orbit, zoom } from "../camera.js";
import { $ } from "./dom.js";

// app: {state, schema, form, live, changed, pg}.
export function orbitControls(app) {
  const { pg } = app;
  const image = $("image");
  let drag = null;

  image.addEventListener("dragstart", (e) => e.preventDefault());
  image.addEventListener("pointerdown", (e) => {
    if (e.button !== 0) return;
    e.preventDefault();
    image.focus({ preventScroll: true });
    drag = { id: e.pointerId, x: e.clientX, y: e.clientY, moved: 0 };
    image.setPointerCapture(e.pointerId);
    pg.dragPointer = e.pointerId;
    image.classList.add("dragging");
    app.live.hold(true);
  });
  image.addEventListener("pointermove", (e) => {
    if (!drag || e.pointerId !== drag.id || !(e.buttons & 1)) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (!dx && !dy) return;
    drag.x = e.clientX; drag.y = e.clientY;
    moveCamera((c) => orbit(c, dx, dy), drag.moved++ === 0 ? "new" : true);
  });
  function endDrag(e) {
    if (!drag || (e && e.pointerId !== drag.id)) return;
    drag = null;
    image.classList.remove("dragging");
    app.live.hold(false);
  }
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) image.addEventListener(type, endDrag);

  function moveCamera(f, continuous = true) {
    const scene = app.state.scene;
    scene.camera = f(scene.camera || app.schema.default(["camera"]));
    app.changed({ path: ["camera", "eye"], continuous });
    // The eye's boxes follow without rebuilding the form.
    const eye = app.form.container.querySelectorAll('.field[data-loc="camera.eye"] input');
    eye.forEach((inp, i) => { inp.value = scene.camera.eye[i]; });
  }

  image.addEventListener("wheel", (e) => {
    e.preventDefault();
    const dy = e.deltaMode === 1 ? e.deltaY * 33 : e.deltaY;
    moveCamera((c) => zoom(c, dy));
  }, { passive: false });

  image.addEventListener("keydown", (e) => {
    const k = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] }[e.key];
    if (k) {
      e.preventDefault();
      // An arrow turns the object the way a drag that way would.
      moveCamera((c) => orbit(c, k[0] * DEG_PER_KEY, k[1] * DEG_PER_KEY, 1));
    } else if (["+", "=", "-", "_"].includes(e.key)) {
      e.preventDefault();
      moveCamera((c) => zoom(c, ["+", "="].includes(e.key) ? -100 : 100));
    }
  });

  // A slider held down is a drag: previews until it is released.
  $("controls").addEventListener("pointerdown", (e) => {
    if (!(e.target instanceof HTMLInputElement) || e.target.type !== "range") return;
    app.live.hold(true);
    const release = () => { window.removeEventListener("pointerup", release); window.removeEventListener("pointercancel", release); app.live.hold(false); };
    window.addEventListener("pointerup", release);
    window.addEventListener("pointercancel", release);
  });
}
