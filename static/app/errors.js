// An API error shown: a shader's compile and interface errors in the shader tab; every other error beside its control
// (the one the user edited for a rule of two fields), the ones no control takes listed under
// the image.  The last good image stays.

import { ApiError } from "../api.js";
import { messageOf } from "../form.js";
import { $ } from "./dom.js";

const SHADER_ERRORS = ["shader_compile_error", "shader_interface_error"];

// app: {state, form, shaderPanel, tabs}; returns showApiError(error, where).
export function apiErrors(app) {
  return function showApiError(e, where = null) {
    const errorBox = $("error");
    errorBox.replaceChildren();
    // A shader's errors, compile or interface, go beside the editor, never under the image.
    if (e instanceof ApiError && SHADER_ERRORS.includes(e.body.type)) {
      app.shaderPanel.showCompileErrors(e.body.errors || [{ stage: null, message: e.body.message }], e.body.type);
      app.tabs.select("shader");
      return;
    }
    if (!(e instanceof ApiError)) { errorBox.textContent = String(e.message || e); return; }
    const all = e.body.errors && e.body.errors.length ? e.body.errors : [{ loc: e.body.loc, message: e.body.message }];
    const left = where ? [] : app.form.showErrors(all, app.state.lastEdited);
    if (where) app.form.showErrorAt(where, messageOf(e));
    const head = document.createElement("p");
    head.textContent = left.length === all.length ? "Not rendered:" : `Not rendered: ${all.length === 1 ? "the error is" : `${all.length} errors are`} beside ${all.length === 1 ? "its control" : "their controls"}${left.length ? "; and:" : "."}`;
    errorBox.append(head);
    if (left.length) {
      const list = document.createElement("ul");
      for (const x of left) {
        const li = document.createElement("li");
        li.textContent = x.loc && x.loc.length && !x.message.startsWith(x.loc.join(".")) ? `${x.loc.join(".")}: ${x.message}` : x.message;
        list.append(li);
      }
      errorBox.append(list);
    }
  };
}
