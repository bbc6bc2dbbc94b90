"""A class graded by ``python -m server grade``: 60 submissions × 6 scenes at 256², start-up
included, with and without the reference cache, embedded and against a running service
(docs/benchmarks.md, issue 27: target ≤ 20 s with the cache on this 2-core machine).

    .venv/bin/python -m bench.class_grading [--students 60] [--workers 2] [--repeats 1] [--smoke]

The class: the typical mistakes of tests/grading_corpus/ and the correct shader, cycled
(or ``--correct-share`` of it correct, the rest mistakes), each with a comment of its own so that every student's program is a distinct source (as a
class's are: each is compiled, none is a program-cache hit).  The assignment is
docs/examples/blinn_phong_point/assignment.toml, its scenes at ``--side``.
Rows: the command's wall time (a fresh process: imports, render processes, EGL), per
submission, and the ratio to the cached embedded run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from bench import SMOKE_HELP
from support.grading_corpus import CASES
from support.live import LiveServer

ROOT = Path(__file__).resolve().parents[1]
ASSIGNMENT = ROOT / "docs" / "examples" / "blinn_phong_point" / "assignment.toml"


def make_class(folder: Path, students: int, correct_share: float) -> None:
    """``correct_share`` of the class hands in the correct shader, the rest the typical
    mistakes in turn (0: the corpus's eight shaders cycled, one correct in eight)."""
    sources = [sub["shader"]["fragment"] for sub, _, _ in CASES.values()
               if "fragment" in sub["shader"] and "vertex" not in sub["shader"] and "space" not in sub]
    correct, mistakes = sources[0], sources[1:]
    for i in range(students):
        d = folder / f"student{i:03d}"
        d.mkdir(parents=True)
        if correct_share:
            text = correct if (i % 100) < 100 * correct_share else mistakes[i % len(mistakes)]
        else:
            text = sources[i % len(sources)]
        # A comment after #version: a distinct source, the same shading.
        head, _, rest = text.partition("\n")
        (d / "blinn_phong.frag").write_text(f"{head}\n// student {i}\n{rest}")


def make_assignment(path: Path, side: int) -> None:
    a = tomllib.loads(ASSIGNMENT.read_text())
    a.pop("$schema", None)
    for s in a["scenes"]:
        s["scene"].update(width=side, height=side)
    path.write_text(json.dumps(a))


def run(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800, check=False)
    elapsed = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {out.returncode}:\n{out.stderr[-3000:]}")
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--students", type=int, default=60)
    ap.add_argument("--side", type=int, default=256)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--correct-share", type=float, default=0.0,
                    help="the share of the class that is correct (default: the corpus cycled, 1 in 8)")
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    if args.smoke:
        args.students, args.side, args.workers, args.repeats = 3, 32, 1, 1
    with tempfile.TemporaryDirectory(prefix="sp-class-") as tmp:
        tmp = Path(tmp)
        make_class(tmp / "class", args.students, args.correct_share)
        make_assignment(tmp / "assignment.json", args.side)
        base = [sys.executable, "-m", "server", "grade", str(tmp / "assignment.json"), str(tmp / "class"),
                "--no-resume", "--format", "jsonl,canvas"]
        env = dict(os.environ, SHADEPLAY_LOG_LEVEL="WARNING")
        rows: dict[str, list[float]] = {}
        server = LiveServer(workers=args.workers, log_level="WARNING")
        try:
            cases = {
                "embedded, reference cache on": (base + ["--workers", str(args.workers), "--out", str(tmp / "a")], env),
                "embedded, reference cache off": (base + ["--workers", str(args.workers), "--out", str(tmp / "b")],
                                                  dict(env, SHADEPLAY_GRADE_REFERENCE_CACHE="0")),
                "embedded, cache on, with images (html report)": (
                    base[:-1] + ["jsonl,canvas,html", "--workers", str(args.workers), "--out", str(tmp / "c")], env),
                "running service (--url, async jobs), cache on": (
                    base + ["--url", server.url, "--out", str(tmp / "d")], env),
            }
            for _ in range(args.repeats):
                for name, (cmd, e) in cases.items():
                    rows.setdefault(name, []).append(run(cmd, e))
        finally:
            server.stop()
    first = statistics.median(next(iter(rows.values())))
    mix = f"{args.correct_share:.0%} correct" if args.correct_share else "the corpus cycled, 1 in 8 correct"
    print(f"| {args.students} submissions ({mix}) × 6 scenes at {args.side}², {args.workers} render processes "
          f"| median s (of {args.repeats}) | per submission ms | × the first row |")
    print("|---|---:|---:|---:|")
    for name, times in rows.items():
        m = statistics.median(times)
        print(f"| {name} | {m:.1f} | {1e3 * m / args.students:.0f} | {m / first:.2f} |")


if __name__ == "__main__":
    main()
