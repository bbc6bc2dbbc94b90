"""The trade-off plots of docs/tradeoff.md: each standard scene's sweep, time against RMSE.

    .venv/bin/python -m pip install matplotlib   # docs extra: pip install -e '.[docs]'
    .venv/bin/python bench/tradeoff_plots.py [--repeats N]   # writes docs/tradeoff-*.png

The standard scenes are the sphere scenes of the grading set (docs/autograding.md; the
fourth, a torus, has no analytic reference) plus a glossy one, at 128²: the default
sweep (72 settings) for each, and the glossy sweep for the glossy scene.  Prints each
frontier as a Markdown table.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from server.assets.library import Assets  # noqa: E402
from server.assets.store import AssetStore  # noqa: E402
from server.config import Settings  # noqa: E402
from server.gpu.renderer import Renderer  # noqa: E402
from server.quality.tradeoff import check_request, measure  # noqa: E402
from server.scene.parse import parse_scene  # noqa: E402
from tests.grading_corpus import STANDARD_SCENES  # noqa: E402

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


def plot(name: str, result: dict, path: Path) -> None:
    pts = result["points"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    ax.scatter([p["time_ms"] for p in pts], [p["rmse"] for p in pts], s=14, color="#999999", label="setting")
    front = [pts[i] for i in result["frontier"]]
    ax.plot([p["time_ms"] for p in front], [p["rmse"] for p in front], "o-", color="#c0392b", ms=4, label="Pareto frontier")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median render time, ms (llvmpipe, 2 cores)")
    ax.set_ylabel("RMSE vs float64 reference, 1/255")
    ax.set_title(f"{name}, 128²")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    settings = Settings()
    parse = lambda d, prefix=(): parse_scene(d, settings, prefix=prefix, assets=assets)  # noqa: E731
    renderer = Renderer(assets=assets)
    for i, (name, fields) in enumerate(SCENES.items(), start=1):
        plan = check_request({"scene": fields | SIZE, "repeats": args.repeats}, parse)
        result = measure(renderer, plan, parse)
        path = ROOT / "docs" / f"tradeoff-{i}.png"
        plot(name, result, path)
        pts = result["points"]
        print(f"### {name} ({len(pts)} settings; reference {result['reference']['seconds']:.1f} s) → docs/{path.name}\n")
        print("| setting | time ms | RMSE | max | FLIP |\n|---|---:|---:|---:|---:|")
        for j in result["frontier"]:
            p = pts[j]
            print(f"| {label(p['settings'])} | {p['time_ms']:.2f} | {p['rmse']:.3f} | {p['max_abs']:.1f} | {p['flip']:.4f} |")
        print()


if __name__ == "__main__":
    main()
