"""The trade-off plots of docs/tradeoff.md: each standard scene's sweep, time against RMSE.

    .venv/bin/python -m pip install matplotlib   # docs extra: pip install -e '.[docs]'
    .venv/bin/python -m bench.tradeoff_plots [--repeats N]   # writes docs/tradeoff-*.png
    .venv/bin/python -m bench.tradeoff_plots --smoke         # one scene, 32², two settings; plots to a temporary folder

The standard scenes are the sphere scenes of the grading set (docs/autograding.md; the
fourth, a torus, has no analytic reference) plus a glossy one, at 128²: the default
sweep (72 settings) for each, and the glossy sweep for the glossy scene.  Prints each
frontier as a Markdown table; without matplotlib (a docs extra), the tables only.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench import SMOKE_HELP
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.config import Settings
from server.gpu.renderer import Renderer
from server.quality.requests import TradeoffRequest, parse
from server.render.tradeoff import measure
from server.scene.parse import parse_scene
from support.grading_corpus import STANDARD_SCENES

ROOT = Path(__file__).resolve().parents[1]

SIZE = {"width": 128, "height": 128}
SCENES = {
    "lecture sphere": STANDARD_SCENES[0],
    "scaled, rotated, point light": STANDARD_SCENES[1],
    "attenuated, ambient": STANDARD_SCENES[2],
    "lit from the side and behind": STANDARD_SCENES[4],
    "glossy sky reflection": {"lights": [{"type": "point", "position": [2, 3, 4]}],
                              "environment": {"cubemap": "builtin:sky", "skybox": False,
                                              "reflect": {"strength": 0.5, "roughness": 0.4}}},
}


def label(settings: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in settings.items())


def plot(name: str, result: dict, path: Path, side: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = result["points"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    ax.scatter([p["time_ms"] for p in pts], [p["rmse"] for p in pts], s=14, color="#999999", label="setting")
    front = [pts[i] for i in result["frontier"]]
    ax.plot([p["time_ms"] for p in front], [p["rmse"] for p in front], "o-", color="#c0392b", ms=4, label="Pareto frontier")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median render time, ms (llvmpipe, 2 cores)")
    ax.set_ylabel("RMSE vs float64 reference, 1/255")
    ax.set_title(f"{name}, {side}²")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    scenes, size, knobs, out = SCENES, SIZE, {}, ROOT / "docs"
    if args.smoke:
        scenes, size, knobs = dict(list(SCENES.items())[:1]), {"width": 32, "height": 32}, {"knobs": {"msaa": [0, 4]}}
        args.repeats, out = 1, Path(tempfile.mkdtemp(prefix="shadeplay-bench-"))
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        out = None
        print("matplotlib is not installed (the docs extra: pip install -e '.[docs]'): tables only, no plots\n")
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    settings = Settings()
    parse_point = lambda d, prefix=(): parse_scene(d, settings, prefix=prefix, assets=assets)  # noqa: E731
    renderer = Renderer(assets=assets)
    for i, (name, fields) in enumerate(scenes.items(), start=1):
        plan = parse(TradeoffRequest, {"scene": fields | size, "repeats": args.repeats, **knobs}, settings, assets).plan
        result = measure(renderer, plan, parse_point)
        where = ""
        if out is not None:
            path = out / f"tradeoff-{i}.png"
            plot(name, result, path, size["width"])
            where = f" → {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}"
        pts = result["points"]
        print(f"### {name} ({len(pts)} settings; reference {result['reference']['seconds']:.1f} s){where}\n")
        print("| setting | time ms | RMSE | max | FLIP |\n|---|---:|---:|---:|---:|")
        for j in result["frontier"]:
            p = pts[j]
            print(f"| {label(p['settings'])} | {p['time_ms']:.2f} | {p['rmse']:.3f} | {p['max_abs']:.1f} | {p['flip']:.4f} |")
        print()


if __name__ == "__main__":
    main()
