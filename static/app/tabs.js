// The tabs beside the image: the scene's controls and the shader editor (arrow keys switch).

import { $ } from "./dom.js";

// onShader() runs when the shader tab opens (it loads the editors); returns {select}.
export function tabs(onShader) {
  function select(name) {
    for (const t of ["scene", "shader"]) {
      const on = t === name;
      $(`tab-${t}`).setAttribute("aria-selected", String(on));
      $(`tab-${t}`).tabIndex = on ? 0 : -1;
      $(`panel-${t}`).hidden = !on;
    }
    if (name === "shader") onShader();
  }
  for (const t of ["scene", "shader"]) $(`tab-${t}`).addEventListener("click", () => select(t));
  document.querySelector(".tabs").addEventListener("keydown", (e) => {
    if (e.key !== "ArrowLeft" && e.key !== "ArrowRight") return;
    const next = $("tab-scene").getAttribute("aria-selected") === "true" ? "shader" : "scene";
    select(next);
    $(`tab-${next}`).focus();
  });
  return { select };
}
