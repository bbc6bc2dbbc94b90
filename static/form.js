// Controls for every field of the scene contract, bound to JSON paths: the widgets
// (form/widgets.js), one module per section, the errors beside their controls
// (form/errors.js) and the physics shown in the form (form/physics.js).  Every enum and
// default comes from GET /v1/schema (the SceneSchema passed in); the ranges of sliders are
// the playground's own choice of what is worth dragging through.  The basic sections come
// first and open (what a first-timer changes); the advanced ones follow, collapsed.

import { Widgets } from "./form/widgets.js";
import { clearErrors, fieldFor, showErrorAt, showErrors } from "./form/errors.js";
import { cameraSection, meshSection, modelSection } from "./form/geometry.js";
import { materialSection } from "./form/material.js";
import { drawLightPlots, lightsSection } from "./form/lights.js";
import { outputSection, qualitySection, shadingSection } from "./form/variant.js";
import { environmentSection } from "./form/environment.js";
import { pruneTips } from "./glossary.js";

export { messageOf } from "./form/errors.js";
export { defaultIntensity, effectiveAttenuation } from "./form/physics.js";

export class SceneForm extends Widgets {
  constructor(container, schema, getScene, onChange) {
    super(container, schema, getScene, onChange);
    this.assets = { images: [], cubemaps: [], meshes: [] };
    this.materials = [];
    this.note = ""; // a line shown above the lights (what a model switch did to them)
  }

  render() {
    this.container.replaceChildren(meshSection(this), shadingSection(this), materialSection(this), lightsSection(this),
      cameraSection(this), modelSection(this), qualitySection(this), outputSection(this), environmentSection(this));
    pruneTips();
    this.drawPlots();
  }

  // What follows the scene without a new form: the plots and the lines beside fields.
  drawPlots() {
    drawLightPlots(this);
    this.refreshNotes();
  }

  // Each error beside its control (see form/errors.js); returns the errors no control took.
  showErrors(errors, edited) {
    return showErrors(this.container, errors, edited);
  }

  fieldFor(loc) {
    return fieldFor(this.container, loc);
  }

  showErrorAt(f, message) {
    showErrorAt(f, message);
  }

  showError(loc, message) {
    return this.showErrors([{ loc, message }]).length === 0;
  }

  clearErrors() {
    clearErrors(this.container);
  }
}
