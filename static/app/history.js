// Undo and redo over scene edits: one step per gesture, Ctrl+Z / Ctrl+Y (and Shift) outside
// text boxes, and the toolbar's buttons.

import { $ } from "./dom.js";

// app: {state, changed, pg}; returns {record, updateButtons}.
export function editHistory(app) {
  const { state, pg } = app;
  const undo = [], redo = [];
  let committed = structuredClone(state.scene); // the state before the edit under way
  let lastEdit = { at: -Infinity, key: null };

  function record(path, continuous) {
    const key = (path || []).join(".");
    const now = performance.now();
    // One step per gesture: a drag or a run of typing on one field within 600 ms is one edit.
    const same = key && key === lastEdit.key && now - lastEdit.at < 600 && continuous !== "new";
    if (!same) {
      undo.push(committed);
      if (undo.length > 200) undo.shift();
      redo.length = 0;
    }
    lastEdit = { at: now, key };
    committed = structuredClone(state.scene);
    updateButtons();
  }

  function updateButtons() {
    $("undo").disabled = undo.length === 0;
    $("redo").disabled = redo.length === 0;
    pg.history = { undo: undo.length, redo: redo.length };
  }

  function travel(from, to) {
    if (!from.length) return;
    to.push(structuredClone(state.scene));
    state.scene = from.pop();
    committed = structuredClone(state.scene);
    lastEdit = { at: -Infinity, key: null };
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

  return { record, updateButtons };
}

function editable(el) {
  return el && (el.isContentEditable || el.tagName === "TEXTAREA" || (el.tagName === "INPUT" && !["range", "checkbox", "color", "file", "button"].includes(el.type)));
}
