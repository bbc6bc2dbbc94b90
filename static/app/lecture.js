// The Lecture menu: the shading lecture's techniques (static/lecture.json), each variant a
// link whose address holds its scene, as share.js writes it — so a link can be copied or
// opened in a new tab, and a click here loads it in place.  A disclosure button in the header
// (index.html is the first view's: the elements are made here) and, once an entry is chosen,
// a note under the header with its text and its variants.

import { postJson } from "../api.js";
import { writeHash } from "../share.js";
import { $, say } from "./dom.js";

function el(tag, props = {}, ...children) {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children);
  return node;
}

// A variant's link; its visible text is the variant's label, its name says which entry.
function variantLink(entry, index) {
  const v = entry.variants[index];
  const a = el("a", { href: writeHash(v.scene, null), className: "lecture-variant" },
    el("span", { className: "visually-hidden", textContent: `${entry.title}: ` }), v.label);
  a.dataset.entry = entry.id;
  a.dataset.variant = String(index);
  return a;
}

// app: {state, requests, changed, showApiError, pg}.
export async function lectureMenu(app) {
  const { pg } = app;
  const lecture = await (await fetch(new URL("../lecture.json", import.meta.url))).json();
  const entries = lecture.entries;

  const button = el("button", { type: "button", id: "lecture-button", textContent: "Lecture" });
  button.setAttribute("aria-expanded", "false");
  button.setAttribute("aria-controls", "lecture-list");
  const list = el("ul", { id: "lecture-list", hidden: true },
    ...entries.map((entry) => el("li", {},
      el("span", { className: "lecture-title", textContent: entry.title }),
      ...entry.variants.map((_, i) => variantLink(entry, i)))));
  const menu = el("nav", { className: "lecture" }, button, list);
  menu.setAttribute("aria-label", "the lecture's techniques");
  document.querySelector("header").append(menu);

  // The chosen entry's note: what to look at, what to change, and its other variants.
  const title = el("h2", { id: "lecture-note-title", tabIndex: -1 });
  const text = el("p", { id: "lecture-text" });
  const variants = el("p", { className: "lecture-variants" });
  const bake = el("button", { type: "button", id: "lecture-bake", textContent: "Bake this scene", hidden: true });
  const close = el("button", { type: "button", id: "lecture-close", textContent: "Close the note" });
  const note = el("section", { id: "lecture-note", hidden: true }, title, text, variants, el("div", { className: "lecture-actions" }, bake, close));
  note.setAttribute("aria-labelledby", "lecture-note-title");
  document.querySelector("header").after(note);

  const links = () => [...list.querySelectorAll("a")];
  function open(focusFirst) {
    list.hidden = false;
    button.setAttribute("aria-expanded", "true");
    if (focusFirst) links()[0].focus();
  }
  function shut(focusButton) {
    list.hidden = true;
    button.setAttribute("aria-expanded", "false");
    if (focusButton) button.focus();
  }

  let chosen = null;
  function choose(entry, index) {
    chosen = { entry, index };
    // The entry shows the built-in model: a student's shader stays in its tab, out of use.
    // One undo step brings back both the scene and the shader's use (as Reset does).
    const before = app.state.shader.use ? app.history.replaceShader({ use: false }) : null;
    app.state.scene = structuredClone(entry.variants[index].scene);
    app.history.record(["lecture"], "new", before && { shader: before });
    app.changed({ structural: true, path: ["lecture"], record: false });
    title.textContent = entry.title;
    text.textContent = entry.text;
    variants.replaceChildren(entry.variants.length > 1 ? "Variants: " : "The scene: ",
      ...entry.variants.flatMap((_, i) => {
        const a = variantLink(entry, i);
        if (i === index) a.setAttribute("aria-current", "true");
        return i ? [" · ", a] : [a];
      }));
    bake.hidden = !entry.bake;
    note.hidden = false;
    pg.lecture = { ...pg.lecture, entry: entry.id, variant: index, baked: null };
  }

  // A plain click loads the scene here; a modified or middle click opens the link as links do.
  function follow(event) {
    const a = event.target.closest("a[data-entry]");
    if (!a || event.button !== 0 || event.ctrlKey || event.metaKey || event.shiftKey || event.altKey) return;
    event.preventDefault();
    const inMenu = list.contains(a);
    choose(entries.find((e) => e.id === a.dataset.entry), Number(a.dataset.variant));
    if (inMenu) {
      shut(false);
      title.focus();
    } else {
      variants.querySelector(`a[data-variant="${a.dataset.variant}"]`).focus();
    }
  }

  button.addEventListener("click", () => (list.hidden ? open(false) : shut(false)));
  button.addEventListener("keydown", (e) => {
    if (e.key === "ArrowDown") { e.preventDefault(); open(true); }
  });
  list.addEventListener("click", follow);
  variants.addEventListener("click", follow);
  // Up and down move between the links, Home and End to the ends, Escape closes.
  menu.addEventListener("keydown", (e) => {
    if (e.defaultPrevented) return; // the button's own ArrowDown
    if (e.key === "Escape" && !list.hidden) { e.preventDefault(); shut(true); return; }
    const all = links(), at = all.indexOf(document.activeElement);
    if (at < 0) return;
    const to = { ArrowDown: at + 1, ArrowUp: at - 1, Home: 0, End: all.length - 1 }[e.key];
    if (to === undefined) return;
    e.preventDefault();
    all[(to + all.length) % all.length].focus();
  });
  document.addEventListener("pointerdown", (e) => { if (!list.hidden && !menu.contains(e.target)) shut(false); });
  menu.addEventListener("focusout", (e) => { if (!list.hidden && e.relatedTarget && !menu.contains(e.relatedTarget)) shut(false); });
  close.addEventListener("click", () => { note.hidden = true; button.focus(); });

  // Baking: the service bakes the scene shown into a diffuse map and answers the unlit scene
  // that reads it, which replaces this one (its address works wherever the map is stored).
  bake.addEventListener("click", async () => {
    const scene = app.requests.cleaned(app.state.scene);
    delete scene.shader;
    bake.disabled = true;
    try {
      const answer = await (await postJson("/v1/bake", { scene, size: chosen.entry.bake.size })).json();
      app.state.scene = structuredClone(answer.scene);
      app.history.record(["lecture", "bake"], "new");
      app.changed({ structural: true, path: ["lecture"], record: false });
      pg.lecture = { ...pg.lecture, baked: answer.asset.id };
      say(`Baked into ${answer.asset.width}×${answer.asset.height} map ${answer.asset.id.slice(0, 15)}…: the scene is now unlit and reads it. Undo brings the live scene back.`);
    } catch (e) {
      app.showApiError(e);
    } finally {
      bake.disabled = false;
    }
  });

  pg.lecture = { ready: true, entries: entries.map((e) => e.id) };
}
