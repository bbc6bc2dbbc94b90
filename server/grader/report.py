"""The instructor's class report: a folder of static HTML pages that opens from disk.

``index.html`` is the class table (every student × scene with points, a total and a status,
the class mean and median, how many passed each scene); ``students/<name>.html`` is one
student's page: the reason per scene in words, the compiler's errors with their lines, and
Yours / Expected / Difference per scene.  The images are PNG files beside the pages, linked
by relative path: a class's data URLs inline would make pages of hundreds of megabytes.
No script, no network, no server: the folder can be zipped, mailed, opened as file://.

The report is the instructor's, so hidden scenes are shown (tagged).  Every string in an
Outcome may be a student's (their name, their compiler's messages): all of it is escaped,
and a student's file name is derived, never taken (:func:`student_files`).
"""

from __future__ import annotations

import hashlib
import html
import os
import re
import statistics
import unicodedata
from pathlib import Path

from server.encode import png_from_data_url
from server.quality.metrics import LOWER_IS_BETTER

# What each image is, in the order a student reads them (the outcome's images keys).
ROLES = (("submission", "Yours"), ("reference", "Expected"), ("difference", "Difference"))
VISIBILITY_TAGS = {"visible": None, "hidden": "hidden", "after_due_date": "after due date",
                   "after_published": "after published"}
# Names Windows will not create a file under, whatever the extension.
RESERVED = {"con", "prn", "aux", "nul", *(f"{p}{i}" for p in ("com", "lpt") for i in range(1, 10))}
MAX_SLUG = 60
# C0 controls other than tab and newline (and DEL): a parse error in HTML, shown as U+FFFD.
CONTROLS = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")

# Inline in every page, so that a page opened alone still has it. Light and dark both keep
# axe's contrast ratios; the cell kinds have text tags as well as colours.
CSS = """
:root { color-scheme: light dark; --bg: #fafafa; --fg: #1d1d1f; --muted: #555; --border: #c4c4c8; --accent: #0a5fb4;
  --full-bg: #e3f3e6; --full-fg: #0b3d1a; --partial-bg: #fff1cc; --partial-fg: #523600;
  --fail-bg: #fde4e6; --fail-fg: #7a0010; --none-bg: #ececee; --none-fg: #3d3d42; --pre-bg: #fff; }
@media (prefers-color-scheme: dark) {
  :root { --bg: #1b1b1f; --fg: #e6e6e6; --muted: #b0b0b0; --border: #4a4a50; --accent: #8fd0ff;
    --full-bg: #143d22; --full-fg: #c8f0d2; --partial-bg: #453405; --partial-fg: #ffe6a3;
    --fail-bg: #4a1117; --fail-fg: #ffd0d5; --none-bg: #2c2c31; --none-fg: #d0d0d4; --pre-bg: #111; }
}
* { box-sizing: border-box; }
body { font-family: system-ui, sans-serif; margin: 0; background: var(--bg); color: var(--fg); line-height: 1.4; }
nav, main { padding: 0.5rem 1rem; }
nav { border-bottom: 1px solid var(--border); }
a { color: var(--accent); }
h1 { font-size: 1.4rem; margin: 0.4rem 0; }
h2 { font-size: 1.1rem; margin: 1.2rem 0 0.4rem; }
table { border-collapse: collapse; margin: 0.5rem 0; }
caption { text-align: left; padding: 0.3rem 0; }
th, td { border: 1px solid var(--border); padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
thead th { font-weight: 600; }
td a, tfoot td { color: inherit; }
.max { color: var(--muted); font-weight: normal; }
.tag { display: inline-block; font-size: 0.8em; border: 1px solid currentColor; border-radius: 0.3em;
  padding: 0 0.3em; margin-left: 0.2em; white-space: nowrap; }
.full { background: var(--full-bg); color: var(--full-fg); }
.partial { background: var(--partial-bg); color: var(--partial-fg); }
.failed { background: var(--fail-bg); color: var(--fail-fg); }
.none { background: var(--none-bg); color: var(--none-fg); }
.status-graded { color: var(--full-fg); }
.status-format_error { background: var(--fail-bg); color: var(--fail-fg); }
.status-not_gradable { background: var(--partial-bg); color: var(--partial-fg); }
.errors { border: 2px solid var(--fail-fg); padding: 0.6rem; }
pre { background: var(--pre-bg); color: var(--fg); padding: 0.5rem; overflow-x: auto; white-space: pre-wrap; }
pre strong { color: var(--fail-fg); }
dl { display: grid; grid-template-columns: max-content 1fr; gap: 0.2rem 1rem; margin: 0.4rem 0; }
dt { font-weight: 600; }
dd { margin: 0; }
.trio { margin: 0.5rem 0; }
.trio > div { display: flex; flex-wrap: wrap; gap: 0.75rem; }
.trio figure { margin: 0; }
.trio img { display: block; width: 192px; max-width: 100%; height: auto; image-rendering: pixelated;
  border: 1px solid var(--border); }
"""


def write_report(out_dir: Path, assignment, outcomes: list[dict]) -> Path:
    """The class report under ``out_dir`` (created); returns its ``index.html``."""
    out_dir = Path(out_dir)
    students_dir = out_dir / "students"
    students_dir.mkdir(parents=True, exist_ok=True)
    ordered = sorted(outcomes, key=_order)
    files = student_files(ordered)
    for outcome, name in zip(ordered, files):
        images = _write_images(students_dir / name, assignment, outcome)
        _write(students_dir / f"{name}.html", _student_page(assignment, outcome, name, images))
    index = out_dir / "index.html"
    _write(index, _class_page(assignment, ordered, files))
    return index


def student_files(outcomes: list[dict]) -> list[str]:
    """A file name per outcome (without extension): ASCII letters, digits, ``._-``, never
    starting with a dot, so no name leaves ``students/``; distinct (case-insensitively, for
    the filesystems that fold case) even when two students' names slug alike."""
    keys = [f"{o.get('student')}\0{o.get('submission')}" for o in outcomes]
    slugs = [_slug(str(o.get("student") or "")) for o in outcomes]
    # A slug two different students share, or one that says nothing, gets a hash of who it is.
    owners: dict[str, set[str]] = {}
    for key, slug in zip(keys, slugs):
        owners.setdefault(slug.lower(), set()).add(key)
    names = [f"{slug}-{_digest(key)}" if len(owners[slug.lower()]) > 1 or slug == "student" or slug.lower() in RESERVED
             else slug for key, slug in zip(keys, slugs)]
    # The same student twice (or a name that happens to equal a hashed one): numbered.
    seen: set[str] = set()
    for i, name in enumerate(names):
        unique, n = name, 1
        while unique.lower() in seen:
            n += 1
            unique = f"{name}-{n}"
        seen.add(unique.lower())
        names[i] = unique
    return names


def _slug(name: str) -> str:
    # NFKC folds look-alike forms (full-width letters, ligatures); NFKD then drops accents.
    text = unicodedata.normalize("NFKD", unicodedata.normalize("NFKC", name))
    text = text.encode("ascii", "ignore").decode("ascii")
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-._")[:MAX_SLUG].rstrip("-._")
    return slug or "student"


def _digest(key: str) -> str:
    return hashlib.sha256(key.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def _order(outcome: dict) -> tuple:
    student = str(outcome.get("student") or "")
    return unicodedata.normalize("NFKC", student).casefold(), student, str(outcome.get("submission") or "")


def _write(path: Path, text: str | bytes) -> None:
    """All of the file or none of it: a crash mid-write leaves the old page, not half a new one."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_images(folder: Path, assignment, outcome: dict) -> dict:
    """Each scene's images as files in the student's folder: {(scene index, role): (file, w, h)}."""
    written = {}
    for i, scene in enumerate(_scenes(assignment, outcome)):
        images = (scene or {}).get("images") or {}
        for role, _ in ROLES:
            data = png_from_data_url(images.get(role))
            if data is None:
                continue
            folder.mkdir(exist_ok=True)
            file = f"scene-{i + 1:02d}-{role}.png"
            _write(folder / file, data)
            # IHDR's width and height: the page keeps its layout while the images load.
            written[i, role] = (f"{folder.name}/{file}", int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big"))
    return written


def _scenes(assignment, outcome: dict) -> list[dict | None]:
    """The outcome's scenes in the assignment's order (None where it has none by that name)."""
    by_name = {s.get("name"): s for s in outcome.get("scenes") or [] if isinstance(s, dict)}
    return [by_name.get(s.name) for s in assignment.scenes]


# --- words ------------------------------------------------------------------------------

def _e(value) -> str:
    """Escaped text: a student's string can never become markup (or a control character)."""
    return html.escape(CONTROLS.sub("\ufffd", str(value)), quote=True)


def _num(x) -> str:
    """Points as a person writes them: 2, 1.5, 0.33."""
    if x is None:
        return "—"
    return f"{float(x):.2f}".rstrip("0").rstrip(".")


def _value(x) -> str:
    return "—" if x is None else f"{float(x):.4g}"


def _points(points, max_points) -> str:
    return f"{_num(points)} / {_num(max_points)}"


def _pts(x) -> str:
    return f"{_num(x)}&nbsp;pt{'' if x == 1 else 's'}"


def _kind(scene: dict | None) -> tuple[str, str]:
    """A scene's result: (CSS class, the word that says it without the colour)."""
    if not scene or scene.get("status") == "not_run":
        return "none", "not run"
    if scene.get("status") != "graded":
        return "none", "error"
    credit = scene.get("credit")
    if scene.get("passed") or credit == 1:
        return "full", "passed"
    if credit:
        return "partial", "partial"
    return "failed", "failed"


def _status(outcome: dict) -> str:
    status = outcome.get("status")
    if status == "graded":
        return "graded"
    if status == "not_gradable":
        return "not gradable: grade again"
    types = {(s.get("error") or {}).get("type") for s in outcome.get("scenes") or [] if isinstance(s, dict)}
    if "shader_compile_error" in types:
        return "did not compile"
    if "shader_interface_error" in types:
        return "interface error"
    return "format error"


def _status_class(outcome: dict) -> str:
    status = outcome.get("status")
    return f"status-{status}" if status in ("graded", "format_error", "not_gradable") else "status-unknown"


def _tag(text: str | None) -> str:
    return f' <span class="tag">{_e(text)}</span>' if text else ""


def _page(title: str, nav: str, body: str) -> str:
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
            f'{nav}<main>\n{body}</main>\n</body>\n</html>\n')


# --- the class table --------------------------------------------------------------------

def _class_page(assignment, outcomes: list[dict], files: list[str]) -> str:
    scenes = assignment.scenes
    graded = [o for o in outcomes if o.get("status") == "graded" and o.get("points") is not None]
    pts = [float(o["points"]) for o in graded]
    count = len(outcomes)
    summary = (f'over the {len(graded)} graded: mean <span id="mean">{_num(statistics.mean(pts))}</span>, '
               f'median <span id="median">{_num(statistics.median(pts))}</span> of {_num(assignment.max_points)} points'
               if pts else "none graded yet")
    caption = (f'<caption><strong>{_e(assignment.title)}</strong>: <span id="submissions">{count}</span> '
               f'submission{"" if count == 1 else "s"}; {summary}.</caption>\n')

    head = ['<th scope="col">Student</th>']
    for s in scenes:
        head.append(f'<th scope="col">{_e(s.name)}{_tag(VISIBILITY_TAGS.get(s.visibility, s.visibility))} '
                    f'<span class="max">({_pts(s.points)})</span></th>')
    head.append(f'<th scope="col">Total <span class="max">({_pts(assignment.max_points)})</span></th>')
    head.append('<th scope="col">Status</th>')

    rows = []
    for outcome, name in zip(outcomes, files):
        page = f"students/{name}.html"
        cells = [f'<th scope="row"><a href="{page}">{_e(outcome.get("student"))}</a></th>']
        for i, (s, scene) in enumerate(zip(scenes, _scenes(assignment, outcome))):
            cls, word = _kind(scene)
            earned = (scene or {}).get("points")
            cells.append(f'<td class="{cls}"><a href="{page}#scene-{i + 1}"><span class="points">'
                         f'{_points(earned, s.points)}</span>{_tag(word)}</a></td>')
        status = outcome.get("status")
        total = outcome.get("points") if status != "not_gradable" else None
        total_text = _points(total, outcome.get("max_points", assignment.max_points))
        cells.append(f'<td class="total"><span class="points">{total_text}</span></td>')
        cells.append(f'<td class="status {_status_class(outcome)}">{_e(_status(outcome))}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>\n")

    foot = ['<th scope="row">Passed</th>']
    for i, _ in enumerate(scenes):
        verdicts = [sc for o in outcomes if (sc := _scenes(assignment, o)[i]) and sc.get("status") == "graded"]
        passed = sum(1 for sc in verdicts if sc.get("passed"))
        foot.append(f'<td class="passed">{passed} of {len(verdicts)}</td>')
    foot.append(f'<td>{len(graded)} graded</td><td></td>')

    body = (f"<h1>Class report: {_e(assignment.title)}</h1>\n<table>\n{caption}"
            f"<thead><tr>{''.join(head)}</tr></thead>\n<tbody>\n{''.join(rows)}</tbody>\n"
            f"<tfoot><tr>{''.join(foot)}</tr></tfoot>\n</table>\n"
            "<p>Each cell links to the student's page: their render, the expected one and the difference, "
            "and the reason in words.</p>\n")
    return _page(f"Class report: {_e(assignment.title)}", "", body)


# --- a student's page -------------------------------------------------------------------

def _student_page(assignment, outcome: dict, name: str, images: dict) -> str:
    student = outcome.get("student")
    status = outcome.get("status")
    total = outcome.get("points") if status != "not_gradable" else None
    total_text = _points(total, outcome.get("max_points", assignment.max_points))
    parts = [f"<h1>{_e(student)}</h1>\n",
             (f'<p><strong>Total: {total_text}</strong> <span class="status {_status_class(outcome)}">'
              f"({_e(_status(outcome))})</span></p>\n")]
    if outcome.get("message"):
        parts.append(f'<p id="message">{_e(outcome["message"])}</p>\n')
    facts = []
    if outcome.get("submission"):
        facts.append(f"read from <code>{_e(outcome['submission'])}</code>")
    if isinstance(outcome.get("seconds"), (int, float)):
        facts.append(f"graded in {float(outcome['seconds']):.1f} s")
    if facts:
        parts.append(f"<p>{_e(assignment.title)}: {'; '.join(facts)}.</p>\n")
    if status == "format_error":
        parts.append(_format_errors(outcome))
    for i, (s, scene) in enumerate(zip(assignment.scenes, _scenes(assignment, outcome))):
        parts.append(_scene_section(assignment, outcome, i, s, scene, images))
    nav = '<nav aria-label="Report"><a href="../index.html">Class report</a></nav>\n'
    return _page(f"{_e(student)}: {_e(assignment.title)}", nav, "".join(parts))


def _format_errors(outcome: dict) -> str:
    """The compiler's and the interface check's errors, each with its stage and line first."""
    found, lines = set(), []
    for scene in outcome.get("scenes") or []:
        for err in ((scene or {}).get("error") or {}).get("errors") or []:
            if not isinstance(err, dict):
                continue
            key = (err.get("stage"), err.get("line"), err.get("column"), err.get("message"))
            if key in found:
                continue
            found.add(key)
            where = f"{err['stage']} shader" if err.get("stage") else "the shader"
            if err.get("line"):
                where += f", line {err['line']}"
                if err.get("column"):
                    where += f", column {err['column']}"
            hint = f" ({err['suggestion']})" if err.get("suggestion") else ""
            lines.append(f"<strong>{_e(where)}</strong>: {_e(err.get('message', ''))}{_e(hint)}")
    messages = [str(k[3]) for k in found if k[3]]
    # The grader's own lines (a file missing) and any the structured errors do not already say.
    for text in outcome.get("format_errors") or []:
        if not any(m in str(text) for m in messages):
            lines.append(_e(text))
    if not lines:
        lines.append(_e(outcome.get("message") or "the submission could not be graded as handed in"))
    return ('<section class="errors" aria-labelledby="errors-heading">\n'
            '<h2 id="errors-heading">Why it was not graded</h2>\n'
            f"<pre>{chr(10).join(lines)}</pre>\n</section>\n")


def _scene_section(assignment, outcome: dict, i: int, s, scene: dict | None, images: dict) -> str:
    cls, word = _kind(scene)
    scene = scene or {}
    metric, threshold = assignment.scene_metric(s)
    metric = scene.get("metric") or metric
    threshold = scene.get("threshold", threshold)
    zero = scene.get("zero_credit", s.zero_credit)
    better, worse = ("≤", "≥") if LOWER_IS_BETTER.get(metric, True) else ("≥", "≤")
    band = f"full credit at {better} {_value(threshold)}"
    if zero is not None:
        band += f", none at {worse} {_value(zero)}, partial credit between"
    heading = f"{_e(s.name)}{_tag(VISIBILITY_TAGS.get(s.visibility, s.visibility))}"
    rows = [("Points", f'<span class="{cls}">{_points(scene.get("points"), s.points)}{_tag(word)}</span>'),
            ("Metric", f"{_e(metric)}{'' if scene.get('value') is None else ' ' + _e(_value(scene['value']))}: {_e(band)}")]
    others = [f"{_e(k)} {_e(_value(v))}" for k, v in (scene.get("scores") or {}).items()
              if k != metric and isinstance(v, (int, float))]
    if others:
        rows.append(("Other scores", ", ".join(others)))
    if scene.get("reason"):
        rows.append(("Reason", _e(scene["reason"])))
    elif cls == "full":
        rows.append(("Reason", "within the threshold"))
    err = scene.get("error")
    if isinstance(err, dict) and outcome.get("status") != "format_error" and err.get("message"):
        rows.append(("Error", _e(err["message"])))
    dl = "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in rows)

    shown = [(role, label, images[i, role]) for role, label in ROLES if (i, role) in images]
    if shown:
        figures = []
        for role, label, (src, w, h) in shown:
            alt = {"submission": f"Yours: {outcome.get('student')}'s render of {s.name}",
                   "reference": f"Expected: the reference render of {s.name}",
                   "difference": f"Difference: the FLIP heatmap between yours and expected for {s.name}"}[role]
            figures.append(f'<figure><img src="{_e(src)}" width="{w}" height="{h}" alt="{_e(alt)}">'
                           f"<figcaption>{label}</figcaption></figure>")
        missing = [label for role, label in ROLES if (i, role) not in images]
        note = f"<p>No {', '.join(missing).lower()} image came back for this scene.</p>" if missing else ""
        figure = (f'<figure class="trio"><div>{"".join(figures)}</div>'
                  f"<figcaption>{' / '.join(label for _, label, _ in shown)}: {_e(s.name)}</figcaption></figure>{note}\n")
    elif scene.get("status") == "not_run" or not scene:
        figure = "<p>No images: this scene was not run.</p>\n"
    else:
        figure = "<p>No images came back for this scene.</p>\n"
    return (f'<section id="scene-{i + 1}" aria-labelledby="scene-{i + 1}-heading">\n'
            f'<h2 id="scene-{i + 1}-heading">{heading}</h2>\n<dl>{dl}</dl>\n{figure}</section>\n')
