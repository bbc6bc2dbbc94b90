// Errors beside the control at fault.  The field for a loc is the one whose data-loc is its
// longest prefix; an error on a field's sibling or on the object holding it (a rule of two
// fields: width × height, c1 = c2 = c3 = 0) goes to the field the user edited, when that
// edit made the error.

import { locKey } from "../scene-path.js";

// Places each error at its field in the container; returns the errors no control took.
export function showErrors(container, errors, edited) {
  clearErrors(container);
  const left = [];
  const placed = new Map();
  for (const e of errors) {
    let f = fieldFor(container, e.loc || []);
    if (edited && relatedTo(e.loc || [], edited)) f = fieldFor(container, edited) || f;
    if (!f) { left.push(e); continue; }
    if (!placed.has(f)) placed.set(f, []);
    placed.get(f).push(e.message);
  }
  for (const [f, messages] of placed) showErrorAt(f, messages.join("\n"));
  return left;
}

export function fieldFor(container, loc) {
  const key = locKey(loc);
  let best = null;
  for (const f of container.querySelectorAll(".field")) {
    const l = f.dataset.loc;
    if ((key === l || key.startsWith(`${l}.`)) && (!best || l.length > best.dataset.loc.length)) best = f;
  }
  return best;
}

export function showErrorAt(f, message) {
  f.querySelector(".field-error").textContent = message;
  f.querySelectorAll("input, select").forEach((i) => i.setAttribute("aria-invalid", "true"));
}

export function clearErrors(container) {
  container.querySelectorAll(".field-error").forEach((e) => { e.textContent = ""; });
  container.querySelectorAll("[aria-invalid]").forEach((e) => e.removeAttribute("aria-invalid"));
}

// An error at `loc` concerns the edited path when it is inside the edited field, on the
// object that holds it (a rule of that object, like c1 = c2 = c3 = 0), or on a sibling field
// of the same object (a rule of two fields, like width × height).
function relatedTo(loc, edited) {
  const k = locKey(loc), e = locKey(edited);
  if (k === e || k.startsWith(`${e}.`)) return true;
  if (e.startsWith(`${k}.`) || (loc.length === 0 && edited.length > 0)) return edited.length - loc.length <= 2;
  return loc.length === edited.length && locKey(loc.slice(0, -1)) === locKey(edited.slice(0, -1));
}

// An API error's messages (or any error's), as one text.
export function messageOf(e) {
  if (e && e.body) {
    const errs = e.body.errors && e.body.errors.length ? e.body.errors : [{ message: e.body.message }];
    return errs.map((x) => x.message).join("\n");
  }
  return String(e && e.message ? e.message : e);
}
