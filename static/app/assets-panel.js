// The assets the form offers (built-in and uploaded images, cubemaps, meshes) and the
// material presets, from the service; an upload adds one and puts it on the scene.

import { getJson, uploadAsset } from "../api.js";

// app: {state, form, changed}; returns {load}.
export function assetsPanel(app) {
  const { form } = app;

  async function refresh() {
    const listing = await getJson("/v1/assets");
    const all = [...listing.builtin];
    for (const id of listing.uploaded) {
      try { all.push(await getJson(`/v1/assets/${id}`)); } catch { /* gone */ }
    }
    form.assets = {
      images: all.filter((a) => a.kind === "image"),
      cubemaps: all.filter((a) => a.kind === "cubemap"),
      meshes: all.filter((a) => a.kind === "mesh" && !a.builtin),
    };
  }

  // An upload's error is thrown back to the form, which shows it at the upload control.
  form.onUpload = async (file, kind) => {
    const meta = await uploadAsset(file, kind);
    await refresh();
    const scene = app.state.scene;
    if (kind === "mesh") scene.mesh = { asset: meta.id };
    else scene.material = { ...(scene.material || {}), diffuse_map: meta.id };
    app.changed({ structural: true, path: kind === "mesh" ? ["mesh", "asset"] : ["material", "upload"] });
  };

  // The material presets and the assets, before the form is first drawn.
  async function load() {
    form.materials = (await getJson("/v1/materials")).materials;
    await refresh();
  }

  return { load };
}
