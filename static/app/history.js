// Undo and redo over the student's edits, scene and shader in one linear history, in the order
// they happened: one step per gesture (a drag, a run of typing on one field or in one editor),
// Ctrl+Z / Ctrl+Y (and Shift) outside text boxes, and the toolbar's buttons.

import { $ } from "./dom.js";

const STAGES = ["fragment", "vertex"];
const GESTURE_MS = 600; // edits of one field closer than this are one step

// app: {state, changed, shaderPanel (once made), dialects, pg};
// returns {record, replaceShader, updateButtons}.
export function editHistory(app) {
  const { state, pg } = app;
  // A step holds what it changed, as it was: {scene} for a scene edit, {shader: {fragment,
  // vertex}} for a shader edit, both for a reset that empties the shader.  Undoing a step
  // puts back only its part, so a shader step never rewinds the scene, nor the other way.
  const undo = [], redo = [];
  let committed = structuredClone(state.scene); // the scene before the edit under way
  let lastEdit = { at: -Infinity, key: null };
  let replacing = false; // the shader written by undo, redo or reset: not an edit

  // Opens a step, or extends the one under way when the same field changes again soon.
  function step(key, continuous, before) {
    const now = performance.now();
    const same = key && key === lastEdit.key && now - lastEdit.at < GESTURE_MS && continuous !== "new";
    if (!same) {
      undo.push(before());
      if (undo.length > 200) undo.shift();
      redo.length = 0;
    }
    lastEdit = { at: now, key };
    updateButtons();
  }
  const newStep = () => { lastEdit = { at: -Infinity, key: null }; };

  // A scene edit (changes.js); extra: more of the state as it was, for a step that changed it too.
  function record(path, continuous, extra = null) {
    const before = committed;
    step((path || []).join("."), continuous, () => ({ scene: before, ...extra }));
    committed = structuredClone(state.scene);
  }

  // The shader panel writes each edit of an editor into state.shader: watching those writes
  // makes every change of a source a step (typing, the example, a suggestion applied) with no
  // hook in the panel.  A burst of typing in one editor is one step; a pause of GESTURE_MS, a
  // compile, or an edit elsewhere starts the next.  Writes before the page is ready (the
  // shader from the address) are where the history starts, not edits.
  for (const stage of STAGES) {
    let text = state.shader[stage];
    Object.defineProperty(state.shader, stage, {
      enumerable: true,
      configurable: true,
      get: () => text,
      set: (value) => {
        if (value !== text && pg.ready && !replacing) step(`shader.${stage}`, false, () => ({ shader: pick(state.shader, STAGES) }));
        text = value;
      },
    });
  }
  $("run-shader").addEventListener("click", newStep);
  document.addEventListener("keydown", (e) => {
    if ((e.ctrlKey || e.metaKey) && e.key === "Enter") newStep(); // the editors' compile
  }, true);

  // Puts shader values back (undo, redo, reset), unrecorded: the state, the editors, "use my
  // shader" and the dialect picker.  Returns what they replaced, for the opposite step.
  function replaceShader(values) {
    const old = pick(state.shader, Object.keys(values));
    replacing = true;
    try { Object.assign(state.shader, values); } finally { replacing = false; }
    if ("use" in values) $("use-shader").checked = state.shader.use;
    if ("dialect" in values && app.dialects) $("dialect").value = state.shader.dialect ?? app.dialects.default;
    // The editors show the state once loaded; when they are, their text follows it now.
    app.shaderPanel.loadEditors().then((editors) => {
      replacing = true;
      try { for (const s of STAGES) editors[s].text = state.shader[s]; } finally { replacing = false; }
    });
    app.saveHash();
    return old;
  }

  function updateButtons() {
    $("undo").disabled = undo.length === 0;
    $("redo").disabled = redo.length === 0;
    pg.history = { undo: undo.length, redo: redo.length };
  }

  function travel(from, to) {
    if (!from.length) return;
    const back = from.pop(), forth = {};
    if (back.scene) {
      forth.scene = structuredClone(state.scene);
      state.scene = back.scene;
    }
    if (back.shader) forth.shader = replaceShader(back.shader);
    to.push(forth);
    committed = structuredClone(state.scene);
    newStep();
    updateButtons();
    app.changed({ structural: true, record: false });
  }

  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.altKey) return;
    const key = e.key.toLowerCase();
    if (key !== "z" && key !== "y") return;
    if (editable(document.activeElement)) return; // text boxes and the editor keep their own undo
    e.preventDefault();
    if (key === "y" || e.shiftKey) travel(redo, undo);
    else travel(undo, redo);
  });
  $("undo").addEventListener("click", () => travel(undo, redo));
  $("redo").addEventListener("click", () => travel(redo, undo));

  return { record, replaceShader, updateButtons };
}

function pick(o, keys) {
  return Object.fromEntries(keys.map((k) => [k, o[k]]));
}

function editable(el) {
  return el && (el.isContentEditable || el.tagName === "TEXTAREA" || (el.tagName === "INPUT" && !["range", "checkbox", "color", "file", "button"].includes(el.type)));
}
