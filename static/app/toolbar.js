// The toolbar: reset, downloads (PNG, scene JSON), copy as curl, copy the link or the JSON,
// render now.  Undo and redo are history.js's.

import { postJson } from "../api.js";
import { storedToken } from "../auth.js";
import { encodeShader, writeHash } from "../share.js";
import { $, say } from "./dom.js";

function shellQuote(s) {
  return `'${s.replace(/'/g, "'\\''")}'`;
}

// The curl command that POSTs this body to the service and saves the PNG.  With a token in
// the tab, the command reads it from $SHADEPLAY_TOKEN: a copied command never holds it.
export function curlCommand(body) {
  const auth = storedToken() ? ` -H "Authorization: Bearer $SHADEPLAY_TOKEN"` : "";
  return `curl -sS -X POST ${shellQuote(`${location.origin}/v1/render`)}${auth} -H 'Content-Type: application/json' --data-binary ${shellQuote(JSON.stringify(body))} -o shadeplay.png`;
}

// app: {state, schema, form, requests, image, live, changed, showApiError, pg}.
export function toolbar(app) {
  const { schema, pg } = app;
  const cleaned = () => app.requests.cleaned(app.state.scene);

  $("reset").addEventListener("click", () => {
    app.state.scene = schema.defaultScene();
    app.form.note = "";
    app.changed({ structural: true, path: ["reset"], continuous: "new" });
    say("Reset to the schema's defaults (Undo brings your scene back).");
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
