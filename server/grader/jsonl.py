"""The class's outcomes as JSON lines, and the one way every grader output reaches disk.

``write_jsonl`` writes one Outcome (server/grader/outcome.py) per line, keys sorted, so two
runs over the same class give the same file and a diff shows what changed.  Images stay out
unless asked for: a class of 60 with three 256² PNGs per scene is tens of megabytes, and
the report (not this file) is where images are looked at.

``write_atomic`` is how results.json (Gradescope, PrairieLearn), the CSVs and these lines
are written: to a temporary file beside the target, then ``os.replace``, so a reader (the
platform's harness, a resumed run) sees the old file or the new one, never half of one.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """``data`` at ``path``, whole or not at all (a crash leaves the previous file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp makes it 0600; the platform may read it as another user than the grader's.
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _without_images(outcome: dict) -> dict:
    return {**outcome, "scenes": [{**s, "images": None} for s in outcome.get("scenes", [])]}


def lines(outcomes: Iterable[dict], images: bool = False) -> str:
    """The JSON-lines text: one outcome a line, keys sorted, images only with ``images``."""
    return "".join(json.dumps(o if images else _without_images(o), sort_keys=True) + "\n" for o in outcomes)


def write_jsonl(path: str | Path, outcomes: Iterable[dict], images: bool = False) -> None:
    write_atomic(path, lines(outcomes, images))


def read_jsonl(path: str | Path) -> list[dict]:
    """The outcomes a previous run wrote (blank lines skipped)."""
    text = Path(path).read_text(encoding="utf-8")
    return [json.loads(line) for line in text.splitlines() if line.strip()]
