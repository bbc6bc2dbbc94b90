// The shader tab: the student's fragment and vertex shaders in CodeMirror (loaded lazily),
// compile errors at their lines, the dialect picker, the composed GLSL (POST /v1/shader), and
// "Compare with the built-in" (POST /v1/compare).

import { postJson } from "../api.js";
import { messageOf } from "../form.js";
import { decodeShader } from "../share.js";
import { showMetrics } from "./compare.js";
import { $, fillChoices, say } from "./dom.js";

// app: {state, schema, dialects, requests, changed, saveHash, showApiError, tabs, pg};
// returns {loadEditors, showCompileErrors, refreshComposed, restore}.
export function shaderPanel(app) {
  const { state, pg, dialects } = app;
  let editors = null; // loaded lazily with CodeMirror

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
    pg.editorReady = true;
    return editors;
  }

  function shaderEdited(stage, text) {
    state.shader[stage] = text;
    app.saveHash();
  }

  function showCompileErrors(errors) {
    const list = $("compile-errors");
    list.replaceChildren();
    for (const e of errors) {
      const item = document.createElement("li");
      item.textContent = e.line ? `${e.stage} line ${e.line}: ${e.message}` : `${e.stage}: ${e.message}`;
      list.appendChild(item);
    }
    pg.compileErrors = errors;
    if (!editors) return;
    for (const stage of ["fragment", "vertex"]) editors[stage].showErrors(errors.filter((e) => e.stage === stage));
    if (errors.some((e) => e.stage === "vertex")) $("vertex-details").open = true;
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
