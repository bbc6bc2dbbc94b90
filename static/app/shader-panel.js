// The shader tab: the student's fragment and vertex shaders in CodeMirror (loaded lazily),
// compile and interface errors beside the editor (the first, the rest folded, a fix a click), the dialect picker, the composed GLSL (POST /v1/shader), and
// "Compare with the built-in" (POST /v1/compare).

import { postJson } from "../api.js";
import { messageOf } from "../form.js";
import { decodeShader } from "../share.js";
import { showMetrics } from "./compare.js";
import { $, fillChoices, say } from "./dom.js";
import { addHeatmapScale } from "../heatmap-scale.js";

// app: {state, schema, dialects, requests, changed, saveHash, showApiError, tabs, pg};
// returns {loadEditors, showCompileErrors, refreshComposed, restore}.
export function shaderPanel(app) {
  const { state, pg, dialects } = app;
  let editors = null; // loaded lazily with CodeMirror
  let shown = { errors: [], type: null }; // the last answer's shader errors
  addHeatmapScale($("heatmap"), "Your shader against the built-in as FLIP sees it: each pixel from 0 (black: no visible difference) to 1 (pale yellow: the most visible).");

  async function loadEditors() {
    if (editors) return editors;
    const { ShaderEditor } = await import("../editor.js");
    const onRun = () => runShader();
    editors = {
      fragment: new ShaderEditor($("fragment-editor"), { labelId: "fragment-label", onRun, onChange: (t) => shaderEdited("fragment", t), minLines: 16 }),
      vertex: new ShaderEditor($("vertex-editor"), { labelId: "vertex-label", onRun, onChange: (t) => shaderEdited("vertex", t), minLines: 8 }),
    };
    editors.fragment.text = state.shader.fragment;
    editors.vertex.text = state.shader.vertex;
    if (state.shader.vertex) $("vertex-details").open = true;
    pg.editors = editors;
    markEditors(); // an error answered before the editors loaded
    pg.editorReady = true;
    return editors;
  }

  function shaderEdited(stage, text) {
    state.shader[stage] = text;
    app.saveHash();
  }

  // A shader's errors (a 422 shader_compile_error or shader_interface_error; [] after an
  // image), beside the editor: the first in full, the rest folded under "N more errors", and
  // each distinct `fix` of the answer as a button.  Replaces the markers every time.
  function showCompileErrors(errors, type = "shader_compile_error") {
    const list = $("compile-errors");
    list.replaceChildren();
    const [first, ...rest] = errors;
    if (first) list.append(errorItem(first));
    const fixes = distinctFixes(errors);
    if (fixes.length) list.append(fixItem(fixes));
    if (rest.length) list.append(foldedItem(rest, type));
    shown = { errors, type };
    pg.compileErrors = errors;
    pg.shaderErrorType = errors.length ? type : null;
    markEditors();
  }

  function markEditors() {
    if (!editors) return; // marked once they load
    const { errors, type } = shown;
    // A compiler's later errors mostly follow from its first (an undeclared name makes each
    // use of it an error, and each call taking it a list of overloads): only the first is
    // marked.  The interface's errors are each a name of its own, each marked.
    const marked = type === "shader_compile_error" ? errors.slice(0, 1) : errors;
    for (const stage of ["fragment", "vertex"]) editors[stage].showErrors(marked.filter((e) => e.stage === stage));
    if (marked.some((e) => e.stage === "vertex")) $("vertex-details").open = true;
  }

  function errorItem(e) {
    const item = document.createElement("li");
    const where = e.line ? `${e.stage} line ${e.line}: ` : e.stage ? `${e.stage}: ` : "";
    item.textContent = `${where}${shortened(e.message)}${e.suggestion ? ` (${e.suggestion})` : ""}`;
    return item;
  }

  function foldedItem(rest, type) {
    const item = document.createElement("li");
    const details = document.createElement("details");
    const summary = document.createElement("summary");
    const n = `${rest.length} more error${rest.length === 1 ? "" : "s"}`;
    summary.textContent = type === "shader_compile_error" ? `${n} (often caused by the first: fix it and compile again)` : n;
    const inner = document.createElement("ul");
    inner.append(...rest.map(errorItem));
    details.append(summary, inner);
    item.append(details);
    item.className = "more-errors";
    return item;
  }

  function fixItem(fixes) {
    const item = document.createElement("li");
    item.className = "shader-fixes";
    for (const fix of fixes) {
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = fixLabel(fix);
      button.addEventListener("click", () => applyFix(fix));
      item.append(button);
    }
    return item;
  }

  // A 422's `fix` merged into the shader (docs/api.md), then compiled and rendered.
  // One undo step: Undo puts back the shader's fields as they were (the dialect, say).
  function applyFix(fix) {
    const merged = Object.fromEntries(Object.entries(fix).map(([k, v]) =>
      [k, v && typeof v === "object" && !Array.isArray(v) ? { ...(state.shader[k] || {}), ...v } : v]));
    const before = app.history.replaceShader({ ...merged, use: true });
    app.history.record(["shader", "fix"], "new", { shader: before });
    pg.fixesApplied = (pg.fixesApplied || 0) + 1;
    app.changed({ path: ["shader"], record: false });
  }

  function runShader() {
    state.shader.use = true;
    $("use-shader").checked = true;
    app.changed({ path: ["shader"], record: false });
  }

  $("run-shader").addEventListener("click", runShader);
  $("use-shader").addEventListener("change", () => {
    state.shader.use = $("use-shader").checked;
    app.changed({ path: ["shader"], record: false });
  });
  $("example").addEventListener("click", async () => {
    await loadEditors();
    editors.fragment.text = await (await fetch("/examples/blinn_phong.frag")).text();
  });

  if (dialects) {
    $("dialect-field").hidden = false;
    $("dialect").replaceChildren(...dialects.list.map((d) => { const o = document.createElement("option"); o.value = d; o.textContent = d; return o; }));
    $("dialect").addEventListener("change", () => {
      state.shader.dialect = $("dialect").value;
      app.saveHash();
      if (state.shader.use) app.changed({ path: ["shader", "dialect"], record: false });
    });
  }

  // The composed GLSL follows the scene: refreshed after each full-quality image while open.
  let composedSeq = 0;
  async function refreshComposed() {
    if (!$("composed").open) return;
    const seq = ++composedSeq;
    try {
      const data = await (await postJson("/v1/shader", app.requests.cleaned(state.scene))).json();
      if (seq !== composedSeq) return;
      $("glsl").textContent = `// key: ${JSON.stringify(data.key)}\n// --- vertex ---\n${data.vertex}\n// --- fragment ---\n${data.fragment}`;
      pg.composedKey = data.key;
    } catch (e) {
      if (seq === composedSeq) $("glsl").textContent = `// ${messageOf(e)}`;
    }
  }
  $("composed").addEventListener("toggle", refreshComposed);

  async function compareWithBuiltin() {
    const builtin = app.requests.cleaned(state.scene);
    delete builtin.shader;
    builtin.lighting = $("variant").value;
    const mine = app.requests.cleaned(state.scene);
    if (app.requests.studentShader()) mine.shader = app.requests.studentShader();
    try {
      const data = await (await postJson("/v1/compare", { a: builtin, b: mine })).json();
      showMetrics(data, "m");
      $("metrics").hidden = false;
      $("heatmap").src = data.heatmap;
      $("heatmap").hidden = false;
    } catch (e) {
      app.showApiError(e);
    }
  }
  $("compare").addEventListener("click", compareWithBuiltin);
  fillChoices($("variant"), app.schema.enum(["lighting"]).filter((m) => m !== "unlit"), "blinn_phong");

  // The shader an address carries (share.js), restored into the editor's state and shown.
  async function restore(encoded) {
    try {
      Object.assign(state.shader, await decodeShader(encoded));
    } catch {
      say("The shader in the address could not be read; it was left out.");
    }
    $("use-shader").checked = state.shader.use;
    if (dialects && state.shader.dialect) $("dialect").value = state.shader.dialect;
    app.tabs.select("shader");
  }

  return { loadEditors, showCompileErrors, refreshComposed, restore };
}

// Mesa lists every overload after a call that matches none ("...; candidates are:; float
// max(float, float); ..." is 28 of them for max): the count and the first few are kept.
const CANDIDATES_SHOWN = 3;
export function shortened(message) {
  const m = /^(.*?);\s*candidates are:;?\s*(.*)$/s.exec(message || "");
  if (!m) return message;
  const all = m[2].split(/;\s*/).filter(Boolean);
  return `${m[1]} (${all.length} candidates: ${all.slice(0, CANDIDATES_SHOWN).join("; ")}${all.length > CANDIDATES_SHOWN ? "; …" : ""})`;
}

// Each fix once: the interface gives the same one for every name of the other dialect.
function distinctFixes(errors) {
  const seen = new Map();
  for (const e of errors) if (e.fix && typeof e.fix === "object") seen.set(JSON.stringify(e.fix), e.fix);
  return [...seen.values()];
}

function fixLabel(fix) {
  const keys = Object.keys(fix);
  if (keys.length === 1 && keys[0] === "dialect") return `Use the ${fix.dialect} dialect`;
  return `Apply ${JSON.stringify(fix)}`;
}
