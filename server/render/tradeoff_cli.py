"""python -m server tradeoff scene.json: the /v1/tradeoff sweep in this process (on its own
renderer: this is the render side), as a table."""

from __future__ import annotations

import argparse
import json
import sys

from server.assets.library import Assets
from server.assets.store import AssetStore
from server.config import Settings
from server.errors import ShadeplayError
from server.gpu.renderer import Renderer
from server.quality.requests import TradeoffRequest, parse
from server.render.tradeoff import measure
from server.scene.parse import loads, parse_scene


def format_table(result: dict) -> str:
    points = result["points"]
    names = list(points[0]["settings"]) if points else []
    head = names + ["time ms", "RMSE", "max", "FLIP", "px/tri", "Pareto"]
    rows = [
        [str(p["settings"][n]) for n in names]
        + [f"{p['time_ms']:.2f}", f"{p['rmse']:.3f}", f"{p['max_abs']:.1f}", f"{p['flip']:.4f}",
           f"{p['pixels_per_triangle']:.1f}", "*" if p["pareto"] else ""]
        for p in sorted(points, key=lambda p: p["time_ms"])
    ]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    ref = result["reference"]
    out = [
        f"renderer: {result['renderer']} · {result['repeats']} repeats · reference: {ref['kind']}, "
        f"{ref['samples_per_pixel']} points per pixel ({ref['seconds']:.1f} s) · errors in 1/255",
        line(head),
        *(line(r) for r in rows),
    ]
    return "\n".join(out)


def tradeoff_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m server tradeoff", description="measure a scene's speed–accuracy trade")
    parser.add_argument("scene", help="a scene JSON file (- for standard input)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--knobs", help='JSON, e.g. \'{"msaa": [0, 4], "shading": ["gouraud", "phong"]}\'')
    parser.add_argument("--json", action="store_true", help="print the JSON answer /v1/tradeoff gives")
    args = parser.parse_args(argv)

    settings = Settings()
    assets = Assets(AssetStore(settings.asset_dir))
    text = sys.stdin.read() if args.scene == "-" else open(args.scene).read()
    body = {"scene": loads(text), "repeats": args.repeats}
    if args.knobs:
        body["knobs"] = loads(args.knobs)
    parse_point = lambda d, prefix=(): parse_scene(d, settings, prefix=prefix, assets=assets)  # noqa: E731
    try:
        plan = parse(TradeoffRequest, body, settings, assets).plan
        result = measure(Renderer(assets=assets), plan, parse_point)
    except ShadeplayError as exc:
        print(f"error: {exc.message}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0
