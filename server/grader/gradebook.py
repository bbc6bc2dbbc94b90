"""The class's points as a CSV a gradebook imports: Canvas's, or Moodle's.

**Canvas** ("Grades → Import"; its importer is canvas-lms app/models/gradebook_importer.rb,
the steps in Instructure's guide "How do I import grades in the Gradebook?"; an institution's summary:
https://teaching.resources.osu.edu/toolsets/carmencanvas/guides/calculating-final-grades/import-csv-file-carmen-grades):
- the header must start ``Student, ID`` and end its student columns with ``Section``
  (``SIS User ID, SIS Login ID`` between them); every later column is an assignment, matched
  by its exact title, or by "Title (id)" as Canvas's own export writes it, else created anew;
- a row whose first cell holds "Points Possible" gives a new assignment its points;
- a student is found by ``ID`` (Canvas's user id), then ``SIS User ID``, then ``SIS Login
  ID``, then by name.
So the CSV is ``Student,ID,SIS User ID,SIS Login ID,Section,<assignment>``, a Points Possible
row, then a row a student.  The assignment column is the assignment's title unless
``column`` names it (an instructor's Canvas assignment is usually named otherwise); with a
roster whose header has that title as "Title (id)", that header is written, so Canvas
matches the assignment by its id.

With a roster (the instructor's gradebook export, :func:`read_roster`), every roster student
gets a row with Canvas's own identifiers, and a submission is matched to a row by SIS Login
ID, then SIS User ID, then ID, then the student's name ("Last, First" or "First Last"), each
compared trimmed and case-insensitively, and only where exactly one row has that value.  A
roster student with no submission, or whose submission was ``not_gradable``, gets an
**empty** cell, never 0: no submission is not a zero, and a failed grading is no verdict.
(Canvas counts an empty cell as no score: a student already graded by hand in Canvas would
lose that score, which the import's review page lists as a change before it is applied.)
A ``format_error`` is 0: the submission was handed in and could not be graded as handed in.
Submissions whose points are not in the CSV (no roster row, or a second submission for a
row) are returned by name, for the command to warn about.

**Moodle** ("Grades → Import → CSV file"; grade/import/csv/classes/load_data.php): in the
dialog's "Identify user by", a column of the file ("Map from") is matched to a user field
("Map to": the user's id, ID number, email address or username), and each other column
is mapped to a grade item.  The CSV is ``idnumber,email,<assignment>``: choose **Map from
idnumber → Map to ID number**, and map the assignment column to its grade item (or "new
grade item").  ``idnumber`` is the roster's "ID number" where a roster gives one, else the
submission's name (a course whose ID numbers are the students' logins).  Two things Moodle
does shape the file:
- one row whose user it cannot find aborts the whole import, so with a roster, submissions
  that match no roster row are left out (and returned);
- an empty grade cell is "no grade", replacing one already there, so a ``not_gradable``
  outcome, and a roster student with no submission, get no row at all;
- a row with an empty user field is read as the previous row's user, so the email column is
  written only when every row has one (then "Map from email → Email address" works too).

Every text cell that a spreadsheet would read as a formula (a leading = + - @, tab or
carriage return) is written with a leading ' (OWASP's "CSV injection").
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from server.errors import ShadeplayError
from server.grader.assignment import Assignment

CANVAS_COLUMNS = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")
CANVAS_MATCH = ("SIS Login ID", "SIS User ID", "ID")  # the order a submission is matched in; then the name
FORMULA_LEAD = ("=", "+", "-", "@", "\t", "\r")
TITLE_ID = re.compile(r"^(?P<title>.*?)\s*\((?P<id>\d+)\)$")  # Canvas's export: "Title (1234)"
MOODLE_IDNUMBER = ("ID number", "idnumber", "ID Number", "id number")
MOODLE_EMAIL = ("Email address", "email", "Email", "E-mail")
MOODLE_USERNAME = ("Username", "username")


def safe(cell: str) -> str:
    """A text cell no spreadsheet runs as a formula."""
    return "'" + cell if cell.startswith(FORMULA_LEAD) else cell


def number(points: float) -> str:
    text = f"{round(float(points), 4):.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def key(text: str | None) -> str:
    return " ".join((text or "").split()).casefold()


def _field(row: dict, names: tuple[str, ...]) -> str:
    """The row's value under the first of ``names`` it has (header case ignored)."""
    lower = {k.strip().casefold(): v for k, v in row.items() if k is not None}
    for n in names:
        v = lower.get(n.casefold())
        if v is not None and v.strip():
            return v.strip()
    return ""


def _cell(outcome: dict | None) -> str:
    """The grade cell: points, or empty where there is no verdict (never 0 for those)."""
    if outcome is None or outcome.get("status") == "not_gradable" or outcome.get("points") is None:
        return ""
    return number(outcome["points"])


def read_roster(path: str | Path) -> list[dict]:
    """An exported gradebook's student rows (Canvas's, or any CSV with a header): the
    "Points Possible" row and Canvas's muted / manual-posting rows are skipped; the test
    student ("Student, Test") is kept like any other."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ShadeplayError("invalid_roster", f"{path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ShadeplayError("invalid_roster", f"{path} is not UTF-8 text: export the gradebook as CSV") from None
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in reader.fieldnames or []]
    known = {h.casefold() for h in (*CANVAS_COLUMNS, *MOODLE_IDNUMBER, *MOODLE_EMAIL, *MOODLE_USERNAME)}
    if not any(h.casefold() in known for h in header):
        raise ShadeplayError("invalid_roster", f"{path}: its header names none of the columns a student is known by "
                             f"({', '.join(CANVAS_COLUMNS)}, or Moodle's ID number / Email address)")
    rows = []
    for raw in reader:
        row = {(k or "").strip(): (v or "").strip() if isinstance(v, str) else "" for k, v in raw.items()}
        first = row.get(header[0], "") if header else ""
        if "Points Possible" in first:
            continue
        values = [v for v in row.values() if v]
        if not values or all(re.fullmatch(r"(?i)muted|manual posting.*", v) for v in values):
            continue
        rows.append(row)
    return rows


def _full_name(row: dict) -> str:
    """Canvas's "Student", or Moodle's "First name" and "Last name"."""
    return _field(row, ("Student",)) or f"{_field(row, ('First name',))} {_field(row, ('Last name', 'Surname'))}"


def _names(student: str) -> set[str]:
    """A roster name's forms: as written, and "Last, First" as "First Last"."""
    out = {key(student)}
    if "," in student:
        last, first = student.split(",", 1)
        out.add(key(f"{first} {last}"))
    return out - {""}


class _Matcher:
    """A submission's roster row: by each identifier in turn, where exactly one row has it."""

    def __init__(self, rows: list[dict], fields: list[tuple[str, ...]]):
        self.indexes = []
        for names_of_field in fields:
            index: dict[str, list[int]] = {}
            for i, row in enumerate(rows):
                v = key(_field(row, names_of_field))
                if v:
                    index.setdefault(v, []).append(i)
            self.indexes.append(index)
        index = {}  # last, the student's name in its forms
        for i, row in enumerate(rows):
            for n in _names(_full_name(row)):
                index.setdefault(n, []).append(i)
        self.indexes.append(index)

    def find(self, student: str) -> int | None:
        k = key(student)
        for index in self.indexes:
            hits = set(index.get(k, ()))
            if len(hits) == 1:
                return hits.pop()
        return None


def _match(rows: list[dict], outcomes: list[dict], matcher: _Matcher) -> tuple[dict[int, dict], list[str]]:
    """Roster row -> its outcome, and the names of submissions with no row of their own."""
    matched: dict[int, dict] = {}
    unmatched = []
    for o in sorted(outcomes, key=lambda o: o["student"]):
        i = matcher.find(o["student"])
        if i is None or i in matched:
            unmatched.append(o["student"])
        else:
            matched[i] = o
    return matched, unmatched


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\r\n").writerows(rows)
    return buf.getvalue()


def _canvas_header(column: str, roster_rows: list[dict] | None) -> str:
    """The assignment's column: the roster's own "Title (id)" header for it where it has one."""
    for h in (roster_rows[0].keys() if roster_rows else ()):
        m = TITLE_ID.match(h)
        if m and m["title"] == column:
            return h
    return column


def canvas_csv(assignment: Assignment, outcomes: list[dict], roster_rows: list[dict] | None = None,
               column: str | None = None) -> tuple[str, list[str]]:
    """Canvas's gradebook import CSV, and the submissions it has no row for."""
    header = _canvas_header(column or assignment.title, roster_rows)
    out = [[*CANVAS_COLUMNS, safe(header)], ["Points Possible", "", "", "", "", number(assignment.max_points)]]
    if roster_rows is None:
        for o in sorted(outcomes, key=lambda o: o["student"]):
            name = safe(o["student"])
            out.append([name, "", "", name, "", _cell(o)])
        return _csv(out), []
    matcher = _Matcher(roster_rows, [(f,) for f in CANVAS_MATCH])
    matched, unmatched = _match(roster_rows, outcomes, matcher)
    for i, row in enumerate(roster_rows):
        out.append([safe(_field(row, (c,))) for c in CANVAS_COLUMNS] + [_cell(matched.get(i))])
    return _csv(out), unmatched


def moodle_csv(assignment: Assignment, outcomes: list[dict], roster_rows: list[dict] | None = None,
               column: str | None = None) -> tuple[str, list[str]]:
    """Moodle's grade import CSV (map idnumber to "ID number"), and the submissions left out."""
    title = column or assignment.title
    graded = [o for o in outcomes if _cell(o) != ""]
    entries: list[tuple[str, str, str]] = []
    unmatched: list[str] = []
    if roster_rows is None:
        entries = [(o["student"], "", _cell(o)) for o in sorted(graded, key=lambda o: o["student"])]
    else:
        matcher = _Matcher(roster_rows, [MOODLE_IDNUMBER, MOODLE_USERNAME, MOODLE_EMAIL, ("SIS Login ID",),
                                         ("SIS User ID",)])
        matched, unmatched = _match(roster_rows, outcomes, matcher)
        for i, o in sorted(matched.items()):
            if _cell(o) != "":
                row = roster_rows[i]
                entries.append((_field(row, MOODLE_IDNUMBER) or o["student"], _field(row, MOODLE_EMAIL), _cell(o)))
    with_email = bool(entries) and all(email for _, email, _ in entries)
    head = ["idnumber", "email", safe(title)] if with_email else ["idnumber", safe(title)]
    out = [head] + [[safe(i), safe(e), c] if with_email else [safe(i), c] for i, e, c in entries]
    return _csv(out), unmatched
