// The toolbar: reset, downloads (PNG, scene JSON), copy as curl, copy the link or the JSON,
// render now.  Undo and redo are history.js's.

import { postJson } from "../api.js";
import { storedToken } from "../auth.js";
import { encodeShader, writeHash } from "../share.js";
import { $, say } from "./dom.js";
import { createState } from "./state.js";

const STAGES = ["fragment", "vertex"];

function shellQuote(s) {
  return `'${s.replace(/'/g, "'\\''")}'`;
}

// The curl command that POSTs this body to the service and saves the PNG.  With a token in
// the tab, the command reads it from $SHADEPLAY_TOKEN: a copied command never holds it.
export function curlCommand(body) {
  const auth = storedToken() ? ` -H "Authorization: Bearer $SHADEPLAY_TOKEN"` : "";
  return `curl -sS -X POST ${shellQuote(`${location.origin}/v1/render`)}${auth} -H 'Content-Type: application/json' --data-binary ${shellQuote(JSON.stringify(body))} -o shadeplay.png`;
}

// The question Reset asks when the student has a shader: "keep", "reset" or "cancel" (the
// button, Escape).  A modal <dialog>, made once here (index.html is the first view's): focus
// moves to "Keep my shader", the choice that loses nothing, and goes back to Reset after.
let resetDialog = null;
function askAboutShader() {
  if (!resetDialog) {
    resetDialog = document.createElement("dialog");
    resetDialog.id = "reset-dialog";
    resetDialog.setAttribute("aria-labelledby", "reset-title");
    resetDialog.setAttribute("aria-describedby", "reset-text");
    resetDialog.innerHTML = `<form method="dialog">
      <h2 id="reset-title">Keep your shader?</h2>
      <p id="reset-text">Reset puts the scene back to the starting scene.  Your shader can stay, or go
        too: the editors emptied and "use my shader" off, so the image is the built-in one.</p>
      <div class="choices">
        <button value="keep" autofocus>Keep my shader</button>
        <button value="reset">Reset the shader too</button>
        <button value="cancel">Cancel</button>
      </div>
    </form>`;
    document.body.append(resetDialog);
  }
  const back = document.activeElement;
  resetDialog.returnValue = "";
  resetDialog.showModal();
  return new Promise((resolve) => {
    resetDialog.addEventListener("close", () => {
      if (back && back.isConnected && typeof back.focus === "function") back.focus();
      resolve(resetDialog.returnValue || "cancel");
    }, { once: true });
  });
}

// app: {state, schema, form, history, requests, image, live, changed, showApiError, pg}.
export function toolbar(app) {
  const { schema, pg } = app;
  const cleaned = () => app.requests.cleaned(app.state.scene);
  // The scene a page opens with: schema.js's starting scene (the schema's defaults with lights
  // that teach).
  const startingScene = () => schema.startingScene();

  // Reset: the scene a page opens with.  With a shader of the student's it asks first, as the
  // shader would otherwise still make the image; one step, so Undo brings both back together.
  $("reset").addEventListener("click", async () => {
    const { shader } = app.state;
    const custom = shader.use || STAGES.some((s) => shader[s].trim());
    const choice = custom ? await askAboutShader() : "keep";
    if (choice === "cancel") return;
    app.state.scene = startingScene();
    app.form.note = "";
    const before = choice === "reset" ? app.history.replaceShader(createState(null).shader) : null;
    app.history.record(["reset"], "new", before && { shader: before });
    app.changed({ structural: true, path: ["reset"], record: false });
    say(`Reset to the starting scene${!custom ? "" : before ? ", your shader emptied" : ", your shader kept"} (Undo brings back what you had).`);
  });

  function download(blob, name) {
    const url = app.image.trackUrl(blob);
    const a = document.createElement("a");
    a.href = url;
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => app.image.revoke(url), 1000);
  }

  $("download-png").addEventListener("click", async () => {
    try {
      const body = cleaned();
      const blob = await (await postJson("/v1/render", body)).blob();
      download(blob, "shadeplay.png");
      say(`Downloaded shadeplay.png (${body.width ?? schema.default(["width"])}×${body.height ?? schema.default(["height"])}, full quality).`);
    } catch (e) {
      app.showApiError(e);
    }
  });
  $("download-json").addEventListener("click", () => {
    download(new Blob([JSON.stringify(cleaned(), null, 2) + "\n"], { type: "application/json" }), "scene.json");
    say("Downloaded scene.json.");
  });

  async function copy(text, what) {
    pg.copied = text;
    try {
      await navigator.clipboard.writeText(text);
      say(`Copied ${what}.`);
    } catch {
      say(`Could not reach the clipboard; ${what}: ${text}`);
    }
  }

  $("copy-curl").addEventListener("click", () => copy(curlCommand(cleaned()), "the curl command for this scene"));
  $("copy-link").addEventListener("click", async () => {
    const shader = app.state.shader.fragment || app.state.shader.vertex ? await encodeShader(app.state.shader) : null;
    history.replaceState(null, "", writeHash(app.state.scene, shader));
    copy(location.href, "the link to this scene and shader");
  });
  $("copy-json").addEventListener("click", () => copy($("scene").value, "the scene JSON"));
  $("render").addEventListener("click", () => app.live.refresh());
}
