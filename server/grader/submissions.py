"""Submissions on disk: which paths are students, and the shader files each hands in.

A path given to ``python -m server grade`` is one submission when it is a file, or a folder
that holds a file the assignment names (or with ``--single``, whatever it holds: a
Gradescope upload may keep the student's folders); otherwise it is a class folder,
and each entry in it is one student's submission: a sub-folder, or a file with the
submission file's extension (``alice.frag``, as docs/examples/grade_folder.py took them).

A file is found by its exact name, else by its name in any case, anywhere in the
submission's tree (Gradescope keeps the folders a student uploads), the shallowest first.
A file the assignment needs and the submission lacks is a format error naming what the
submission does hold, never a crash; so is one that is a symbolic link (it could point at
the reference solution beside the assignment in a grader's container).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from server import __version__
from server.grader.assignment import MAX_SOURCE_BYTES, Assignment

MAX_TREE_FILES = 2000  # a submission's files looked through for a name (an upload of node_modules stops here)


@dataclass
class Submission:
    student: str
    path: Path
    sources: dict[str, str] = field(default_factory=dict)  # stage -> GLSL
    problems: list[str] = field(default_factory=list)  # format errors found on disk
    fingerprint: str = ""


def _stages(assignment: Assignment) -> dict[str, str]:
    return {st: name for st in ("fragment", "vertex") if (name := getattr(assignment.submission, st))}


def _tree(root: Path) -> list[Path]:
    out = []
    for p in sorted(root.rglob("*"), key=lambda p: (len(p.parts), str(p))):
        if len(out) >= MAX_TREE_FILES:
            break
        # Links listed (to be refused by name in read()), hidden files not.
        if (p.is_file() or p.is_symlink()) and not any(part.startswith(".") for part in p.relative_to(root).parts):
            out.append(p)
    return out


def discover(paths: list[Path], assignment: Assignment, single: bool = False) -> list[tuple[str, Path]]:
    """(student, path) for each submission the paths hold, sorted by student; a name seen
    twice (two class folders with an alice) keeps both, the second suffixed.  ``single``:
    each path is one submission whatever it holds (a Gradescope or PrairieLearn upload)."""
    names = {n.lower() for n in _stages(assignment).values()}
    suffixes = {Path(n).suffix.lower() for n in names}
    found: list[tuple[str, Path]] = []
    for path in paths:
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such file or folder")
        if path.is_file():
            found.append((path.stem, path))
        elif single or any(p.is_file() and p.name.lower() in names for p in path.iterdir()):
            found.append((path.resolve().name, path))
        elif path.is_dir():
            for child in sorted(path.iterdir()):
                if child.name.startswith("."):
                    continue
                if child.is_dir():
                    found.append((child.name, child))
                elif child.is_file() and child.suffix.lower() in suffixes:
                    found.append((child.stem, child))
    seen: dict[str, int] = {}
    out = []
    for student, path in sorted(found, key=lambda sp: (sp[0], str(sp[1]))):
        n = seen.get(student, 0)
        seen[student] = n + 1
        out.append((student if n == 0 else f"{student}~{n + 1}", path))
    return out


def read(student: str, path: Path, assignment: Assignment) -> Submission:
    sub = Submission(student, path)
    stages = _stages(assignment)
    files = [path] if path.is_file() else _tree(path)
    for stage, name in stages.items():
        if path.is_file():
            # A lone file is the fragment shader (or the only stage the assignment names).
            match = path if (stage == "fragment" or len(stages) == 1) else None
        else:
            match = next((p for p in files if p.name == name), None) or \
                next((p for p in files if p.name.lower() == name.lower()), None)
        if match is None:
            held = ", ".join(sorted(p.name for p in files)[:12]) or "no files"
            sub.problems.append(f"the submission has no {name} (the {stage} shader); it holds: {held}")
            continue
        if match is not path and match.is_symlink():
            # A link could point anywhere the grader can read: the reference solution beside
            # the assignment in a Gradescope or PrairieLearn container.
            sub.problems.append(f"{match.name} is a symbolic link, not a file: hand in the file itself")
            continue
        data = match.read_bytes()
        if len(data) > MAX_SOURCE_BYTES:
            sub.problems.append(f"{match.name} is {len(data):,} bytes, over the limit of {MAX_SOURCE_BYTES:,}")
            continue
        if b"\x00" in data:
            at = data.index(b"\x00")
            sub.problems.append(f"{match.name} holds NUL bytes (byte {at}; saved as UTF-16?): save it as plain text (UTF-8)")
            continue
        try:
            sub.sources[stage] = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            sub.problems.append(f"{match.name} is not UTF-8 text (byte {exc.start}): save it as plain text")
    sub.fingerprint = fingerprint(assignment, sub)
    return sub


def fingerprint(assignment: Assignment, sub: Submission) -> str:
    """What decides a grade: the assignment (its reference's sources included), the
    submission's sources and this version.  Unchanged, a submission is not graded again."""
    blob = json.dumps({"version": __version__, "assignment": assignment.model_dump(mode="json"),
                       "reference": assignment.reference_fields(), "sources": sub.sources,
                       "problems": sub.problems}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()
