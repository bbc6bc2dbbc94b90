"""The in-process renderer of this checkout against the same at another git revision: did a
change (a restructure, say) cost render time?

    .venv/bin/python -m bench.revisions [--rev dd78bd9] [--rounds 4] [--repeats 30] [--smoke]

The revision is checked out into a temporary git worktree.  Each round runs one process per
tree, in the order ABBA (so that a machine slowing down or speeding up through the run does
not favour one tree), and each process times ``Renderer.render`` (draw and readback, no
encode) of the scenes below after two warm-up renders; a tree's figure is the median of its
processes' medians.  Both trees run with this checkout's .venv.  ``--smoke``: HEAD against
itself, 32², one round of 2 repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench import SMOKE_HELP

ROOT = Path(__file__).resolve().parents[1]
SCENES = {
    "default": {"width": 512, "height": 512},
    "default, small": {"width": 64, "height": 64},
    "cel, outline, skybox": {"width": 256, "height": 256, "lighting": "cel", "cel": {"outline": {"width_px": 2}},
                             "environment": {"cubemap": "builtin:sky", "skybox": True}},
}

# Run in each tree (its own server package first on the path): {scene: median ms}.  Its
# timing loop is written out, not support.timing.median_ms: an older revision lacks support/.
PROBE = r"""
import json, statistics, sys, tempfile, time
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene
scenes, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
assets = Assets(AssetStore(tempfile.mkdtemp()))
renderer = Renderer(assets=assets)
out = {}
for name, fields in scenes.items():
    scene = parse_scene(fields, assets=assets)
    renderer.render(scene); renderer.render(scene)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        renderer.render(scene)
        times.append((time.perf_counter() - t0) * 1e3)
    out[name] = statistics.median(times)
print(json.dumps(out))
"""


def run_tree(tree: Path, scenes: dict, repeats: int) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(scenes), str(repeats)], cwd=tree,
                         env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rev", default="dd78bd9", help="the revision to compare with (default: dd78bd9, the renderer before it was split into passes)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    scenes = SCENES
    if args.smoke:
        args.rev, args.rounds, args.repeats = "HEAD", 1, 2
        scenes = {name: dict(fields, width=32, height=32) for name, fields in SCENES.items()}
    with tempfile.TemporaryDirectory(prefix="sp-rev-") as tmp:
        old = Path(tmp) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(old), args.rev], cwd=ROOT, check=True)
        try:
            runs: dict[str, list[dict]] = {"rev": [], "this": []}
            for _ in range(args.rounds):
                for side in ("rev", "this", "this", "rev"):
                    runs[side].append(run_tree(old if side == "rev" else ROOT, scenes, args.repeats))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT, check=True)
    print(f"{args.rounds} rounds (ABBA), {args.repeats} renders a process; medians of the processes' medians, ms\n")
    print(f"| scene | {args.rev} | this checkout | this ÷ {args.rev} |")
    print("|---|---:|---:|---:|")
    for name in scenes:
        before = statistics.median(r[name] for r in runs["rev"])
        after = statistics.median(r[name] for r in runs["this"])
        print(f"| {scenes[name]['width']}² {name} | {before:.1f} | {after:.1f} | {after / before:.2f} |")


if __name__ == "__main__":
    main()
