// The form's controls, each bound to a JSON path of the scene.  Each control's wrapper (a
// .field) carries data-loc (the path joined by "."), so an API error's loc finds it.  Enums
// and defaults come from the schema; slider spans are the caller's choice.  Each field's
// label explains its term (glossary.js, by the field's path) on hover and focus.

import { getPath, setPath, locKey, toHex, fromHex } from "../scene-path.js";
import { attachTip, noteFor, termFor } from "../glossary.js";
import { messageOf, showErrorAt } from "./errors.js";

let uid = 0;

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k === "dataset") Object.assign(e.dataset, v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children) if (c != null) e.append(c);
  return e;
}

export class Widgets {
  constructor(container, schema, getScene, onChange) {
    this.container = container;
    this.schema = schema;
    this.getScene = getScene; // () => the scene object (mutated in place)
    this.onChange = onChange; // (structural, {path, continuous}) => void
    this.onUpload = async () => {};
    this.opened = {}; // a collapsible section's key -> open, as the user left it (kept across renders)
    this.lines = new Map(); // element -> (form) => its text: lines that follow the scene
    // An edit that redraws nothing (a number typed) still rewrites those lines; the field's
    // own listener has written the scene by the time the event bubbles here.
    for (const type of ["input", "change"]) container.addEventListener(type, () => this.refreshNotes());
  }

  // The value at a path, else the given fallback, else the schema's default for it.
  value(path, fallback) {
    const v = getPath(this.getScene(), path);
    if (v !== undefined) return v;
    if (fallback !== undefined) return fallback;
    return this.schema.default(path, this.getScene());
  }

  set(path, value, structural = false, continuous = false) {
    setPath(this.getScene(), path, value);
    this.onChange(structural, { path, continuous });
  }

  bounds(path, opts) {
    const r = this.schema.range(path, this.getScene());
    return { min: opts.min ?? r.min, max: opts.max ?? r.max };
  }

  field(path, label, ...inputs) {
    const labelEl = el("label", { for: inputs[0].id }, label);
    const f = el("div", { class: "field", dataset: { loc: locKey(path) } },
      labelEl, ...inputs, el("span", { class: "field-error", role: "alert" }));
    const text = termFor(path) ?? this.describe(path);
    if (text) attachTip(labelEl, text, inputs);
    // A line that follows the scene (a physical light's scale).
    const note = noteFor(path);
    if (note) f.insertBefore(this.line(() => note(this, path), "term-note", "span"), f.querySelector(".field-error"));
    return f;
  }

  // A line whose words follow the scene: text(form) now, and again after every edit.
  line(text, cls, tag = "p") {
    const e = el(tag, { class: cls });
    e.textContent = text(this) || "";
    this.lines.set(e, text);
    return e;
  }

  // The schema's own description of a field, for a term the glossary leaves out.
  describe(path) {
    try {
      return this.schema.leaf(path, this.getScene())?.description;
    } catch {
      return undefined;
    }
  }

  refreshNotes() {
    for (const [e, text] of this.lines) {
      if (e.isConnected) e.textContent = text(this) || "";
      else this.lines.delete(e);
    }
  }

  number(path, label, { min, max, step = "any", fallback, structural = false, write } = {}) {
    const id = `f${uid++}`;
    const b = this.bounds(path, { min, max });
    const value = this.value(path, fallback);
    const input = el("input", { type: "number", id, min: b.min, max: b.max, step, value: value ?? "" });
    input.addEventListener("input", () => {
      if (input.value === "" || Number.isNaN(Number(input.value))) return;
      if (write) write(Number(input.value));
      else this.set(path, Number(input.value), structural);
    });
    return this.field(path, label, input);
  }

  integer(path, label, opts = {}) {
    return this.number(path, label, { step: 1, ...opts, write: (v) => { if (Number.isInteger(v)) this.set(path, v, opts.structural); } });
  }

  // A range for dragging (the playground's span) and a number box for the exact value.
  slider(path, label, { min, max, step, fallback }) {
    const id = `f${uid++}`;
    const current = this.value(path, fallback);
    const range = el("input", { type: "range", id, min, max, step, value: current });
    const b = this.bounds(path, {});
    const box = el("input", { type: "number", min: b.min, max: b.max, step: "any", value: current, "aria-label": `${label} (exact value)` });
    range.addEventListener("input", () => { box.value = range.value; this.set(path, Number(range.value), false, true); });
    box.addEventListener("input", () => {
      if (box.value === "" || Number.isNaN(Number(box.value))) return;
      range.value = box.value;
      this.set(path, Number(box.value));
    });
    return this.field(path, label, range, box);
  }

  vec3(path, label, fallback) {
    const current = this.value(path, fallback) || [0, 0, 0];
    const inputs = ["x", "y", "z"].map((axis, i) => {
      const input = el("input", { type: "number", step: "any", id: `f${uid++}`, value: current[i], "aria-label": `${label} ${axis}` });
      input.addEventListener("input", () => {
        if (input.value === "" || Number.isNaN(Number(input.value))) return;
        const v = [...(this.value(path, fallback) || [0, 0, 0])];
        v[i] = Number(input.value);
        this.set(path, v);
      });
      return input;
    });
    return this.field(path, label, ...inputs);
  }

  color(path, label, fallback) {
    const f = this.vec3(path, label, fallback);
    const picker = el("input", { type: "color", value: toHex(this.value(path, fallback) || [1, 1, 1]), "aria-label": `${label} colour picker` });
    picker.addEventListener("input", () => {
      const rgb = fromHex(picker.value);
      f.querySelectorAll("input[type=number]").forEach((inp, i) => { inp.value = rgb[i]; });
      this.set(path, rgb, false, true);
    });
    const described = f.querySelector("input").getAttribute("aria-describedby");
    if (described) picker.setAttribute("aria-describedby", described);
    f.insertBefore(picker, f.querySelector(".field-error"));
    return f;
  }

  // A menu of the schema's enum at the path (or the options given).
  // ``current``: the value shown as chosen, where the path holds more than it (the mesh
  // object, shown by its primitive or asset id).
  select(path, label, options, { fallback, structural = true, onPick, cls, current: shown } = {}) {
    const id = `f${uid++}`;
    const opts = options || this.schema.enum(path, this.getScene()) || [];
    const current = String(shown ?? this.value(path, fallback) ?? "");
    const s = el("select", { id, class: cls });
    for (const o of opts) {
      const [value, text] = Array.isArray(o) ? o : [o, o];
      const opt = el("option", { value }, text);
      if (String(value) === current) opt.selected = true;
      s.append(opt);
    }
    s.addEventListener("change", () => (onPick ? onPick(s.value) : this.set(path, s.value, structural)));
    return this.field(path, label, s);
  }

  checkbox(path, label, fallback) {
    const id = `f${uid++}`;
    const box = el("input", { type: "checkbox", id });
    box.checked = Boolean(this.value(path, fallback));
    box.addEventListener("change", () => this.set(path, box.checked));
    return this.field(path, label, box);
  }

  upload(loc, label, accept, kind) {
    const input = el("input", { type: "file", id: `f${uid++}`, accept });
    input.addEventListener("change", async () => {
      if (!input.files[0]) return;
      const f = input.closest(".field");
      f.querySelector(".field-error").textContent = "";
      input.removeAttribute("aria-invalid");
      f.querySelector(".upload-status").textContent = `uploading ${input.files[0].name}…`;
      try {
        await this.onUpload(input.files[0], kind);
      } catch (e) {
        // The upload's error belongs to the upload control, in the service's words.
        showErrorAt(f, messageOf(e));
        f.querySelector(".upload-status").textContent = "";
        return;
      }
      const done = this.container.querySelector(`.field[data-loc="${locKey(loc)}"] .upload-status`);
      if (done) done.textContent = `uploaded ${input.files[0].name}`;
    });
    const field = this.field(loc, label, input);
    field.insertBefore(el("span", { class: "upload-status", role: "status" }), field.querySelector(".field-error"));
    return field;
  }

  // A group of fields: a fieldset, always open; or, with {title, advanced: true, key}, a
  // <details> closed at first (what a first-timer can leave for later), which stays as the
  // user left it when the form is drawn again.  key (default: the title) also finds the
  // summary's explanation in the glossary.
  section(title, ...children) {
    const o = typeof title === "object" ? title : { title };
    if (!o.advanced) return el("fieldset", {}, el("legend", {}, o.title), ...children);
    const key = o.key || o.title;
    const summary = el("summary", {}, o.title);
    const d = el("details", { class: "section advanced", dataset: { section: key } }, summary, ...children);
    d.open = this.opened[key] ?? false;
    d.addEventListener("toggle", () => { this.opened[key] = d.open; });
    const text = termFor(key);
    if (text) attachTip(summary, text, [summary]);
    return d;
  }
}

// What a menu calls an asset: a built-in by its id, an upload by the file name it was
// uploaded under (GET /v1/assets/{id}'s name), else by the start of its hash.
export function assetLabel(a) {
  if (a.builtin || String(a.id).startsWith("builtin:")) return a.id;
  return a.name || `uploaded ${a.id.slice(7, 15)}…`;
}
