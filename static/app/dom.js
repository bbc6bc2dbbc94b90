// The page's elements by id, the status line, and menus filled from a list.

export const $ = (id) => document.getElementById(id);

// A line in the status box (what a toolbar button did).
export function say(text) {
  $("status").textContent = text;
}

export function fillChoices(select, choices, pick) {
  select.replaceChildren(...choices.map((c) => { const o = document.createElement("option"); o.value = c; o.textContent = c; o.selected = c === pick; return o; }));
}
