// Compare two variants of the scene (a field, two of its values): both rendered, and the
// compare endpoint's FLIP, PSNR, SSIM and heatmap.

import { postJson } from "../api.js";
import { addHeatmapScale } from "../heatmap-scale.js";
import { $, fillChoices } from "./dom.js";

// The compare endpoint's scores into the elements named prefix-flip, prefix-psnr, ...
export function showMetrics(data, prefix) {
  const s = data.scores;
  $(`${prefix}-flip`).textContent = s.flip.toPrecision(3);
  $(`${prefix}-psnr`).textContent = s.psnr.toFixed(2);
  $(`${prefix}-max`).textContent = String(s.max_abs);
  $(`${prefix}-ssim`).textContent = s.ssim.toFixed(4);
  $(`${prefix}-over`).textContent = s.over_tolerance_pct.toFixed(2);
}

// app: {state, schema, requests, image, showApiError}.
export function comparePanel(app) {
  const compareUrls = [];

  async function compareVariants() {
    const field = $("compare-field").value;
    const a = app.requests.cleaned(app.state.scene), b = app.requests.cleaned(app.state.scene);
    a[field] = $("compare-a").value;
    b[field] = $("compare-b").value;
    try {
      const [ra, rb] = await Promise.all([postJson("/v1/render", a), postJson("/v1/render", b)]);
      while (compareUrls.length) app.image.revoke(compareUrls.pop());
      for (const [id, r] of [["compare-image-a", ra], ["compare-image-b", rb]]) {
        const url = app.image.trackUrl(await r.blob());
        compareUrls.push(url);
        $(id).src = url;
      }
      const data = await (await postJson("/v1/compare", { a, b })).json();
      showMetrics(data, "cmp");
      $("compare-heatmap").src = data.heatmap;
      $("compare-results").hidden = false;
    } catch (e) {
      app.showApiError(e);
    }
  }

  function fillCompareChoices() {
    const field = $("compare-field").value;
    const choices = app.schema.enum([field]);
    fillChoices($("compare-a"), choices, field === "shading" ? "gouraud" : "phong");
    fillChoices($("compare-b"), choices, field === "shading" ? "phong" : "blinn_phong");
  }

  addHeatmapScale($("compare-heatmap"), "Difference of A and B as FLIP sees it: each pixel from 0 (black: no visible difference) to 1 (pale yellow: the most visible).");
  $("compare-field").addEventListener("change", fillCompareChoices);
  $("compare-variants").addEventListener("click", compareVariants);
  fillCompareChoices();
}
