"""Grade a folder of student fragment shaders against a built-in reference; write a CSV.

    python grade_folder.py submissions/ grades.csv --url http://127.0.0.1:8000

Each ``*.frag`` in the folder is one student's submission (its file name is the student).
Needs only httpx (or httpx2): ``pip install httpx``.

The REST API in a page, to read or adapt.  For a class, use ``python -m server grade``
(docs/autograding.md): an assignment file, points and partial credit, async jobs, resuming,
Gradescope, PrairieLearn and Canvas outputs, the class report.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

try:
    import httpx
except ImportError:  # the service's own test environment has httpx2
    import httpx2 as httpx

# The assignment: Blinn-Phong, graded on the standard scenes with FLIP.
REFERENCE = {"lighting": "blinn_phong"}
SCENES = [
    {"width": 128, "height": 128},
    {"width": 128, "height": 128, "model": {"scale": [1.6, 0.7, 1.0], "rotate_deg": [20, 30, 0]},
     "lights": [{"type": "point", "position": [2, 3, 4]}], "material": {"shininess": 60}},
    {"width": 128, "height": 128, "material": {"ambient": [0.3, 0.1, 0.2], "shininess": 40},
     "lights": [{"type": "point", "position": [0.5, 1.2, 2.0], "ambient": [0.25, 0.25, 0.25],
                 "attenuation": {"constant": 0.3, "linear": 0.2, "quadratic": 0.15}}]},
    {"width": 128, "height": 128, "material": {"shininess": 3}, "lights": [{"type": "point", "position": [4, 0.5, -1.5]}]},
]


def post_grade(client, body: dict, tries: int = 20):
    """A 429 (a limit) or a 503 (starting, or busy) is waited out as Retry-After says."""
    for _ in range(tries):
        r = client.post("/v1/grade", json=body)
        if r.status_code not in (429, 503):
            return r
        time.sleep(min(60.0, float(r.headers.get("retry-after", "1"))))
    return r


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", type=Path)
    ap.add_argument("csv", type=Path)
    ap.add_argument("--url", default="http://127.0.0.1:8000")
    ap.add_argument("--metric", default="flip")
    args = ap.parse_args()
    rows = []
    with httpx.Client(base_url=args.url, timeout=300) as client:
        for path in sorted(args.folder.glob("*.frag")):
            body = {"submission": {"shader": {"fragment": path.read_text()}}, "reference": REFERENCE,
                    "scenes": SCENES, "metric": args.metric}
            r = post_grade(client, body)
            if r.status_code >= 500:  # the service failed (502: no scene could be graded): no grade, not a 0
                rows.append({"student": path.stem, "score": "", "passed": "", "reasons": f"not graded: HTTP {r.status_code}"})
                continue
            r.raise_for_status()
            result = r.json()
            reasons = "; ".join(f"scene {s['index']}: {s['reason']}" for s in result["scenes"] if s["reason"])
            rows.append({"student": path.stem, "score": f"{result['score']:.3f}", "passed": result["passed"], "reasons": reasons})
            print(f"{path.stem}: {result['score']:.2f}", file=sys.stderr)
    with args.csv.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["student", "score", "passed", "reasons"])
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
