"""Measure each corpus case's metrics on the standard scenes (docs/autograding.md).

    .venv/bin/python bench/grading_margins.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fastapi.testclient import TestClient  # noqa: E402

from server.app import create_app  # noqa: E402
from server.config import Settings  # noqa: E402
from tests.grading_corpus import CASES, STANDARD_SCENES  # noqa: E402


def main() -> None:
    import tempfile

    d = tempfile.mkdtemp()
    settings = Settings(workers=2, asset_dir=d + "/a", jobs_db=d + "/j.db", log_level="WARNING", png_cache_bytes=0)
    with TestClient(create_app(settings)) as c:
        print("| case | max FLIP | min PSNR dB | max max_abs | min SSIM | scenes failed: FLIP, PSNR, max_abs, SSIM at the defaults |")
        print("|---|---:|---:|---:|---:|---|")
        for name, (sub, ref, _) in CASES.items():
            failed = []
            for metric in ("flip", "psnr", "max_abs", "ssim"):
                r = c.post("/v1/grade", json={"submission": sub, "reference": ref, "scenes": STANDARD_SCENES, "metric": metric}).json()
                failed.append(sum(not x["passed"] for x in r["scenes"]))
            s = r["scenes"]
            flip = max(x["flip"] for x in s)
            psnr = min(x["psnr"] for x in s)
            mx = max(x["max_abs"] for x in s)
            ssim = min(x["ssim"] for x in s)
            best = max(s, key=lambda x: x["flip"])
            counts = ", ".join(f"{f}/{len(s)}" for f in failed)
            print(f"| {name} | {flip:.4g} | {psnr:.4g} | {mx} | {ssim:.4g} | {counts} (most visible in scene {best['index']}) |")
        sub, ref, _ = CASES["correct"]
        scenes8 = (STANDARD_SCENES * 2)[:8]
        scenes8 = [dict(s, width=256, height=256) for s in scenes8]
        t0 = time.perf_counter()
        c.post("/v1/grade", json={"submission": sub, "reference": ref, "scenes": scenes8})
        print(f"\ngrading one submission on 8 scenes of 256² (2 render processes, cache off): {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
