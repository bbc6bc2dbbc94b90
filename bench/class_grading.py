"""A class graded by ``python -m server grade``: 60 submissions × 6 scenes at 256², start-up
included, with and without the reference cache, embedded and against a running service
(docs/benchmarks.md, issue 27: target ≤ 20 s with the cache on this 2-core machine).

    .venv/bin/python -m bench.class_grading [--students 60] [--workers 2] [--repeats 1] [--smoke]
        [--cases cached,uncached,images,service] [--trees DIR,DIR] [--phases]

The class: the typical mistakes of tests/grading_corpus/ and the correct shader, cycled
(or ``--correct-share`` of it correct, the rest mistakes), each with a comment of its own so that every student's program is a distinct source (as a
class's are: each is compiled, none is a program-cache hit).  The assignment is
docs/examples/blinn_phong_point/assignment.toml, its scenes at ``--side``.
Rows: the command's wall time (a fresh process: imports, render processes, EGL), per
submission, and the ratio to the cached embedded run.  ``--trees`` runs the command from
each source tree in turn within every round (a checkout before and after a change, on the
same machine at the same time): a row per tree and case, and the median of the per-round
ratios to the first tree.

``--phases``: what one pair costs by phase, in this process on one core as a render process
runs (one llvmpipe thread, one OpenMP thread, pinned), the class graded through grade()
with the reference cache: the reference's PNG decoded (or rendered, once a scene), the
student's render, each metric, and the pipe (the pair and its answer pickled both ways).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import pickle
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


def run(cmd: list[str], env: dict, cwd: Path = ROOT) -> float:
    t0 = time.perf_counter()
    env = dict(env, PYTHONPATH=str(cwd))  # the tree's server, and its render processes'
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=1800, check=False)
    elapsed = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {out.returncode}:\n{out.stderr[-3000:]}")
    return elapsed


ROWS = ("cached", "uncached", "images", "service")


def phases(args) -> None:
    """Per pair, by phase (``--phases``): see the module's docstring."""
    os.environ.update(LP_NUM_THREADS="1", OMP_NUM_THREADS="1")  # before GL and OpenMP load
    os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    from server.assets.library import Assets
    from server.assets.store import AssetStore
    from server.config import Settings
    from server.encode import encode_png
    from server.gpu.renderer import Renderer
    from server.grader.assignment import load
    from server.protocol import GradePair
    from server.quality import metrics
    from server.quality.grading import grade
    from server.quality.requests import GradeRequest, parse
    from server.render import grading as render_grading
    from server.scene.parse import scene_hash
    from server.scene.schema import Scene

    spent: dict[str, list[float]] = {}

    def timed(name: str, fn):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent.setdefault(name, []).append(time.perf_counter() - t)
        return wrapper

    # Whichever of these the tree has (the metrics' functions changed with issue 31).
    for module, name, label in ((metrics, "_flip", "FLIP"), (metrics, "_flip_planes", "FLIP: the submission's half"),
                                (metrics, "_reference_planes", "FLIP: the reference's half (kept)"),
                                (metrics, "_flip_pair", "FLIP: the pair's error, mean"),
                                (metrics, "_ssim", "SSIM"), (metrics, "_heatmap", "heatmap PNG"),
                                (render_grading, "decode_png", "reference: cached PNG decoded")):
        if hasattr(module, name):
            setattr(module, name, timed(label, getattr(module, name)))
    for name in ("compare", "identical"):
        setattr(render_grading, name, timed(f"metrics ({name}, all)", getattr(render_grading, name)))

    with tempfile.TemporaryDirectory(prefix="sp-phases-") as tmp:
        tmp = Path(tmp)
        make_class(tmp / "class", args.students, args.correct_share)
        make_assignment(tmp / "assignment.json", args.side)
        assignment = load(tmp / "assignment.json")
        settings = Settings(asset_dir=str(tmp / "a"), jobs_db=str(tmp / "j.db"), log_level="WARNING")
        assets = Assets(AssetStore(str(tmp / "a")))
        renderer = Renderer(assets=assets)
        renderer.render(Scene.model_validate({"width": 16, "height": 16}))  # EGL and the first program: start-up

        def render_pixels(scene):
            label = "student's render" if scene.shader is not None else "reference: rendered"
            t = time.perf_counter()
            result = renderer.render(scene)
            spent.setdefault(label, []).append(time.perf_counter() - t)
            if result.compiled and scene.shader is not None:
                spent.setdefault("(of which compiles)", []).append(result.timings_ms["compile"] / 1e3)
            return result.pixels

        class InProcess:
            """The pool and a render process in one: the pair and its answer pickled as the
            pipe does, the reference's PNG rendered once a scene (the PNG cache)."""

            def __init__(self) -> None:
                self.pngs: dict[str, bytes] = {}

            async def reference_png(self, scene) -> bytes:
                key = scene_hash(scene)
                if key not in self.pngs:
                    self.pngs[key] = encode_png(render_pixels(scene))
                return self.pngs[key]

            async def grade_pair(self, pair: dict) -> dict:
                t = time.perf_counter()
                job = pickle.loads(pickle.dumps(GradePair(**pair)))
                ipc = time.perf_counter() - t
                out = render_grading.grade_pair(render_pixels, assets, job)
                t = time.perf_counter()
                out = pickle.loads(pickle.dumps(out))
                spent.setdefault("pipe: the pair and its answer pickled", []).append(ipc + time.perf_counter() - t)
                return out

        grader = InProcess()
        pairs = 0
        t0 = time.perf_counter()
        for d in sorted((tmp / "class").iterdir()):
            body = assignment.grade_request({"fragment": (d / "blinn_phong.frag").read_text()}, include_images=False)
            req = parse(GradeRequest, body, settings, assets).request()
            asyncio.run(grade(req, grader, settings, assets, concurrency=1))
            pairs += len(req["scenes"])
        wall = time.perf_counter() - t0
    print(f"| {args.students} submissions × 6 scenes at {args.side}², one process on one core: {pairs} pairs "
          f"| pairs timed | ms a timed pair (median) | ms a pair, over all {pairs} |")
    print("|---|---:|---:|---:|")
    for name, ts in spent.items():
        print(f"| {name} | {len(ts)} | {1e3 * statistics.median(ts):.1f} | {1e3 * sum(ts) / pairs:.1f} |")
    print(f"| the whole pair (grade() included) | {pairs} | | {1e3 * wall / pairs:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--students", type=int, default=60)
    ap.add_argument("--side", type=int, default=256)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--correct-share", type=float, default=0.0,
                    help="the share of the class that is correct (default: the corpus cycled, 1 in 8)")
    ap.add_argument("--cases", default=",".join(ROWS), help=f"which rows, of {','.join(ROWS)}")
    ap.add_argument("--trees", default=str(ROOT), help="source trees to run the command from, in turn each round")
    ap.add_argument("--phases", action="store_true", help="what a pair costs by phase, in this process")
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    if args.smoke:
        args.students, args.side, args.workers, args.repeats = 3, 32, 1, 1
    if args.phases:
        return phases(args)
    wanted = args.cases.split(",")
    trees = [Path(t).resolve() for t in args.trees.split(",")]
    if "service" in wanted and len(trees) > 1:
        raise SystemExit("--cases service runs support/live.py's server, of this tree only: not with --trees")
    with tempfile.TemporaryDirectory(prefix="sp-class-") as tmp:
        tmp = Path(tmp)
        make_class(tmp / "class", args.students, args.correct_share)
        make_assignment(tmp / "assignment.json", args.side)
        base = [sys.executable, "-m", "server", "grade", str(tmp / "assignment.json"), str(tmp / "class"),
                "--no-resume", "--format", "jsonl,canvas"]
        env = dict(os.environ, SHADEPLAY_LOG_LEVEL="WARNING")
        rows: dict[str, list[float]] = {}
        servers: dict[Path, LiveServer] = {}
        try:
            for _ in range(args.repeats):
                for tree in trees:
                    if "service" in wanted and tree not in servers:
                        servers[tree] = LiveServer(workers=args.workers, log_level="WARNING")
                    cases = {
                        "cached": ("embedded, reference cache on",
                                   base + ["--workers", str(args.workers), "--out", str(tmp / "a")], env),
                        "uncached": ("embedded, reference cache off",
                                     base + ["--workers", str(args.workers), "--out", str(tmp / "b")],
                                     dict(env, SHADEPLAY_GRADE_REFERENCE_CACHE="0")),
                        "images": ("embedded, cache on, with images (html report)",
                                   base[:-1] + ["jsonl,canvas,html", "--workers", str(args.workers), "--out", str(tmp / "c")], env),
                        "service": ("running service (--url, async jobs), cache on",
                                    base + ["--url", servers[tree].url, "--out", str(tmp / "d")] if tree in servers else [], env),
                    }
                    for case in wanted:
                        name, cmd, e = cases[case]
                        label = name if len(trees) == 1 else f"{name} [{tree}]"
                        rows.setdefault(label, []).append(run(cmd, e, tree))
        finally:
            for server in servers.values():
                server.stop()
    first = statistics.median(next(iter(rows.values())))
    mix = f"{args.correct_share:.0%} correct" if args.correct_share else "the corpus cycled, 1 in 8 correct"
    print(f"| {args.students} submissions ({mix}) × 6 scenes at {args.side}², {args.workers} render processes "
          f"| median s (of {args.repeats}) | per submission ms | × the first row |")
    print("|---|---:|---:|---:|")
    for name, times in rows.items():
        m = statistics.median(times)
        print(f"| {name} | {m:.1f} | {1e3 * m / args.students:.0f} | {m / first:.2f} |")
    if len(trees) > 1:
        per_tree = len(wanted)
        names = list(rows)
        print("\nmedian of the per-round ratios to the first tree: " + "; ".join(
            f"{names[t * per_tree + c]}: {statistics.median(b / a for a, b in zip(rows[names[c]], rows[names[t * per_tree + c]])):.2f}"
            for t in range(1, len(trees)) for c in range(per_tree)))


if __name__ == "__main__":
    main()
