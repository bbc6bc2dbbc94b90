// The playground: every knob of the scene, rendered live by the service.  This module
// assembles it: the schema (GET /v1/schema), the shared state (app/state.js), and one module
// per concern, each handed `app`, the object that joins them (state, schema, form, live
// preview, and what each module gives the others).

import { getJson } from "./api.js";
import { SceneForm } from "./form.js";
import { SceneSchema } from "./schema.js";
import { readHash } from "./share.js";
import { $ } from "./app/dom.js";
import { pg } from "./app/probe.js";
import { createState } from "./app/state.js";
import { dialectsOf, requests } from "./app/request.js";
import { editHistory } from "./app/history.js";
import { changes } from "./app/changes.js";
import { imageBox } from "./app/image.js";
import { apiErrors } from "./app/errors.js";
import { livePreview } from "./app/preview.js";
import { orbitControls } from "./app/orbit.js";
import { lightHandle } from "./app/light-handle.js";
import { toolbar } from "./app/toolbar.js";
import { tabs } from "./app/tabs.js";
import { explainPage } from "./glossary.js";
import { shaderPanel } from "./app/shader-panel.js";
import { comparePanel } from "./app/compare.js";
import { tradeoffPanel } from "./app/tradeoff-panel.js";
import { assetsPanel } from "./app/assets-panel.js";
import { session } from "./app/session.js";
import { lectureMenu } from "./app/lecture.js";

export { curlCommand } from "./app/toolbar.js";

const schema = await SceneSchema.load(getJson);
const hashed = readHash(location.hash);
const state = createState(hashed.scene || schema.startingScene());
const app = { schema, state, pg, dialects: dialectsOf(schema) };
app.requests = requests(schema, state, app.dialects);
app.form = new SceneForm($("controls"), schema, () => state.scene, (structural, info) => app.changed({ structural, ...info }));
app.history = editHistory(app);
Object.assign(app, changes(app)); // changed(), saveHash()
app.image = imageBox(app);
app.showApiError = apiErrors(app);
app.live = livePreview(app);
orbitControls(app);
app.lightHandle = lightHandle(app);
toolbar(app);
explainPage(); // the page's own terms (data-term): their one-line explanations
app.tabs = tabs(() => app.shaderPanel.loadEditors());
app.shaderPanel = shaderPanel(app);
comparePanel(app);
tradeoffPanel(app);
lectureMenu(app).catch((e) => app.showApiError(e)); // the menu's data did not load: said, the rest works
const assets = assetsPanel(app);

async function loadAssets() {
  try {
    await assets.load();
  } catch (e) {
    app.showApiError(e);
  }
}
session(async () => { await loadAssets(); app.form.render(); app.live.refresh(); });
await loadAssets();
if (hashed.shader) await app.shaderPanel.restore(hashed.shader);
app.form.render();
$("scene").value = JSON.stringify(state.scene, null, 2);
app.image.updateBox();
app.history.updateButtons();
pg.ready = true;
app.live.refresh();
