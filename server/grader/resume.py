"""Resuming a class: each outcome is kept as it is graded, so a run that stops (Ctrl-C, a
lost connection, the laptop closed) or a run again after a few students resubmit grades
only what changed.

One JSON file per student under ``OUT/.outcomes/``, written atomically the moment its
grade is in; an outcome is taken again only when its fingerprint (the assignment, the
submission's sources, this version: server/grader/submissions.py) is the same and it was
gradable.  A not-gradable outcome (the service failed) is always graded again.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from pathlib import Path


class Outcomes:
    def __init__(self, out_dir: Path) -> None:
        self.dir = out_dir / ".outcomes"
        self.dir.mkdir(parents=True, exist_ok=True)

    def _path(self, student: str) -> Path:
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", student).strip("._")[:80] or "student"
        return self.dir / f"{slug}-{hashlib.sha256(student.encode()).hexdigest()[:10]}.json"

    def get(self, student: str, fingerprint: str, images: bool = False) -> dict | None:
        """The kept outcome, if it still holds; ``images``: only if it has its scenes'
        images (a run for the report after one for the CSV grades again)."""
        try:
            kept = json.loads(self._path(student).read_text())
        except (OSError, ValueError):
            return None  # none kept, or a file a crash cut short: grade it again
        if kept.get("fingerprint") != fingerprint or kept.get("status") == "not_gradable":
            return None
        if images and any(s.get("status") == "graded" and not s.get("images") and not s.get("error")
                          for s in kept.get("scenes") or ()):
            return None
        return kept

    def put(self, outcome: dict) -> None:
        path = self._path(outcome["student"])
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".tmp-")
        with os.fdopen(fd, "w") as f:
            json.dump(outcome, f, sort_keys=True)
        os.replace(tmp, path)
