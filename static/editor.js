// The shader editor: CodeMirror 6 (static/vendor/codemirror.js, built by
// scripts/build-vendor.sh) with GLSL highlighting, line numbers, Ctrl/Cmd+Enter to compile,
// and the service's compile errors as diagnostics at their lines (the message on hover).

import {
  EditorState, EditorView, keymap, lineNumbers, highlightActiveLine, highlightActiveLineGutter, drawSelection,
  defaultKeymap, history, historyKeymap, indentWithTab, StreamLanguage, syntaxHighlighting, HighlightStyle,
  indentOnInput, bracketMatching, searchKeymap, highlightSelectionMatches, closeBrackets, closeBracketsKeymap,
  lintGutter, setDiagnostics, glslMode, tags,
} from "./vendor/codemirror.js";

// Colours from the page's theme (CSS variables), so light and dark both read well.
const glslStyle = HighlightStyle.define([
  { tag: tags.keyword, color: "var(--code-keyword)" },
  { tag: [tags.typeName, tags.standard(tags.variableName)], color: "var(--code-type)" },
  { tag: [tags.number, tags.bool, tags.atom], color: "var(--code-number)" },
  { tag: [tags.comment, tags.lineComment, tags.blockComment], color: "var(--code-comment)", fontStyle: "italic" },
  { tag: [tags.meta, tags.processingInstruction], color: "var(--code-meta)" },
  { tag: tags.string, color: "var(--code-string)" },
  { tag: tags.operator, color: "var(--code-operator)" },
]);

const theme = EditorView.theme({
  "&": { backgroundColor: "var(--field-bg)", color: "var(--fg)", border: "1px solid var(--border)", fontSize: "0.85rem" },
  ".cm-content": { fontFamily: "ui-monospace, monospace", caretColor: "var(--fg)" },
  ".cm-gutters": { backgroundColor: "var(--gutter-bg)", color: "var(--muted)", border: "none" },
  ".cm-activeLine": { backgroundColor: "var(--active-line)" },
  ".cm-activeLineGutter": { backgroundColor: "var(--active-line)" },
  "&.cm-focused .cm-cursor": { borderLeftColor: "var(--fg)" },
  "&.cm-focused .cm-selectionBackground, .cm-selectionBackground": { backgroundColor: "var(--selection)" },
  ".cm-scroller": { overflow: "auto" },
  ".cm-tooltip": { backgroundColor: "var(--bg)", color: "var(--fg)", border: "1px solid var(--border)" },
});

export class ShaderEditor {
  // parent: the element; label: the id of its label; onRun: Ctrl/Cmd+Enter; onChange: text.
  constructor(parent, { labelId, onRun, onChange, minLines = 12 }) {
    this.view = new EditorView({
      parent,
      state: EditorState.create({
        doc: "",
        extensions: [
          lineNumbers(), highlightActiveLineGutter(), lintGutter(), history(), drawSelection(), indentOnInput(),
          bracketMatching(), closeBrackets(), highlightActiveLine(), highlightSelectionMatches(),
          StreamLanguage.define(glslMode), syntaxHighlighting(glslStyle), theme,
          keymap.of([
            { key: "Mod-Enter", run: () => { onRun(); return true; } },
            indentWithTab, ...closeBracketsKeymap, ...defaultKeymap, ...searchKeymap, ...historyKeymap,
          ]),
          EditorView.updateListener.of((u) => { if (u.docChanged) onChange(this.text); }),
          // tabindex 0: a contenteditable is in the tab order already; said so, axe sees the
          // scrolling editor (a shader longer than the box) as reachable by keyboard.
          EditorView.contentAttributes.of({ "aria-labelledby": labelId, "aria-multiline": "true", tabindex: "0" }),
          EditorView.theme({ ".cm-content, .cm-gutter": { minHeight: `${minLines * 1.3}em` } }),
        ],
      }),
    });
  }

  get text() {
    return this.view.state.doc.toString();
  }

  set text(value) {
    if (value === this.text) return;
    this.view.dispatch({ changes: { from: 0, to: this.view.state.doc.length, insert: value } });
  }

  // errors: [{line, column?, name?, message}] in the student's lines (1-based), each marked
  // at its token.  Every call replaces the markers: none outlive the compile that made them.
  showErrors(errors) {
    const doc = this.view.state.doc;
    const diagnostics = errors.filter((e) => e.line).map((e) => {
      const line = doc.line(Math.min(Math.max(e.line, 1), doc.lines));
      const [from, to] = tokenRange(line.text, e);
      return { from: line.from + from, to: line.from + to, severity: "error", message: e.message, source: "compiler" };
    });
    if (!diagnostics.length && !(this.errorLines || []).length) return; // nothing shown, nothing to clear
    this.view.dispatch(setDiagnostics(this.view.state, diagnostics));
    this.errorLines = diagnostics.map((d) => doc.lineAt(d.from).number);
  }
}

// The identifier an error names: the interface's `name`, else the first quoted word of the
// compiler's message (Mesa: "`nope' undeclared", "no function with name 'normalise'",
// "cannot construct `vec4' ...").
function namedIn(e) {
  if (e.name) return e.name;
  const m = /[`'‘]([A-Za-z_]\w*)/.exec(e.message || "");
  return m ? m[1] : null;
}

const WORD = /[A-Za-z_]\w*|\d+(\.\d*)?([eE][-+]?\d+)?/g;

// [from, to) of the token on this line the error is about: the word it names nearest its
// column (Mesa's columns are 1-based and start at the token), else the word at its column,
// else the line without its indent.  Only the token is underlined, never the whole line.
export function tokenRange(text, e) {
  const at = e.column ? e.column - 1 : null;
  const name = namedIn(e);
  // `pointLights[3].position`, `material.diffuse`: the line holds the base or the field.
  const words = name ? [name, name.split(/[[.]/)[0], name.split(".").pop()] : [];
  for (const w of words) {
    const hits = [...text.matchAll(new RegExp(`(?<![\\w.])${w.replace(/[.[\]]/g, "\\$&")}(?!\\w)`, "g"))].map((m) => m.index);
    if (!hits.length) continue;
    const best = at == null ? hits[0] : hits.reduce((a, b) => (Math.abs(b - at) < Math.abs(a - at) ? b : a));
    return [best, best + w.length];
  }
  if (at != null) {
    for (const m of text.matchAll(WORD)) if (m.index <= at && at < m.index + m[0].length) return [m.index, m.index + m[0].length];
  }
  const start = text.length - text.trimStart().length;
  return [start, Math.max(start, text.trimEnd().length)];
}
